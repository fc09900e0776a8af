"""The CANopen bridge core (no rclpy): start-up of the drive network, the SYNC cycle, the hot-path PDOs and the
fault supervision. The rclpy node around it only converts messages, declares parameters and times the loop.

canopen is used for what it does well (NMT, SDO configuration from the EDS, the object dictionary); the hot path
packs and parses PDOs directly on python-can frames with precompiled structs (see pdo.py).

Cycle (one ``tick()`` per control period):
  1. check that every drive answered the previous SYNC within its cycle (a missing answer counts as a miss at the
     end of that SYNC's cycle, i.e. at this tick; ``max_missed_cycles`` misses in a row -> node lost -> fault)
     and the heartbeats;
  2. drives whose command frame (RPDO) for this cycle was not yet sent get it now (latest command through the
     last-hop safety, or the safe state);
  3. SYNC. The drives apply the RPDO received before the SYNC (cyclic synchronous torque) and answer with their
     TPDOs, which the receive thread parses; when all have arrived the joint sample is handed to ``on_sample``.
A command arriving after the SYNC is limited and sent at once (that is the SYNC -> command-frame latency the
benchmark measures); at most ``max_rpdo_per_cycle`` frames per drive and cycle keep the bus budget.
A fault seen by the receive thread sends the safe state to all drives at once, without waiting for the tick.
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass, field
from typing import Callable

import can
import canopen
import numpy as np
from exo_common.joints import JOINT_INDEX, JOINT_NAMES

from . import cia402
from .budget import BusBudget, cycle_budget
from .cia402 import State
from .pdo import PDO_NOT_VALID, PdoConfigError, PdoLayout
from .safety import Decision, LastHopSafety
from .units import JointUnits

NMT_RESET_NODE = 0x81
NMT_ENTER_PRE_OPERATIONAL = 0x80
NMT_START = 0x01
NMT_OPERATIONAL = 5
SYNC_COB_ID = 0x080
EMCY_BASE = 0x080
HEARTBEAT_BASE = 0x700

# linux/can/error.h: error classes in the identifier, controller status in data[1]
CAN_ERR_CRTL = 0x004
CAN_ERR_BUSOFF = 0x040
CAN_ERR_RESTARTED = 0x100
CAN_ERR_CRTL_RX_WARNING = 0x04
CAN_ERR_CRTL_TX_WARNING = 0x08
CAN_ERR_CRTL_RX_PASSIVE = 0x10
CAN_ERR_CRTL_TX_PASSIVE = 0x20
CAN_ERR_CRTL_ACTIVE = 0x40

#: default hub scales: value in SI units per raw unit (config/eds/exo_sensor_hub.eds)
HUB_SCALES = {"pitch": 1e-4, "pitch_rate": 1e-3, "left_fx": 0.1, "left_fy": 0.1, "right_fx": 0.1, "right_fy": 0.1}


class StartupError(RuntimeError):
    """The drive network could not be brought up (the message says which node and which step)."""


@dataclass(frozen=True)
class DriveConfig:
    joint: str
    node_id: int
    units: JointUnits = JointUnits()


@dataclass(frozen=True)
class BridgeConfig:
    drives: tuple[DriveConfig, ...]
    drive_eds: str
    rate: float = 500.0                    # [Hz] SYNC / control rate
    bitrate: float = 1_000_000.0
    tpdos: tuple[tuple[str, ...], ...] = (("position", "statusword", "torque"), ("velocity", "link_torque"))
    rpdo: tuple[str, ...] = ("target_torque", "controlword")
    hub_node_id: int = 0                   # sensor hub (IMU, foot forces) node id; 0 = not on CAN
    hub_eds: str = ""
    hub_tpdos: tuple[tuple[str, ...], ...] = (("pitch", "pitch_rate"), ("left_fx", "left_fy", "right_fx", "right_fy"))
    hub_every: int = 1                     # hub TPDOs every n-th SYNC (transmission type n)
    hub_scales: dict = field(default_factory=lambda: dict(HUB_SCALES))
    heartbeat_period: float = 0.05         # [s] producer heartbeat time written to 0x1017
    heartbeat_timeout: float = 0.15        # [s] consumer: no heartbeat for this long -> fault
    max_missed_cycles: int = 2             # SYNCs in a row a node may leave unanswered (while other nodes answer
                                           # them) before it counts as lost
    max_stalled_cycles: int = 10           # SYNCs in a row no node answers at all (bus, power of all drives or the
                                           # bridge's own receive path stalled) before all drives count as lost
    response_wait: float = 0.5             # [periods] a tick waits at most this long for late answers (lets a
                                           # descheduled receive thread catch up before a node counts as silent)
    max_torque: float = 80.0               # [Nm] link side, written to 0x6072 (drive's own limit)
    quick_stop_option: int = 6             # 0x605A: stay in QUICK STOP ACTIVE at zero torque
    bus_load_ceiling: float = 0.8
    sdo_timeout: float = 0.3
    boot_timeout: float = 2.0
    fault_reset_timeout: float = 0.5       # [s] a drive must leave FAULT this long after a reset
    max_rpdo_per_cycle: int = 2
    max_send_failures: int = 3             # consecutive CAN transmit errors -> fault

    def __post_init__(self) -> None:
        if not self.drives:
            raise ValueError("no drives configured")
        ids = [d.node_id for d in self.drives] + ([self.hub_node_id] if self.hub_node_id else [])
        if len(set(ids)) != len(ids) or not all(1 <= i <= 127 for i in ids):
            raise ValueError(f"node ids must be distinct and in 1..127, got {ids}")
        joints = [d.joint for d in self.drives]
        if len(set(joints)) != len(joints) or any(j not in JOINT_INDEX for j in joints):
            raise ValueError(f"drive joints must be distinct names of {JOINT_NAMES}, got {joints}")
        if not (0 < self.rate <= 10_000):
            raise ValueError(f"cycle rate must be in (0, 10000] Hz, got {self.rate}")
        if self.heartbeat_timeout <= self.heartbeat_period:
            raise ValueError("heartbeat_timeout must exceed heartbeat_period")
        if self.max_missed_cycles < 1 or self.max_stalled_cycles < 1:
            raise ValueError("max_missed_cycles and max_stalled_cycles must be >= 1")
        if not 1 <= self.hub_every <= 240:
            raise ValueError("hub_every must be 1..240")


@dataclass(frozen=True, slots=True)
class JointReading:
    """Joint sample of one SYNC, joint order; NaN where the drive is faulted, lost or not configured."""

    t: float                 # [s] monotonic time of the SYNC it answers
    cycle: int
    q: np.ndarray            # [rad]
    qd: np.ndarray           # [rad/s]
    tau: np.ndarray          # [Nm] link-side strain gauge
    valid: np.ndarray        # bool per joint


@dataclass(frozen=True, slots=True)
class ImuReading:
    t: float
    pitch: float             # [rad], NaN when the hub is faulted
    pitch_rate: float        # [rad/s]


@dataclass(frozen=True, slots=True)
class FootReading:
    t: float
    left: np.ndarray         # [N] [x forward, y up]
    right: np.ndarray


@dataclass(frozen=True, slots=True)
class DriveReport:
    joint: str
    node_id: int
    statusword: int
    state: State
    nmt_state: int
    error_code: int
    fault: bool
    age: float


@dataclass(frozen=True, slots=True)
class BridgeStatus:
    t: float
    drives: tuple[DriveReport, ...]
    hub: DriveReport | None
    bus_load: float
    cycle_rate: float
    bus_errors: int
    bus_state: str
    decision: Decision
    cycles: int
    unanswered_syncs: int = 0      # SYNCs some armed drive had not answered by the check (late or missing)
    stalled_syncs: int = 0         # of these, SYNCs no drive had answered
    longest_stall: int = 0         # the longest run of stalled SYNCs in a row (compare max_stalled_cycles)
    max_heartbeat_gap: float = 0.0  # [s] longest gap between two heartbeats of a node, as read


class _Node:
    """Run-time state of one CANopen node (drive or sensor hub), filled from its frames."""

    def __init__(self, name: str, node_id: int, tpdos: list[PdoLayout], joint_index: int | None,
                 units: JointUnits | None) -> None:
        self.name = name
        self.node_id = node_id
        self.tpdos = tpdos
        self.joint_index = joint_index
        self.units = units
        self.full_mask = (1 << len(tpdos)) - 1
        self.got = 0
        self.missed = 0
        self.miss_counted = False     # the last check counted a miss (undone if the answer was on the bus in time)
        self.late = 0                 # TPDOs of the previous SYNC read after the check (stamped before this SYNC)
        self.partial = 0              # the TPDOs of the missed SYNC that had been read by the check
        self.raw: dict[str, int] = {}
        self.statusword = 0
        self.state = State.UNKNOWN
        self.nmt_state = 0
        self.error_code = 0
        self.emcy = False
        self.lost = False
        self.faulted = False          # this node's data must not be used (fault, EMCY, lost) until reset
        self.last_frame = -math.inf
        self.last_heartbeat = -math.inf
        self.heartbeat_stamp = 0.0    # bus timestamp of the last heartbeat (0: the bus gives none)
        self.booted = False
        self.reset_deadline = -math.inf
        self.armed = False            # PDO supervision starts at the node's first complete answer
        self.seen_operational = False  # NMT supervision starts at the node's first operational heartbeat
        self.cw = 0                   # last controlword sent
        self.rpdo_count = 0           # RPDOs sent in this cycle

    def report(self, now: float) -> DriveReport:
        return DriveReport(self.name, self.node_id, self.statusword, self.state, self.nmt_state, self.error_code,
                           self.faulted, now - self.last_frame)


class CanBridge:
    """CANopen master for the joint drives (CiA 402, cyclic synchronous torque) and an optional sensor hub."""

    def __init__(self, bus: can.BusABC, config: BridgeConfig, safety: LastHopSafety,
                 clock: Callable[[], float] = time.monotonic,
                 on_sample: Callable[[JointReading], None] | None = None,
                 on_imu: Callable[[ImuReading], None] | None = None,
                 on_feet: Callable[[FootReading], None] | None = None,
                 on_fault: Callable[[str], None] | None = None,
                 log: Callable[[str], None] = print) -> None:
        self.bus = bus
        self.config = config
        self.safety = safety
        self.clock = clock
        self.on_sample = on_sample
        self.on_imu = on_imu
        self.on_feet = on_feet
        self.on_fault = on_fault
        self.log = log
        self._lock = threading.RLock()
        self._tx_lock = threading.Lock()
        self.network = canopen.Network(bus)
        drive_od = canopen.import_od(config.drive_eds)
        self.tpdos = [PdoLayout.from_names("tpdo", i + 1, names, drive_od) for i, names in enumerate(config.tpdos)]
        self.rpdo = PdoLayout.from_names("rpdo", 1, config.rpdo, drive_od)
        for need in ("target_torque", "controlword"):
            if need not in self.rpdo.names:
                raise PdoConfigError(f"the RPDO must carry '{need}'")
        tnames = [n for t in self.tpdos for n in t.names]
        for need in ("statusword", "position", "velocity", "link_torque"):
            if need not in tnames:
                raise PdoConfigError(f"the drive TPDOs must carry '{need}'")
        self._rpdo_torque_at = self.rpdo.index_of("target_torque")
        self._rpdo_cw_at = self.rpdo.index_of("controlword")
        self.drives: list[_Node] = []
        self._remote: dict[int, canopen.RemoteNode] = {}
        for d in config.drives:
            self.drives.append(_Node(d.joint, d.node_id, self.tpdos, JOINT_INDEX[d.joint], d.units))
            self._remote[d.node_id] = self.network.add_node(d.node_id, canopen.import_od(config.drive_eds, d.node_id))
        self.hub: _Node | None = None
        self.hub_tpdos: list[PdoLayout] = []
        if config.hub_node_id:
            hub_od = canopen.import_od(config.hub_eds)
            self.hub_tpdos = [PdoLayout.from_names("tpdo", i + 1, names, hub_od, trans_type=config.hub_every)
                              for i, names in enumerate(config.hub_tpdos)]
            self.hub = _Node("sensor_hub", config.hub_node_id, self.hub_tpdos, None, None)
            self._remote[config.hub_node_id] = self.network.add_node(
                config.hub_node_id, canopen.import_od(config.hub_eds, config.hub_node_id))
        for node in self._remote.values():
            node.sdo.RESPONSE_TIMEOUT = config.sdo_timeout
        self.nodes: list[_Node] = self.drives + ([self.hub] if self.hub else [])
        # receive dispatch: cob-id -> (kind, node, tpdo number)
        self._rx: dict[int, tuple[str, _Node, int]] = {}
        for n in self.nodes:
            for k, layout in enumerate(n.tpdos):
                self._rx[layout.cob_id(n.node_id)] = ("tpdo", n, k)
            self._rx[EMCY_BASE + n.node_id] = ("emcy", n, 0)
            self._rx[HEARTBEAT_BASE + n.node_id] = ("hb", n, 0)
        self.budget: BusBudget = self._budget()
        self.started = False
        self.operational = False
        self.cycle = 0
        self.t_sync = -math.inf
        self.t_operational = math.inf
        self.bus_errors = 0
        self.stalled_cycles = 0        # SYNCs in a row that no node answered
        self.unanswered_syncs = 0      # statistics (status, diagnostics): checks that found an answer missing
        self.stalled_syncs = 0         # ... and that found no drive's answer at all
        self.longest_stall = 0         # ... the longest run of those in a row
        self._stall_run = 0
        self.max_heartbeat_gap = 0.0   # [s] longest time between two heartbeats of a node, as read (operational)
        self._t_sync_stamp = 0.0       # time.time() of the latest SYNC
        self._rx_stamp = 0.0           # bus timestamp of the newest frame the receive path has handled
        self.bus_state = "active"
        self._send_failures = 0
        self._sample_done = False
        self._q = np.full(len(JOINT_NAMES), np.nan)
        self._qd = np.full(len(JOINT_NAMES), np.nan)
        self._tau = np.full(len(JOINT_NAMES), np.nan)
        self._decision = safety.decide(np.zeros(len(JOINT_NAMES)), clock(), ready=False)
        self._boot_cv = threading.Condition(self._lock)
        self.sync_to_command: list[float] = []     # [s] SYNC -> first command frame of the cycle (benchmark)
        self._cmd_sent_cycle = -1
        self.record_latency = False
        self._listener = _HotPath(self)
        self.network.listeners.append(self._listener)

    # --- configuration figures -----------------------------------------------------------------------------
    def _budget(self) -> BusBudget:
        c = self.config
        hub = [(f"hub TPDO{i + 1}", t.size, c.hub_every) for i, t in enumerate(self.hub_tpdos)]
        return cycle_budget(c.bitrate, c.rate, len(self.drives), [t.size for t in self.tpdos], [self.rpdo.size],
                            hub, c.heartbeat_period, len(self.nodes))

    # --- start-up ------------------------------------------------------------------------------------------
    def start(self) -> BusBudget:
        """Budget check, NMT reset -> pre-operational -> SDO configuration -> operational. The CiA 402 enable
        sequence then runs in ``tick()`` from the reported statuswords. Raises BusLoadError / StartupError."""
        self.log(self.budget.report())
        self.budget.check(self.config.bus_load_ceiling)
        self.network.connect()              # re-uses the given bus; starts the notifier (receive thread)
        self.started = True
        with self._lock:
            for n in self.nodes:
                n.booted = False
        self.log("NMT reset of all nodes, waiting for their boot-up")
        self._send(can.Message(arbitration_id=0x000, data=bytes([NMT_RESET_NODE, 0]), is_extended_id=False))
        deadline = self.clock() + self.config.boot_timeout
        with self._boot_cv:
            while not all(n.booted for n in self.nodes):
                left = deadline - self.clock()
                if left <= 0:
                    missing = [f"{n.name} (node {n.node_id})" for n in self.nodes if not n.booted]
                    raise StartupError(f"no boot-up from {', '.join(missing)} within {self.config.boot_timeout} s "
                                       "after NMT reset: check power, wiring, node ids and bitrate")
                self._boot_cv.wait(left)
        self._send(can.Message(arbitration_id=0x000, data=bytes([NMT_ENTER_PRE_OPERATIONAL, 0]),
                               is_extended_id=False))
        for d in self.drives:
            self._configure_drive(d)
        if self.hub:
            self._configure_hub(self.hub)
        now = self.clock()
        with self._lock:
            for n in self.nodes:
                n.last_heartbeat = now       # the heartbeat consumer starts counting now
                if n.heartbeat_stamp > 0.0:
                    n.heartbeat_stamp = time.time()   # the same instant in the bus's timestamp domain
                n.last_frame = now
        self.log("NMT start (operational)")
        self._send(can.Message(arbitration_id=0x000, data=bytes([NMT_START, 0]), is_extended_id=False))
        self.t_operational = self.clock()
        self.operational = True
        return self.budget

    def _sdo_step(self, n: _Node, what: str, fn):
        try:
            return fn()
        except (canopen.SdoCommunicationError, canopen.SdoAbortedError) as exc:
            raise StartupError(f"{n.name} (node {n.node_id}): SDO {what} failed: {exc}") from exc

    def _configure_pdo(self, n: _Node, node: canopen.RemoteNode, layout: PdoLayout) -> None:
        comm, mapping = node.sdo[layout.comm_index], node.sdo[layout.map_index]
        cob = layout.cob_id(n.node_id)
        self._sdo_step(n, f"{layout.kind}{layout.number} disable", lambda: setattr(comm[1], "raw", cob | PDO_NOT_VALID))
        self._sdo_step(n, f"{layout.kind}{layout.number} transmission type",
                       lambda: setattr(comm[2], "raw", layout.trans_type))
        self._sdo_step(n, f"{layout.kind}{layout.number} clear mapping", lambda: setattr(mapping[0], "raw", 0))
        for k, e in enumerate(layout.entries):
            self._sdo_step(n, f"{layout.kind}{layout.number} map {e.name}",
                           lambda k=k, e=e: setattr(mapping[k + 1], "raw", e.map_value))
        self._sdo_step(n, f"{layout.kind}{layout.number} mapping count",
                       lambda: setattr(mapping[0], "raw", len(layout.entries)))
        self._sdo_step(n, f"{layout.kind}{layout.number} enable", lambda: setattr(comm[1], "raw", cob))

    def _disable_unused_pdos(self, n: _Node, node: canopen.RemoteNode, kind: str, used: int) -> None:
        base = 0x1800 if kind == "tpdo" else 0x1400
        for k in range(used, 4):
            if base + k in node.object_dictionary:
                comm = node.sdo[base + k]
                cob = self._sdo_step(n, f"{kind}{k + 1} read", lambda comm=comm: comm[1].raw)
                self._sdo_step(n, f"{kind}{k + 1} disable",
                               lambda comm=comm, cob=cob: setattr(comm[1], "raw", cob | PDO_NOT_VALID))

    def _configure_drive(self, d: _Node) -> None:
        node = self._remote[d.node_id]
        c = self.config
        self.log(f"configuring {d.name} (node {d.node_id}) by SDO")
        dev = self._sdo_step(d, "read device type 0x1000", lambda: node.sdo[0x1000].raw)
        if dev & 0xFFFF != 402:
            raise StartupError(f"{d.name} (node {d.node_id}): device type 0x{dev:08X} is not a CiA 402 drive")
        self._sdo_step(d, "heartbeat 0x1017", lambda: setattr(node.sdo[0x1017], "raw", round(c.heartbeat_period * 1e3)))
        self._sdo_step(d, "quick stop option 0x605A", lambda: setattr(node.sdo[0x605A], "raw", c.quick_stop_option))
        self._sdo_step(d, "mode of operation 0x6060 = 10 (CST)",
                       lambda: setattr(node.sdo[0x6060], "raw", cia402.MODE_CYCLIC_SYNC_TORQUE))
        mode = self._sdo_step(d, "read mode display 0x6061", lambda: node.sdo[0x6061].raw)
        if mode != cia402.MODE_CYCLIC_SYNC_TORQUE:
            raise StartupError(f"{d.name} (node {d.node_id}): mode display 0x6061 = {mode}, not cyclic synchronous "
                               "torque (10): the drive refused the mode")
        rated = self._sdo_step(d, "read rated torque 0x6076", lambda: node.sdo[0x6076].raw)
        if rated <= 0:
            raise StartupError(f"{d.name} (node {d.node_id}): rated torque 0x6076 = {rated} mNm")
        units = d.units
        if abs(rated / 1e3 - units.rated_torque) > 1e-9:
            self.log(f"  {d.name}: rated torque from the drive {rated} mNm "
                     f"(config said {units.rated_torque * 1e3:.0f})")
            d.units = JointUnits(units.counts_per_rev, units.gear_ratio, units.velocity_unit, rated / 1e3,
                                 units.gauge_scale, units.direction, units.offset)
        max_pm = min(65535, abs(round(c.max_torque / d.units.nm_per_permille)))
        self._sdo_step(d, "max torque 0x6072", lambda: setattr(node.sdo[0x6072], "raw", max_pm))
        for layout in self.tpdos:
            self._configure_pdo(d, node, layout)
        self._disable_unused_pdos(d, node, "tpdo", len(self.tpdos))
        self._configure_pdo(d, node, self.rpdo)
        self._disable_unused_pdos(d, node, "rpdo", 1)
        self.log(f"  {d.name}: CST mode, max torque {max_pm} per mille ({c.max_torque:.0f} Nm link), "
                 f"heartbeat {c.heartbeat_period * 1e3:.0f} ms, TPDOs "
                 + ", ".join(f"{t.size} B {t.names}" for t in self.tpdos)
                 + f", RPDO {self.rpdo.size} B {self.rpdo.names}")

    def _configure_hub(self, h: _Node) -> None:
        node = self._remote[h.node_id]
        self.log(f"configuring the sensor hub (node {h.node_id}) by SDO")
        self._sdo_step(h, "heartbeat 0x1017",
                       lambda: setattr(node.sdo[0x1017], "raw", round(self.config.heartbeat_period * 1e3)))
        for layout in self.hub_tpdos:
            self._configure_pdo(h, node, layout)
        self._disable_unused_pdos(h, node, "tpdo", len(self.hub_tpdos))

    def wait_enabled(self, timeout: float) -> bool:
        """Wait (ticks must be running) until every drive reports OPERATION ENABLED."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.all_enabled():
                return True
            time.sleep(0.005)
        return False

    def all_enabled(self) -> bool:
        with self._lock:
            return all(d.state == State.OPERATION_ENABLED and not d.faulted for d in self.drives)

    # --- the cycle -----------------------------------------------------------------------------------------
    def tick(self) -> None:
        """One control period: supervision of the last cycle, pending command frames, then SYNC."""
        if not self.operational:
            return
        sample = None
        with self._lock:
            now = self.clock()
            if self.cycle > 0:
                if not self._answered():
                    deadline = now + self.config.response_wait / self.config.rate
                    while not self._answered() and self.clock() < deadline:
                        self._boot_cv.wait(max(1e-4, deadline - self.clock()))
                    now = self.clock()
                self._check_responses(now)
                # a drive that faults now no longer holds the sample back: publish the others, NaN for it.
                # A set still incomplete because healthy drives answer late is not published (no sample for
                # that cycle, so nothing late is ever published as NaN or as valid).
                if not self._sample_done and self.on_sample is not None and any(d.got for d in self.drives) \
                        and all(d.got == d.full_mask or d.faulted for d in self.drives):
                    sample = self._make_sample()
                    self._sample_done = True
            self._decide(now)
            for d in self.drives:
                if d.rpdo_count == 0:
                    self._send_rpdo(d)
            self.cycle += 1
            for d in self.drives:
                d.got = 0
                d.late = 0
                d.rpdo_count = 0
            self._sample_done = False
            self.t_sync = self.clock()
            self._t_sync_stamp = time.time()     # the bus's timestamp domain (virtual: time.time(); SocketCAN: rx)
            self._send(can.Message(arbitration_id=SYNC_COB_ID, data=b"", is_extended_id=False))
        if sample is not None and self.on_sample is not None:
            self.on_sample(sample)

    def _answered(self) -> bool:
        """True when the tick need not wait any longer for answers to the last SYNC.

        The wait (``response_wait``) is a tolerance for a receive thread that was descheduled, not for a drive
        that is silent: it ends as soon as every drive that answered the SYNC before has answered this one. A
        drive that already left the previous SYNC unanswered does not extend it once another drive's complete
        answer shows that the receive thread has handled this cycle's burst; so a silent drive costs one wait (at
        its first miss, which shifts only that SYNC: the schedule is absolute) and the next SYNC's check counts
        its second miss on time. If no drive has answered at all (the whole process or bus stalled), it waits.
        """
        pending = [d for d in self.drives if d.armed and not d.lost and d.got != d.full_mask]
        if not pending:
            return True
        if any(d.missed == 0 or d.got for d in pending):    # late after a good cycle, or an answer half-read
            return False
        return any(d.got == d.full_mask for d in self.drives if d.armed and not d.lost)

    def _check_responses(self, now: float) -> None:
        """Supervision at the end of the last SYNC's cycle. A node's missing answer counts as a miss when the
        cycle was observed, i.e. another drive's complete answer to that SYNC arrived (the bus and the receive
        path worked): ``max_missed_cycles`` misses in a row -> lost. A cycle that no drive answered says nothing
        about a drive that answered the cycle before (the whole process or bus stalled; on the exoskeleton a dead
        bus also shows as missing ACKs -> error-passive): ``max_stalled_cycles`` of them in a row -> every drive
        lost. (An unobserved cycle neither counts nor clears a drive's misses: on the exoskeleton it means the
        bridge itself was descheduled, and a bridge that is not running sends no SYNC and no safe command either.)"""
        c = self.config
        # evidence from the drives only: they all answer every SYNC (the hub's set may be from an older SYNC)
        observed = any(d.armed and not d.lost and d.got == d.full_mask for d in self.drives)
        waiting = [d for d in self.drives if d.armed and not d.lost]
        self.stalled_cycles = 0 if observed or not waiting else self.stalled_cycles + 1
        armed = [d for d in self.drives if d.armed]      # statistics over every armed drive, lost or not
        if any(d.got != d.full_mask for d in armed):
            self.unanswered_syncs += 1
        if armed and not any(d.got == d.full_mask for d in armed):
            self.stalled_syncs += 1
            self._stall_run += 1
            self.longest_stall = max(self.longest_stall, self._stall_run)
        else:
            self._stall_run = 0
        if self.stalled_cycles >= max(c.max_stalled_cycles, c.max_missed_cycles):   # never below the tolerance
            for d in waiting:
                d.lost = True
                d.faulted = True
            self._trip(f"no PDO answer from any node to {self.stalled_cycles} SYNC(s): "
                       + ", ".join(f"{d.name} (node {d.node_id})" for d in waiting) + " lost", None)
        for n in self.nodes:
            allowed = c.max_missed_cycles * (c.hub_every if n is self.hub else 1)
            if not n.armed:
                if n.got == n.full_mask:
                    n.armed = True
                elif now - self.t_operational > c.boot_timeout and not n.lost:
                    n.lost = True
                    self._trip(f"{n.name} (node {n.node_id}) sent no PDOs within {c.boot_timeout} s of NMT start", n)
            if not n.armed:
                pass
            elif n.got == n.full_mask:
                n.missed = 0
                n.miss_counted = False
                n.partial = 0
                if n is self.hub:
                    n.got = 0          # the hub answers every hub_every-th SYNC: count its sets, not cycles
            elif not observed:
                n.miss_counted = False     # an unobserved cycle counts in stalled_cycles, not against the node
                n.partial = 0
            else:
                n.missed += 1
                n.miss_counted = True
                n.partial = n.got
                if n.missed >= allowed and not n.lost:
                    n.lost = True
                    self._trip(f"{n.name} (node {n.node_id}) lost: no PDO answer to {n.missed} SYNC(s)", n)
            if self._heartbeat_lost(n, now) and not n.lost:
                self._heartbeat_trip(n, now)
            if (n.state in cia402.FAULT_STATES and n is not self.hub and not n.faulted
                    and now > n.reset_deadline):
                self._trip(f"{n.name} (node {n.node_id}) still in FAULT after the fault reset "
                           f"(error code 0x{n.error_code:04X})", n)

    def _heartbeat_lost(self, n: _Node, now: float) -> bool:
        """Heartbeat consumer: no heartbeat from ``n`` for ``heartbeat_timeout``. On a bus with frame timestamps
        (SocketCAN, the virtual bus) this is counted in bus time: a frame put on the bus more than the timeout
        after ``n``'s last heartbeat has been handled (frames are read in bus order, so ``n``'s heartbeats up to
        then have been read too). A bridge process that was descheduled for longer than the timeout then does not
        take the heartbeats still waiting in its receive queue for lost ones. The receive path checks this at
        every frame; if nothing newer arrives at all, every PDO has stopped too and ``max_stalled_cycles`` trips.
        Buses without timestamps (the TCP relay) fall back to the bridge's clock."""
        timeout = self.config.heartbeat_timeout
        if n.heartbeat_stamp > 0.0:
            return self._rx_stamp - n.heartbeat_stamp > timeout
        return now - n.last_heartbeat > timeout

    def _heartbeat_trip(self, n: _Node, now: float) -> None:
        n.lost = True
        if n.heartbeat_stamp > 0.0:
            age = f"{self._rx_stamp - n.heartbeat_stamp:.3f} s of bus time"
        else:
            age = f"{now - n.last_heartbeat:.3f} s"
        self._trip(f"{n.name} (node {n.node_id}) lost: no heartbeat for {age} "
                   f"(timeout {self.config.heartbeat_timeout:.3f} s)", n)

    def _decide(self, now: float) -> Decision:
        ready = all(d.state == State.OPERATION_ENABLED and not d.faulted for d in self.drives)
        before = len(self.safety.latched)
        self._decision = self.safety.decide(np.where(np.isfinite(self._qd), self._qd, 0.0), now, ready)
        for reason in self.safety.latched[before:]:     # latched by the decision itself (command watchdog)
            self.log(f"[fault] {reason}")
            if self.on_fault is not None:
                self.on_fault(reason)
        return self._decision

    def rpdo_torque(self, data: bytes) -> int:
        """Target torque [per mille] carried by a command frame (RPDO) of this bridge's map."""
        return self.rpdo.unpack(bytes(data))[self._rpdo_torque_at]

    def _send_rpdo(self, d: _Node) -> None:
        dec = self._decision
        if dec.enable and not self.safety.safe:
            cw = cia402.enable_step(d.state, fault_reset=math.isfinite(d.reset_deadline) and
                                    self.clock() <= d.reset_deadline, previous_cw=d.cw)
            tau = float(dec.torque[d.joint_index]) if d.state == State.OPERATION_ENABLED else 0.0
        else:
            cw = cia402.safe_step(d.state)
            tau = 0.0
        values = [0] * len(self.rpdo.entries)
        values[self._rpdo_torque_at] = d.units.permille(tau)
        values[self._rpdo_cw_at] = cw
        d.cw = cw
        d.rpdo_count += 1
        self._send(can.Message(arbitration_id=self.rpdo.cob_id(d.node_id), data=self.rpdo.pack(*values),
                               is_extended_id=False))

    def _send(self, msg: can.Message) -> None:
        failed = None
        with self._tx_lock:
            try:
                self.bus.send(msg)
                self._send_failures = 0
            except can.CanError as exc:
                self.bus_errors += 1
                self._send_failures += 1
                if self._send_failures >= self.config.max_send_failures:
                    self._send_failures = 0
                    failed = exc
        if failed is not None:              # outside the transmit lock: lock order is always _lock -> _tx_lock
            with self._lock:
                self._trip(f"CAN transmit failing ({failed})", None, send=False)

    def _trip(self, reason: str, node: _Node | None, send: bool = True) -> None:
        """A fault: latch it, mark the node's data invalid, send the safe state to every drive now."""
        if node is not None:
            node.faulted = True
        new = self.safety.latch(reason)
        if new:
            self.log(f"[fault] {reason}")
            if self.on_fault is not None:
                self.on_fault(reason)
        if send and self.operational:
            self._decide(self.clock())
            for d in self.drives:
                self._send_rpdo(d)

    # --- commands and operator inputs -----------------------------------------------------------------------
    def command(self, names, torques) -> list[str]:
        """A (partial) joint torque command [Nm link side]; sent at once for the named drives (limited)."""
        with self._lock:
            now = self.clock()
            problems = self.safety.command(names, torques, now)
            if not self.operational or self.cycle == 0:
                return problems
            self._decide(now)
            named = {n for n in names if isinstance(n, str)}
            first = True
            for d in self.drives:
                if d.name in named and d.rpdo_count < self.config.max_rpdo_per_cycle:
                    if first and self.record_latency and self._cmd_sent_cycle != self.cycle:
                        self.sync_to_command.append(self.clock() - self.t_sync)
                        self._cmd_sent_cycle = self.cycle
                    first = False
                    self._send_rpdo(d)
            return problems

    def estop(self, active: bool) -> None:
        with self._lock:
            was = self.safety.estop_latched
            self.safety.estop(active)
            if active and not was:
                self.log("[estop] e-stop latched: all drives to the safe state")
                if self.operational:
                    self._decide(self.clock())
                    for d in self.drives:
                        self._send_rpdo(d)

    def reset(self) -> tuple[bool, str]:
        """Explicit fault reset: refused while a node is silent, the bus is error-passive/off, or the e-stop
        input is active. Faulted drives then get a fault reset; the enable sequence follows their statusword."""
        with self._lock:
            now = self.clock()
            silent = [f"{n.name} (node {n.node_id})" for n in self.nodes
                      if now - n.last_frame > self.config.heartbeat_timeout]
            if silent:
                return False, "reset refused: no frames from " + ", ".join(silent)
            if self.bus_state in ("passive", "bus_off"):
                return False, f"reset refused: CAN bus is {self.bus_state}"
            ok, msg = self.safety.reset()
            if not ok:
                return False, msg
            self.stalled_cycles = 0
            for n in self.nodes:
                n.faulted = n.lost = n.emcy = False
                n.missed = 0
                n.error_code = 0
                if n.state in cia402.FAULT_STATES:
                    n.reset_deadline = now + self.config.fault_reset_timeout
            self.log(f"[reset] {msg}")
            return True, msg

    # --- receive path (notifier thread) --------------------------------------------------------------------
    def _on_frame(self, msg: can.Message) -> None:
        if msg.is_error_frame:
            self._on_error_frame(msg)
            return
        entry = self._rx.get(msg.arbitration_id)
        if entry is None:
            return
        kind, n, k = entry
        now = self.clock()
        sample = imu = feet = None
        with self._lock:
            n.last_frame = now
            if msg.timestamp > self._rx_stamp:
                self._rx_stamp = msg.timestamp
            if kind == "tpdo":
                layout = n.tpdos[k]
                try:
                    values = layout.unpack(msg.data)
                except PdoConfigError as exc:
                    self._trip(f"{n.name} (node {n.node_id}): bad TPDO{k + 1}: {exc}", n)
                    return
                raw = n.raw
                for name, v in zip(layout.names, values):
                    raw[name] = v
                late = n is not self.hub and 0.0 < msg.timestamp < self._t_sync_stamp
                if late:
                    # on the bus before the latest SYNC: an answer to the previous SYNC that this thread read
                    # after the check (receive lag, not a bus miss): it undoes that miss, it does not answer
                    # the latest SYNC. (Buses without timestamps, e.g. the TCP relay, give 0: not used.)
                    # (with the part of that answer the check had already read: the TPDOs of one answer may
                    # straddle the check)
                    n.late |= 1 << k
                    if (n.late | n.partial) == n.full_mask and n.miss_counted and not n.lost:
                        n.missed -= 1
                        n.miss_counted = False
                        n.partial = 0
                else:
                    n.got |= 1 << k
                    if n.got == n.full_mask:
                        self._boot_cv.notify_all()
                if n is self.hub:
                    imu, feet = self._hub_readings(layout, now)
                else:
                    if "statusword" in layout.names:
                        self._on_statusword(n, raw["statusword"], now)
                    if not late and self.on_sample is not None and not self._sample_done and all(
                            d.got == d.full_mask or d.faulted for d in self.drives):
                        sample = self._make_sample()
                        self._sample_done = True
            elif kind == "emcy":
                code = int.from_bytes(bytes(msg.data[0:2]), "little") if len(msg.data) >= 2 else 0
                reg = msg.data[2] if len(msg.data) >= 3 else 0
                if code != 0:
                    n.error_code = code
                    n.emcy = True
                    self._trip(f"EMCY from {n.name} (node {n.node_id}): error code 0x{code:04X}, "
                               f"error register 0x{reg:02X}", n)
            elif kind == "hb" and len(msg.data) >= 1:
                state = msg.data[0] & 0x7F
                n.nmt_state = state
                if self.operational and math.isfinite(n.last_heartbeat):
                    self.max_heartbeat_gap = max(self.max_heartbeat_gap, now - n.last_heartbeat)
                n.last_heartbeat = now
                n.heartbeat_stamp = msg.timestamp
                if state == 0:
                    n.booted = True
                    self._boot_cv.notify_all()
                    if self.operational:
                        self._trip(f"{n.name} (node {n.node_id}) rebooted (boot-up message while operational)", n)
                elif state == NMT_OPERATIONAL and self.operational:
                    n.seen_operational = True
                elif self.operational and n.seen_operational and not n.faulted:
                    self._trip(f"{n.name} (node {n.node_id}) left NMT operational (state {state})", n)
            if self.operational and msg.timestamp > 0.0:
                # the heartbeat consumer in bus time, as soon as a frame shows that a deadline has passed
                for m in self.nodes:
                    if not m.lost and m.heartbeat_stamp > 0.0 and \
                            msg.timestamp - m.heartbeat_stamp > self.config.heartbeat_timeout:
                        self._heartbeat_trip(m, now)
        if sample is not None:
            self.on_sample(sample)
        if imu is not None and self.on_imu is not None:
            self.on_imu(imu)
        if feet is not None and self.on_feet is not None:
            self.on_feet(feet)

    def _on_statusword(self, d: _Node, sw: int, now: float) -> None:
        d.statusword = sw
        d.state = cia402.decode(sw)
        if d.state in cia402.FAULT_STATES:
            if now <= d.reset_deadline:        # a fault reset is in progress: give it its time
                return
            if not d.faulted:
                self._trip(f"{d.name} (node {d.node_id}) reports FAULT (statusword 0x{sw:04X}, "
                           f"error code 0x{d.error_code:04X})", d)
        elif math.isfinite(d.reset_deadline):
            d.reset_deadline = -math.inf       # the drive left FAULT: reset done

    def _make_sample(self) -> JointReading:
        n = len(JOINT_NAMES)
        valid = np.zeros(n, dtype=bool)
        q, qd, tau = np.full(n, np.nan), np.full(n, np.nan), np.full(n, np.nan)
        for d in self.drives:
            i = d.joint_index
            if d.faulted or d.got != d.full_mask or d.state in cia402.FAULT_STATES:
                continue
            r, u = d.raw, d.units
            q[i], qd[i], tau[i] = u.position(r["position"]), u.velocity(r["velocity"]), u.gauge(r["link_torque"])
            valid[i] = True
        self._q, self._qd, self._tau = q, qd, tau
        return JointReading(self.t_sync, self.cycle, q, qd, tau, valid)

    def _hub_readings(self, layout: PdoLayout, now: float):
        h = self.hub
        s = self.config.hub_scales
        bad = h.faulted
        names = layout.names
        imu = feet = None
        if "pitch" in names or "pitch_rate" in names:
            p = math.nan if bad else h.raw.get("pitch", 0) * s.get("pitch", 1.0)
            r = math.nan if bad else h.raw.get("pitch_rate", 0) * s.get("pitch_rate", 1.0)
            imu = ImuReading(now, p, r)
        if any(k in names for k in ("left_fx", "left_fy", "right_fx", "right_fy")):
            def f(k):
                return math.nan if bad else h.raw.get(k, 0) * s.get(k, 1.0)
            feet = FootReading(now, np.array([f("left_fx"), f("left_fy")]), np.array([f("right_fx"), f("right_fy")]))
        return imu, feet

    def _on_error_frame(self, msg: can.Message) -> None:
        cls = msg.arbitration_id
        ctrl = msg.data[1] if len(msg.data) > 1 else 0
        with self._lock:
            self.bus_errors += 1
            if cls & CAN_ERR_BUSOFF:
                self.bus_state = "bus_off"
                self._trip("CAN bus-off: the controller stopped transmitting", None)
            elif cls & CAN_ERR_CRTL and ctrl & (CAN_ERR_CRTL_RX_PASSIVE | CAN_ERR_CRTL_TX_PASSIVE):
                self.bus_state = "passive"
                self._trip(f"CAN controller error-passive (status 0x{ctrl:02X})", None)
            elif cls & CAN_ERR_CRTL and ctrl & (CAN_ERR_CRTL_RX_WARNING | CAN_ERR_CRTL_TX_WARNING):
                if self.bus_state == "active":
                    self.bus_state = "warning"
            elif (cls & CAN_ERR_CRTL and ctrl & CAN_ERR_CRTL_ACTIVE) or cls & CAN_ERR_RESTARTED:
                self.bus_state = "active"

    # --- status and shutdown -------------------------------------------------------------------------------
    def status(self) -> BridgeStatus:
        with self._lock:
            now = self.clock()
            return BridgeStatus(now, tuple(d.report(now) for d in self.drives),
                                self.hub.report(now) if self.hub else None, self.budget.load, self.config.rate,
                                self.bus_errors, self.bus_state, self._decision, self.cycle,
                                self.unanswered_syncs, self.stalled_syncs, self.longest_stall,
                                self.max_heartbeat_gap)

    def stop(self) -> None:
        """Bring the drives down: zero torque + quick stop, disable voltage, NMT pre-operational; stop the
        receive thread (the bus belongs to the caller)."""
        if self.operational:
            with self._lock:
                for cw in (None, cia402.CW_DISABLE_VOLTAGE):
                    for d in self.drives:
                        values = [0] * len(self.rpdo.entries)
                        values[self._rpdo_cw_at] = cia402.safe_step(d.state) if cw is None else cw
                        self._send(can.Message(arbitration_id=self.rpdo.cob_id(d.node_id),
                                               data=self.rpdo.pack(*values), is_extended_id=False))
                    self._send(can.Message(arbitration_id=SYNC_COB_ID, data=b"", is_extended_id=False))
                    time.sleep(2.0 / self.config.rate)
                self._send(can.Message(arbitration_id=0x000, data=bytes([NMT_ENTER_PRE_OPERATIONAL, 0]),
                                       is_extended_id=False))
            self.operational = False
        if self.network.notifier is not None:
            self.network.notifier.stop(1.0)
            self.network.notifier = None
        self.started = False


