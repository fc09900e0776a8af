#!/usr/bin/env python3
"""Time from fault to safe state, per fault of the last hop, with a controller running (in-process emulated
network, python-can virtual bus). Safe state = every healthy drive applies zero torque at a SYNC (measured by the
emulated drives, i.e. what the joints actually get). Prints median and max over ``--repeats`` injections, in ms
and in control periods.

  python exo_hw_can/benchmarks/bench_faults.py [--rate 500] [--repeats 5]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
for p in (ROOT / "exo_hw_can", ROOT / "exo_msgs"):
    if str(p) not in sys.path:
        sys.path.insert(0, str(p))

from exo_common.joints import JOINT_NAMES  # noqa: E402
from exo_hw_can.core.loopback import build_loopback, default_config, default_safety  # noqa: E402

NAMES = list(JOINT_NAMES)
CMD = [8.0, -4.0, 6.0, -5.0]


def one(kind: str, rate: float, max_missed: int) -> float:
    holder = {"on": True}

    def on_sample(s):
        if holder["on"] and "b" in holder:
            holder["b"].command(NAMES, CMD)

    cfg = default_config(rate, heartbeat_period=0.02, heartbeat_timeout=0.06, max_missed_cycles=max_missed)
    lb = build_loopback(cfg, default_safety(command_timeout=0.03, quick_stop_delay=0.1), on_sample=on_sample)
    holder["b"] = lb.bridge
    try:
        if not lb.bridge.wait_enabled(3.0):
            return float("nan")
        time.sleep(0.2)
        if lb.bridge.safety.safe:          # tripped before the injection (machine stall): not a valid run
            return float("nan")
        emu = lb.emulator
        joints = None
        if kind == "emcy":
            t0 = emu.inject_fault(1, 0x2310, emcy=True)
        elif kind == "statusword":
            t0 = emu.inject_fault(1, 0x2310, emcy=False)
        elif kind == "silence":
            t0 = emu.silence(2)
            joints = [0, 1, 3]
        elif kind == "heartbeat":
            t0 = emu.mute_heartbeat(0) + cfg.heartbeat_timeout     # from the consumer timeout
        elif kind == "bus_passive":
            t0 = emu.inject_bus_error("passive")
        elif kind == "bus_off":
            t0 = emu.inject_bus_error("bus_off")
        elif kind == "estop":
            t0 = time.monotonic()
            lb.bridge.estop(True)
        elif kind == "watchdog":
            holder["on"] = False
            t0 = time.monotonic() + 0.03                               # from the command timeout
        else:
            raise ValueError(kind)
        deadline = time.monotonic() + 1.0
        while time.monotonic() < deadline:
            rec = emu.first_safe_sync(t0, joints)
            if rec is not None:
                return rec.t - t0
            time.sleep(0.005)
        return float("nan")
    finally:
        lb.close()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rate", type=float, default=500.0)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--max-missed", type=int, default=2)
    ns = ap.parse_args(argv)
    sys.setswitchinterval(0.0005)
    period = 1e3 / ns.rate
    kinds = ["emcy", "statusword", "silence", "heartbeat", "bus_passive", "bus_off", "estop", "watchdog"]
    print(f"fault -> safe state at {ns.rate:.0f} Hz (period {period:.2f} ms), {ns.repeats} runs each, "
          f"max_missed_cycles {ns.max_missed}")
    print(f"{'fault':<12} {'median ms':>10} {'max ms':>8} {'max periods':>12}")
    for k in kinds:
        v = np.array([one(k, ns.rate, ns.max_missed) * 1e3 for _ in range(ns.repeats)])
        ok = v[np.isfinite(v)]
        med = np.median(ok) if ok.size else float("nan")
        mx = ok.max() if ok.size else float("nan")
        print(f"{k:<12} {med:10.2f} {mx:8.2f} {mx / period:12.2f}" + ("" if ok.size == v.size else
                                                                        f"  ({v.size - ok.size} runs invalid: "
                                                                        "tripped before the injection or never safe)"),
              flush=True)
    print("heartbeat: from the consumer timeout; watchdog: from the command timeout; silence: from the last frame")
    return 0


if __name__ == "__main__":
    sys.exit(main())
