"""Scoring of trial logs in the paper's form (spec/wecc.md §8.1 "Analysis windows", §9.2 "Analysis").

- Per-leg stance/swing from the true contacts (the simulator's ground truth), debounced so that a foot bouncing
  for less than ``contact_min_duration`` does not make a phase; heel strike = the start of a stance run.
- Windows from one heel strike to the next of the same leg; only whole cycles after the dropped start count.
  Stance = that leg's single and double stance, swing = the rest.
- Metric per cycle and phase: mean |x| over the samples, x = τ_int (transparency, Table VI) or τ_int − τ*_int
  (rendering, Table VIII; τ* is the filtered, commanded desired torque: spec §10 item 17), normalized by the body
  mass (Nm/kg, 71.6 kg). Hip and knee of both legs are pooled per joint, as in the paper; the backpack row is
  reported over the left leg's cycles (it is not in the paper's tables).
- Summary: mean and SD over the pooled per-cycle values (the paper's box-plot samples).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable, Sequence

import numpy as np

JOINTS = ("hip", "knee")
PHASES = ("stance", "swing", "whole")
LEGS = ("left", "right")
#: index of (leg, joint) in the 5-vector [backpack, LH, LK, RH, RK]
INDEX = {("left", "hip"): 1, ("left", "knee"): 2, ("right", "hip"): 3, ("right", "knee"): 4}
SOURCES = ("truth", "paper", "online")
#: log array of each source's interaction torque
SOURCE_FIELD = {"truth": "true_tau_int", "paper": "paper_est", "online": "est"}


def debounce(mask: Sequence[bool], min_len: int) -> np.ndarray:
    """``mask`` with every run (of True or of False) shorter than ``min_len`` samples merged into its neighbours.

    Runs are removed shortest first, so a one-sample dropout inside a stance is filled and a one-sample touch
    inside a swing is erased; the first and last runs are kept whatever their length (they are cut by the log).
    """
    m = np.asarray(mask, dtype=bool).copy()
    if min_len <= 1 or m.size == 0:
        return m
    while True:
        edges = np.flatnonzero(np.diff(m.astype(np.int8))) + 1
        starts = np.concatenate(([0], edges))
        ends = np.concatenate((edges, [m.size]))
        lengths = ends - starts
        inner = np.arange(1, len(starts) - 1)
        if inner.size == 0:
            return m
        short = inner[lengths[inner] < min_len]
        if short.size == 0:
            return m
        j = short[np.argmin(lengths[short])]
        m[starts[j]:ends[j]] = not m[starts[j]]


def heel_strikes(stance: Sequence[bool]) -> np.ndarray:
    """Indices where a stance run starts (a rising edge of the debounced contact)."""
    s = np.asarray(stance, dtype=bool)
    return np.flatnonzero(s[1:] & ~s[:-1]) + 1


def cycles(strikes: Sequence[int], first: int, last: int) -> list[tuple[int, int]]:
    """Whole gait cycles [hs_k, hs_{k+1}) that lie within samples [first, last)."""
    hs = [int(i) for i in strikes if first <= i <= last]
    return [(a, b) for a, b in zip(hs[:-1], hs[1:]) if b > a]


@dataclass(frozen=True, slots=True)
class LegPhases:
    """Debounced stance masks and the gait cycles of both legs within the scored window."""

    stance: dict            # leg -> bool array (N,)
    cycles: dict            # leg -> list of (start, end) sample indices
    first: int              # first scored sample (after the dropped start)
    t: np.ndarray | None = None   # sample times (graph logs may have gaps: curves are resampled in time)


def leg_phases(contact: np.ndarray, t: np.ndarray, drop: float, min_duration: float) -> LegPhases:
    """Stance/swing per leg from the true contacts (N, 2) and whole cycles after ``drop`` seconds."""
    t = np.asarray(t, dtype=float)
    dt = float(np.median(np.diff(t))) if t.size > 1 else 0.003
    min_len = max(1, int(round(min_duration / dt)))
    first = int(np.searchsorted(t, t[0] + drop - 1e-9)) if t.size else 0
    stance, cyc = {}, {}
    for j, leg in enumerate(LEGS):
        s = debounce(np.asarray(contact)[:, j], min_len)
        stance[leg] = s
        cyc[leg] = cycles(heel_strikes(s), first, t.size)
    return LegPhases(stance, cyc, first, t)


def cycle_means(values: np.ndarray, stance: np.ndarray, cyc: Iterable[tuple[int, int]]) -> dict[str, np.ndarray]:
    """Per cycle: the mean of ``values`` (N,) over its stance samples, its swing samples and the whole cycle.
    NaN samples (no valid estimate) are left out; a phase without any valid sample gives NaN for that cycle."""
    out = {p: [] for p in PHASES}
    v = np.asarray(values, dtype=float)
    for a, b in cyc:
        seg, st = v[a:b], stance[a:b]
        for phase, sel in (("stance", st), ("swing", ~st), ("whole", np.ones_like(st))):
            x = seg[sel]
            x = x[np.isfinite(x)]
            out[phase].append(float(x.mean()) if x.size else np.nan)
    return {p: np.array(vals) for p, vals in out.items()}


def interaction_metric(tau: np.ndarray, desired: np.ndarray | None, mode: str) -> np.ndarray:
    """|τ_int| (transparency, Table VI) or |τ_int − τ*_int| (rendering, Table VIII), elementwise (N, 5)."""
    tau = np.asarray(tau, dtype=float)
    if mode == "rendering":
        if desired is None:
            raise ValueError("rendering metric needs the desired interaction torque")
        return np.abs(tau - np.asarray(desired, dtype=float))
    if mode != "transparency":
        raise ValueError(f"mode must be transparency or rendering, got {mode!r}")
    return np.abs(tau)


def score_metric(metric: np.ndarray, phases: LegPhases, body_mass: float) -> dict[str, dict[str, np.ndarray]]:
    """{joint: {phase: per-cycle means [Nm/kg]}} with both legs pooled; 'backpack' over the left cycles."""
    if not body_mass > 0:
        raise ValueError("body_mass must be > 0")
    m = np.asarray(metric, dtype=float) / body_mass
    out: dict[str, dict[str, np.ndarray]] = {}
    for joint in JOINTS:
        parts = [cycle_means(m[:, INDEX[(leg, joint)]], phases.stance[leg], phases.cycles[leg]) for leg in LEGS]
        out[joint] = {p: np.concatenate([pt[p] for pt in parts]) for p in PHASES}
    out["backpack"] = cycle_means(m[:, 0], phases.stance["left"], phases.cycles["left"])
    return out


def score_log(log, mode: str, body_mass: float, min_duration: float, drop: float | None = None,
              sources: Sequence[str] = SOURCES) -> dict[str, dict[str, dict[str, np.ndarray]]]:
    """{source: {joint: {phase: per-cycle values}}} for a trial log (see trial.TrialLog)."""
    d = float(log.meta.get("spec", {}).get("drop", 5.0)) if drop is None else drop
    ph = leg_phases(log["true_contact"], log["t"], d, min_duration)
    out = {}
    for src in sources:
        name = SOURCE_FIELD[src]
        if name not in log:
            continue
        tau = np.array(log[name], dtype=float)
        if src == "online" and "est_valid" in log:
            tau[~np.asarray(log["est_valid"], bool)] = np.nan
        out[src] = score_metric(interaction_metric(tau, log["desired"], mode), ph, body_mass)
    return out


@dataclass(frozen=True, slots=True)
class Stat:
    mean: float
    sd: float
    n: int

    def fmt(self, digits: int = 3) -> str:
        if self.n == 0 or not np.isfinite(self.mean):
            return "n/a"
        return f"{self.mean:.{digits}f} ({self.sd:.{digits}f})"


def summarize(values: Iterable[float]) -> Stat:
    """Mean and SD (ddof = 1; 0 for one value) of the finite values."""
    x = np.asarray(list(values), dtype=float)
    x = x[np.isfinite(x)]
    if x.size == 0:
        return Stat(float("nan"), float("nan"), 0)
    return Stat(float(x.mean()), float(x.std(ddof=1)) if x.size > 1 else 0.0, int(x.size))


def pool(scores: Sequence[dict]) -> dict:
    """Concatenate the per-cycle values of several trials (same nested layout)."""
    if not scores:
        return {}
    out: dict = {}
    for key in scores[0]:
        vals = [s[key] for s in scores if key in s]
        if isinstance(vals[0], dict):
            out[key] = pool(vals)
        else:
            out[key] = np.concatenate([np.asarray(v, dtype=float) for v in vals])
    return out


def gait_curves(signal: np.ndarray, phases: LegPhases, joint: str, n_points: int = 101) -> np.ndarray:
    """Each whole cycle of ``signal`` (N, 5) for ``joint`` of both legs resampled to 0..100 % (cycles, n_points)."""
    rows = []
    x = np.linspace(0.0, 1.0, n_points)
    for leg in LEGS:
        col = INDEX[(leg, joint)]
        for a, b in phases.cycles[leg]:
            seg = np.asarray(signal[a:b + 1, col], dtype=float)
            ts = phases.t[a:b + 1] if phases.t is not None else np.arange(seg.size, dtype=float)
            ok = np.isfinite(seg)
            if ok.sum() < 3 or ok.mean() < 0.5:
                continue
            u = (ts - ts[0]) / (ts[-1] - ts[0])
            rows.append(np.interp(x, u[ok], seg[ok]))
    return np.array(rows).reshape(-1, n_points)


def stance_share(phases: LegPhases) -> float:
    """Mean share of a cycle spent in stance (the toe-off percentage), over both legs' whole cycles."""
    shares = [float(phases.stance[leg][a:b].mean()) for leg in LEGS for a, b in phases.cycles[leg]]
    return float(np.mean(shares)) if shares else float("nan")
