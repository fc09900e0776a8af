"""Bridge + emulated drive network in one process on a python-can virtual bus (tests, benchmark, demos).
No rclpy. The cross-process variant (bridge and emulator as separate processes over a TCP relay) is in relay.py.
"""

from __future__ import annotations

import os
import uuid
from dataclasses import dataclass, replace
from pathlib import Path

import can
from exo_common.joints import JOINT_NAMES
from exo_common.limits import JointLimits

from .bridge import BridgeConfig, CanBridge, CycleRunner, DriveConfig
from .emulator import DriveNetworkEmulator
from .plant import JointInertiaPlant, Plant
from .safety import LastHopSafety, SafetyConfig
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

    def close(self) -> None:
        if self.runner is not None:
            self.runner.stop()
        try:
            self.bridge.stop()
        finally:
            self.emulator.stop()
            for b in self.buses:
                b.shutdown()


def build_loopback(config: BridgeConfig | None = None, safety: LastHopSafety | None = None,
                   plant: Plant | None = None, start: bool = True, run: bool = True, channel: str | None = None,
                   log=lambda s: None, **callbacks) -> Loopback:
    """Emulator + bridge on a fresh virtual channel; ``start`` runs the start-up, ``run`` starts the cycle."""
    config = config or default_config()
    channel = channel or f"exo-{uuid.uuid4().hex[:8]}"
    bus_emu = can.Bus(interface="virtual", channel=channel)
    bus_bridge = can.Bus(interface="virtual", channel=channel)
    drives = [(JOINT_NAMES.index(d.joint), d.node_id, d.units) for d in config.drives]
    emu = DriveNetworkEmulator(bus_emu, drives, config.drive_eds, plant or JointInertiaPlant(), rate=config.rate,
                               hub_node_id=config.hub_node_id, hub_eds=config.hub_eds).start()
    bridge = CanBridge(bus_bridge, config, safety or default_safety(), log=log, **callbacks)
    lb = Loopback(bridge, emu, None, [bus_bridge, bus_emu])
    try:
        if start:
            bridge.start()
            if run:
                lb.runner = CycleRunner(bridge.tick, config.rate).start()
    except BaseException:
        lb.close()
        raise
    return lb
