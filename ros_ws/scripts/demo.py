#!/usr/bin/env python3
"""The main job: a simulated walking trial of the exoskeleton graph, recorded to a bag, with a summary.

    make demo                                    # 30 s no-drive trial (defaults)
    make demo ARGS="--controller wecc --mode rendering --duration 65 --seed 3"

It launches config/launch/sim_walk.launch.yaml with the launch runner (each node its own process, its own
ROS_DOMAIN_ID, DDS on localhost), prints the nodes' progress lines as they come, and when the simulator has walked
the trial it stops the graph, reads the bag back and prints where it is and a summary: duration, steps detected,
mean absolute true interaction torque per joint and leg phase.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

from exo_tools.core.procs import installed_executable, ros_env, unique_domain_id
from exo_tools.core.trial_summary import summarize_bag

ROOT = Path(__file__).resolve().parents[2]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--duration", type=float, default=30.0, help="simulated walking time (s), default 30")
    ap.add_argument("--controller", default="no_drive", choices=["no_drive", "wecc", "simplified"],
                    help="which controller drives the exoskeleton (default no_drive)")
    ap.add_argument("--mode", default="transparency", choices=["transparency", "rendering"],
                    help="haptic mode: transparency (tau* = 0) or rendering (Table V)")
    ap.add_argument("--seed", type=int, default=1, help="simulator seed")
    ap.add_argument("--realtime", action="store_true",
                    help="run the simulator in wall-clock real time (default: simulated time, lockstep)")
    ap.add_argument("--out", type=Path, default=None, help="bag directory to create (default results/bags/...)")
    ns = ap.parse_args(argv)

    out = ns.out or ROOT / "results" / "bags" / time.strftime(f"demo_{ns.controller}_%Y%m%d_%H%M%S")
    if out.exists():
        print(f"[demo] error: {out} exists; choose another --out", file=sys.stderr)
        return 2
    out.parent.mkdir(parents=True, exist_ok=True)
    domain = unique_domain_id()
    cmd = [str(installed_executable("exo_tools", "launch")), "exo_config", "sim_walk.launch.yaml",
           f"controller:={ns.controller}", f"mode:={ns.mode}", f"duration:={ns.duration}", f"seed:={ns.seed}",
           f"bag:={out}", f"sim_time:={'false' if ns.realtime else 'true'}",
           f"estimator_mode:={'simplified' if ns.controller == 'simplified' else 'whole_body'}"]
    print(f"[demo] {ns.controller} / {ns.mode}, {ns.duration:.0f} s of walking, seed {ns.seed}, "
          f"ROS_DOMAIN_ID={domain}, bag {out}")
    proc = subprocess.Popen(cmd, env=ros_env(domain))
    try:
        code = proc.wait()
    except KeyboardInterrupt:  # Ctrl-C reaches the runner too (same process group); let it stop the graph
        print("[demo] interrupted: stopping the graph (the bag is closed, not lost)")
        code = proc.wait()
    if not (out / "metadata.yaml").exists():
        print(f"[demo] error: no complete bag at {out} (launch exit code {code})", file=sys.stderr)
        return 1
    print(f"[demo] bag: {out}")
    try:
        print(summarize_bag(out).format())
    except Exception as exc:  # a summary problem must not hide that the bag exists
        print(f"[demo] could not summarize the bag: {exc}", file=sys.stderr)
        return 1
    return 0 if code == 0 else 1


if __name__ == "__main__":
    raise SystemExit(main())
