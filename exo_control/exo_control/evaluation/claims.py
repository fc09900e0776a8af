"""Claims C3-C9, C11, C13 and C15 of spec/wecc.md §9.1: the measured figure beside the paper's, and a pass/fail
on the ordering or ratio each claim states. Every threshold is a parameter of config/params/wecc_experiment.yaml.

Each claim is judged on the simulator's ground truth ("truth") and, where the paper's own metric applies, on the
paper's method (the unfiltered whole-body estimate applied to the logged data, "paper"). A claim whose trials were
not run (e.g. ``--quick``) is reported as "not run", never as passed.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

from .scoring import Stat, pool, summarize
from .summary import TrialSummary

Key = tuple[str, str, str]   # (setting, controller, mode)


@dataclass
class Claim:
    cid: str
    statement: str
    paper: str
    measured: str
    passed: bool | None          # None = not run / not applicable
    checks: list[tuple[str, bool]] = field(default_factory=list)
    note: str = ""

    @property
    def verdict(self) -> str:
        return "not run" if self.passed is None else ("PASS" if self.passed else "FAIL")


class Results:
    """Trial summaries grouped by (setting, controller, mode); fallen trials are kept aside, not scored."""

    def __init__(self, summaries: Sequence[TrialSummary]):
        self.all = list(summaries)
        self.groups: dict[Key, list[TrialSummary]] = {}
        self.fallen: list[TrialSummary] = []
        for s in self.all:
            if s.fallen:
                self.fallen.append(s)
                continue
            self.groups.setdefault((s.setting, s.controller, s.mode), []).append(s)
        self._pooled: dict[Key, dict] = {}

    def has(self, key: Key) -> bool:
        return key in self.groups

    def pooled(self, key: Key) -> dict:
        if key not in self._pooled:
            self._pooled[key] = pool([s.scores for s in self.groups.get(key, [])])
        return self._pooled[key]

    def stat(self, key: Key, source: str, joint: str, phase: str) -> Stat:
        p = self.pooled(key)
        try:
            return summarize(p[source][joint][phase])
        except KeyError:
            return summarize([])

    def figure(self, key: Key, name: str) -> list:
        return [s.figures[name] for s in self.groups.get(key, []) if name in s.figures]


def _m(s: Stat) -> float:
    return s.mean if s.n else float("nan")


def _lt(a: float, b: float) -> bool:
    return bool(np.isfinite(a) and np.isfinite(b) and a < b)


def _near(a: float, b: float, tol: float) -> bool:
    return bool(np.isfinite(a) and np.isfinite(b) and abs(a - b) <= tol)


def _verdict(checks: list[tuple[str, bool]]) -> bool:
    return all(ok for _, ok in checks)


def _not_run(cid: str, statement: str, paper: str, missing: str) -> Claim:
    return Claim(cid, statement, paper, f"trials missing: {missing}", None)


def evaluate_claims(res: Results, cfg: Any, setting: str = "nominal") -> list[Claim]:
    return [c3(res, cfg, setting), c4(res, cfg, setting), c5(res, cfg, setting), c6(res, cfg, setting),
            c7(res, cfg, setting), c8(res, cfg, setting), c9(res, cfg, setting), c11(res, cfg), c13(res, cfg, setting),
            c15(res, cfg)]


def c3(res: Results, cfg: Any, setting: str) -> Claim:
    st = "During walking the neglected inertia |M q̈| is ≈ 14 % of |M q̈ + b + g| (mean absolute)"
    key = (setting, "wecc", "transparency")
    ine, tot = res.figure(key, "c3_inertial"), res.figure(key, "c3_total")
    if not ine:
        return _not_run("C3", st, "≈ 14 % (order 10-20 %)", "/".join(key))
    ine, tot = np.nanmean(np.array(ine), axis=0), np.nanmean(np.array(tot), axis=0)
    ine_lp = np.nanmean(np.array(res.figure(key, "c3_inertial_lp")), axis=0)
    tot_lp = np.nanmean(np.array(res.figure(key, "c3_total_lp")), axis=0)
    joints = float(ine[1:].sum() / tot[1:].sum())
    joints_lp = float(ine_lp[1:].sum() / tot_lp[1:].sum())
    lo, hi = cfg.c3_band
    checks = [(f"joints' ratio ({cfg.c3_lowpass_hz:g} Hz low-passed M q̈, the paper's processing) within "
               f"{lo:.0%}-{hi:.0%}", bool(lo <= joints_lp <= hi))]
    per = ", ".join(f"{n} {i / t:.0%}" for n, i, t in zip(("backpack", "LH", "LK", "RH", "RK"), ine_lp, tot_lp))
    return Claim("C3", st, "≈ 14 %", f"joints {joints_lp:.1%} low-passed ({per}); {joints:.1%} unfiltered; WECC "
                 "transparency, true motion", _verdict(checks), checks,
                 "q̈ by central differences of the true velocity; rotor inertia excluded (link side)")


def c4(res: Results, cfg: Any, setting: str) -> Claim:
    st = "Setting γ = 0 changes the double-stance τ_int estimate only a little"
    key = (setting, "wecc", "transparency")
    d, sig = res.figure(key, "c4_diff"), res.figure(key, "c4_signal")
    if not d:
        return _not_run("C4", st, "small vs signal (Fig. 10)", "/".join(key))
    d, sig = np.nanmean(np.array(d), axis=0), np.nanmean(np.array(sig), axis=0)
    ratio = float(d[1:].sum() / sig[1:].sum())
    checks = [(f"mean |Δ| / mean |τ_int| at the joints in DS ≤ {cfg.c4_tolerance:.0%}", ratio <= cfg.c4_tolerance)]
    per = ", ".join(f"{n} {a:.2f}/{b:.2f} Nm" for n, a, b in zip(("bp", "LH", "LK", "RH", "RK"), d, sig))
    return Claim("C4", st, "changed little", f"{ratio:.1%} of the signal ({per}: |Δ| / |τ|)", _verdict(checks),
                 checks, "paper-method estimate (no filter) on the WECC transparency logs")


def c5(res: Results, cfg: Any, setting: str) -> Claim:
    st = "Transparency, WECC: mean |τ_int| about the same in stance and swing, ≈ 0.07-0.08 Nm/kg"
    key = (setting, "wecc", "transparency")
    if not res.has(key):
        return _not_run("C5", st, "hip 0.08/0.07, knee 0.07/0.07", "/".join(key))
    checks, parts = [], []
    for src in ("truth", "paper"):
        for j in ("hip", "knee"):
            a, b = res.stat(key, src, j, "stance"), res.stat(key, src, j, "swing")
            checks.append((f"{src} {j}: |stance − swing| ≤ {cfg.swing_tolerance}", _near(_m(a), _m(b),
                                                                                          cfg.swing_tolerance)))
            parts.append(f"{src} {j} {_m(a):.3f}/{_m(b):.3f}")
    return Claim("C5", st, "hip 0.08/0.07, knee 0.07/0.07 (stance/swing)", "; ".join(parts), _verdict(checks), checks,
                 "absolute values depend on the human model (see the report)")


def c6(res: Results, cfg: Any, setting: str) -> Claim:
    st = "Transparency: simplified ≈ WECC in swing, ≈ 2× WECC in stance (hip 0.16 vs 0.08, knee 0.14 vs 0.07)"
    kw, ks = (setting, "wecc", "transparency"), (setting, "simplified", "transparency")
    if not (res.has(kw) and res.has(ks)):
        return _not_run("C6", st, "ratio ≈ 2 in stance, Δ ≤ 0.01 in swing", "wecc and simplified transparency")
    checks, parts = [], []
    for src in ("truth", "paper"):
        for j in ("hip", "knee"):
            w, s = _m(res.stat(kw, src, j, "stance")), _m(res.stat(ks, src, j, "stance"))
            ws, ss = _m(res.stat(kw, src, j, "swing")), _m(res.stat(ks, src, j, "swing"))
            checks.append((f"{src} {j}: stance WECC < simplified", _lt(w, s)))
            checks.append((f"{src} {j}: swing |simplified − WECC| ≤ {cfg.swing_tolerance}",
                           _near(ws, ss, cfg.swing_tolerance)))
            parts.append(f"{src} {j}: stance ratio {s / w:.2f} ({s:.3f}/{w:.3f}), swing Δ {ss - ws:+.3f}")
    return Claim("C6", st, "stance ratio 2.0 (hip), 2.0 (knee); swing Δ ≤ 0.01", "; ".join(parts), _verdict(checks),
                 checks, "the (36) mass-removal check is the unit test of C1 (exo_estimation)")


def c7(res: Results, cfg: Any, setting: str) -> Claim:
    st = "No-drive: worst stance knee, high hip in swing, lowest knee in swing"
    keys = {c: (setting, c, "transparency") for c in ("no_drive", "simplified", "wecc")}
    if not all(res.has(k) for k in keys.values()):
        return _not_run("C7", st, "stance knee 0.25; swing hip 0.11; swing knee lowest", "transparency trials")
    checks, parts = [], []
    for src in ("truth", "paper"):
        v = {c: {(j, p): _m(res.stat(k, src, j, p)) for j in ("hip", "knee") for p in ("stance", "swing")}
             for c, k in keys.items()}
        nd, sm, wc = v["no_drive"], v["simplified"], v["wecc"]
        checks.append((f"{src}: stance knee no-drive worst (required)",
                       _lt(sm[("knee", "stance")], nd[("knee", "stance")]) and
                       _lt(wc[("knee", "stance")], nd[("knee", "stance")])))
        checks.append((f"{src}: swing hip no-drive highest", _lt(sm[("hip", "swing")], nd[("hip", "swing")]) and
                       _lt(wc[("hip", "swing")], nd[("hip", "swing")])))
        checks.append((f"{src}: swing knee no-drive lowest", _lt(nd[("knee", "swing")], sm[("knee", "swing")]) and
                       _lt(nd[("knee", "swing")], wc[("knee", "swing")])))
        parts.append(f"{src}: stance knee ND {nd[('knee', 'stance')]:.3f} / S {sm[('knee', 'stance')]:.3f} / "
                     f"W {wc[('knee', 'stance')]:.3f}; swing hip ND {nd[('hip', 'swing')]:.3f}; swing knee ND "
                     f"{nd[('knee', 'swing')]:.3f} / S {sm[('knee', 'swing')]:.3f} / W {wc[('knee', 'swing')]:.3f}")
    required = all(ok for name, ok in checks if "required" in name)
    return Claim("C7", st, "stance knee 0.25 vs 0.14/0.07; swing hip 0.11 vs 0.06/0.07; swing knee ≈0.06 (lowest)",
                 "; ".join(parts), required, checks,
                 "verdict on the required ordering (stance knee); the other orderings are listed as checks")


def c8(res: Results, cfg: Any, setting: str) -> Claim:
    st = ("Rendering: WECC error ≈ 0.05 in both phases; simplified ≈ WECC in swing, much worse in stance, with an "
          "error peak near the end of single stance")
    kw, ks = (setting, "wecc", "rendering"), (setting, "simplified", "rendering")
    if not (res.has(kw) and res.has(ks)):
        return _not_run("C8", st, "WECC 0.05; simplified stance hip 0.12, knee 0.21", "rendering trials")
    checks, parts = [], []
    for src in ("truth", "paper"):
        for j in ("hip", "knee"):
            w, s = _m(res.stat(kw, src, j, "stance")), _m(res.stat(ks, src, j, "stance"))
            ws, ss = _m(res.stat(kw, src, j, "swing")), _m(res.stat(ks, src, j, "swing"))
            checks.append((f"{src} {j}: stance WECC < simplified", _lt(w, s)))
            checks.append((f"{src} {j}: swing |simplified − WECC| ≤ {cfg.swing_tolerance}",
                           _near(ws, ss, cfg.swing_tolerance)))
            parts.append(f"{src} {j}: stance {w:.3f} vs {s:.3f}, swing {ws:.3f} vs {ss:.3f}")
    # shape: where the simplified error curve (truth, mean over cycles) peaks within stance
    curves = [s.curves["truth_err"] for s in res.groups[ks]]
    contra = np.nanmean(res.figure(ks, "contra_heel_strike")) if res.figure(ks, "contra_heel_strike") else np.nan
    share = np.nanmean(res.figure(ks, "stance_share"))
    peaks = []
    for j in ("hip", "knee"):
        c = np.concatenate([cv[j] for cv in curves if cv[j].size])
        if c.size == 0:
            continue
        mean = c.mean(axis=0)
        n_st = int(round(share * (mean.size - 1)))
        pk = int(np.argmax(mean[:n_st + 1])) / (mean.size - 1)
        peaks.append(pk)
        ok = bool(np.isfinite(contra) and abs(pk - contra) <= cfg.c8_peak_window)
        checks.append((f"shape {j}: simplified stance error peaks within ±{cfg.c8_peak_window:.0%} of the end of "
                       f"single stance ({contra:.0%})", ok))
    parts.append("simplified stance-error peak at " + ", ".join(f"{p:.0%}" for p in peaks) +
                 f" of the cycle (single stance ends at {contra:.0%})")
    required = all(ok for name, ok in checks if "stance WECC < simplified" in name or "swing" in name)
    return Claim("C8", st, "WECC 0.05/0.04 hip, 0.05/0.05 knee; simplified stance 0.12 hip, 0.21 knee",
                 "; ".join(parts), required, checks, "verdict on the orderings; the peak place is listed as a check")


def c9(res: Results, cfg: Any, setting: str) -> Claim:
    st = "τ* from Table V with a 5 Hz filter stays within ≈ ±15 Nm, and the filter removes jumps at phase switches"
    key = (setting, "wecc", "rendering")
    lo, hi = res.figure(key, "c9_min"), res.figure(key, "c9_max")
    if not lo:
        return _not_run("C9", st, "±15 Nm (Fig. 7)", "/".join(key))
    lo, hi = np.min(np.array(lo), axis=0), np.max(np.array(hi), axis=0)
    jf = float(np.max(res.figure(key, "c9_jump_filtered")))
    jr = float(np.max(res.figure(key, "c9_jump_raw")))
    rng = float(max(abs(lo[1:]).max(), abs(hi[1:]).max()))
    checks = [(f"max |τ*| ≤ {cfg.c9_limit:g} Nm", rng <= cfg.c9_limit),
              ("filter: largest per-tick jump of τ* below 20 % of the unfiltered (28)", jf < 0.2 * jr)]
    per = ", ".join(f"{n} [{a:+.1f}, {b:+.1f}]" for n, a, b in zip(("LH", "LK", "RH", "RK"), lo[1:], hi[1:]))
    return Claim("C9", st, "≈ ±15 Nm", f"τ* range {per} Nm; largest jump {jf:.2f} Nm filtered vs {jr:.2f} Nm raw",
                 _verdict(checks), checks, "the range depends on the gait's joint angles against Table V's q*")


def oscillating(fig: dict, cfg: Any, fallen: bool = False) -> bool:
    """A trial whose command oscillates: high-frequency power share, saturation share, or a fall."""
    return bool(fallen or fig.get("hf_ratio", 0.0) > cfg.oscillation_ratio or
                fig.get("saturation", 0.0) > cfg.saturation_fraction)


def c11_rows(res: Results, cfg: Any) -> list[dict]:
    """One row per virtual-mass scale (WECC transparency) plus the unfiltered estimate: error and oscillation."""
    rows = []
    scales = sorted(set([float(s) for s in cfg.mvirt_scales] + [1.0]))
    entries = [(s, "nominal" if abs(s - 1.0) < 1e-12 else f"mvirt_x{s:g}") for s in scales]
    entries.append((1.0, "nofilter"))
    for scale, setting in entries:
        key = (setting, "wecc", "transparency")
        trials = [s for s in res.all if (s.setting, s.controller, s.mode) == key]
        if not trials:
            continue
        st_hip, st_knee = res.stat(key, "truth", "hip", "stance"), res.stat(key, "truth", "knee", "stance")
        sw_hip, sw_knee = res.stat(key, "truth", "hip", "swing"), res.stat(key, "truth", "knee", "swing")
        figs = [s.figures for s in trials]
        osc = any(oscillating(f, cfg, s.fallen) for f, s in zip(figs, trials))
        rows.append({"setting": setting, "scale": scale, "filter": setting != "nofilter",
                     "stance_hip": _m(st_hip), "stance_knee": _m(st_knee), "swing_hip": _m(sw_hip),
                     "swing_knee": _m(sw_knee),
                     "hf_ratio": float(np.nanmax([f["hf_ratio"] for f in figs])),
                     "hf_peak_hz": float(np.nanmedian([f["hf_peak_hz"] for f in figs])),
                     "saturation": float(np.nanmax([f["saturation"] for f in figs])),
                     "fallen": any(s.fallen for s in trials), "oscillating": osc})
    return rows


def c11(res: Results, cfg: Any) -> Claim:
    st = ("Lowering M_virt reduces the interaction error until oscillation appears; Table IV is stable with a soft "
          "coupling and a one-cycle delay")
    rows = c11_rows(res, cfg)
    sweep = [r for r in rows if r["filter"]]
    if len(sweep) < 2:
        return _not_run("C11", st, "trend", "virtual-mass sweep")
    checks = []
    stable = [r for r in sweep if not r["oscillating"]]
    errs = [(r["scale"], 0.5 * (r["stance_hip"] + r["stance_knee"])) for r in stable]
    mono = all(e1 < e2 for (_, e1), (_, e2) in zip(errs[:-1], errs[1:])) and len(errs) >= 2
    checks.append(("stance error rises with M_virt over the non-oscillating scales", mono))
    osc_scales = [r["scale"] for r in sweep if r["oscillating"]]
    if osc_scales:
        checks.append(("oscillation only below the stable scales", max(osc_scales) < min(r["scale"] for r in stable)
                       if stable else False))
    table_iv = [r for r in sweep if abs(r["scale"] - 1.0) < 1e-12]
    checks.append(("Table IV (×1, 10 Hz estimate filter) does not oscillate", bool(table_iv) and
                   not table_iv[0]["oscillating"]))
    nf = [r for r in rows if not r["filter"]]
    parts = [f"×{r['scale']:g}: stance hip/knee {r['stance_hip']:.3f}/{r['stance_knee']:.3f}, HF {r['hf_ratio']:.0%}"
             f"{' OSC' if r['oscillating'] else ''}" for r in sweep]
    if nf:
        r = nf[0]
        parts.append(f"no estimate filter ×1: HF share {r['hf_ratio']:.0%} peak {r['hf_peak_hz']:.0f} Hz, saturated "
                     f"{r['saturation']:.1%}{', fell' if r['fallen'] else ''} -> "
                     f"{'oscillates' if r['oscillating'] else 'no oscillation'}")
    return Claim("C11", st, "trend (tuned just above instability)", "; ".join(parts), _verdict(checks), checks,
                 "oscillation = HF power share above "
                 f"{cfg.oscillation_band_hz:g} Hz > {cfg.oscillation_ratio:.0%}, or > {cfg.saturation_fraction:.0%} "
                 "of samples at the torque limit, or a fall")


def c13(res: Results, cfg: Any, setting: str) -> Claim:
    st = "Hip interaction power in early double stance is large for no-drive and simplified, near zero for WECC"
    keys = {c: (setting, c, "transparency") for c in ("no_drive", "simplified", "wecc")}
    if not all(res.has(k) for k in keys.values()):
        return _not_run("C13", st, "Fig. 9 (no numbers)", "transparency trials")
    p = {c: float(np.nanmean(res.figure(k, "c13_abs_power"))) for c, k in keys.items()}
    ps = {c: float(np.nanmean(res.figure(k, "c13_power"))) for c, k in keys.items()}
    r = cfg.c13_ratio
    checks = [(f"WECC mean |P| < {r:g} × simplified", p["wecc"] < r * p["simplified"]),
              (f"WECC mean |P| < {r:g} × no-drive", p["wecc"] < r * p["no_drive"])]
    meas = ", ".join(f"{c} |P| {p[c]:.2f} W (mean P {ps[c]:+.2f} W)" for c in keys)
    return Claim("C13", st, "large vs ≈ 0 (Fig. 9)", meas, _verdict(checks), checks,
                 "P = τ_int·q̇ on both hips from heel strike to the other foot's toe-off; + = the human does work")


def c15(res: Results, cfg: Any) -> Claim:
    st = ("Overground-style run (FSR-like α, γ = 0): WECC stance error ≈ 35 % (hip) and 65 % (knee) below "
          "simplified; swing within ≈ 1-5 %")
    kw, ks = ("overground", "wecc", "transparency"), ("overground", "simplified", "transparency")
    if not (res.has(kw) and res.has(ks)):
        return _not_run("C15", st, "−35 % hip, −65 % knee in stance", "overground trials")
    checks, parts = [], []
    for src in ("truth", "paper"):
        for j in ("hip", "knee"):
            w, s = _m(res.stat(kw, src, j, "stance")), _m(res.stat(ks, src, j, "stance"))
            ws, ss = _m(res.stat(kw, src, j, "swing")), _m(res.stat(ks, src, j, "swing"))
            change = w / s - 1.0
            sw = (ws - ss) / ss
            checks.append((f"{src} {j}: stance WECC below simplified", _lt(w, s)))
            checks.append((f"{src} {j}: swing within ±{cfg.c15_swing_tolerance:.0%}",
                           bool(abs(sw) <= cfg.c15_swing_tolerance)))
            parts.append(f"{src} {j}: stance {change:+.0%}, swing {sw:+.0%} (WECC vs simplified)")
    required = all(ok for name, ok in checks if "stance" in name)
    return Claim("C15", st, "stance −35 % hip, −65 % knee; swing < 1 % hip, < 5.5 % knee", "; ".join(parts),
                 required, checks, "verdict on the stance ratio; FSR-like: foot-force noise raised, γ = 0 in (19)")
