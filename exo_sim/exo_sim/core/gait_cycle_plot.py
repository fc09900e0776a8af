"""One gait cycle of a recorded trial as a PNG: joint angles, ground reaction forces and true interaction torques
(pure numpy + matplotlib with the Agg backend; no rclpy, no bag reading: the command feeds arrays in).

A gait cycle runs from a left heel strike to the next one, both taken from the simulator's ground-truth events
(``SimGroundTruth.events`` bit EVENT_LEFT_HEEL_STRIKE); the x axis is the percentage of that cycle.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .plant import EVENT_LEFT_HEEL_STRIKE, EVENT_LEFT_TOE_OFF, EVENT_RIGHT_HEEL_STRIKE, EVENT_RIGHT_TOE_OFF

JOINT_LABELS = ("left hip", "left knee", "right hip", "right knee")
COORD_LABELS = ("backpack", "left hip", "left knee", "right hip", "right knee")


@dataclass(frozen=True, slots=True)
class TruthSeries:
    """Ground truth of a trial, one row per sample (from sim/ground_truth)."""

    t: np.ndarray                    # [n] s, sample stamps
    q: np.ndarray                    # [n, 7] flight coordinates
    grf_left: np.ndarray             # [n, 2] N
    grf_right: np.ndarray            # [n, 2] N
    interaction_torque: np.ndarray   # [n, 5] Nm
    events: np.ndarray               # [n] bit masks

    def __post_init__(self) -> None:
        n = self.t.shape[0]
        for name, shape in (("q", (n, 7)), ("grf_left", (n, 2)), ("grf_right", (n, 2)),
                            ("interaction_torque", (n, 5)), ("events", (n,))):
            if getattr(self, name).shape != shape:
                raise ValueError(f"ground truth: {name} has shape {getattr(self, name).shape}, expected {shape}")


@dataclass(frozen=True, slots=True)
class MeasuredSeries:
    """Measured joint angles (joint_states), optional overlay."""

    t: np.ndarray                    # [m] s
    q: np.ndarray                    # [m, 4] rad


def left_heel_strikes(truth: TruthSeries, min_cycle: float = 0.5) -> np.ndarray:
    """Times of the left heel strikes; a strike closer than ``min_cycle`` s to the previous one does not start a
    new cycle (it is reported by ``cycles`` as a re-contact, not hidden)."""
    hs = truth.t[(truth.events & EVENT_LEFT_HEEL_STRIKE) > 0]
    keep: list[float] = []
    for t in hs:
        if not keep or t - keep[-1] >= min_cycle:
            keep.append(float(t))
    return np.asarray(keep)


def cycles(truth: TruthSeries, min_cycle: float = 0.5) -> list[tuple[float, float]]:
    """Complete gait cycles (left heel strike to the next) as (start, end) times."""
    hs = left_heel_strikes(truth, min_cycle)
    return [(float(a), float(b)) for a, b in zip(hs[:-1], hs[1:])]


def plot_gait_cycle(truth: TruthSeries, output: str | Path, cycle: int = -1, measured: MeasuredSeries | None = None,
                    title: str = "", min_cycle: float = 0.5) -> dict:
    """Plot cycle number ``cycle`` (Python indexing: -1 = the last complete one) to ``output`` (PNG).

    Returns a small summary (start, end, duration, events inside). Raises ValueError without a complete cycle."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    all_cycles = cycles(truth, min_cycle)
    if not all_cycles:
        n_hs = int(((truth.events & EVENT_LEFT_HEEL_STRIKE) > 0).sum())
        raise ValueError(f"no complete gait cycle: {n_hs} left heel strike(s) in {truth.t[-1] - truth.t[0]:.2f} s of "
                         "ground truth (need two, at least one cycle apart)")
    try:
        t0, t1 = all_cycles[cycle]
    except IndexError:
        raise ValueError(f"cycle {cycle} does not exist: the trial has {len(all_cycles)} complete cycle(s)") from None
    m = (truth.t >= t0) & (truth.t <= t1)
    pct = 100.0 * (truth.t[m] - t0) / (t1 - t0)
    fig, axes = plt.subplots(3, 1, figsize=(9, 10), sharex=True)
    colors = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple")
    ax = axes[0]
    for j in range(4):
        ax.plot(pct, np.degrees(truth.q[m, 3 + j]), color=colors[j + 1], label=f"{JOINT_LABELS[j]} (true)")
    if measured is not None and measured.t.size:
        mm = (measured.t >= t0) & (measured.t <= t1)
        mp = 100.0 * (measured.t[mm] - t0) / (t1 - t0)
        for j in range(4):
            ax.plot(mp, np.degrees(measured.q[mm, j]), color=colors[j + 1], ls="--", lw=0.8,
                    label=f"{JOINT_LABELS[j]} (joint_states)")
    ax.set_ylabel("joint angle [deg]\n(hip flexion +, knee flexion -)")
    ax.legend(ncol=2, fontsize=7, loc="best")
    ax = axes[1]
    for side, grf, c in (("left", truth.grf_left, "tab:blue"), ("right", truth.grf_right, "tab:red")):
        ax.plot(pct, grf[m, 1], color=c, label=f"{side} vertical")
        ax.plot(pct, grf[m, 0], color=c, ls=":", label=f"{side} horizontal (forward +)")
    ax.set_ylabel("ground reaction force [N]")
    ax.legend(ncol=2, fontsize=7, loc="best")
    ax = axes[2]
    for k in range(5):
        ax.plot(pct, truth.interaction_torque[m, k], color=colors[k], label=COORD_LABELS[k])
    ax.set_ylabel("true interaction torque [Nm]")
    ax.set_xlabel("gait cycle [%] (left heel strike = 0)")
    ax.legend(ncol=3, fontsize=7, loc="best")
    marks = {EVENT_LEFT_TOE_OFF: ("left toe-off", "tab:blue", ":"),
             EVENT_RIGHT_HEEL_STRIKE: ("right heel strike", "tab:red", "--"),
             EVENT_RIGHT_TOE_OFF: ("right toe-off", "tab:red", ":"),
             EVENT_LEFT_HEEL_STRIKE: ("left heel strike", "tab:blue", "--")}
    inside: dict[str, int] = {}
    ev = truth.events[m]
    for bit, (label, c, ls) in marks.items():
        hits = pct[(ev & bit) > 0]
        inside[label] = int(hits.size)
        for x in hits:
            for a in axes:
                a.axvline(x, color=c, ls=ls, lw=0.7, alpha=0.6)
    for a in axes:
        a.grid(alpha=0.3)
    axes[0].set_xlim(0.0, 100.0)
    fig.suptitle((title + "\n" if title else "") + f"gait cycle {t0:.2f}-{t1:.2f} s ({t1 - t0:.2f} s); "
                 "dashed: heel strikes, dotted: toe-offs (blue left, red right)", fontsize=9)
    fig.tight_layout()
    out = Path(output)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return {"start": t0, "end": t1, "duration": t1 - t0, "cycles": len(all_cycles), "events": inside,
            "output": str(out)}
