"""fes_evaluate: the hybrid FES evaluation of issue 6 (spec §6, §7.1), headless, no ROS.

3-minute trials at 0.5 and 0.8 mph, several seeds, for the paper's controller and the delay-aware variant; a
muscle-delay sweep; C14 (kinematic only), C15 (e-stop); the cable topology (the paper's rig, T_c = 20 ms) at both
speeds and a cable-lag sweep; ē_s with the sliding term of (18) weakened and off. Each trial's result is written to
``<out>/trials/<name>.json`` (and its whole 1 kHz log to ``<name>.log.npz``) as soon as it completes, and finished
trials are skipped on a re-run, so an interrupted evaluation loses nothing; ``--rescore`` recomputes the metrics
of finished trials from their logs. Writes ``summary.md`` / ``summary.json`` (Table-2 metrics beside the paper's,
claims C1-C7 and C10-C16 with pass/fail) and PNG plots.

    fes_evaluate [--out results/fes_eval] [--seeds 3] [--duration 180] [--workers 1] [--quick] [--only PATTERN..]
"""

from __future__ import annotations

import argparse
import fnmatch
import json
import math
import multiprocessing as mp
import os
import sys
import time
from dataclasses import asdict
from pathlib import Path

import numpy as np

from exo_fes.core.evaluate import PAPER, TrialSpec, load_log, run_trial, save_log, trial_metrics, with_delay

#: bump when a change makes earlier trial results incomparable (2: the whole log is kept, per-cycle metrics leave
#: out cycles that span a missed heel strike); older results are re-run, not reused
RESULTS_VERSION = 2

#: the cable topology's motor layer, as in config/params/fes_stim_allocator_cable.yaml (a unit test checks it)
CABLE = {"topology": "cable", "lead_time_constant": 0.02, "lead_filter": 0.005}
#: the cable rig's controller overrides, as in config/params/fes_controller_cable.yaml (a unit test checks it): the
#: stride fades in over the treadmill ramp (without it seed 100 trips S3 at 2.3 s at 20 ms lag), and the robust
#: terms of (11) use each leg's own norm (with the shared one seeds 2 and 5 trip S3 mid-run); see README
CABLE_CONTROLLER = {"stride_fade_in_cycles": 5.0, "robust_norm": "leg"}
#: seeds of the cable-lag sweep (100: the EMD sweep's seed, whose start-up transient tripped S3 at 20 ms, see README)
CABLE_SWEEP_SEEDS = (0, 1, 100)
#: ē_s against the sliding term of (18): paper gains, the sliding term 10x weaker, and off (k7 = k8 = 0)
ES_VARIANTS = {"paper": {}, "sliding_0.1x": {"k7": 0.65, "k8": 0.005}, "sliding_off": {"k7": 0.0, "k8": 0.0}}

VARIANTS = {
    "paper": {},
    "delay_aware": {"delay_compensation": "feedforward", "ff_gain": 0.7, "ff_lead": 0.08, "ff_predictor": 0.06},
}


def _bar(done: int, total: int, t0: float, label: str) -> None:
    frac = done / max(total, 1)
    eta = (time.time() - t0) / frac * (1 - frac) if frac > 0 else float("nan")
    bar = "#" * int(30 * frac) + "-" * (30 - int(30 * frac))
    sys.stderr.write(f"\r[{bar}] {done}/{total} trials  eta {eta:5.0f} s  {label[:40]:40s}")
    sys.stderr.flush()


def _run_one(job: tuple[str, dict, str]) -> tuple[str, dict]:
    name, spec_d, out = job
    spec = TrialSpec(**spec_d)
    t0 = time.perf_counter()
    log = run_trial(spec)
    wall = time.perf_counter() - t0
    save_log(log, Path(out) / "trials" / f"{name}.log.npz")
    res = score(name, spec_d, log)
    res["wall_time"] = wall
    _write(Path(out) / "trials" / f"{name}.json", res)
    return name, res


def _write(path: Path, res: dict) -> None:
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(res, indent=1, default=float))
    os.replace(tmp, path)


