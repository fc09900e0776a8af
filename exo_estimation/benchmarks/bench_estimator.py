#!/usr/bin/env python3
"""Per-update compute time of the gait-state machine + interaction-torque estimator (issue 4 point 5).

Feeds a synthetic walking-like stream (LS -> DS -> RS -> DS, 3.0 s cycle, moving joints) through
GaitStateMachine.update + InteractionTorqueEstimator.update and prints median / p99 / max per update for each
estimator mode, split by single and double stance. Prints figures only: no pass/fail (STYLE: benchmarks are scripts).

    . ros_ws/env.sh && python exo_estimation/benchmarks/bench_estimator.py [--n 20000]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

_ROOT = Path(__file__).resolve().parents[2]
for p in (_ROOT / "exo_estimation", _ROOT / "exo_msgs"):
    if str(p) not in sys.path:
        sys.path.insert(0, str(p))

from exo_common.samples import SensorSample  # noqa: E402
from exo_estimation.core.estimator import EstimatorParams, InteractionTorqueEstimator  # noqa: E402
from exo_estimation.core.gait import DOUBLE_STANCE, GaitStateMachine  # noqa: E402
from exo_estimation.core.model import ExoModel  # noqa: E402

DT = 0.003
CYCLE = 3.0


def stream(n: int, rng: np.random.Generator) -> list[SensorSample]:
    out = []
    for k in range(n):
        t = k * DT
        ph = (t % CYCLE) / CYCLE
        # left loaded in [0, 0.55), DS around 0.45-0.55 and 0.95-0.05 (phase), right loaded in [0.45, 1.05)
        share_left = float(np.clip(0.5 + 0.5 * np.cos(2 * np.pi * ph) * 1.6, 0.0, 1.0))
        w = 203.0 + rng.normal(0, 2)
        q = np.array([0.3 * np.sin(2 * np.pi * ph), -0.5 + 0.4 * np.cos(2 * np.pi * ph),
                      0.3 * np.sin(2 * np.pi * ph + np.pi), -0.5 + 0.4 * np.cos(2 * np.pi * ph + np.pi)])
        qd = rng.normal(0, 0.5, 4)
        out.append(SensorSample(t=t, q=q, qd=qd, tau_joint=rng.normal(0, 10, 4), pitch=0.05 * np.sin(4 * np.pi * ph),
                                pitch_rate=0.1, grf_left=np.array([5.0, share_left * w]),
                                grf_right=np.array([-5.0, (1 - share_left) * w])))
    return out


def bench(model: ExoModel, params: EstimatorParams, samples: list[SensorSample]) -> dict[str, np.ndarray]:
    machine = GaitStateMachine()
    est = InteractionTorqueEstimator(model, params)
    times: dict[str, list[float]] = {"all": [], "single": [], "double": []}
    clock = time.perf_counter_ns
    for s in samples[:200]:  # warm-up
        est.update(s, machine.update(s.t, s.grf_left, s.grf_right))
    machine.reset()
    est.reset()
    for s in samples:
        t0 = clock()
        g = machine.update(s.t, s.grf_left, s.grf_right)
        e = est.update(s, g)
        dt_us = (clock() - t0) / 1e3
        if not e.valid:
            raise RuntimeError(f"invalid estimate in the benchmark stream: {e.reason}")
        times["all"].append(dt_us)
        times["double" if g.state == DOUBLE_STANCE else "single"].append(dt_us)
    return {k: np.array(v) for k, v in times.items()}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=20000, help="updates per mode (default 20000 = 60 s at 333 Hz)")
    args = ap.parse_args(argv)
    model = ExoModel.from_urdf()
    samples = stream(args.n, np.random.default_rng(0))
    modes = [("whole_body (15)/(19), lowpass 10 Hz", EstimatorParams()),
             ("whole_body, gamma_zero", EstimatorParams(gamma_zero=True)),
             ("simplified (20)", EstimatorParams(use_simplified=True))]
    print(f"gait + estimator per update, {args.n} updates per mode (us)")
    print(f"{'mode':40s} {'subset':8s} {'n':>6s} {'median':>8s} {'p99':>8s} {'max':>8s}")
    for i, (name, params) in enumerate(modes, 1):
        print(f"[{i}/{len(modes)}] running {name} ...", file=sys.stderr, flush=True)
        res = bench(model, params, samples)
        for subset in ("all", "single", "double"):
            x = res[subset]
            if x.size:
                print(f"{name:40s} {subset:8s} {x.size:6d} {np.median(x):8.1f} {np.percentile(x, 99):8.1f} "
                      f"{x.max():8.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
