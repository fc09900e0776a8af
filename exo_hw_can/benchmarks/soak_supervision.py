#!/usr/bin/env python3
"""Soak of the bridge's default supervision against the emulated drive network: how many SYNCs go unanswered
within their cycle, the longest run of them, the largest heartbeat gap the bridge saw, and whether anything trips.

The bridge runs the defaults of config/params/can_bridge.yaml (max_missed_cycles 2, max_stalled_cycles 10,
heartbeat 0.05 s with a 0.15 s consumer timeout) with a controller that commands all four joints at every sample.
A trip is counted, printed with its reason, reset explicitly, and the soak goes on. "Unanswered" = a SYNC for which
the bridge published no joint sample (some drive's answer was not read within the cycle).

  python exo_hw_can/benchmarks/soak_supervision.py                         # in-process, 500 Hz, 60 s
  python exo_hw_can/benchmarks/soak_supervision.py --cross-process --rate 333.33 --plant exo_sim
      # emulator in a child process behind the TCP relay, as in can_sim.launch.yaml (bridge: serial_fast)
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import can

HERE = Path(__file__).resolve()
ROOT = HERE.parents[2]
for p in (ROOT / "exo_hw_can", ROOT / "exo_msgs", ROOT / "exo_sim"):
    if str(p) not in sys.path:
        sys.path.insert(0, str(p))

from exo_common.joints import JOINT_NAMES  # noqa: E402
from exo_hw_can.core.bridge import HEARTBEAT_BASE, CanBridge, CycleRunner  # noqa: E402
from exo_hw_can.core.loopback import build_loopback, default_config, default_safety  # noqa: E402

NAMES = list(JOINT_NAMES)
CMD = [5.0, -3.0, 5.0, -3.0]


def serve(port: int, rate: float, plant_kind: str) -> None:
    """Child process: the emulated network behind the relay exactly as the drive_emulator node builds it."""
    from exo_hw_can.core.emulator import DriveNetworkEmulator  # noqa: PLC0415
    from exo_hw_can.core.plant import make_plant  # noqa: PLC0415
    from exo_hw_can.core.relay import SerialFrameRelay  # noqa: PLC0415
    from exo_hw_can.core.syncbus import SynchronousVirtualBus  # noqa: PLC0415
    from exo_hw_can.core.units import JointUnits  # noqa: PLC0415

    sys.setswitchinterval(0.0005)
    cfg = default_config(rate)
    emu_bus = SynchronousVirtualBus("soak-emu")
    gateway = SynchronousVirtualBus("soak-emu", replying=False)
    plant = make_plant(plant_kind, 1.0 / rate, log=lambda s: print(s, file=sys.stderr))
    emu = DriveNetworkEmulator(emu_bus, [(i, i + 1, JointUnits()) for i in range(4)], cfg.drive_eds, plant,
                               rate=rate, hub_node_id=cfg.hub_node_id, hub_eds=cfg.hub_eds,
                               deferred_plant=True).start()
    relay = SerialFrameRelay(port, gateway, after_chunk=emu.step_pending).start()
    print(f"relay listening on 127.0.0.1:{relay.port}", flush=True)
    try:
        sys.stdin.read()
    finally:
        print(f"emulator: {emu.syncs} SYNCs, {emu.dropped_steps} plant steps merged, handler errors "
              f"{emu_bus.errors}", file=sys.stderr, flush=True)
        relay.stop()
        emu.stop()
        gateway.shutdown()
        emu_bus.shutdown()


class CheckRecorder:
    """Wraps ``bridge.tick``: after each check, the run of SYNCs no drive answered (``stalled_cycles``) and each
    drive's run of SYNCs it alone left unanswered (``missed``, while others answered)."""

    def __init__(self, bridge: CanBridge) -> None:
        self.bridge = bridge
        self.on = False
        self.stalled_syncs = 0       # checks that found no drive's answer
        self.partial_syncs = 0       # checks that found some drives' answers but not all
        self.max_stalled = 0
        self.max_missed = 0

    def tick(self) -> None:
        self.bridge.tick()
        if not self.on:
            return
        b = self.bridge
        st = b.stalled_cycles
        missed = max(d.missed for d in b.drives)
        if st:
            self.stalled_syncs += 1
        elif missed:
            self.partial_syncs += 1
        self.max_stalled = max(self.max_stalled, st)
        self.max_missed = max(self.max_missed, missed)