def score(name: str, spec_d: dict, log) -> dict:
    """The metrics of one trial from its log (used after a run and by --rescore)."""
    spec = TrialSpec(**spec_d)
    res = trial_metrics(log, spec, log.period)
    res["name"] = name
    res["spec"] = spec_d
    res["results_version"] = RESULTS_VERSION
    if spec.estop_at is not None:
        k0 = int(round(spec.estop_at / 1e-3))
        res["c15_zero_from_estop_sample"] = bool(np.all(log.pw[k0:] == 0) and np.all(log.current[k0:] == 0))
        res["c15_latched"] = bool(log.stopped[k0:].all())
        res["c15_active_before"] = bool(np.any(log.pw[:k0] > 0) and np.any(log.current[:k0] != 0))
    return res


def plan(args) -> dict[str, TrialSpec]:
    jobs: dict[str, TrialSpec] = {}
    for variant, ctrl in VARIANTS.items():
        for speed in (0.5, 0.8):
            for seed in range(args.seeds):
                label = "plot" if seed == 0 else "main"
                jobs[f"{variant}_{speed}mph_s{seed}"] = TrialSpec(speed_mph=speed, seed=seed, duration=args.duration,
                                                                  controller=ctrl, label=f"{label}:{variant}")
        for emd in args.emd:
            base = TrialSpec(speed_mph=0.8, seed=100, duration=args.sweep_duration, controller=ctrl,
                             label=f"sweep:{variant}", stop_on_safety=False,
                             safety={"current_stop_factor": 1000.0})  # analysis of the loop: no S3/S7/S8 stop
            jobs[f"sweep_{variant}_emd{int(round(emd * 1000)):03d}"] = with_delay(base, emd)
    jobs["c14_kinematic_only"] = TrialSpec(speed_mph=0.8, seed=7, duration=min(60.0, args.duration), stiffness=False,
                                           label="c14")
    jobs["c15_estop"] = TrialSpec(speed_mph=0.8, seed=8, duration=12.0, estop_at=10.0, label="c15")
    # the paper's rig: antagonistic cable pairs, the spec's cable lag, the paper controller (issue 6 follow-up)
    for speed in (0.5, 0.8):
        for seed in range(args.seeds):
            jobs[f"cable_{speed}mph_s{seed}"] = TrialSpec(speed_mph=speed, seed=seed, duration=args.duration,
                                                          allocator=CABLE, controller=CABLE_CONTROLLER,
                                                          label="cable")
    for lag in args.cable_lags:  # lag sweep with the motor layer's lead compensator; without it at the spec's lag
        for tag, alloc in (("fb", CABLE), ("nofb", {"topology": "cable"})):
            if tag == "nofb" and abs(lag - 0.02) > 1e-9:
                continue
            for seed in CABLE_SWEEP_SEEDS:
                jobs[f"cablelag_{tag}_{int(round(lag * 1000)):02d}ms_s{seed}"] = TrialSpec(
                    speed_mph=0.8, seed=seed, duration=args.sweep_duration, allocator=alloc,
                    controller=CABLE_CONTROLLER, cable={"cable_lag": lag}, label=f"cablelag:{tag}")
    # ē_s (spec §10): the sliding term of (18) pins e_s; without it / weaker, e_s is free to grow
    for tag, ctrl in ES_VARIANTS.items():
        jobs[f"es_{tag}"] = TrialSpec(speed_mph=0.8, seed=101, duration=args.sweep_duration, controller=ctrl,
                                      label=f"es:{tag}")
    if args.exo_sim:
        from exo_fes.core.exosim_plant import exosim_available

        if not exosim_available():
            print("[warn] --exo-sim: exo_sim.core.plant is not importable; skipped", file=sys.stderr)
        else:
            for variant, ctrl in VARIANTS.items():
                jobs[f"exosim_{variant}"] = TrialSpec(speed_mph=0.8, seed=0, duration=args.exo_sim_duration,
                                                      controller=ctrl, plant="exo_sim", label=f"exosim:{variant}")
    return jobs


