#!/usr/bin/env python3
"""Real-time factor of the headless batch mode (exo_sim.core.batch.run_trial) with the ZeroTorque (no-drive)
and JointPD controllers: median of a few repeats. Prints figures; asserts nothing (goal: >= 20x real time).

    . ros_ws/env.sh && python exo_sim/benchmarks/bench_batch.py [--duration 10] [--repeats 3] [--rate 333.33]
    python exo_sim/benchmarks/bench_batch.py --profile pd     # cProfile of one repeat (no-drive, drives or pd)

Both wall-clock and process-CPU real-time factors are printed, each measured around the whole ``run_trial`` call
(the log's assembly included): on a shared machine the wall figure depends on the load (the load average is
printed before and after); the CPU figure is the one to compare.
"""

from __future__ import annotations

import argparse
import cProfile
import os
import pstats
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


def cases(rate: float) -> dict[str, tuple[str, SimConfig, object]]:
    return {
        "no-drive": ("ZeroTorque, no-drive exo", SimConfig(control_rate=rate, drives_enabled=False), ZeroTorque()),
        "drives": ("ZeroTorque, drives (rotor inertia + friction)", SimConfig(control_rate=rate), ZeroTorque()),
        "pd": ("JointPD (kp 40, kd 2), drives", SimConfig(control_rate=rate), JointPD(40.0, 2.0)),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=10.0, help="simulated seconds per repeat")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--rate", type=float, default=333.33, help="control rate [Hz]: 333.33, 500 or 1000")
    ap.add_argument("--profile", choices=("no-drive", "drives", "pd"), default=None,
                    help="instead of the figures: cProfile one repeat of this case, top 25 functions by own time")
    args = ap.parse_args(argv)
    if args.duration <= 0.0 or args.repeats < 1:
        ap.error("--duration must be > 0 and --repeats >= 1")
    table = cases(args.rate)
    if args.profile:
        name, cfg, ctrl = table[args.profile]
        sim = ExoSim(cfg)
        run_trial(sim, ctrl, min(1.0, args.duration), progress=False)       # warm-up
        prof = cProfile.Profile()
        prof.enable()
        log = run_trial(sim, ctrl, args.duration, progress=False)
        prof.disable()
        print(f"exo_sim batch profile: {name}, {log.steps} ticks (profiler overhead included)")
        pstats.Stats(prof).sort_stats("tottime").print_stats(25)
        return 0
    print(f"exo_sim batch benchmark: {args.duration:g} s simulated x {args.repeats} repeats, control "
          f"{args.rate:g} Hz, load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores", flush=True)
    for name, cfg, ctrl in table.values():
        sim = ExoSim(cfg)
        walls, cpus = [], []
        for _ in range(args.repeats):
            w0, c0 = time.perf_counter(), time.process_time()
            log = run_trial(sim, ctrl, args.duration, progress=False)
            cpu, wall = time.process_time() - c0, time.perf_counter() - w0
            sim_t = log.steps * sim.dt
            walls.append(sim_t / wall)
            cpus.append(sim_t / cpu)
        print(f"  {name:48s} real-time factor: wall {statistics.median(walls):5.1f}x  cpu "
              f"{statistics.median(cpus):5.1f}x  (cpu min {min(cpus):4.1f}x, max {max(cpus):4.1f}x; substeps "
              f"{sim.substeps}, fallen={sim.fallen})", flush=True)
    print(f"load average at the end {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
