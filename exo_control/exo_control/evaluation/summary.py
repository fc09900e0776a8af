"""Everything the tables, plots and claims need from one trial log, computed once per trial (the arrays of a
65 s trial are ~10 MB, the summary a few hundred kB), so a report over dozens of trials stays small in memory."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .scoring import INDEX, LEGS, SOURCE_FIELD, gait_curves, interaction_metric, leg_phases, score_metric, stance_share

#: gait_state values (exo_estimation.core.gait)
DOUBLE_STANCE = 3


@dataclass
class TrialSummary:
    """Scores, gait-cycle curves and claim figures of one trial."""

    trial_id: str
    setting: str
    controller: str
    mode: str
    seed: int
    source: str                                  # batch | graph
    meta: dict
    scores: dict = field(default_factory=dict)   # {source: {joint: {phase: per-cycle Nm/kg}}}
    curves: dict = field(default_factory=dict)   # {name: {joint: (cycles, 101) Nm/kg}}
    figures: dict = field(default_factory=dict)  # claim figures (floats / small lists)

    @property
    def fallen(self) -> bool:
        return bool(self.meta.get("fallen", False))


def oscillation_index(cmd: np.ndarray, dt: float, band_hz: float) -> tuple[float, float]:
    """(share of the command's power above ``band_hz``, frequency of the largest peak above it) over the joints;
    the gait itself has its power below ~10 Hz, the delay-loop oscillation sits near a quarter of the rate."""
    x = np.asarray(cmd, dtype=float)
    if x.shape[0] < 16:
        return float("nan"), float("nan")
    x = x - x.mean(axis=0)
    spec = np.abs(np.fft.rfft(x, axis=0)) ** 2
    f = np.fft.rfftfreq(x.shape[0], dt)
    total = float(spec.sum())
    if total <= 0:
        return 0.0, float("nan")
    hf = f > band_hz
    power = spec.sum(axis=1)
    peak = float(f[hf][np.argmax(power[hf])]) if hf.any() else float("nan")
    return float(spec[hf].sum() / total), peak


def lowpass_zero_phase(x: np.ndarray, dt: float, cutoff_hz: float) -> np.ndarray:
    """2nd-order Butterworth low-pass applied forward and backward (scipy.signal.filtfilt) along axis 0."""
    from scipy.signal import butter, filtfilt

    if cutoff_hz <= 0 or x.shape[0] < 16:
        return np.array(x, dtype=float)
    b, a = butter(2, cutoff_hz * 2.0 * dt)
    return filtfilt(b, a, x, axis=0)


def early_double_stance(phases, first: int) -> dict[str, list[tuple[int, int]]]:
    """Per leg: windows from its heel strike to the other leg's toe-off (the loading response)."""
    out = {}
    for j, leg in enumerate(LEGS):
        other = phases.stance[LEGS[1 - j]]
        wins = []
        for a, b in phases.cycles[leg]:
            off = np.flatnonzero(~other[a:b])
            end = a + int(off[0]) if off.size else a
            if end > a:
                wins.append((a, end))
        out[leg] = wins
    return out


def summarize_trial(log: Any, cfg: Any) -> TrialSummary:
    spec = log.meta.get("spec", {})
    mode = spec.get("mode", "transparency")
    drop = float(spec.get("drop", cfg.drop))
    s = TrialSummary(log.meta.get("trial_id", ""), spec.get("setting", ""), spec.get("controller", ""), mode,
                     int(spec.get("seed", 0)), log.meta.get("source", "batch"), dict(log.meta))
    t = log["t"]
    ph = leg_phases(log["true_contact"], t, drop, cfg.contact_min_duration)
    first = ph.first
    bm = cfg.body_mass
    desired = log["desired"]
    # the paper's method follows the trial's estimator set-up: with γ = 0 (overground-style run) it uses γ = 0 too
    gamma_zero = bool(spec.get("pipeline", {}).get("estimator", {}).get("gamma_zero", False))
    fields = dict(SOURCE_FIELD, paper="paper_est_g0" if gamma_zero and "paper_est_g0" in log else "paper_est")
    for src, name in fields.items():
        if name not in log:
            continue
        tau = np.array(log[name], dtype=float)
        if src == "online" and "est_valid" in log:
            tau[~np.asarray(log["est_valid"], bool)] = np.nan
        metric = interaction_metric(tau, desired, mode)
        s.scores[src] = score_metric(metric, ph, bm)
        if src in ("truth", "paper"):
            s.curves[f"{src}_tau"] = {j: gait_curves(tau / bm, ph, j) for j in ("hip", "knee")}
            s.curves[f"{src}_err"] = {j: gait_curves(metric / bm, ph, j) for j in ("hip", "knee")}
    s.curves["desired"] = {j: gait_curves(desired / bm, ph, j) for j in ("hip", "knee")}
    f = s.figures
    f["cycles"] = {leg: len(ph.cycles[leg]) for leg in LEGS}
    f["stance_share"] = stance_share(ph)
    # the other leg's heel strike within each cycle ends this leg's single stance (C8: the error peak's place)
    contra = []
    for j, leg in enumerate(LEGS):
        other = ph.stance[LEGS[1 - j]]
        for a, b in ph.cycles[leg]:
            seg = other[a:b]
            rises = np.flatnonzero(seg[1:] & ~seg[:-1]) + 1
            if rises.size:
                contra.append(float(rises[0]) / (b - a))
    f["contra_heel_strike"] = float(np.mean(contra)) if contra else float("nan")
    sel = slice(first, None)
    # C3: neglected inertia M q̈ against the total M q̈ + b + g (mean absolute, scored window, stance models)
    if "inertial" in log:
        raw_i, raw_t = log["inertial"], log["dyn_total"]
        ok = np.all(np.isfinite(raw_i), axis=1) & np.all(np.isfinite(raw_t), axis=1)
        ok[:first] = False
        f["c3_inertial"] = np.mean(np.abs(raw_i[ok]), axis=0).tolist() if ok.any() else [float("nan")] * 5
        f["c3_total"] = np.mean(np.abs(raw_t[ok]), axis=0).tolist() if ok.any() else [float("nan")] * 5
        # the paper's processing of accelerations (§3.3: numerical difference, then a 10 Hz low-pass): the same
        # ratio with M q̈ low-passed at c3_lowpass_hz (zero phase), which removes the heel-strike impact spikes
        filt = lowpass_zero_phase(np.where(np.isfinite(raw_i), raw_i, 0.0), log.dt, cfg.c3_lowpass_hz)
        tot_f = raw_t - raw_i + filt
        f["c3_inertial_lp"] = np.mean(np.abs(filt[ok]), axis=0).tolist() if ok.any() else [float("nan")] * 5
        f["c3_total_lp"] = np.mean(np.abs(tot_f[ok]), axis=0).tolist() if ok.any() else [float("nan")] * 5
    # C4: γ = 0 vs measured γ, double stance samples of the paper-method estimate
    if "paper_est_g0" in log:
        ds = (log["gait_state"][sel] == DOUBLE_STANCE)
        a, b = log["paper_est"][sel][ds], log["paper_est_g0"][sel][ds]
        ok = np.all(np.isfinite(a), axis=1) & np.all(np.isfinite(b), axis=1)
        f["c4_diff"] = np.mean(np.abs(a[ok] - b[ok]), axis=0).tolist() if ok.any() else [float("nan")] * 5
        f["c4_signal"] = np.mean(np.abs(a[ok]), axis=0).tolist() if ok.any() else [float("nan")] * 5
    # C9: range of τ*, and the largest per-tick jump with and without the 5 Hz filter
    if mode == "rendering":
        d, raw = desired[sel], log["desired_raw"][sel]
        f["c9_min"] = np.nanmin(d, axis=0).tolist()
        f["c9_max"] = np.nanmax(d, axis=0).tolist()
        f["c9_jump_filtered"] = float(np.nanmax(np.abs(np.diff(d, axis=0)))) if d.shape[0] > 1 else float("nan")
        f["c9_jump_raw"] = float(np.nanmax(np.abs(np.diff(raw, axis=0)))) if raw.shape[0] > 1 else float("nan")
    # C11: oscillation of the command, saturation, QP fallbacks
    dt = log.dt
    cmd = log["cmd"][sel]
    hf, peak = oscillation_index(cmd, dt, cfg.oscillation_band_hz)
    f["hf_ratio"], f["hf_peak_hz"] = hf, peak
    f["saturation"] = float(np.mean(np.abs(cmd) >= 0.99 * 80.0)) if cmd.size else float("nan")
    f["cmd_abs_max"] = float(np.max(np.abs(cmd))) if cmd.size else float("nan")
    # C13: hip interaction power P = τ_int q̇ (+ = the human does work on the exo) in early double stance
    tau_true = log["true_tau_int"]
    v = log["true_v5"]
    eds = early_double_stance(ph, first)
    p_abs, p_signed = [], []
    for leg in LEGS:
        for a, b in eds[leg]:
            for hip_leg in LEGS:
                col = INDEX[(hip_leg, "hip")]
                p = tau_true[a:b, col] * v[a:b, col]
                p_abs.append(float(np.mean(np.abs(p))))
                p_signed.append(float(np.mean(p)))
    f["c13_abs_power"] = float(np.mean(p_abs)) if p_abs else float("nan")
    f["c13_power"] = float(np.mean(p_signed)) if p_signed else float("nan")
    return s
