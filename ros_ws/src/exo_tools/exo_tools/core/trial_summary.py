"""Summary of a recorded walking trial (no rclpy): what the main job prints after a run.

From the simulator's ground truth (`sim/ground_truth`) and, when recorded, `gait_state` and `joint_torque_cmd`:
duration, steps (heel strikes from the ground truth, and the steps the gait-state machine detected), and the mean
absolute true interaction torque per joint and leg phase, in Nm and in Nm/kg for the reference subject.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .bag import BagError, read_bag

SUBJECT_MASS = 71.6  # [kg] WECC reference subject (spec §9.2 "Analysis")
JOINTS = ("left_hip", "left_knee", "right_hip", "right_knee")
EV_LEFT_HS, EV_RIGHT_HS = 1, 4          # SimGroundTruth event bits
LS, RS, DS = 1, 2, 3                    # GaitState states


@dataclass
class TrialSummary:
    duration: float
    samples: int
    heel_strikes: tuple[int, int]                  # true (left, right)
    detected_steps: int | None                     # from gait_state (single stance -> double stance), if recorded
    mean_abs_tau: dict[str, dict[str, float]]      # joint -> {"stance": Nm, "swing": Nm}; "backpack" -> {"all": Nm}
    fallen: bool
    max_abs_cmd: np.ndarray | None = None
    notes: list[str] = field(default_factory=list)

    def format(self) -> str:
        lines = [f"[summary] {self.samples} ground-truth samples over {self.duration:.1f} s of bag time, "
                 f"heel strikes left {self.heel_strikes[0]} / right {self.heel_strikes[1]}"
                 + (f", steps detected by the gait-state machine {self.detected_steps}"
                    if self.detected_steps is not None else "")
                 + (", FELL" if self.fallen else "")]
        lines.append("[summary] mean |true interaction torque|   stance Nm (Nm/kg)    swing Nm (Nm/kg)")
        for j in JOINTS:
            st, sw = self.mean_abs_tau[j]["stance"], self.mean_abs_tau[j]["swing"]
            lines.append(f"[summary]   {j:<11} {st:8.2f} ({st / SUBJECT_MASS:.3f})   "
                         f"{sw:8.2f} ({sw / SUBJECT_MASS:.3f})")
        bp = self.mean_abs_tau["backpack"]["all"]
        lines.append(f"[summary]   {'backpack':<11} {bp:8.2f} ({bp / SUBJECT_MASS:.3f})   (whole trial)")
        if self.max_abs_cmd is not None:
            lines.append("[summary] max |joint torque command| Nm: "
                         + ", ".join(f"{j} {v:.1f}" for j, v in zip(JOINTS, self.max_abs_cmd)))
        lines += [f"[summary] note: {n}" for n in self.notes]
        return "\n".join(lines)


def summarize_arrays(t: np.ndarray, tau_int: np.ndarray, left_contact: np.ndarray, right_contact: np.ndarray,
                     events: np.ndarray, fallen: np.ndarray, gait_states: np.ndarray | None = None,
                     commands: np.ndarray | None = None, skip: float = 0.0) -> TrialSummary:
    """Summary from arrays: t (N,), tau_int (N, 5), contacts (N,) bool, events (N,) bit masks, fallen (N,)."""
    if len(t) == 0:
        raise ValueError("no ground-truth samples")
    keep = t >= t[0] + skip
    tau, lc, rc = np.abs(tau_int[keep]), left_contact[keep].astype(bool), right_contact[keep].astype(bool)

    def mean(x: np.ndarray, m: np.ndarray) -> float:
        return float(x[m].mean()) if m.any() else float("nan")

    table: dict[str, dict[str, float]] = {"backpack": {"all": float(tau[:, 0].mean())}}
    for i, j in enumerate(JOINTS, start=1):
        contact = lc if j.startswith("left") else rc
        table[j] = {"stance": mean(tau[:, i], contact), "swing": mean(tau[:, i], ~contact)}
    ev = events.astype(int)
    steps = None
    if gait_states is not None and len(gait_states) > 1:
        g = gait_states.astype(int)
        steps = int(np.sum((g[1:] == DS) & ((g[:-1] == LS) | (g[:-1] == RS))))
    return TrialSummary(duration=float(t[-1] - t[0]), samples=int(len(t)),
                        heel_strikes=(int(np.sum(ev & EV_LEFT_HS > 0)), int(np.sum(ev & EV_RIGHT_HS > 0))),
                        detected_steps=steps, mean_abs_tau=table, fallen=bool(np.any(fallen)),
                        max_abs_cmd=None if commands is None or len(commands) == 0 else np.abs(commands).max(0))


def summarize_bag(path: str | Path, skip: float = 0.0) -> TrialSummary:
    """Read a trial bag (sim/ground_truth required; gait_state and joint_torque_cmd used when present)."""
    t, tau, lc, rc, ev, fell, gs, cmds = [], [], [], [], [], [], [], []
    topics = {"/sim/ground_truth", "/gait_state", "/joint_torque_cmd"}
    from .bag import bag_summary  # local: only to know which topics exist

    have = {ti.topic for ti in bag_summary(path).topics}
    if "/sim/ground_truth" not in have:
        raise BagError(f"bag {path} has no /sim/ground_truth (has: {', '.join(sorted(have))})")
    for m in read_bag(path, sorted(topics & have)):
        msg = m.msg
        if m.topic == "/sim/ground_truth":
            t.append(msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec)
            tau.append(np.asarray(msg.interaction_torque, dtype=float))
            lc.append(msg.left_contact)
            rc.append(msg.right_contact)
            ev.append(msg.events)
            fell.append(msg.fallen)
        elif m.topic == "/gait_state":
            gs.append(msg.state)
        else:
            full = dict(zip(msg.name, msg.torque))
            cmds.append([full.get(j, 0.0) for j in JOINTS])
    s = summarize_arrays(np.array(t), np.array(tau).reshape(-1, 5), np.array(lc), np.array(rc), np.array(ev),
                         np.array(fell), np.array(gs) if gs else None, np.array(cmds) if cmds else None, skip)
    if not gs:
        s.notes.append("no gait_state in the bag: steps are the simulator's heel strikes only")
    return s
