"""Bridge + emulated drive network in one process on a python-can virtual bus (tests, benchmark, demos).
No rclpy. The cross-process variant (bridge and emulator as separate processes over a TCP relay) is in relay.py.
"""

from __future__ import annotations

import math
import os
import uuid
from dataclasses import dataclass, replace
from pathlib import Path

import can
from exo_common.joints import JOINT_NAMES
from exo_common.limits import JointLimits

from . import bustrace
from .bridge import BridgeConfig, CanBridge, CycleRunner, DriveConfig
from .bustrace import BusTrace, SafeStateMeasure
from .emulator import DriveNetworkEmulator
from .plant import JointInertiaPlant, Plant
from .safety import LastHopSafety, SafetyConfig
from .syncbus import SynchronousVirtualBus
from .units import JointUnits


def eds_dir() -> Path:
    """config/eds of the source tree (EXO_ROOT or next to this package), else the installed exo_config share."""
    candidates = []
    if os.environ.get("EXO_ROOT"):
        candidates.append(Path(os.environ["EXO_ROOT"]) / "config" / "eds")
    candidates.append(Path(__file__).resolve().parents[3] / "config" / "eds")
    for c in candidates:
        if (c / "exo_drive.eds").is_file():
            return c
    try:
        from ament_index_python.packages import get_package_share_directory  # noqa: PLC0415

        share = Path(get_package_share_directory("exo_config")) / "eds"
        if (share / "exo_drive.eds").is_file():
            return share
    except Exception:  # not installed: fall through to the error
        pass
    raise FileNotFoundError("config/eds/exo_drive.eds not found (set EXO_ROOT or build and source ros_ws)")


def default_config(rate: float = 500.0, hub: bool = True, **overrides) -> BridgeConfig:
    """The default map: 4 drives, node id = joint index + 1 (CORC), sensor hub node 10 every 2nd SYNC."""
    d = eds_dir()
    cfg = BridgeConfig(tuple(DriveConfig(n, i + 1, JointUnits()) for i, n in enumerate(JOINT_NAMES)),
                       str(d / "exo_drive.eds"), rate=rate, hub_node_id=10 if hub else 0,
                       hub_eds=str(d / "exo_sensor_hub.eds"), hub_every=2 if rate > 400 else 1)
    return replace(cfg, **overrides) if overrides else cfg


def default_safety(command_timeout: float = 0.05, quick_stop_delay: float = 0.2) -> LastHopSafety:
    """WECC limits: 80 Nm, 100 W, 3.0 rad/s (spec/wecc.md C10)."""
    return LastHopSafety(SafetyConfig(JointLimits.uniform(4, 80.0, 100.0, 3.0), command_timeout, quick_stop_delay))


@dataclass
class Loopback:
    bridge: CanBridge
    emulator: DriveNetworkEmulator
    runner: CycleRunner | None
    buses: list
    trace: BusTrace | None = None

    def close(self) -> None:
        if self.runner is not None:
            self.runner.stop()
        try:
            self.bridge.stop()
        finally:
            self.emulator.stop()
            if self.trace is not None:
                self.trace.close()
            for b in self.buses:
                b.shutdown()

    def safe_state_periods(self, fault: str, joint: int | None = None, after: float = -math.inf,
                           reference_time: float | None = None, timeout: float = 0.0) -> SafeStateMeasure | None:
        """Control periods from ``fault`` to the safe state, counted on the bus (bustrace.py: SYNC frames from
        the reference to the first all-zero command frames of every drive). Needs ``build_loopback(trace=True)``.

        fault: "emcy" | "statusword" (drive ``joint``), "silence" (drive ``joint``), "heartbeat" (drive ``joint``,
        reference its last heartbeat + the consumer timeout), "bus_error" (error frame), or "time" (watchdog,
        e-stop: ``reference_time``, a time.time() stamp as the virtual bus uses). Frames before ``after``
        (time.time()) are not references. None when the trace holds no reference or no safe state yet."""
        if self.trace is None:
            raise RuntimeError("safe_state_periods needs a bus trace: build_loopback(..., trace=True)")
        frames = self.trace.frames()
        br = self.bridge
        node_id = br.drives[joint].node_id if joint is not None else 0
        ref: int | float | None
        if fault == "emcy":
            ref = bustrace.emcy_reference(frames, node_id, after)
        elif fault == "statusword":
            k = next(i for i, t in enumerate(br.tpdos) if "statusword" in t.names)
            layout = br.tpdos[k]
            at = layout.index_of("statusword")
            offset = sum(e.bits // 8 for e in layout.entries[:at])
            ref = bustrace.statusword_fault_reference(frames, layout.cob_id(node_id), offset, after)
        elif fault == "silence":
            ref = bustrace.silence_reference(frames, [t.cob_id(node_id) for t in br.tpdos])
        elif fault == "heartbeat":
            ref = bustrace.heartbeat_loss_reference(frames, node_id, br.config.heartbeat_timeout)
        elif fault == "bus_error":
            ref = bustrace.error_frame_reference(frames, after)
        elif fault == "time":
            if reference_time is None:
                raise ValueError("fault 'time' needs reference_time")
            ref = float(reference_time)
        else:
            raise ValueError(f"unknown fault kind {fault!r}")
        if ref is None:
            return None
        return bustrace.periods_to_safe(frames, ref, [br.rpdo.cob_id(d.node_id) for d in br.drives],
                                        br.rpdo_torque)


def build_loopback(config: BridgeConfig | None = None, safety: LastHopSafety | None = None,
                   plant: Plant | None = None, start: bool = True, run: bool = True, channel: str | None = None,
                   log=lambda s: None, trace: bool = False, **callbacks) -> Loopback:
    """Emulator + bridge on a fresh virtual channel; ``start`` runs the start-up, ``run`` starts the cycle;
    ``trace`` records every frame on the channel (``Loopback.trace``, ``Loopback.safe_state_periods``).

    The emulated drives sit on a SynchronousVirtualBus: they answer each SYNC (and take each RPDO, SDO and NMT
    frame) in the bridge's own ``send`` call, so their answers are on the bus within the cycle, deterministically.
    The bridge reads its ordinary virtual connection from its receive thread, as it reads SocketCAN."""
    config = config or default_config()
    channel = channel or f"exo-{uuid.uuid4().hex[:8]}"
    bus_emu = SynchronousVirtualBus(channel)     # opens the channel: its answers reach the others after the frame
    bus_trace = can.Bus(interface="virtual", channel=channel) if trace else None
    bus_bridge = can.Bus(interface="virtual", channel=channel)
    drives = [(JOINT_NAMES.index(d.joint), d.node_id, d.units) for d in config.drives]
    emu = DriveNetworkEmulator(bus_emu, drives, config.drive_eds, plant or JointInertiaPlant(), rate=config.rate,
                               hub_node_id=config.hub_node_id, hub_eds=config.hub_eds).start()
    bridge = CanBridge(bus_bridge, config, safety or default_safety(), log=log, **callbacks)
    lb = Loopback(bridge, emu, None, [bus_bridge, bus_emu] + ([bus_trace] if bus_trace else []),
                  BusTrace(bus_trace) if bus_trace else None)
    try:
        if start:
            bridge.start()
            if run:
                lb.runner = CycleRunner(bridge.tick, config.rate).start()
    except BaseException:
        lb.close()
        raise
    return lb
