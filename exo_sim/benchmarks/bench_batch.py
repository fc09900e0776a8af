#!/usr/bin/env python3
"""Real-time factor of the headless batch mode (exo_sim.core.batch.run_trial) with the ZeroTorque (no-drive)
and JointPD controllers: median of a few repeats. Prints figures; asserts nothing (goal: >= 20x real time).

    . ros_ws/env.sh && python exo_sim/benchmarks/bench_batch.py [--duration 10] [--repeats 3] [--rate 333.33]

Both wall-clock and process-CPU real-time factors are printed: on a shared machine the wall figure depends on
the load (the load average is printed too).
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
for p in (ROOT / "exo_sim", ROOT / "exo_msgs"):
    if str(p) not in sys.path:
        sys.path.insert(0, str(p))

from exo_sim.core.batch import JointPD, ZeroTorque, run_trial  # noqa: E402
from exo_sim.core.plant import ExoSim, SimConfig  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=10.0, help="simulated seconds per repeat")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--rate", type=float, default=333.33, help="control rate [Hz]: 333.33, 500 or 1000")
    args = ap.parse_args(argv)
    print(f"exo_sim batch benchmark: {args.duration:.0f} s simulated x {args.repeats} repeats, control "
          f"{args.rate:g} Hz, load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    cases = [
        ("ZeroTorque, no-drive exo", SimConfig(control_rate=args.rate, drives_enabled=False), ZeroTorque()),
        ("ZeroTorque, drives (rotor inertia + friction)", SimConfig(control_rate=args.rate), ZeroTorque()),
        ("JointPD (kp 40, kd 2), drives", SimConfig(control_rate=args.rate), JointPD(40.0, 2.0)),
    ]
    for name, cfg, ctrl in cases:
        sim = ExoSim(cfg)
        walls, cpus = [], []
        for _ in range(args.repeats):
            c0 = time.process_time()
            log = run_trial(sim, ctrl, args.duration, progress=False)
            cpu = time.process_time() - c0
            sim_t = log.steps * sim.dt
            walls.append(sim_t / log.meta["wall_time"])
            cpus.append(sim_t / cpu)
        print(f"  {name:48s} real-time factor: wall {statistics.median(walls):5.1f}x  cpu "
              f"{statistics.median(cpus):5.1f}x  (substeps {sim.substeps}, fallen={sim.fallen})", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