class CycleRunner:
    """Calls ``tick()`` at a fixed rate from a thread (tests, benchmark, headless use; the node uses a ROS timer).
    Absolute schedule; a late tick is not followed by a burst: missed slots are skipped and counted."""

    def __init__(self, tick: Callable[[], None], rate: float) -> None:
        self.tick, self.period = tick, 1.0 / rate
        self.skipped = 0
        self.ticks = 0
        self.late: list[float] = []        # [s] lateness of each tick against its slot
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="can-cycle", daemon=True)

    def start(self) -> "CycleRunner":
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)

    def _run(self) -> None:
        nxt = time.monotonic()
        while not self._stop.is_set():
            now = time.monotonic()
            if now < nxt:
                time.sleep(nxt - now)
                now = time.monotonic()
            self.late.append(now - nxt)
            self.tick()
            self.ticks += 1
            nxt += self.period
            behind = time.monotonic() - nxt
            if behind > self.period:
                k = int(behind / self.period)
                self.skipped += k
                nxt += k * self.period


class _HotPath(can.Listener):
    def __init__(self, bridge: CanBridge) -> None:
        self.bridge = bridge

    def on_message_received(self, msg: can.Message) -> None:
        self.bridge._on_frame(msg)

    def on_error(self, exc: Exception) -> None:
        b = self.bridge
        with b._lock:
            b.bus_errors += 1
            b._trip(f"CAN receive failed: {exc}", None)
