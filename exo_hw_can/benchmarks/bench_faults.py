#!/usr/bin/env python3
"""Time from fault to safe state, per fault of the last hop, with a controller running (in-process emulated
network on a python-can virtual bus, the bridge's default supervision: max_missed_cycles 2, max_stalled_cycles 10,
response_wait 0.5, heartbeat 0.05 s with a 0.15 s consumer timeout, command timeout 0.05 s).

Measured on the bus exactly as the fault tests measure it (exo_hw_can/core/bustrace.py): from the reference, the
earliest moment the bridge can know of the fault (EMCY frame; first TPDO with the statusword fault bit; error
frame; the first SYNC a silent drive leaves unanswered; last heartbeat + consumer timeout; last command + command
timeout; the e-stop input) to the first all-zero command frames of every drive. Periods = SYNC frames on the bus
in that interval (a SYNC that is the reference counts); ms = the same interval in the frames' timestamps. The
drives apply the zero torque at the next SYNC. Prints median and max over ``--repeats`` injections.

  python exo_hw_can/benchmarks/bench_faults.py [--rate 500] [--repeats 5]
"""

from __future__ import annotations

import argparse
import os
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
KINDS = ["emcy", "statusword", "silence", "heartbeat", "bus_passive", "bus_off", "estop", "watchdog"]


def one(kind: str, rate: float, max_missed: int):
    """One injection: (periods, ms) or None when the run is not valid (tripped before the injection)."""
    holder = {"on": True, "t_cmd": -1.0}

    def on_sample(s):
        if holder["on"] and "b" in holder:
            holder["t_cmd"] = time.time()
            holder["b"].command(NAMES, CMD)

    cfg = default_config(rate, max_missed_cycles=max_missed)      # heartbeat 0.05 s / timeout 0.15 s
    safety = default_safety()                                      # command timeout 0.05 s, quick stop 0.2 s
    lb = build_loopback(cfg, safety, on_sample=on_sample, trace=True)
    holder["b"] = lb.bridge
    try:
        if not lb.bridge.wait_enabled(3.0):
            return None
        time.sleep(0.2)
        if lb.bridge.safety.safe:          # tripped before the injection (machine stall): not a valid run
            print(f"  [{kind}: tripped before the injection: {'; '.join(lb.bridge.safety.latched)}]", flush=True)
            return None
        emu = lb.emulator
        t_before = time.time()
        if kind == "emcy":
            emu.inject_fault(1, 0x2310, emcy=True)
            args = dict(fault="emcy", joint=1, after=t_before)
        elif kind == "statusword":
            emu.inject_fault(1, 0x2310, emcy=False)
            args = dict(fault="statusword", joint=1, after=t_before)
        elif kind == "silence":
            emu.silence(2)
            args = dict(fault="silence", joint=2)
        elif kind == "heartbeat":
            emu.mute_heartbeat(0)
            args = dict(fault="heartbeat", joint=0)
        elif kind in ("bus_passive", "bus_off"):
            emu.inject_bus_error({"bus_passive": "passive", "bus_off": "bus_off"}[kind])
            args = dict(fault="bus_error", after=t_before)
        elif kind == "estop":
            lb.bridge.estop(True)
            args = dict(fault="time", reference_time=t_before)
        elif kind == "watchdog":
            holder["on"] = False
            time.sleep(2.0 / rate)
            args = dict(fault="time", reference_time=holder["t_cmd"] + safety.config.command_timeout)
        else:
            raise ValueError(kind)
        deadline = time.monotonic() + 1.0
        while time.monotonic() < deadline:
            if lb.bridge.safety.safe:
                time.sleep(0.02)
                m = lb.safe_state_periods(**args)
                if m is not None:
                    return m.periods, m.seconds * 1e3
            time.sleep(0.005)
        return None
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
    print(f"load average {' '.join(f'{x:.2f}' for x in os.getloadavg())}  ({time.strftime('%Y-%m-%d %H:%M')})")
    print(f"fault -> safe state at {ns.rate:.0f} Hz (period {period:.2f} ms), {ns.repeats} runs each, "
          f"max_missed_cycles {ns.max_missed}; periods = SYNC frames on the bus from the reference to the "
          "all-zero command frames (goal <= 2)")
    print(f"{'fault':<12} {'periods med':>11} {'max':>4} {'ms med':>8} {'ms max':>8}")
    worst = 0
    for k in KINDS:
        runs = [one(k, ns.rate, ns.max_missed) for _ in range(ns.repeats)]
        ok = [r for r in runs if r is not None]
        if ok:
            p = np.array([r[0] for r in ok])
            ms = np.array([r[1] for r in ok])
            worst = max(worst, int(p.max()))
            line = f"{k:<12} {np.median(p):11.1f} {p.max():4d} {np.median(ms):8.2f} {ms.max():8.2f}"
        else:
            line = f"{k:<12} {'-':>11} {'-':>4} {'-':>8} {'-':>8}"
        if len(ok) < len(runs):
            line += f"  ({len(runs) - len(ok)} runs invalid: tripped before the injection or never safe)"
        print(line, flush=True)
    print("references: emcy/bus errors the frame; statusword the first TPDO with the fault bit; silence the first "
          "unanswered SYNC; heartbeat last heartbeat + timeout; watchdog last command + timeout; estop the input")
    print(f"worst: {worst} period(s)  -> {'meets' if worst <= 2 else 'MISSES'} the goal of 2")
    return 0


if __name__ == "__main__":
    sys.exit(main())
