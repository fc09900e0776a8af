"""Per-tick compute time of the WECC hot path: gait state machine + interaction-torque estimator + QP controller
(issue 4 point 5, first half; goal p99 < 200 µs). Prints figures; asserts nothing.

    . ros_ws/env.sh && python exo_control/benchmarks/bench_wecc.py [--ticks 20000] [--controller wecc]

Inputs: a synthetic slow gait (joint swing ~0.8 Hz, load moving left -> both -> right feet, noisy gauges), so the
gait machine goes through LS/DS/RS and the QP warm-starts from a slowly changing problem as in a real trial.
"""

from __future__ import annotations

import argparse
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


def stats(x: np.ndarray) -> str:
    x = np.asarray(x) * 1e6
    return f"median {np.median(x):7.1f} µs   p99 {np.percentile(x, 99):7.1f} µs   max {np.max(x):8.1f} µs"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--ticks", type=int, default=20000)
    ap.add_argument("--controller", default="wecc", choices=("wecc", "simplified", "no_drive"))
    ap.add_argument("--mode", default="rendering", choices=("transparency", "rendering"))
    a = ap.parse_args()
    model = ExoModel.from_urdf()
    pipe = ControlPipeline(a.controller, model, mode=a.mode)
    data = list(samples(a.ticks))
    for s in data[:500]:            # warm-up (imports, caches)
        pipe.update(s)
    pipe.reset()
    est_t, ctrl_t, total_t, iters, solve = [], [], [], [], []
    clock = time.perf_counter
    gsm, est, ren, ctrl = pipe.gait_machine, pipe.estimator, pipe.renderer, pipe.controller
    gait_prev = None
    prev = (None, None)
    step = max(1, a.ticks // 10)
    for k, s in enumerate(data):
        t0 = clock()
        gait = gsm.update(s.t, s.grf_left, s.grf_right)
        e = est.update(s, gait_prev)
        t1 = clock()
        d = ren.update(s.t, s, gait_prev)
        tau_int = prev[0].torque if prev[0] is not None and prev[0].valid else None
        t2 = clock()
        cmd = ctrl.update(s, gait_prev, tau_int, prev[1])
        t3 = clock()
        gait_prev, prev = gait, (e, d)
        est_t.append(t1 - t0)
        ctrl_t.append(t3 - t2)
        total_t.append(t3 - t0)
        iters.append(cmd.qp_iterations)
        solve.append(cmd.solve_time)
        if (k + 1) % step == 0:
            print(f"\r  {k + 1}/{a.ticks} ticks", end="", file=sys.stderr, flush=True)
    print("", file=sys.stderr)
    load = os.getloadavg()[0]
    print(f"{a.controller} ({a.mode}), {a.ticks} ticks of a synthetic gait; load average {load:.2f} on "
          f"{os.cpu_count()} cores (p99 and max include preemption by other processes)")
    print(f"  gait machine + estimator       {stats(est_t)}")
    print(f"  controller ({a.controller:10s})      {stats(ctrl_t)}")
    if a.controller == "wecc":
        print(f"    of which OSQP solve          {stats(solve)}   iterations median {np.median(iters):.0f}, "
              f"max {np.max(iters)}")
        c = ctrl.counters
        print(f"    statuses: ok {c.ok}, slack fallback {c.slack}, hold fallback {c.hold}, invalid {c.invalid}")
    print(f"  total (gait + estimator + renderer + controller) {stats(total_t)}")
    p99 = np.percentile(total_t, 99) * 1e6
    print(f"  goal p99 < 200 µs: {'met' if p99 < 200 else 'NOT met'} ({p99:.0f} µs)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
