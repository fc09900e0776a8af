"""Batch evaluation of the hybrid FES loop (issue 6 point 5; hybrid FES spec §6, §7.1).

One trial = the upper layer (HybridFesController) + the stimulator allocator (StimAllocator, with its §8 output
layer) + the plant (FesRig: the paper's rig, passive-leg human, exo_sim's muscle and cable models), stepped in
lockstep at 1 kHz, no ROS. Metrics are computed as the paper's Table 2 (§6): one-gait-cycle moving-window RMS of
hip and knee errors (mean ± SD over the trial), mean error per cycle, cycles segmented at right heel strike from
the 6th cycle after the belt reaches steady speed, ē_s both as the controller's integral and as a one-cycle
moving-window integral (D10).
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass, field, fields, replace
from typing import Any

import numpy as np
from exo_sim.core.cable import CableParams
from exo_sim.core.muscle import MuscleParams

from .allocator import AllocatorConfig, StimAllocator
from .controller import FesControllerConfig, FesInput, HybridFesController
from .rig import FesRig, RigParams
from .safety import SafetyLimits, StartupSequencer, TrackingErrorMonitor, joint_angle_violations, non_finite
from .trajectory import MPH, GaitReference

DEG = 180.0 / math.pi
#: Table 2 of the paper (spec §6): group means and worst leg-trials
PAPER = {"knee_rms_mean": 4.2, "hip_rms_mean": 2.7, "knee_rms_worst": 8.5, "hip_rms_worst": 4.7,
         "knee_rms_high": 3.15, "hip_rms_high": 2.58, "knee_rms_low": 5.23, "hip_rms_low": 2.77,
         "es_mean": 34.6, "es_range": (-40.4, 90.9),
         "cycle_std": {"right_knee": 5.85, "right_hip": 5.03, "left_knee": 8.57, "left_hip": 5.88}}


@dataclass(frozen=True, slots=True)
class TrialSpec:
    speed_mph: float = 0.8
    seed: int = 0
    duration: float = 180.0
    controller: dict = field(default_factory=dict)   # FesControllerConfig overrides
    allocator: dict = field(default_factory=dict)    # AllocatorConfig overrides
    safety: dict = field(default_factory=dict)       # SafetyLimits overrides
    muscle: dict = field(default_factory=dict)       # MuscleParams.from_dict overrides
    rig: dict = field(default_factory=dict)          # RigParams overrides
    cable: dict = field(default_factory=dict)
    kinematic_delay: float = 0.05                    # S9 start-up order
    stiffness_delay: float = 2.0
    stiffness: bool = True                           # False: kinematic-only (C14)
    estop_at: float | None = None                    # trigger an e-stop at this time (C15)
    stop_on_safety: bool = True                      # S7/S8 trip the latch (True) or are only counted
    plant: str = "rig"                               # "rig" (the paper's hip-fixed rig) or "exo_sim" (ExoSim)
    sim: dict = field(default_factory=dict)          # SimConfig overrides for plant="exo_sim"
    label: str = ""


@dataclass
class TrialLog:
    t: np.ndarray
    q: np.ndarray
    q_d: np.ndarray
    e: np.ndarray
    pw: np.ndarray
    current: np.ndarray
    u_s: np.ndarray
    e_s: np.ndarray
    tau_d: np.ndarray
    tau_k: np.ndarray
    sigma_m: np.ndarray
    sigma_e: np.ndarray
    rhs: np.ndarray        # right heel strike flags
    stopped: np.ndarray
    fatigue: np.ndarray    # (4) at the end
    recruit_flat: float    # fraction of stimulated time with s at 0 or 1 (B_m ≈ 0, §7.2 item 7)
    stop_reasons: tuple = ()
    period: float = 2.0    # [s] stride period of the reference used


def _merge_muscle(base: dict, over: dict) -> dict:
    out = {k: (dict(v) if isinstance(v, dict) else v) for k, v in base.items()}
    for k, v in over.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = {**out[k], **v}
        else:
            out[k] = v
    return out


def build(spec: TrialSpec):
    """Construct (reference, controller, allocator, rig, sequencer, limits) for a trial."""
    ctrl_cfg = FesControllerConfig.from_dict(spec.controller)
    alloc_cfg = AllocatorConfig.from_dict(spec.allocator)
    limits = SafetyLimits.from_dict(spec.safety)
    muscles = MuscleParams.from_dict(_merge_muscle({}, spec.muscle))
    if spec.plant == "exo_sim":
        from .exosim_plant import ExoSimPlant

        if alloc_cfg.topology != "bidirectional":
            raise ValueError("plant exo_sim has joint drives: use topology bidirectional")
        rig = ExoSimPlant(_merge_muscle({}, spec.muscle), spec.seed, spec.sim)
        ref = rig.reference()
    elif spec.plant == "rig":
        ref = GaitReference.for_speed(spec.speed_mph)
        rig_p = RigParams.from_dict({"drive_torque_per_amp": alloc_cfg.torque_per_amp_knee, **spec.rig})
        cable = CableParams.from_dict({"joint_gain": alloc_cfg.torque_per_amp_knee, **spec.cable})
        rig = FesRig(rig_p, muscles, alloc_cfg.topology, cable, ref, spec.speed_mph * MPH, seed=spec.seed)
    else:
        raise ValueError(f"plant must be 'rig' or 'exo_sim', got {spec.plant!r}")
    ctrl = HybridFesController(ctrl_cfg, ref)
    alloc = StimAllocator(alloc_cfg, limits)
    seq = StartupSequencer(spec.kinematic_delay, spec.stiffness_delay, spec.stiffness)
    return ref, ctrl, alloc, rig, seq, limits


def run_trial(spec: TrialSpec, progress=None) -> TrialLog:
    """Run one trial in lockstep at 1 kHz; ``progress(fraction)`` is called about every simulated second."""
    ref, ctrl, alloc, rig, seq, limits = build(spec)
    dt = rig.dt
    n = int(round(spec.duration / dt))
    nm = alloc.n_motors
    log = TrialLog(t=np.zeros(n), q=np.zeros((n, 4)), q_d=np.zeros((n, 4)), e=np.zeros((n, 4)),
                   pw=np.zeros((n, 4)), current=np.zeros((n, nm)), u_s=np.zeros((n, 2)), e_s=np.zeros((n, 2)),
                   tau_d=np.zeros((n, 2)), tau_k=np.zeros((n, 2)), sigma_m=np.zeros((n, 4)),
                   sigma_e=np.zeros((n, nm)), rhs=np.zeros(n, bool), stopped=np.zeros(n, bool),
                   fatigue=np.ones(4), recruit_flat=0.0)
    runaway = TrackingErrorMonitor(limits)
    seq.start(0.0)
    freeze = np.zeros(2, bool)
    flat = stim_on = 0
    for k in range(n):
        t = k * dt
        s = rig.sense()
        kin, stiff = seq.update(t)
        if (kin, stiff) != (ctrl.kinematic_on, ctrl.stiffness_on):
            ctrl.enable(kin, stiff)
        cmd = ctrl.update(FesInput(t, s.q, s.qd, s.tau_knee), freeze)
        # safety supervision of the controller side (S7, S8, S11) and the operator e-stop (S1)
        reasons = joint_angle_violations(s.q, limits) + runaway.update(t, cmd.e if kin else np.zeros(4))
        reasons += non_finite(q=s.q, qd=s.qd)
        if spec.estop_at is not None and t >= spec.estop_at:
            reasons.append("e-stop")
        if reasons and (spec.stop_on_safety or "e-stop" in reasons) and not alloc.stopped:
            for r in reasons:  # the latch keeps the reasons that stopped it, not every tick's repeat
                alloc.trip(r, t)
        out = alloc.update(t, cmd.u_kappa, cmd.u_s, s.joint_torque if alloc.cfg.topology == "cable" else None)
        freeze = out.saturated[[1, 3]]
        motor = out.joint_torque if alloc.cfg.topology == "bidirectional" else out.motor_current
        rig.step(motor, out.stim.pulse_width, out.stim.current, out.stim.frequency)
        log.t[k] = t
        log.q[k] = rig.true_q()
        log.q_d[k] = cmd.q_d
        log.e[k] = cmd.q_d - log.q[k]
        log.pw[k] = out.stim.pulse_width
        log.current[k] = out.motor_current
        log.u_s[k] = cmd.u_s
        log.e_s[k] = cmd.e_s
        log.tau_d[k] = cmd.tau_d
        log.tau_k[k] = s.tau_knee
        log.sigma_m[k] = out.sigma_m
        log.sigma_e[k] = out.sigma_e
        log.rhs[k] = rig.heel_strike[1]
        log.stopped[k] = out.safe_state
        rec = rig.muscles.recruitment if rig.muscles is not None else (0.0,) * 4
        for i in range(4):
            if out.stim.pulse_width[i] > 0:
                stim_on += 1
                if rec[i] <= 0.0 or rec[i] >= 1.0:
                    flat += 1
        if progress is not None and k % 1000 == 0:
            progress(k / n)
    log.fatigue = rig.muscles.fatigue if rig.muscles is not None else np.ones(4)
    log.recruit_flat = flat / max(stim_on, 1)
    log.stop_reasons = tuple(alloc.latch.reasons)
    log.period = ref.period
    if progress is not None:
        progress(1.0)
    return log


def save_log(log: TrialLog, path) -> None:
    """The whole 1 kHz log (float32, compressed), so the metrics can be recomputed without re-running."""
    arrays = {f.name: getattr(log, f.name) for f in fields(log)}
    out = {k: (v.astype(np.float32) if isinstance(v, np.ndarray) and v.dtype == np.float64 else v)
           for k, v in arrays.items() if isinstance(v, np.ndarray)}
    out["scalars"] = np.array(json.dumps({"recruit_flat": log.recruit_flat, "stop_reasons": list(log.stop_reasons),
                                          "period": log.period}))
    np.savez_compressed(path, **out)


def load_log(path) -> TrialLog:
    d = np.load(path)
    sc = json.loads(str(d["scalars"]))
    kw = {f.name: d[f.name].astype(np.float64) if d[f.name].dtype == np.float32 else d[f.name]
          for f in fields(TrialLog) if f.name in d.files}
    return TrialLog(**kw, recruit_flat=float(sc["recruit_flat"]), stop_reasons=tuple(sc["stop_reasons"]),
                    period=float(sc["period"]))


def moving_rms(x: np.ndarray, window: int) -> np.ndarray:
    """RMS over a moving window of ``window`` samples (valid part)."""
    c = np.concatenate(([0.0], np.cumsum(x * x)))
    return np.sqrt(np.maximum(c[window:] - c[:-window], 0.0) / window)


def moving_integral(x: np.ndarray, window: int, dt: float) -> np.ndarray:
    c = np.concatenate(([0.0], np.cumsum(x)))
    return (c[window:] - c[:-window]) * dt


def gait_cycles(edges: np.ndarray, end: int, period: float, dt: float,
                max_cycle_factor: float = 1.5) -> tuple[list[tuple[int, int]], int]:
    """Gait cycles (start, stop sample) between consecutive right heel strikes that end before ``end``.

    A cycle longer than ``max_cycle_factor`` reference periods spans a MISSED heel strike (on the hip-fixed rig
    the foot sometimes skims the belt below the F_on = 20 N stance threshold, so no rising edge is seen): it
    holds two strides, and time-normalising it as one cycle would compare mid-swing with stance. Such cycles
    are left out of the per-cycle metrics and counted (the second return value).
    """
    out: list[tuple[int, int]] = []
    missed = 0
    for a, b in zip(edges[:-1], edges[1:]):
        if b > end or b - a <= 10:
            continue
        if (b - a) * dt > max_cycle_factor * period:
            missed += 1
            continue
        out.append((int(a), int(b)))
    return out, missed


def trial_metrics(log: TrialLog, spec: TrialSpec, period: float, dt: float = 1e-3,
                  ramp_cycles: float = 5.0, max_cycle_factor: float = 1.5) -> dict[str, Any]:
    """Table 2 metrics per leg (§6) + the checks that need one trial's samples (C1-C4, C10-C13, C15, C16)."""
    # cycles start at right heel strike; analysis from the 6th cycle after the belt reached steady speed
    rhs = np.flatnonzero(log.rhs)
    if rhs.size:  # debounce contact chatter: a heel strike at least half a stride after the previous one
        keep = [rhs[0]]
        for k in rhs[1:]:
            if k - keep[-1] >= 0.5 * period / dt:
                keep.append(k)
        rhs = np.array(keep)
    steady = ramp_cycles * period
    after = rhs[log.t[rhs] >= steady] if rhs.size else rhs
    if after.size >= 7:
        start = int(after[5])
        cyc_edges = after[5:]
    else:  # no reliable heel strikes: fall back to the reference period (counted in the result)
        start = int(round((steady + 5 * period) / dt))
        cyc_edges = np.arange(start, log.t.size, int(round(period / dt)))
    end = log.t.size
    if log.stopped.any():
        end = min(end, int(np.flatnonzero(log.stopped)[0]))
    w = int(round(period / dt))
    cycles, missed = gait_cycles(cyc_edges, end, period, dt, max_cycle_factor)
    res: dict[str, Any] = {"speed_mph": spec.speed_mph, "seed": spec.seed, "label": spec.label,
                           "heel_strikes": int(rhs.size), "analysed_from": float(start * dt),
                           "cycles_used": len(cycles), "cycles_missed_heel_strike": missed,
                           "stopped": bool(log.stopped.any()), "stop_reasons": list(log.stop_reasons),
                           "stopped_at": float(np.flatnonzero(log.stopped)[0] * dt) if log.stopped.any() else None}
    seg = slice(start, end)
    names = {"left_hip": 0, "left_knee": 1, "right_hip": 2, "right_knee": 3}
    e_deg = log.e * DEG
    for name, j in names.items():
        x = e_deg[seg, j]
        if x.size <= w:
            res[f"{name}_rms"] = res[f"{name}_rms_sd"] = float("nan")
            res[f"{name}_mean_err"] = res[f"{name}_mean_err_sd"] = float("nan")
            continue
        mr = moving_rms(x, w)
        res[f"{name}_rms"] = float(mr.mean())
        res[f"{name}_rms_sd"] = float(mr.std())
        per_cycle = [e_deg[a:b, j].mean() for a, b in cycles]
        res[f"{name}_mean_err"] = float(np.mean(per_cycle)) if per_cycle else float("nan")
        res[f"{name}_mean_err_sd"] = float(np.std(per_cycle)) if per_cycle else float("nan")
        # C12 cycle-to-cycle consistency: group STD of the joint angle across cycles (time-normalised, 100 pts)
        normed = [log.q[np.linspace(a, b - 1, 100).astype(int), j] * DEG for a, b in cycles]
        res[f"{name}_cycle_std"] = float(np.std(np.array(normed), axis=0).mean()) if len(normed) > 2 else float("nan")
    for leg, kk in (("left", 0), ("right", 1)):
        es = log.e_s[seg, kk]
        per_cycle = [log.e_s[a:b, kk].mean() for a, b in cycles]
        res[f"{leg}_es_mean"] = float(np.mean(per_cycle)) if per_cycle else float("nan")
        res[f"{leg}_es_sd"] = float(np.std(per_cycle)) if per_cycle else float("nan")
        mov = moving_integral(log.tau_d[:, kk] - log.tau_k[:, kk], w, dt)[max(start - w, 0):max(end - w, 0)]
        res[f"{leg}_es_window_mean"] = float(mov.mean()) if mov.size else float("nan")
        res[f"{leg}_es_window_sd"] = float(mov.std()) if mov.size else float("nan")
        res[f"{leg}_es_abs_max"] = float(np.abs(es).max()) if es.size else float("nan")
        # C10: no drift: max |e_s| over the last 60 s <= 1.5 × max over 60-120 s (+ a small floor)
        n = log.t.size
        if n * dt >= 180 - 1e-6 and not log.stopped.any():
            late = np.abs(log.e_s[n - 60000:, kk]).max()
            mid = np.abs(log.e_s[60000:120000, kk]).max()
            res[f"{leg}_es_drift_ok"] = bool(late <= 1.5 * mid + 0.5)
        else:
            res[f"{leg}_es_drift_ok"] = None
    # C1: antagonists never together; hips never stimulated (no hip channels exist); one lead per joint
    pw = log.pw
    res["c1_coactivation_samples"] = int(np.sum((pw[:, 0] > 0) & (pw[:, 1] > 0))
                                         + np.sum((pw[:, 2] > 0) & (pw[:, 3] > 0)))
    if log.sigma_e.shape[1] == 8:
        lead_pairs = log.sigma_e.reshape(-1, 4, 2).sum(axis=2)
        res["c1_multi_lead_samples"] = int(np.sum(lead_pairs > 1))
    else:
        res["c1_multi_lead_samples"] = 0
    # C2: pulse width 0 or pw_min..PW_max
    lim = SafetyLimits.from_dict(spec.safety)
    on = pw > 0
    res["c2_pw_violations"] = int(np.sum(on & ((pw < lim.pw_min - 1e-9) | (pw > lim.pw_max + 1e-9))))
    res["pw_at_cap_fraction"] = float(np.mean(np.isclose(pw[on], np.broadcast_to(lim.pw_max, pw.shape)[on])))\
        if on.any() else 0.0
    # C3: currents within I_max and the slew limit; cable currents >= 0
    cur = log.current
    imax = lim.current_max if cur.shape[1] == 4 else np.repeat(lim.current_max, 2)
    slew = np.abs(np.diff(cur, axis=0)) / dt
    running = ~log.stopped[1:]
    res["c3_current_violations"] = int(np.sum(np.abs(cur) > imax + 1e-9))
    res["c3_slew_violations"] = int(np.sum((slew > lim.current_slew * 1.0001)[running]))
    res["c3_negative_cable_current"] = int(np.sum(cur < -1e-12)) if cur.shape[1] == 8 else 0
    res["hip_current_saturated_fraction"] = float(np.mean(np.abs(cur[:, [0, 2]]) >= imax[[0, 2]] - 1e-9)) \
        if cur.shape[1] == 4 else float(np.mean(cur[:, [0, 1, 4, 5]] >= lim.current_max_hip - 1e-9))
    # C4: u_s(t0) = e_s(t0) = 0, nothing non-finite
    res["c4_initial_ok"] = bool(np.all(log.u_s[0] == 0) and np.all(log.e_s[0] == 0))
    res["c4_finite"] = bool(all(np.all(np.isfinite(a)) for a in (log.q, log.pw, log.current, log.u_s, log.e_s)))
    # C13: each knee gets a hamstring and a quadriceps burst per cycle; switch counts per cycle
    bursts_ok = True
    switches = []
    lead_switches = []
    for a, b in cycles:
        for quad, ham in ((0, 1), (2, 3)):
            if not (np.any(pw[a:b, quad] > 0) and np.any(pw[a:b, ham] > 0)):
                bursts_ok = False
            choice = np.sign(pw[a:b, quad]) - np.sign(pw[a:b, ham])
            nz = choice[choice != 0]
            switches.append(int(np.sum(np.diff(nz) != 0)))
        if log.sigma_e.shape[1] == 8:
            lead_switches.append(int(np.sum(np.abs(np.diff(log.sigma_e[a:b], axis=0)) > 0) // 2))
        else:
            lead_switches.append(int(np.sum(np.abs(np.diff(np.sign(cur[a:b]), axis=0)) > 0)))
    res["c13_bursts_ok"] = bool(bursts_ok) and len(switches) > 0
    res["c13_muscle_switches_per_cycle"] = float(np.mean(switches)) if switches else float("nan")
    res["c13_motor_lead_switches_per_cycle"] = float(np.mean(lead_switches)) if lead_switches else float("nan")
    # C16 fatigue loss over the trial
    res["c16_fatigue_loss_max"] = float(np.max(1.0 - log.fatigue))
    res["recruitment_flat_fraction"] = float(log.recruit_flat)
    res["knee_rms"] = float(np.nanmean([res["left_knee_rms"], res["right_knee_rms"]]))
    res["hip_rms"] = float(np.nanmean([res["left_hip_rms"], res["right_hip_rms"]]))
    res["es_abs_max"] = float(np.nanmax([res["left_es_abs_max"], res["right_es_abs_max"]]))
    res["max_abs_knee_err"] = float(np.abs(e_deg[seg][:, [1, 3]]).max()) if end > start else float("nan")
    return res


def estop_latency(spec: TrialSpec) -> dict[str, Any]:
    """C15: from the e-stop sample on, every pulse width and current is 0 (within one control period), latched."""
    log = run_trial(spec)
    k0 = int(round(spec.estop_at / 1e-3))
    after_pw = log.pw[k0:]
    after_i = log.current[k0:]
    first_zero = int(np.argmax(np.all(log.pw[k0:] == 0, axis=1) & np.all(log.current[k0:] == 0, axis=1)))
    return {"latency_samples": first_zero, "all_zero_after": bool(np.all(after_pw == 0) and np.all(after_i == 0)),
            "latched": bool(log.stopped[k0:].all()), "active_before": bool(np.any(log.pw[:k0] > 0))}


def timed(fn, *a, **kw):
    t0 = time.perf_counter()
    out = fn(*a, **kw)
    return out, time.perf_counter() - t0


def with_delay(spec: TrialSpec, emd: float) -> TrialSpec:
    """The same trial with the muscles' electromechanical delay set to ``emd``."""
    muscle = _merge_muscle(spec.muscle, {"all": {"emd": float(emd)}})
    return replace(spec, muscle=muscle)
