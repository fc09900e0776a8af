"""Per-tick compute time of the WECC hot path: gait state machine + interaction-torque estimator + haptic renderer +
controller (issue 4 point 5, first half; goal p99 < 200 µs). Prints figures; asserts nothing.

    . ros_ws/env.sh && python exo_control/benchmarks/bench_wecc.py [--ticks 10000] [--controller wecc simplified]
                                                                   [--mode transparency rendering]

Inputs: a synthetic slow gait (joint swing ~0.8 Hz, load moving left -> both -> right feet, noisy gauges), so the
gait machine goes through LS/DS/RS and the QP warm-starts from a slowly changing problem as in a real trial. Each
tick runs the chain as the node graph does (every part on the sample of tick k, the gait state, estimate and τ* of
tick k-1), timed part by part with perf_counter.

Noise floor: after every tick the same loop times a fixed piece of work that does not depend on the data (pure
Python arithmetic calibrated at start to about the median tick). Its median is the work; its p99 and max above the
median are what the machine (preemption by other processes, caches, frequency) adds in this run, so a tick p99 far
above the tick median but matched by the floor's p99 is the machine, not the code. The figures are printed with the
load average, the CPU time of the ticks (thread_time: what the code costs, preemption excluded; slower caches and a
busy sibling hyperthread still count) and the number of garbage collections that ran during the timed ticks
(gc.freeze() after the set-up, as a long-running node would do).
"""

from __future__ import annotations

import argparse
import gc
import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
for p in ("exo_msgs", "exo_estimation", "exo_control"):
    if str(ROOT / p) not in sys.path:
        sys.path.insert(0, str(ROOT / p))

from exo_common.samples import SensorSample  # noqa: E402
from exo_control.core.pipeline import ControlPipeline  # noqa: E402
from exo_estimation.core.model import ExoModel  # noqa: E402


def samples(n: int, dt: float = 0.003, seed: int = 0):
    rng = np.random.default_rng(seed)
    for k in range(n):
        t = k * dt
        w = 2 * np.pi / 1.2
        ph = w * t
        q = np.array([0.2 + 0.2 * np.sin(ph), -0.3 - 0.2 * np.sin(ph + 1), -0.1 + 0.2 * np.sin(ph + 3),
                      -0.2 - 0.1 * np.sin(ph + 2)])
        qd = w * np.array([0.2 * np.cos(ph), -0.2 * np.cos(ph + 1), 0.2 * np.cos(ph + 3), -0.1 * np.cos(ph + 2)])
        share = min(max(0.5 + 0.8 * np.sin(ph), 0.0), 1.0)
        tau = np.array([10.0, -5.0, 8.0, -4.0]) * np.sin(ph) + rng.normal(size=4) * 0.3
        yield SensorSample(t, q, qd, tau, 0.05 + 0.02 * np.sin(ph), 0.02 * w * np.cos(ph),
                           np.array([5.0, 203.0 * share]), np.array([-3.0, 203.0 * (1 - share)]))


def stats(x) -> str:
    x = np.asarray(x) * 1e6
    return f"median {np.median(x):7.1f} µs   p99 {np.percentile(x, 99):7.1f} µs   max {np.max(x):8.1f} µs"


def fixed_work(n: int) -> float:
    """The noise-floor work: n rounds of plain float arithmetic (no allocation, no data dependence)."""
    acc = 0.0
    for i in range(n):
        acc = acc * 0.5 + i
    return acc


def calibrate(target: float) -> int:
    """Rounds of fixed_work that take about ``target`` seconds (best of a few tries)."""
    n = 1000
    best = min(_timed(fixed_work, n) for _ in range(20))
    return max(1, int(n * target / best))


def _timed(f, *a) -> float:
    t0 = time.perf_counter()
    f(*a)
    return time.perf_counter() - t0