def _same_spec(saved: dict, spec: TrialSpec) -> bool:
    """A finished trial counts when its recorded spec equals this one (fields added later at their defaults)."""
    default = asdict(TrialSpec())
    new = asdict(spec)
    return all(saved.get(k, default[k]) == v for k, v in new.items())


def _mean_sd(vals):
    v = np.array([x for x in vals if x is not None and math.isfinite(x)])
    return (float(v.mean()), float(v.std())) if v.size else (float("nan"), float("nan"))


def summarise(results: dict[str, dict], args) -> tuple[str, dict]:
    lines = ["# Hybrid FES evaluation (issue 6)", ""]
    summary: dict = {"variants": {}, "claims": {}}
    legs = ("left", "right")
    for variant in VARIANTS:
        main = [r for n, r in results.items() if n.startswith(f"{variant}_") and "mph_s" in n]
        rows = []
        for r in main:
            for leg in legs:
                rows.append({"trial": r["name"], "leg": leg, "speed": r["speed_mph"],
                             "knee_rms": r[f"{leg}_knee_rms"], "knee_sd": r[f"{leg}_knee_rms_sd"],
                             "hip_rms": r[f"{leg}_hip_rms"], "hip_sd": r[f"{leg}_hip_rms_sd"],
                             "knee_mean": r[f"{leg}_knee_mean_err"], "hip_mean": r[f"{leg}_hip_mean_err"],
                             "es": r[f"{leg}_es_mean"], "es_win": r[f"{leg}_es_window_mean"],
                             "stopped": r["stopped"]})
        k = _mean_sd([x["knee_rms"] for x in rows])
        h = _mean_sd([x["hip_rms"] for x in rows])
        by_speed = {s: (_mean_sd([x["knee_rms"] for x in rows if x["speed"] == s])[0],
                        _mean_sd([x["hip_rms"] for x in rows if x["speed"] == s])[0]) for s in (0.5, 0.8)}
        summary["variants"][variant] = {"leg_trials": rows, "knee_rms_mean": k[0], "hip_rms_mean": h[0],
                                        "knee_rms_worst": max((x["knee_rms"] for x in rows), default=float("nan")),
                                        "hip_rms_worst": max((x["hip_rms"] for x in rows), default=float("nan")),
                                        "by_speed": by_speed,
                                        "mean_sd_of_window_rms": {
                                            "knee": _mean_sd([x["knee_sd"] for x in rows])[0],
                                            "hip": _mean_sd([x["hip_sd"] for x in rows])[0]}}
        lines += [f"## Variant `{variant}` ({VARIANTS[variant] or 'paper defaults'})", "",
                  "| trial | leg | RMS knee (deg) | RMS hip (deg) | ē knee | ē hip | ē_s (N m s) "
                  "| ē_s 1-cycle window |",
                  "|---|---|---|---|---|---|---|---|"]
        for x in rows:
            lines.append(f"| {x['trial']} | {x['leg'][0].upper()} | {x['knee_rms']:.1f} ± {x['knee_sd']:.1f} | "
                         f"{x['hip_rms']:.1f} ± {x['hip_sd']:.1f} | {x['knee_mean']:+.1f} | {x['hip_mean']:+.1f} | "
                         f"{x['es']:+.2f} | {x['es_win']:+.2f} |")
        s = summary["variants"][variant]
        lines += ["", f"Group mean RMS knee **{k[0]:.2f}°** (paper 4.2), hip **{h[0]:.2f}°** (paper 2.7); worst "
                  f"leg-trial knee {s['knee_rms_worst']:.2f}° (paper 8.5), hip {s['hip_rms_worst']:.2f}° (paper 4.7). "
                  f"At 0.8 mph knee/hip {by_speed[0.8][0]:.2f}/{by_speed[0.8][1]:.2f}° (paper 3.15/2.58); at 0.5 mph "
                  f"{by_speed[0.5][0]:.2f}/{by_speed[0.5][1]:.2f}° (paper 5.23/2.77).", ""]
    # delay sweep
    lines += ["## Knee/hip error against the muscle's electromechanical delay (0.8 mph)", "",
              "| EMD (ms) | variant | RMS knee | RMS hip | stopped |", "|---|---|---|---|---|"]
    sweep: dict = {}
    for n, r in sorted(results.items()):
        if n.startswith("sweep_"):
            variant = r["label"].split(":")[1]
            emd = int(n.rsplit("emd", 1)[1])
            sweep.setdefault(variant, []).append((emd, r["knee_rms"], r["hip_rms"]))
            lines.append(f"| {emd} | {variant} | {r['knee_rms']:.2f} | {r['hip_rms']:.2f} | {r['stopped']} |")
    summary["sweep"] = sweep
    # cable topology (the paper's rig)
    cab = [r for n, r in sorted(results.items()) if n.startswith("cable_") and "mph_s" in n]
    if cab:
        lines += ["## Cable topology (antagonistic cable pairs, T_c = 20 ms, motor-layer lead compensator)", "",
                  f"Allocator: `{CABLE}`; paper controller with `{CABLE_CONTROLLER}`.", "",
                  "| trial | RMS knee L/R (deg) | RMS hip L/R (deg) | stopped | hip current at I_max "
                  "| lead switches/cycle |",
                  "|---|---|---|---|---|---|"]
        for r in cab:
            lines.append(f"| {r['name']} | {r['left_knee_rms']:.2f} / {r['right_knee_rms']:.2f} | "
                         f"{r['left_hip_rms']:.2f} / {r['right_hip_rms']:.2f} | "
                         f"{r['stopped_at'] if r['stopped'] else 'no'} | {r['hip_current_saturated_fraction']:.2f} | "
                         f"{r['c13_motor_lead_switches_per_cycle']:.0f} |")
        kn = [r[f"{leg}_knee_rms"] for r in cab for leg in legs]
        hp = [r[f"{leg}_hip_rms"] for r in cab for leg in legs]
        summary["cable"] = {"knee_rms_mean": _mean_sd(kn)[0], "hip_rms_mean": _mean_sd(hp)[0],
                            "knee_rms_worst": max(kn), "hip_rms_worst": max(hp),
                            "stopped": [r["name"] for r in cab if r["stopped"]]}
        lines += ["", f"Cable group mean knee {_mean_sd(kn)[0]:.2f}°, hip {_mean_sd(hp)[0]:.2f}°; worst leg-trial "
                  f"knee {max(kn):.2f}° / hip {max(hp):.2f}° (paper 8.5 / 4.7).", ""]
    by_lag: dict = {}
    for n, r in sorted(results.items()):
        if n.startswith("cablelag_"):
            tag, ms = n.split("_")[1], int(n.split("_")[2][:-2])
            by_lag.setdefault((tag, ms), []).append(r)
    lag: dict = {}
    if by_lag:
        lines += ["## Cable response lag sweep (0.8 mph, paper gains with CABLE_CONTROLLER, seeds " +
                  ", ".join(str(x) for x in CABLE_SWEEP_SEEDS) + ")", "",
                  "| T_c (ms) | lead compensator | RMS knee (runs without stop) | RMS hip | safety stops (seed: s) |",
                  "|---|---|---|---|---|"]
        for (tag, ms), rs in sorted(by_lag.items()):
            ok = [r for r in rs if not r["stopped"]]
            k = _mean_sd([r["knee_rms"] for r in ok])[0]
            h = _mean_sd([r["hip_rms"] for r in ok])[0]
            stops = ", ".join(f"{r['seed']}: {r['stopped_at']:.1f}" for r in rs if r["stopped"]) or "-"
            lines.append(f"| {ms} | {'on' if tag == 'fb' else 'off'} | {k:.2f} ({len(ok)}/{len(rs)}) | {h:.2f} | "
                         f"{stops} |")
            lag.setdefault(tag, []).append((ms, k, h, min((r["stopped_at"] for r in rs if r["stopped"]),
                                                         default=None)))
        lines.append("")
        summary["cable_lag_sweep"] = lag
    es = {n[3:]: r for n, r in results.items() if n.startswith("es_")}
    if es:
        lines += ["## ē_s against the sliding term of (18) (0.8 mph, 1 seed)", "",
                  "| (18) | k7 | k8 | ē_s L/R controller's e_s (N m s) | ē_s L/R one-cycle window (N m s) | "
                  "max abs(e_s) | RMS knee | RMS hip |", "|---|---|---|---|---|---|---|---|"]
        for tag in ES_VARIANTS:
            if tag not in es:
                continue
            r = es[tag]
            ctrl = {**{"k7": 6.5, "k8": 0.05}, **ES_VARIANTS[tag]}
            lines.append(f"| {tag} | {ctrl['k7']} | {ctrl['k8']} | {r['left_es_mean']:+.2f} / "
                         f"{r['right_es_mean']:+.2f} | {r['left_es_window_mean']:+.2f} / "
                         f"{r['right_es_window_mean']:+.2f} | {r.get('es_abs_max', float('nan')):.2f} | "
                         f"{r['knee_rms']:.2f} | {r['hip_rms']:.2f} |")
        lines.append("")
        summary["es"] = {t: {k: es[t][k] for k in ("left_es_mean", "right_es_mean", "left_es_window_mean",
                                                    "right_es_window_mean", "knee_rms", "hip_rms")} for t in es}
    # claims
    allres = [r for n, r in results.items() if "mph_s" in n or n.startswith(("c14", "cable"))]
    paper = summary["variants"].get("paper", {})
    rows_p = paper.get("leg_trials", [])
    c = {}
    c["C1"] = all(r["c1_coactivation_samples"] == 0 and r["c1_multi_lead_samples"] == 0 for r in allres)
    c["C2"] = all(r["c2_pw_violations"] == 0 for r in allres)
    c["C3"] = all(r["c3_current_violations"] == 0 and r["c3_slew_violations"] == 0
                  and r["c3_negative_cable_current"] == 0 for r in allres)
    c["C4"] = all(r["c4_initial_ok"] and r["c4_finite"] for r in allres)
    c["C5"] = bool(rows_p) and all(x["knee_rms"] <= 8.5 and x["hip_rms"] <= 4.7 and not x["stopped"] for x in rows_p)
    c["C5_group_means"] = bool(rows_p) and paper["knee_rms_mean"] <= 4.2 and paper["hip_rms_mean"] <= 2.7
    c["C6"] = bool(rows_p) and all(paper["by_speed"][s][1] < paper["by_speed"][s][0] for s in (0.5, 0.8))
    sp = sorted(sweep.get("paper", []))
    c["C7"] = len(sp) >= 2 and all(b[1] >= a[1] - 0.05 for a, b in zip(sp, sp[1:])) and sp[-1][1] > sp[0][1] and \
        (sp[-1][2] - sp[0][2]) < (sp[-1][1] - sp[0][1])
    main_p = [r for n, r in results.items() if n.startswith("paper_") and "mph_s" in n]
    c["C10"] = all(r[f"{leg}_es_drift_ok"] is not False for r in main_p for leg in legs)
    c["C11"] = True  # structural: (11) and (18) take no ρ input (controller.py); V_κ continuous by construction
    c["C12"] = all(all(r[f"{j}_cycle_std"] <= PAPER["cycle_std"][j] for j in PAPER["cycle_std"]) for r in main_p)
    c["C13"] = all(r["c13_bursts_ok"] for r in main_p)
    c14 = results.get("c14_kinematic_only")
    c["C14"] = bool(c14) and not c14["stopped"] and c14["knee_rms"] < 15 and c14["hip_rms"] < 10
    c15 = results.get("c15_estop")
    c["C15"] = bool(c15) and c15["c15_zero_from_estop_sample"] and c15["c15_latched"] and c15["c15_active_before"]
    c["C16"] = all(r["c16_fatigue_loss_max"] < 0.2 for r in main_p)
    if cab:
        c["CABLE"] = all(not r["stopped"] and max(r["left_knee_rms"], r["right_knee_rms"]) <= 8.5
                         and max(r["left_hip_rms"], r["right_hip_rms"]) <= 4.7 for r in cab)
    summary["claims"] = c
    ex = {n: r for n, r in results.items() if n.startswith("exosim_")}
    if ex:
        lines += ["", "## On the simulator's plant (exo_sim ExoSim, passive_leg, its own 3.0 s gait)", "",
                  "| trial | RMS knee L/R (deg) | RMS hip L/R (deg) | stopped | pw at cap |", "|---|---|---|---|---|"]
        for n, r in sorted(ex.items()):
            lines.append(f"| {n} | {r['left_knee_rms']:.2f} / {r['right_knee_rms']:.2f} | {r['left_hip_rms']:.2f} / "
                         f"{r['right_hip_rms']:.2f} | {r['stopped']} | {r['pw_at_cap_fraction']:.2f} |")
        summary["exo_sim"] = {n: {k: r[k] for k in ("knee_rms", "hip_rms", "stopped")} for n, r in ex.items()}
    notes = {
        "C1": "no quad+ham overlap at any sample; one lead motor per joint (cable)",
        "C2": "pw ∈ {0} ∪ [20, PW_max]; amplitude 80 mA, 60 Hz fixed",
        "C3": "|i| ≤ I_max, |di/dt| ≤ slew while running, cable currents ≥ 0",
        "C4": "u_s(t0) = e_s(t0) = 0, all finite",
        "C5": "every leg-trial within the paper's worst case (8.5° knee, 4.7° hip), paper controller",
        "C5_group_means": "paper controller's group means ≤ 4.2° / 2.7°",
        "C6": "hip RMS < knee RMS at each speed",
        "C7": "knee RMS rises with EMD, hip changes less",
        "C10": "|e_s| does not drift (last 60 s ≤ 1.5 × 60-120 s)",
        "C11": "structural: the laws have no ρ input",
        "C12": "cycle-to-cycle joint-angle SD ≤ paper's",
        "C13": "each knee gets a hamstring and a quadriceps burst every cycle",
        "C14": "kinematic-only loop stays bounded",
        "C15": "e-stop: all pw and currents 0 from the e-stop sample, latched",
        "C16": "fatigue loss < 20 % in 3 min",
        "CABLE": "cable topology (T_c = 20 ms): every leg-trial within 8.5° knee / 4.7° hip, no safety stop",
    }
    lines += ["", "## Claims (§7.1)", "", "| claim | result | check |", "|---|---|---|"]
    for key, ok in c.items():
        lines.append(f"| {key} | {'PASS' if ok else 'FAIL'} | {notes.get(key, '')} |")
    extra = []
    for r in main_p:
        extra.append((r["name"], r["pw_at_cap_fraction"], r["hip_current_saturated_fraction"],
                      r["c13_muscle_switches_per_cycle"], r["c13_motor_lead_switches_per_cycle"],
                      r["c16_fatigue_loss_max"], r["recruitment_flat_fraction"]))
    lines += ["", "| trial | pw at cap | hip current saturated | muscle switches/cycle | motor lead switches/cycle | "
              "fatigue loss | B_m≈0 fraction |", "|---|---|---|---|---|---|---|"]
    for e in extra:
        lines.append(f"| {e[0]} | {e[1]:.2f} | {e[2]:.2f} | {e[3]:.1f} | {e[4]:.1f} | {e[5]:.3f} | {e[6]:.2f} |")
    return "\n".join(lines) + "\n", summary


