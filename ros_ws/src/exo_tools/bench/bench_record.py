"""Benchmark: can the recorder keep up with the graph's rates? Prints figures, asserts nothing.

Starts `heartbeat` at RATE Hz (a UInt64 + a 4-joint JointState per tick, i.e. 2*RATE messages/s) and `record`, each
as its own process on a private ROS_DOMAIN_ID, runs for DURATION s, stops both and reports: messages published vs
recorded, recorder CPU share, bag size, and replay timing (player at rate 1: wall time vs bag span).

    . ros_ws/env.sh && python ros_ws/src/exo_tools/bench/bench_record.py [--rate 333] [--duration 5]
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[4]
sys.path.insert(0, str(ROOT / "ros_ws" / "src" / "exo_tools"))

from exo_tools.core.bag import bag_summary, read_bag  # noqa: E402
from exo_tools.core.procs import ProcessGroup, ros_env, unique_domain_id  # noqa: E402

TOOLS = ROOT / "ros_ws" / "install" / "exo_tools" / "lib" / "exo_tools"


def cpu_seconds(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rate", type=float, default=333.0, help="heartbeat ticks per second")
    ap.add_argument("--duration", type=float, default=5.0, help="seconds of recording")
    ns = ap.parse_args()
    env = ros_env(unique_domain_id())
    with tempfile.TemporaryDirectory(prefix="bench_record_") as tmp:
        bag = Path(tmp) / "bench"
        with ProcessGroup(out=None) as g:
            rec = g.start("record", [TOOLS / "record", "--ros-args", "-p", f"output:={bag}",
                                     "-p", "topics:=[heartbeat, joint_states]", "-p", "qos_depth:=1000"], env)
            hb = g.start("heartbeat", [TOOLS / "heartbeat", "--ros-args", "-p", f"rate_hz:={ns.rate}"], env)
            print(f"[bench] waiting for the recorder to subscribe (rate {ns.rate:g} Hz)...", flush=True)
            if not (rec.wait_for_line("recording /heartbeat", 30) and rec.wait_for_line("recording /joint_states",
                                                                                          30)):
                print("[bench] recorder did not subscribe:\n" + "\n".join(rec.lines))
                return 1
            c0, t0 = cpu_seconds(rec.pid), time.monotonic()
            for k in range(int(ns.duration)):
                time.sleep(1.0)
                print(f"[bench] recording... {k + 1}/{int(ns.duration)} s", flush=True)
            cpu = cpu_seconds(rec.pid) - c0
            wall = time.monotonic() - t0
            hb.stop()
            rec.stop()
        s = bag_summary(bag)
        counts = {t.topic: t.count for t in s.topics}
        span = s.duration_ns / 1e9
        size = sum(p.stat().st_size for p in bag.iterdir())
        print(f"[bench] recorded {s.message_count} messages over {span:.2f} s of bag time "
              f"(/heartbeat {counts.get('/heartbeat', 0)}, /joint_states {counts.get('/joint_states', 0)}); "
              f"{s.message_count / span:.0f} msg/s vs {2 * ns.rate:.0f} msg/s published")
        beats = [m.msg.data for m in read_bag(bag, ["/heartbeat"])]
        sent = beats[-1] - beats[0] + 1
        print(f"[bench] talker achieved {(sent - 1) / span:.0f} Hz of {ns.rate:g}; recorded {len(beats)} of the "
              f"{sent} heartbeats sent in that span ({len(beats) / sent * 100:.2f} %, reliable QoS)")
        print(f"[bench] recorder CPU: {cpu / wall * 100:.1f} % of one core; bag {size / 1024:.0f} KiB")
        with ProcessGroup(out=None) as g:
            t0 = time.monotonic()
            player = g.start("play", [TOOLS / "play", "--ros-args", "-p", f"bag:={bag}", "-p", "start_delay:=0.0"],
                             env)
            player.proc.wait(timeout=span * 3 + 30)
            took = time.monotonic() - t0
        print(f"[bench] replay of {span:.2f} s at rate 1 took {took:.2f} s wall (process start-up included)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