class HeartbeatGaps(can.Listener):
    """Largest gap between two heartbeats of each node as the bridge's receive thread read them."""

    def __init__(self) -> None:
        self.last: dict[int, float] = {}
        self.max_gap: dict[int, float] = {}

    def on_message_received(self, msg: can.Message) -> None:
        if HEARTBEAT_BASE < msg.arbitration_id < HEARTBEAT_BASE + 0x80:
            now = time.monotonic()
            nid = msg.arbitration_id - HEARTBEAT_BASE
            if nid in self.last:
                self.max_gap[nid] = max(self.max_gap.get(nid, 0.0), now - self.last[nid])
            self.last[nid] = now


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rate", type=float, default=500.0)
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--cross-process", action="store_true")
    ap.add_argument("--plant", default="simple", choices=("simple", "exo_sim", "auto"),
                    help="cross-process emulator plant (in-process: always the simple model)")
    ap.add_argument("--port", type=int, default=29811)
    ap.add_argument("--serve", nargs=3, metavar=("PORT", "RATE", "PLANT"), help=argparse.SUPPRESS)
    ns = ap.parse_args(argv)
    if ns.serve:
        serve(int(ns.serve[0]), float(ns.serve[1]), ns.serve[2])
        return 0
    sys.setswitchinterval(0.0005)
    cfg = default_config(ns.rate)
    mode = f"cross-process (relay, serial_fast, plant {ns.plant})" if ns.cross_process else "in-process"
    print(f"soak {ns.seconds:.0f} s at {ns.rate:.2f} Hz, {mode}; supervision max_missed_cycles "
          f"{cfg.max_missed_cycles}, max_stalled_cycles {cfg.max_stalled_cycles}, heartbeat "
          f"{cfg.heartbeat_period} s / timeout {cfg.heartbeat_timeout} s; load average "
          f"{' '.join(f'{x:.2f}' for x in os.getloadavg())} ({time.strftime('%Y-%m-%d %H:%M')})", flush=True)
    cycles_seen: list[int] = []
    lock = threading.Lock()
    holder: dict = {}

    def on_sample(s) -> None:
        with lock:
            cycles_seen.append(s.cycle)
        br = holder.get("bridge")
        if br is not None:
            br.command(NAMES, CMD)

    child = None
    if ns.cross_process:
        from exo_hw_can.core.relay import make_bus  # noqa: PLC0415

        child = subprocess.Popen([sys.executable, str(HERE), "--serve", str(ns.port), str(ns.rate), ns.plant],
                                 stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
                                 env=dict(os.environ, PYTHONUNBUFFERED="1"))
        line = child.stdout.readline()
        if "listening" not in line:
            raise RuntimeError(f"emulator child did not start: {line!r}")
        bus = make_bus("serial_fast", f"socket://127.0.0.1:{ns.port}", 1_000_000)
        bridge = CanBridge(bus, cfg, default_safety(), log=lambda s: None, on_sample=on_sample)
        gaps = HeartbeatGaps()
        bridge.network.listeners.append(gaps)
        holder["bridge"] = bridge
        bridge.start()
        rec = CheckRecorder(bridge)
        runner = CycleRunner(rec.tick, ns.rate).start()
        closers = [runner.stop, bridge.stop, bus.shutdown]
    else:
        lb = build_loopback(cfg, default_safety(), on_sample=on_sample, start=False)
        bridge = lb.bridge
        gaps = HeartbeatGaps()
        bridge.network.listeners.append(gaps)
        holder["bridge"] = bridge
        bridge.start()
        rec = CheckRecorder(bridge)
        lb.runner = runner = CycleRunner(rec.tick, ns.rate).start()
        closers = [lb.close]
    trips: list[tuple[float, str]] = []
    try:
        if not bridge.wait_enabled(5.0):
            print(f"drives not enabled: {bridge.status()}")
            return 1
        time.sleep(0.5)
        gaps.max_gap.clear()
        rec.on = True
        with lock:
            cycles_seen.clear()
        c0 = bridge.cycle
        t0 = time.monotonic()
        next_report = t0 + 10.0
        while time.monotonic() - t0 < ns.seconds:
            time.sleep(0.05)
            if bridge.safety.latched:
                reasons = "; ".join(bridge.safety.latched)
                trips.append((time.monotonic() - t0, reasons))
                print(f"  TRIP at {trips[-1][0]:.1f} s: {reasons}", flush=True)
                deadline = time.monotonic() + 2.0
                while not bridge.reset()[0] and time.monotonic() < deadline:
                    time.sleep(0.05)
                bridge.wait_enabled(2.0)
                if bridge.safety.latched:
                    print("  reset did not clear the trip: stopping the soak", flush=True)
                    break
            if time.monotonic() > next_report:
                print(f"  {time.monotonic() - t0:.0f} s: {bridge.cycle - c0} SYNCs, {len(trips)} trip(s)",
                      flush=True)
                next_report += 10.0
        t1 = time.monotonic()
        c1 = bridge.cycle
    finally:
        for c in closers:
            c()
        if child is not None:
            child.stdin.close()
            child.wait(timeout=10)
    with lock:
        seen = sorted(set(c for c in cycles_seen if c0 < c <= c1))
    syncs = c1 - c0
    unanswered = syncs - len(seen)
    run, longest, prev = 0, 0, c0
    for c in seen + [c1 + 1]:
        run = c - prev - 1
        longest = max(longest, run)
        prev = c
    print(f"SYNCs {syncs} in {t1 - t0:.1f} s ({syncs / (t1 - t0):.1f} Hz), skipped slots {runner.skipped}")
    print(f"unanswered within the cycle: {unanswered} ({100 * unanswered / max(syncs, 1):.3f} %), longest run "
          f"{longest} SYNC(s)")
    print(f"at the checks: {rec.stalled_syncs} SYNC(s) no drive had answered (longest run {rec.max_stalled}, "
          f"trips at max_stalled_cycles {cfg.max_stalled_cycles}), {rec.partial_syncs} answered only partly "
          f"(longest run of one drive {rec.max_missed}, trips at max_missed_cycles {cfg.max_missed_cycles})")
    gap = max(gaps.max_gap.values()) if gaps.max_gap else float("nan")
    print(f"largest heartbeat gap read by the bridge: {gap * 1e3:.1f} ms (period {cfg.heartbeat_period * 1e3:.0f} "
          f"ms, timeout {cfg.heartbeat_timeout * 1e3:.0f} ms)")
    print(f"trips: {len(trips)}" + "".join(f"\n  {t:.1f} s: {r}" for t, r in trips))
    return 0


if __name__ == "__main__":
    sys.exit(main())