def plots(out: Path, results: dict, summary: dict) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    made = []

    def save(fig, name: str) -> None:
        path = out / name
        fig.tight_layout()
        fig.savefig(path, dpi=110)
        plt.close(fig)
        made.append(str(path))

    for variant in (*VARIANTS, "cable"):
        f = out / "trials" / f"{variant}_0.8mph_s0.log.npz"
        if not f.exists():
            continue
        log = load_log(f)
        a = max(0, log.t.size - int(round(3 * log.period / 1e-3)))  # the last three gait cycles
        cur = log.current[a:]
        if cur.shape[1] == 8:  # cable pairs: the net current per joint (+ motor − − motor)
            cur = cur[:, 0::2] - cur[:, 1::2]
        d = {"q": log.q[a:], "q_d": log.q_d[a:], "pw": log.pw[a:], "current": cur}
        t = log.t[a:]
        fig, ax = plt.subplots(4, 1, figsize=(10, 9), sharex=True)
        for j, name in enumerate(("left hip", "left knee", "right hip", "right knee")):
            ax[j].plot(t, np.degrees(d["q_d"][:, j]), "k--", lw=1, label="reference")
            ax[j].plot(t, np.degrees(d["q"][:, j]), lw=1, label="measured")
            ax[j].set_ylabel(f"{name} (deg)")
        ax[0].legend(loc="upper right")
        ax[-1].set_xlabel("time (s)")
        fig.suptitle(f"Joint angles vs references, 0.8 mph, {variant}")
        save(fig, f"angles_{variant}.png")
        fig, ax = plt.subplots(3, 1, figsize=(10, 7), sharex=True)
        names = ("L quadriceps", "L hamstrings", "R quadriceps", "R hamstrings")
        for i in range(4):
            ax[i // 2].plot(t, d["pw"][:, i], lw=1, label=names[i])
        ax[0].set_ylabel("pulse width (us)")
        ax[1].set_ylabel("pulse width (us)")
        ax[0].legend(loc="upper right")
        ax[1].legend(loc="upper right")
        for j, name in enumerate(("LH", "LK", "RH", "RK")):
            ax[2].plot(t, d["current"][:, j], lw=1, label=name)
        ax[2].set_ylabel("motor current (A)")
        ax[2].legend(loc="upper right", ncol=4)
        ax[2].set_xlabel("time (s)")
        fig.suptitle(f"Stimulation and motor commands, 0.8 mph, {variant}")
        save(fig, f"commands_{variant}.png")
    if summary.get("cable_lag_sweep"):
        fig, ax = plt.subplots(figsize=(7, 4.5))
        for tag, pts in sorted(summary["cable_lag_sweep"].items()):
            pts = sorted(pts)
            lbl = "with lead compensator" if tag == "fb" else "without (stopped at {})".format(
                ", ".join(f"{p[3]:.0f} s" for p in pts if p[3] is not None) or "-")
            ax.plot([p[0] for p in pts], [p[1] for p in pts], "o-" if tag == "fb" else "x", ms=8, label=f"knee, {lbl}")
            ax.plot([p[0] for p in pts], [p[2] for p in pts], "s--" if tag == "fb" else "+", ms=8, label=f"hip, {lbl}")
        ax.axhline(8.5, color="grey", lw=0.8, ls=":")
        ax.axhline(4.7, color="grey", lw=0.8, ls=":")
        ax.set_xlabel("cable response lag T_c (ms)")
        ax.set_ylabel("RMS error (deg)")
        ax.legend(fontsize=8)
        ax.set_title("Cable topology: tracking error vs cable lag, 0.8 mph")
        save(fig, "cable_lag_sweep.png")
    if summary.get("sweep"):
        fig, ax = plt.subplots(figsize=(7, 4.5))
        for variant, pts in summary["sweep"].items():
            pts = sorted(pts)
            x = [p[0] for p in pts]
            ax.plot(x, [p[1] for p in pts], "o-", label=f"knee, {variant}")
            ax.plot(x, [p[2] for p in pts], "s--", label=f"hip, {variant}")
        ax.axhline(4.2, color="grey", lw=0.8, ls=":")
        ax.axhline(2.7, color="grey", lw=0.8, ls=":")
        ax.set_xlabel("electromechanical (pure) delay (ms); activation 40/80 ms on top")
        ax.set_ylabel("RMS error (deg)")
        ax.legend()
        ax.set_title("Tracking error vs muscle delay, 0.8 mph")
        save(fig, "error_vs_delay.png")
    return made


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default=os.path.join(os.environ.get("EXO_ROOT", "."), "results", "fes_eval"))
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--duration", type=float, default=180.0, help="trial length [s] (paper: 180)")
    ap.add_argument("--sweep-duration", type=float, default=60.0)
    ap.add_argument("--emd", type=float, nargs="+", default=[0.0, 0.025, 0.05, 0.1], help="delay sweep [s]")
    ap.add_argument("--cable-lags", type=float, nargs="+", default=[0.005, 0.01, 0.02, 0.03],
                    help="cable response lag sweep T_c [s]")
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--exo-sim", action="store_true", help="also run both variants on exo_sim's ExoSim (passive_leg)")
    ap.add_argument("--exo-sim-duration", type=float, default=60.0)
    ap.add_argument("--quick", action="store_true", help="1 seed, 40 s trials, 20 s sweep (smoke run)")
    ap.add_argument("--fresh", action="store_true", help="ignore finished trials in --out")
    ap.add_argument("--rescore", action="store_true",
                    help="recompute the metrics of finished trials from their saved logs (no re-run)")
    ap.add_argument("--only", nargs="+", default=None, metavar="PATTERN",
                    help="run only the trials whose names match these shell patterns (the summary uses all done)")
    args = ap.parse_args(argv)
    if args.quick:
        args.seeds, args.duration, args.sweep_duration = 1, 40.0, 40.0
    if args.seeds < 1 or args.duration < 20 or args.workers < 1:
        print("[error] need --seeds >= 1, --duration >= 20, --workers >= 1", file=sys.stderr)
        return 2
    out = Path(args.out)
    (out / "trials").mkdir(parents=True, exist_ok=True)
    jobs = plan(args)
    results: dict[str, dict] = {}
    todo = []
    for name, spec in jobs.items():
        f = out / "trials" / f"{name}.json"
        if args.only and not any(fnmatch.fnmatch(name, pat) for pat in args.only):
            if f.exists():  # not selected: the summary still uses its finished result if it is current
                old = json.loads(f.read_text())
                if _same_spec(old.get("spec") or {}, spec) and old.get("results_version") == RESULTS_VERSION:
                    results[name] = old
            continue
        if f.exists() and not args.fresh:
            old = json.loads(f.read_text())
            if _same_spec(old.get("spec") or {}, spec) and old.get("results_version") == RESULTS_VERSION:
                log_file = out / "trials" / f"{name}.log.npz"
                if args.rescore and log_file.exists():  # metrics changed, the trial did not: score its log again
                    wall = old.get("wall_time")
                    old = score(name, old["spec"], load_log(log_file))
                    old["wall_time"] = wall
                    _write(f, old)
                results[name] = old
                continue
        todo.append((name, asdict(spec), str(out)))
    print(f"fes_evaluate: {len(jobs)} trials, {len(results)} already done, {len(todo)} to run -> {out}")
    t0 = time.time()
    try:
        if args.workers == 1:
            for i, job in enumerate(todo):
                _bar(i, len(todo), t0, job[0])
                name, res = _run_one(job)
                results[name] = res
        else:
            with mp.get_context("spawn").Pool(args.workers) as pool:
                for i, (name, res) in enumerate(pool.imap_unordered(_run_one, todo)):
                    results[name] = res
                    _bar(i + 1, len(todo), t0, name)
        _bar(len(todo), len(todo), t0, "done")
        sys.stderr.write("\n")
    except KeyboardInterrupt:
        sys.stderr.write("\ninterrupted: finished trials are kept; run again to continue\n")
        return 130
    text, summary = summarise(results, args)
    made = plots(out, results, summary)
    (out / "summary.md").write_text(text)
    (out / "summary.json").write_text(json.dumps(summary, indent=1, default=float))
    print(text)
    print("plots: " + ", ".join(made))
    return 0 if all(summary["claims"].get(k) for k in ("C1", "C2", "C3", "C4", "C15")) else 1


if __name__ == "__main__":
    raise SystemExit(main())

