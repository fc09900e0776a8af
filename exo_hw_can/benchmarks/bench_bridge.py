#!/usr/bin/env python3
"""Benchmark of the CAN bridge with 4 emulated CiA 402 drives: the highest cycle rate it holds on this machine,
the SYNC -> command-frame latency (median, p99), beside the computed bus load of the configuration.

Per rate, the bridge ticks (SYNC) from its CycleRunner, the emulated drives answer each SYNC with their TPDOs,
the bridge parses them and hands the joint sample to a trivial controller that commands all four joints at once;
the bridge limits the command and sends the RPDOs. "Latency" is SYNC sent -> first command frame of that cycle
sent. A rate is "held" when >= 99 % of the cycles got their command frames, < 1 % of the SYNC slots were
skipped, and no node was declared lost.

  python exo_hw_can/benchmarks/bench_bridge.py                     # in-process (python-can virtual bus)
  python exo_hw_can/benchmarks/bench_bridge.py --cross-process     # emulator in its own process, TCP relay
  python exo_hw_can/benchmarks/bench_bridge.py --rates 333 500 1000 --seconds 3 --plot results/bench_can.png

The virtual bus has no bandwidth limit, so rates whose computed load exceeds the ceiling are run anyway (the
bridge would refuse them on a real bus) and flagged "over" in the table.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve()
ROOT = HERE.parents[2]
for p in (ROOT / "exo_hw_can", ROOT / "exo_msgs"):
    if str(p) not in sys.path:
        sys.path.insert(0, str(p))

from exo_common.joints import JOINT_NAMES  # noqa: E402
from exo_hw_can.core.bridge import CanBridge, CycleRunner  # noqa: E402
from exo_hw_can.core.loopback import build_loopback, default_config, default_safety  # noqa: E402

NAMES = list(JOINT_NAMES)
CMD = [5.0, -3.0, 5.0, -3.0]


def serve_emulator(port: int, rate: float) -> None:
    """Child process: the emulated drive network behind the TCP relay (no ROS)."""
    from exo_hw_can.core.emulator import DriveNetworkEmulator  # noqa: PLC0415
    from exo_hw_can.core.plant import JointInertiaPlant  # noqa: PLC0415
    from exo_hw_can.core.relay import SerialFrameRelay  # noqa: PLC0415
    from exo_hw_can.core.syncbus import SynchronousVirtualBus  # noqa: PLC0415
    from exo_hw_can.core.units import JointUnits  # noqa: PLC0415

    sys.setswitchinterval(0.0005)
    cfg = default_config(rate)
    a = SynchronousVirtualBus("bench-emu")                  # the drives answer in the relay thread's call
    b = SynchronousVirtualBus("bench-emu", replying=False)  # the relay's end: forwards to the socket
    emu = DriveNetworkEmulator(a, [(i, i + 1, JointUnits()) for i in range(4)], cfg.drive_eds, JointInertiaPlant(),
                               rate=rate, hub_node_id=cfg.hub_node_id, hub_eds=cfg.hub_eds).start()
    relay = SerialFrameRelay(port, b).start()
    print(f"relay listening on 127.0.0.1:{relay.port}", flush=True)
    try:
        sys.stdin.read()          # until the parent closes our stdin
    finally:
        relay.stop()
        emu.stop()
        a.shutdown()
        b.shutdown()


def cycle_cost(n: int = 2000) -> dict:
    """CPU cost of the bridge's own work per cycle (no emulator, a bus that drops frames): tick (supervision,
    safety decision, 4 RPDOs, SYNC), parsing the 8 drive TPDOs (with the joint sample), one 4-joint command."""
    import can  # noqa: PLC0415
    from exo_hw_can.core.cia402 import State  # noqa: PLC0415

    class NullBus(can.BusABC):
        def __init__(self):
            super().__init__(channel="null")

        def send(self, msg, timeout=None):
            pass

        def _recv_internal(self, timeout):
            return None, False

    bus = NullBus()
    b = CanBridge(bus, default_config(500.0, hub=False), default_safety(), log=lambda s: None,
                  on_sample=lambda s: None)
    b.operational = True
    for d in b.drives:
        d.armed, d.state = True, State.OPERATION_ENABLED
    t1, t2 = b.tpdos
    frames = []
    for d in b.drives:
        frames.append(can.Message(arbitration_id=t1.cob_id(d.node_id), data=t1.pack(1000, 0x0637, 10),
                                  is_extended_id=False))
        frames.append(can.Message(arbitration_id=t2.cob_id(d.node_id), data=t2.pack(5000, -20),
                                  is_extended_id=False))
    tt, tf, tc = [], [], []
    for _ in range(n):
        for d in b.drives:
            d.last_heartbeat = time.monotonic()
        a = time.perf_counter()
        b.tick()
        tt.append(time.perf_counter() - a)
        a = time.perf_counter()
        for f in frames:
            b._on_frame(f)
        tf.append(time.perf_counter() - a)
        a = time.perf_counter()
        b.command(NAMES, CMD)
        tc.append(time.perf_counter() - a)
    bus.shutdown()
    med = {k: float(np.median(v)) * 1e6 for k, v in (("tick", tt), ("tpdos", tf), ("command", tc))}
    med["total"] = med["tick"] + med["tpdos"] + med["command"]
    med["faults"] = list(b.safety.latched)
    return med


def run_rate(rate: float, seconds: float, cross: bool, port: int) -> dict:
    cfg = default_config(rate, bus_load_ceiling=10.0)     # the default supervision (2 / 10 / 0.15 s)
    budget_load = None
    child = None
    cmd_count = [0]
    holder = {}

    def on_sample(sample):
        br = holder.get("bridge")
        if br is not None:
            br.command(NAMES, CMD)
            cmd_count[0] += 1

    if cross:
        from exo_hw_can.core.relay import make_bus  # noqa: PLC0415

        env = dict(os.environ, PYTHONUNBUFFERED="1")
        child = subprocess.Popen([sys.executable, str(HERE), "--serve-emulator", str(port), str(rate)],
                                 stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, env=env)
        line = child.stdout.readline()
        if "listening" not in line:
            raise RuntimeError(f"emulator child did not start: {line!r}")
        bus = make_bus("serial_fast", f"socket://127.0.0.1:{port}", 1_000_000)
        bridge = CanBridge(bus, cfg, default_safety(), log=lambda s: None, on_sample=on_sample)
        holder["bridge"] = bridge
        bridge.start()
        runner = CycleRunner(bridge.tick, rate).start()
        closers = [runner.stop, bridge.stop, bus.shutdown]
    else:
        lb = build_loopback(cfg, default_safety(), on_sample=on_sample)
        bridge = lb.bridge
        holder["bridge"] = bridge
        runner = lb.runner
        closers = [lb.close]
    try:
        budget_load = bridge.budget.load
        ok = bridge.wait_enabled(3.0)
        time.sleep(0.3)
        bridge.sync_to_command.clear()
        bridge.record_latency = True
        c0, s0, l0 = bridge.cycle, runner.skipped, len(runner.late)
        t0 = time.monotonic()
        time.sleep(seconds)
        t1 = time.monotonic()
        cycles = bridge.cycle - c0
        skipped = runner.skipped - s0
        lat = np.array(bridge.sync_to_command) * 1e3
        faults = list(bridge.safety.latched)
        late = np.array(runner.late[l0:]) * 1e3
    finally:
        for c in closers:
            c()
        if child is not None:
            child.stdin.close()
            child.wait(timeout=5)
    slots = (t1 - t0) * rate
    answered = min(1.0, len(lat) / max(cycles, 1))
    held = ok and not faults and answered >= 0.99 and skipped / max(slots, 1) < 0.01
    return dict(rate=rate, achieved=cycles / (t1 - t0), answered=answered, skipped=skipped / max(slots, 1),
                median=float(np.median(lat)) if lat.size else float("nan"),
                p99=float(np.percentile(lat, 99)) if lat.size else float("nan"), load=budget_load,
                late99=float(np.percentile(late, 99)) if late.size else float("nan"),
                faults=faults, held=held)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rates", type=float, nargs="+", default=[250, 333.33, 500, 750, 1000, 1500, 2000])
    ap.add_argument("--seconds", type=float, default=3.0)
    ap.add_argument("--cross-process", action="store_true", help="emulator in a child process over the TCP relay")
    ap.add_argument("--port", type=int, default=29701)
    ap.add_argument("--plot", type=Path, default=None, help="write a PNG of latency and load against rate")
    ap.add_argument("--serve-emulator", nargs=2, metavar=("PORT", "RATE"), help=argparse.SUPPRESS)
    ns = ap.parse_args(argv)
    if ns.serve_emulator:
        serve_emulator(int(ns.serve_emulator[0]), float(ns.serve_emulator[1]))
        return 0
    sys.setswitchinterval(0.0005)
    mode = "cross-process (TCP relay, serial_fast)" if ns.cross_process else "in-process (virtual bus)"
    c = cycle_cost()
    print(f"bridge CPU per cycle (median): tick {c['tick']:.0f} us, 8 TPDOs + sample {c['tpdos']:.0f} us, "
          f"command {c['command']:.0f} us = {c['total']:.0f} us -> {100 * c['total'] * 1e-6 * 500:.0f} % of a core "
          f"at 500 Hz{'  FAULTS ' + str(c['faults']) if c['faults'] else ''}")
    print(f"bench_bridge: 4 emulated drives + sensor hub, {mode}, {ns.seconds:.1f} s per rate; "
          f"load {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    rows = []
    for k, rate in enumerate(ns.rates):
        print(f"[{k + 1}/{len(ns.rates)}] {rate:.0f} Hz ...", flush=True)
        r = run_rate(rate, ns.seconds, ns.cross_process, ns.port + k)
        rows.append(r)
    print()
    print(f"{'rate Hz':>8} {'achieved':>9} {'answered':>9} {'skipped':>8} {'SYNC->cmd median':>17} {'p99':>8} "
          f"{'bus load (1 Mbit/s)':>20} {'tick late p99':>13}  held")
    for r in rows:
        over = " over" if r["load"] > 0.8 else ""
        print(f"{r['rate']:8.0f} {r['achieved']:9.1f} {100 * r['answered']:8.1f}% {100 * r['skipped']:7.2f}% "
              f"{r['median']:14.3f} ms {r['p99']:6.3f} ms {100 * r['load']:15.1f} %{over:5} {r['late99']:10.2f} ms  "
              f"{'yes' if r['held'] else 'no'}{'  faults: ' + r['faults'][0] if r['faults'] else ''}")
    print("tick late p99: how late the SYNC thread woke against its slot (scheduler stalls of this machine)")
    held = [r["rate"] for r in rows if r["held"]]
    best = max(held) if held else None
    print(f"\nhighest rate held: {best:.0f} Hz" if best else "\nno rate held")
    within = [r["rate"] for r in rows if r["held"] and r["load"] <= 0.8]
    if within:
        print(f"highest rate held within the 80 % bus-load ceiling: {max(within):.0f} Hz")
    if ns.plot:
        import matplotlib  # noqa: PLC0415

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt  # noqa: PLC0415

        ns.plot.parent.mkdir(parents=True, exist_ok=True)
        fig, ax = plt.subplots(1, 2, figsize=(10, 4))
        rr = [r["rate"] for r in rows]
        ax[0].plot(rr, [r["median"] for r in rows], "o-", label="median")
        ax[0].plot(rr, [r["p99"] for r in rows], "s-", label="p99")
        ax[0].plot(rr, [1e3 / r for r in rr], "k--", label="period")
        ax[0].set_xlabel("cycle rate [Hz]")
        ax[0].set_ylabel("SYNC -> command frame [ms]")
        ax[0].legend()
        ax[1].plot(rr, [100 * r["load"] for r in rows], "o-")
        ax[1].axhline(80, color="r", ls="--", label="ceiling")
        ax[1].set_xlabel("cycle rate [Hz]")
        ax[1].set_ylabel("computed bus load [%]")
        ax[1].legend()
        fig.suptitle(f"exo_hw_can bridge, 4 emulated drives, {mode}")
        fig.tight_layout()
        fig.savefig(ns.plot, dpi=120)
        print(f"plot: {ns.plot}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
