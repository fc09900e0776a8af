"""plot_gait_cycle: one gait cycle of a recorded bag (left heel strike to the next, from sim/ground_truth events)
as a PNG of joint angles, ground reaction forces and true interaction torques.

    ros2 run exo_sim plot_gait_cycle <bag> --output results/plots/cycle.png [--cycle -1] [--min-cycle 0.5]

Needs ``sim/ground_truth`` in the bag; ``joint_states`` (measured angles) is overlaid when present. Exit codes:
0 written, 1 no complete cycle in the bag, 2 bad arguments or an unreadable bag.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from exo_sim.core.gait_cycle_plot import MeasuredSeries, TruthSeries, plot_gait_cycle

TRUTH = "/sim/ground_truth"
JOINTS = "/joint_states"
JOINT_ORDER = ("left_hip", "left_knee", "right_hip", "right_knee")


def _stamp(msg) -> float:
    return float(msg.header.stamp.sec) + 1e-9 * float(msg.header.stamp.nanosec)


def read_series(bag: Path) -> tuple[TruthSeries, MeasuredSeries | None]:
    """Ground truth and (if recorded) measured joint angles of a bag, by sample stamp."""
    from exo_tools.core.bag import bag_summary, read_bag  # noqa: PLC0415 (workspace tool package)

    topics = {t.topic for t in bag_summary(bag).topics}
    if TRUTH not in topics:
        raise ValueError(f"bag {bag} has no {TRUTH} (has: {', '.join(sorted(topics))}); record it with the "
                         "simulator running")
    want = [TRUTH] + ([JOINTS] if JOINTS in topics else [])
    tt, q, gl, gr, tau, ev = [], [], [], [], [], []
    jt, jq = [], []
    for m in read_bag(bag, want):
        msg = m.msg
        if m.topic == TRUTH:
            tt.append(_stamp(msg))
            q.append(np.asarray(msg.q, float))
            gl.append(np.asarray(msg.grf_left, float))
            gr.append(np.asarray(msg.grf_right, float))
            tau.append(np.asarray(msg.interaction_torque, float))
            ev.append(int(msg.events))
        else:
            names = list(msg.name)
            if all(n in names for n in JOINT_ORDER) and len(msg.position) == len(names):
                jt.append(_stamp(msg))
                jq.append([float(msg.position[names.index(n)]) for n in JOINT_ORDER])
    if not tt:
        raise ValueError(f"bag {bag}: {TRUTH} has no messages")
    order = np.argsort(np.asarray(tt), kind="stable")
    truth = TruthSeries(np.asarray(tt)[order], np.asarray(q)[order], np.asarray(gl)[order], np.asarray(gr)[order],
                        np.asarray(tau)[order], np.asarray(ev, dtype=np.int64)[order])
    measured = None
    if jt:
        o = np.argsort(np.asarray(jt), kind="stable")
        measured = MeasuredSeries(np.asarray(jt)[o], np.asarray(jq)[o])
    return truth, measured


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="plot_gait_cycle", description=__doc__.split("\n\n")[0])
    ap.add_argument("bag", type=Path, help="rosbag2 directory with sim/ground_truth (and joint_states)")
    ap.add_argument("--output", "-o", type=Path, required=True, help="PNG file to write")
    ap.add_argument("--cycle", type=int, default=-1, help="which complete cycle (0 = first, -1 = last; default -1)")
    ap.add_argument("--min-cycle", type=float, default=0.5,
                    help="a left heel strike closer than this [s] to the previous one does not start a cycle")
    ns = ap.parse_args(sys.argv[1:] if argv is None else argv)
    if ns.output.suffix.lower() != ".png":
        print(f"[plot_gait_cycle] error: --output must be a .png file, got {ns.output}", file=sys.stderr)
        return 2
    try:
        from exo_tools.core.bag import BagError  # noqa: PLC0415
    except ImportError as exc:
        print(f"[plot_gait_cycle] error: exo_tools is not available ({exc}): source ros_ws/env.sh", file=sys.stderr)
        return 2
    print(f"[plot_gait_cycle] reading {ns.bag} ...", flush=True)
    try:
        truth, measured = read_series(ns.bag)
    except (BagError, ValueError) as exc:
        print(f"[plot_gait_cycle] error: {exc}", file=sys.stderr)
        return 2
    print(f"[plot_gait_cycle] {truth.t.size} ground-truth samples ({truth.t[0]:.2f}-{truth.t[-1]:.2f} s)"
          + (f", {measured.t.size} joint_states" if measured is not None else ", no joint_states"), flush=True)
    try:
        info = plot_gait_cycle(truth, ns.output, ns.cycle, measured, title=str(ns.bag), min_cycle=ns.min_cycle)
    except ValueError as exc:
        print(f"[plot_gait_cycle] {exc}", file=sys.stderr)
        return 1
    ev = ", ".join(f"{k} {v}" for k, v in info["events"].items())
    print(f"[plot_gait_cycle] wrote {info['output']}: cycle {info['start']:.2f}-{info['end']:.2f} s "
          f"({info['duration']:.2f} s) of {info['cycles']} complete; events inside: {ev}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