def run(controller: str, mode: str, data: list, model: ExoModel, floor_target: float) -> dict:
    pipe = ControlPipeline(controller, model, mode=mode)
    gsm, est, ren, ctrl = pipe.gait_machine, pipe.estimator, pipe.renderer, pipe.controller
    clock, cpu = time.perf_counter, time.thread_time

    def chain(record: np.ndarray | None) -> None:
        gait_prev = None
        prev = (None, None)
        for k, s in enumerate(data):
            c0 = cpu()
            t0 = clock()
            gait = gsm.update(s.t, s.grf_left, s.grf_right)
            e = est.update(s, gait_prev)
            t1 = clock()
            d = ren.update(s.t, s, gait_prev)
            tau_int = prev[0].torque if prev[0] is not None and prev[0].valid else None
            t2 = clock()
            cmd = ctrl.update(s, gait_prev, tau_int, prev[1])
            t3 = clock()
            c3 = cpu()
            gait_prev, prev = gait, (e, d)
            if record is not None:
                t4 = clock()
                fixed_work(floor_rounds)
                t5 = clock()
                # into a preallocated array: the bench itself keeps no new objects alive (no gc it would trigger)
                record[k] = (t1 - t0, t3 - t2, t3 - t0, t5 - t4, cmd.qp_iterations, cmd.solve_time, c3 - c0)

    floor_rounds = 1
    chain(None)                      # warm-up (imports, caches), then the timed run from a fresh state
    for part in (gsm, est, ren, ctrl):
        part.reset()
    floor_rounds = calibrate(floor_target) if floor_target > 0 else 1
    rec = np.zeros((len(data), 7))
    gc.collect()
    gc.freeze()                      # what start-up leaves behind is never scanned again (as in a node)
    collections = [0]

    def count(phase: str, info: dict) -> None:
        if phase == "start":
            collections[0] += 1

    gc.callbacks.append(count)
    try:
        chain(rec)
    finally:
        gc.callbacks.remove(count)
        gc.unfreeze()
    a = rec
    return {"est": a[:, 0], "ctrl": a[:, 1], "total": a[:, 2], "floor": a[:, 3], "iters": a[:, 4],
            "solve": a[:, 5], "cpu": a[:, 6], "gc": collections[0], "counters": getattr(ctrl, "counters", None)}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--ticks", type=int, default=10000)
    ap.add_argument("--controller", nargs="+", default=["wecc", "simplified"],
                    choices=("wecc", "simplified", "no_drive"))
    ap.add_argument("--mode", nargs="+", default=["transparency", "rendering"], choices=("transparency", "rendering"))
    ap.add_argument("--floor-us", type=float, default=80.0,
                    help="duration of the noise-floor work per tick [µs] (0: clock pair only)")
    a = ap.parse_args()
    model = ExoModel.from_urdf()
    data = list(samples(a.ticks))
    load0 = os.getloadavg()
    print(f"{a.ticks} ticks of a synthetic gait per run; load average {load0[0]:.2f} {load0[1]:.2f} {load0[2]:.2f} "
          f"on {os.cpu_count()} cores; {time.strftime('%Y-%m-%d %H:%M %Z')}")
    summary = []
    runs = [(c, m) for c in a.controller for m in a.mode]
    for i, (controller, mode) in enumerate(runs):
        print(f"  [{i + 1}/{len(runs)}] {controller} ({mode}) ...", file=sys.stderr, flush=True)
        r = run(controller, mode, data, model, a.floor_us * 1e-6)
        print(f"{controller} ({mode}); {r['gc']} gc collections during the timed ticks")
        print(f"  gait machine + estimator       {stats(r['est'])}")
        print(f"  controller ({controller:10s})    {stats(r['ctrl'])}")
        if controller == "wecc":
            it = r["iters"]
            print(f"    of which OSQP solve          {stats(r['solve'])}   iterations median {np.median(it):.0f}, "
                  f"p99 {np.percentile(it, 99):.0f}, max {np.max(it):.0f}")
            c = r["counters"]
            print(f"    statuses: ok {c.ok}, slack fallback {c.slack}, hold fallback {c.hold}, invalid {c.invalid}")
        print(f"  total (gait + estimator + renderer + controller) {stats(r['total'])}")
        print(f"  total, CPU time of this thread {stats(r['cpu'])}   (preemption excluded)")
        print(f"  noise floor (fixed work)       {stats(r['floor'])}")
        p99 = np.percentile(r["total"], 99) * 1e6
        summary.append((controller, mode, np.median(r["total"]) * 1e6, p99, np.max(r["total"]) * 1e6,
                        np.median(r["cpu"]) * 1e6, np.percentile(r["cpu"], 99) * 1e6,
                        np.median(r["floor"]) * 1e6, np.percentile(r["floor"], 99) * 1e6))
    load1 = os.getloadavg()
    print(f"\nsummary (µs per tick; load average {load0[0]:.2f} at start, {load1[0]:.2f} at end)")
    print("| controller | mode | median | p99 | max | CPU median | CPU p99 | floor median | floor p99 | p99 < 200 µs |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for controller, mode, med, p99, mx, cmed, cp99, fmed, fp99 in summary:
        print(f"| {controller} | {mode} | {med:.0f} | {p99:.0f} | {mx:.0f} | {cmed:.0f} | {cp99:.0f} | {fmed:.0f} | "
              f"{fp99:.0f} | {'met' if p99 < 200 else 'NOT met'} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
