"""Emulated drive network (no rclpy): CiA 402 drives and the sensor hub as canopen LocalNodes on a python-can
bus, so the bridge closes the loop over real CANopen frames.

canopen's LocalNode gives the SDO server, the NMT slave and the heartbeat producer; the glue a drive needs is
here (ENV.md "CAN"): NMT reset with boot-up, the CiA 402 state machine (cia402.DriveStateMachine), RPDO
handling and TPDO-on-SYNC from the PDO mapping the master configured by SDO (0x14xx/0x16xx/0x18xx/0x1Axx),
EMCY, and fault injection for the tests (drive fault with/without EMCY, silence, heartbeat loss, bus errors).
Joint motion comes from a Plant (plant.py) stepped once per SYNC with the torques the drives apply.

On a ``SynchronousVirtualBus`` (syncbus.py, what build_loopback and the drive_emulator node use) every frame is
handled in the sender's call: a SYNC is answered with the TPDOs before the SYNC producer's ``send`` returns, as real
drives answer within the cycle, whatever the scheduler and the GIL do. On any other python-can bus the frames are
read by canopen's Notifier thread as usual. Heartbeats: canopen's NMT slave starts and stops them (boot-up,
0x1017 writes, state changes), but the periodic sending is the emulator's (HeartbeatProducer): due heartbeats go
out in the SYNC handler right after the TPDOs, so while SYNCs flow their spacing on the bus is the period within
one SYNC period whatever the scheduler does; one thread sends them when no SYNC comes (pre-operational).
"""

from __future__ import annotations

import struct
import threading
import time
from collections import deque
from dataclasses import dataclass

import can
import canopen
import numpy as np
from canopen.objectdictionary import ODVariable

from . import cia402
from .bridge import (
    CAN_ERR_BUSOFF,
    CAN_ERR_CRTL,
    CAN_ERR_CRTL_ACTIVE,
    CAN_ERR_CRTL_RX_PASSIVE,
    CAN_ERR_CRTL_RX_WARNING,
    HUB_SCALES,
    SYNC_COB_ID,
)
from .pdo import PDO_NOT_VALID, STRUCT_CODE
from .plant import Plant
from .syncbus import SynchronousVirtualBus
from .units import JointUnits


@dataclass(frozen=True, slots=True)
class SyncRecord:
    """What the emulated drives did at one SYNC (for tests and the benchmark)."""

    t: float                    # monotonic time the SYNC was handled
    applied: np.ndarray         # [Nm] link-side torque applied per joint (0 unless OPERATION ENABLED)
    states: tuple               # CiA 402 state per drive
    target_pm: tuple            # target torque 0x6071 per drive as received


class _PdoTable:
    def __init__(self, cob_id: int, trans_type: int, fmt: struct.Struct, keys: list[tuple[int, int]]) -> None:
        self.cob_id, self.trans_type, self.fmt, self.keys = cob_id, trans_type, fmt, keys


class _EmulatedNode:
    """A LocalNode with NMT reset/boot-up and PDO tables read from its own object dictionary."""

    def __init__(self, node_id: int, eds: str) -> None:
        self.node_id = node_id
        self.node = canopen.LocalNode(node_id, canopen.import_od(eds, node_id))
        self.node.add_read_callback(self._on_read)
        self.node.add_write_callback(self._on_write)
        self.values: dict[tuple[int, int], int] = {}
        self.tpdos: list[_PdoTable] = []
        self.rpdos: dict[int, _PdoTable] = {}
        self.silent = False             # sends nothing at all (power or cable lost)
        self.heartbeat_muted = False
        self.sync_count = 0

    @property
    def operational(self) -> bool:
        return self.node.nmt.state == "OPERATIONAL"

    def _on_read(self, index, subindex, od):
        return self.values.get((index, subindex))

    def _on_write(self, index, subindex, od, data):
        return None

    def nmt_command(self, cmd: int) -> None:
        if cmd in (0x81, 0x82):
            if cmd == 0x81:
                self.node.data_store.clear()
            else:
                for idx in [i for i in self.node.data_store if 0x1000 <= i < 0x2000]:
                    del self.node.data_store[idx]
            self.reset_application()
            self.node.nmt.stop_heartbeat()
            self.tpdos, self.rpdos = [], {}
            if not self.silent:
                self.node.nmt.send_command(0x81)      # INITIALISING + boot-up frame
                self.node.nmt.send_command(0x80)      # PRE-OPERATIONAL, heartbeat from 0x1017
        elif cmd == 0x01:
            self.build_pdos()
            self.sync_count = 0

    def reset_application(self) -> None:
        pass

    def _var(self, index: int, sub: int) -> ODVariable:
        obj = self.node.object_dictionary[index]
        return obj if isinstance(obj, ODVariable) else obj[sub]

    def build_pdos(self) -> None:
        sdo = self.node.sdo
        od = self.node.object_dictionary
        self.tpdos, self.rpdos = [], {}
        for comm_base, map_base, is_tx in ((0x1800, 0x1A00, True), (0x1400, 0x1600, False)):
            for k in range(4):
                if comm_base + k not in od:
                    continue
                cob = sdo[comm_base + k][1].raw
                if cob & PDO_NOT_VALID:
                    continue
                trans = sdo[comm_base + k][2].raw
                n = sdo[map_base + k][0].raw
                keys, codes = [], ""
                for i in range(1, n + 1):
                    m = sdo[map_base + k][i].raw
                    index, sub = m >> 16, (m >> 8) & 0xFF
                    keys.append((index, sub))
                    codes += STRUCT_CODE[self._var(index, sub).data_type]
                table = _PdoTable(cob & 0x7FF, trans, struct.Struct("<" + codes), keys)
                if is_tx:
                    self.tpdos.append(table)
                else:
                    self.rpdos[table.cob_id] = table

    def tpdo_frames(self) -> list[can.Message]:
        """The TPDOs due at this SYNC (transmission type n: every n-th SYNC)."""
        self.sync_count += 1
        out = []
        for t in self.tpdos:
            if 1 <= t.trans_type <= 240 and self.sync_count % t.trans_type == 0:
                vals = [self.value(k) for k in t.keys]
                out.append(can.Message(arbitration_id=t.cob_id, data=t.fmt.pack(*vals), is_extended_id=False))
        return out

    def value(self, key: tuple[int, int]) -> int:
        v = self.values.get(key)
        if v is None:
            v = self._var(*key).decode_raw(self.node.get_data(*key))
        return int(v)


class EmulatedDrive(_EmulatedNode):
    """A CiA 402 drive in cyclic synchronous torque mode (the parts of a Copley Accelnet the bridge uses)."""

    def __init__(self, joint_index: int, node_id: int, eds: str, units: JointUnits) -> None:
        super().__init__(node_id, eds)
        self.joint_index = joint_index
        self.units = units
        self.sm = cia402.DriveStateMachine()
        self.target_pm = 0
        self.fault_code = 0
        self.reset_application()

    def reset_application(self) -> None:
        self.sm.reset()
        self.target_pm = 0
        self.fault_code = 0
        self.values = {(0x6064, 0): 0, (0x606C, 0): 0, (0x6077, 0): 0, (0x2100, 0): 0, (0x603F, 0): 0,
                       (0x1001, 0): 0}

    def _on_read(self, index, subindex, od):
        if index == 0x6041:
            return self.sm.statusword
        return self.values.get((index, subindex))

    def _on_write(self, index, subindex, od, data):
        if index == 0x6040:
            self.sm.controlword(int.from_bytes(data, "little"))
        elif index == 0x6060:
            self.node.data_store.setdefault(0x6061, {})[0] = bytes(data)   # mode display follows the mode

    @property
    def mode(self) -> int:
        return self.value((0x6061, 0))

    def applied_torque(self) -> float:
        """Link-side torque the drive applies now: the target, within 0x6072, only when OPERATION ENABLED in
        cyclic synchronous torque mode."""
        if not (self.operational and self.sm.torque_enabled and self.mode == cia402.MODE_CYCLIC_SYNC_TORQUE):
            return 0.0
        max_pm = self.value((0x6072, 0))
        pm = max(-max_pm, min(max_pm, self.target_pm))
        return self.units.torque(pm)

    def update(self, q: float, qd: float, applied: float, gauge: float) -> None:
        u = self.units
        self.values[(0x6064, 0)] = u.counts(q)
        self.values[(0x606C, 0)] = u.velocity_units(qd)
        self.values[(0x6077, 0)] = u.permille(applied) if applied else 0
        self.values[(0x2100, 0)] = u.gauge_raw(gauge)
        self.values[(0x6041, 0)] = self.sm.statusword

    def on_rpdo(self, table: _PdoTable, data: bytes) -> None:
        for key, v in zip(table.keys, table.fmt.unpack(data)):
            if key == (0x6040, 0):
                self.sm.controlword(v)
            elif key == (0x6071, 0):
                self.target_pm = v
            else:
                self.values[key] = v


class EmulatedHub(_EmulatedNode):
    """The sensor hub: backpack IMU (pitch, pitch rate) and the two foot force sensors."""

    def __init__(self, node_id: int, eds: str, scales: dict | None = None) -> None:
        super().__init__(node_id, eds)
        self.scales = dict(HUB_SCALES if scales is None else scales)

    def update(self, pitch: float, pitch_rate: float, left: np.ndarray, right: np.ndarray) -> None:
        s = self.scales

        def raw(x, k):
            return int(max(-32768, min(32767, round(x / s[k])))) if np.isfinite(x) else 0
        self.values[(0x2200, 0)] = raw(pitch, "pitch")
        self.values[(0x2201, 0)] = raw(pitch_rate, "pitch_rate")
        self.values[(0x2210, 0)] = raw(left[0], "left_fx")
        self.values[(0x2211, 0)] = raw(left[1], "left_fy")
        self.values[(0x2212, 0)] = raw(right[0], "right_fx")
        self.values[(0x2213, 0)] = raw(right[1], "right_fy")


class DriveNetworkEmulator:
    """Four (or any number of) emulated drives plus an optional sensor hub on one python-can bus."""

    def __init__(self, bus: can.BusABC, drives: list[tuple[int, int, JointUnits]], drive_eds: str, plant: Plant,
                 rate: float = 500.0, hub_node_id: int = 0, hub_eds: str = "", hub_scales: dict | None = None,
                 clock=time.monotonic, history: int = 20000, threaded_plant: bool = False,
                 deferred_plant: bool = False) -> None:
        """``threaded_plant``: the plant steps in a worker thread (a slow plant never delays an answer, steps are
        merged when it falls behind). ``deferred_plant``: the SYNC handler only records the step, the owner runs
        it with ``step_pending()`` after the answers are out, in its own thread (the relay after each chunk: one
        busy thread in the process, no GIL hand-over to a plant thread before an answer). Else the plant steps
        in the SYNC handler right after the TPDOs are sent."""
        if threaded_plant and deferred_plant:
            raise ValueError("threaded_plant and deferred_plant exclude each other")
        self.bus = bus
        self.plant = plant
        self.dt = 1.0 / rate
        self.clock = clock
        self.network = canopen.Network(bus)
        self.heartbeats = HeartbeatProducer(bus)
        self.network.send_periodic = self.heartbeats.send_periodic     # canopen's NMT slaves start/stop them
        self.drives = [EmulatedDrive(j, nid, drive_eds, u) for j, nid, u in drives]
        self.hub = EmulatedHub(hub_node_id, hub_eds, hub_scales) if hub_node_id else None
        self.nodes: list[_EmulatedNode] = self.drives + ([self.hub] if self.hub else [])
        for n in self.nodes:
            self.network.add_node(n.node)
        self.network.subscribe(0x000, self._on_nmt)
        self._lock = threading.Lock()
        self._rpdo_index: dict[int, EmulatedDrive] = {}
        self.history: deque[SyncRecord] = deque(maxlen=history)
        self.syncs = 0
        self._t_last = None
        self.last_sample = None
        self.network.listeners.append(_EmuListener(self))
        self._worker: _PlantWorker | None = _PlantWorker(self) if threaded_plant else None
        self.deferred_plant = deferred_plant
        self._pending_step: tuple[np.ndarray, float] | None = None
        self._merged = 0

    @property
    def synchronous(self) -> bool:
        """True when frames are handled in the sender's call (SynchronousVirtualBus), not by a receive thread."""
        return isinstance(self.bus, SynchronousVirtualBus)

    def start(self) -> "DriveNetworkEmulator":
        if self._worker is not None:
            self._worker.start()
        self.heartbeats.start()
        if self.synchronous:
            for listener in self.network.listeners:     # canopen's (SDO server, NMT) first, then the PDO glue
                self.bus.add_listener(listener)
        else:
            self.network.connect()
        return self

    @property
    def dropped_steps(self) -> int:
        """SYNCs whose plant step was merged into a later one because the plant was still busy."""
        return self._worker.dropped if self._worker is not None else self._merged

    def step_pending(self) -> bool:
        """Run the plant step the last SYNC recorded (``deferred_plant``); False when none was pending."""
        with self._lock:
            pending, self._pending_step = self._pending_step, None
        if pending is None:
            return False
        sample = self.plant.step(*pending)
        with self._lock:
            self.last_sample = sample
        return True

    def stop(self) -> None:
        if self._worker is not None:
            self._worker.stop()
        for n in self.nodes:
            n.node.nmt.stop_heartbeat()
        self.heartbeats.stop()
        if self.synchronous:
            self.bus.remove_handlers()
        if self.network.notifier is not None:
            self.network.notifier.stop(1.0)
            self.network.notifier = None

    def drive(self, joint_index: int) -> EmulatedDrive:
        for d in self.drives:
            if d.joint_index == joint_index:
                return d
        raise KeyError(f"no emulated drive for joint {joint_index}")

    # --- protocol ------------------------------------------------------------------------------------------
    def _on_nmt(self, can_id, data, timestamp) -> None:
        if len(data) < 2:
            return
        cmd, target = data[0], data[1]
        with self._lock:
            for n in self.nodes:
                if target in (0, n.node_id):
                    n.nmt_command(cmd)
            self._rpdo_index = {cob: d for d in self.drives for cob in d.rpdos}

    def _on_frame(self, msg: can.Message) -> None:
        if msg.is_error_frame:
            return
        cid = msg.arbitration_id
        if cid == SYNC_COB_ID:
            self._on_sync()
            return
        d = self._rpdo_index.get(cid)
        if d is not None and d.operational and not d.silent:
            with self._lock:
                d.on_rpdo(d.rpdos[cid], bytes(msg.data))

    def _on_sync(self) -> None:
        """As a drive does at SYNC: latch the targets received before it, sample the encoders and answer with
        the TPDOs at once; then move the plant through the period with the applied torques."""
        now = self.clock()
        stamp = time.time()              # the sampling instant: every answer to this SYNC carries it
        frames: list[can.Message] = []
        with self._lock:
            dt = self.dt if self._t_last is None else min(4 * self.dt, max(0.25 * self.dt, now - self._t_last))
            self._t_last = now
            tau = np.zeros(4)
            for d in self.drives:
                tau[d.joint_index] = d.applied_torque()
            s = self.last_sample
            if s is not None:
                for d in self.drives:
                    i = d.joint_index
                    d.update(s.q[i], s.qd[i], tau[i], s.tau_joint[i])
                if self.hub is not None:
                    self.hub.update(s.pitch, s.pitch_rate, s.grf_left, s.grf_right)
            for d in self.drives:
                d.values[(0x6041, 0)] = d.sm.statusword
                d.values[(0x6077, 0)] = d.units.permille(tau[d.joint_index]) if tau[d.joint_index] else 0
            self.syncs += 1
            self.history.append(SyncRecord(now, tau, tuple(d.sm.state for d in self.drives),
                                           tuple(d.target_pm for d in self.drives)))
            for n in self.nodes:
                if n.operational and not n.silent:
                    frames += n.tpdo_frames()
        for f in frames:
            f.timestamp = stamp
            self.bus.send(f)
        self.heartbeats.send_due()
        if self._worker is not None:
            self._worker.request(tau, dt)
        elif self.deferred_plant:
            with self._lock:
                if self._pending_step is not None:      # the owner did not run the last one: merge (latest
                    self._merged += 1                  # torques, accumulated dt), as the worker does
                    dt += self._pending_step[1]
                self._pending_step = (tau.copy(), dt)
        else:
            sample = self.plant.step(tau, dt)
            with self._lock:
                self.last_sample = sample

    # --- fault injection -------------------------------------------------------------------------------------
    def inject_fault(self, joint_index: int, code: int = 0x2310, emcy: bool = True) -> float:
        """Drive fault (e.g. 0x2310 continuous over-current): FAULT state, torque off, EMCY unless ``emcy`` is
        False (then only the statusword tells). Returns the injection time."""
        d = self.drive(joint_index)
        with self._lock:
            t = self.clock()
            d.sm.fault()
            d.fault_code = code
            d.values[(0x603F, 0)] = code
            d.values[(0x1001, 0)] = 0x01
        if emcy:
            d.node.emcy.send(code, 0x01)
        return t

    def clear_fault(self, joint_index: int) -> None:
        d = self.drive(joint_index)
        with self._lock:
            d.sm.fault_active = False
            d.values[(0x1001, 0)] = 0

    def silence(self, joint_index: int | None = None, hub: bool = False) -> float:
        """A node stops sending anything (power or cable lost). Returns the time."""
        n = self.hub if hub else self.drive(joint_index)
        with self._lock:
            t = self.clock()
            n.silent = True
            n.node.nmt.stop_heartbeat()
        return t

    def mute_heartbeat(self, joint_index: int) -> float:
        """Only the heartbeat stops (PDOs continue): the consumer must notice."""
        d = self.drive(joint_index)
        t = self.clock()
        d.heartbeat_muted = True
        d.node.nmt.stop_heartbeat()
        return t

    def restore(self, joint_index: int | None = None, hub: bool = False) -> None:
        n = self.hub if hub else self.drive(joint_index)
        with self._lock:
            n.silent = False
            n.heartbeat_muted = False
            period = n.node.sdo[0x1017].raw
            n.node.nmt.start_heartbeat(period)

    def inject_bus_error(self, kind: str) -> float:
        """Error frame as SocketCAN reports it: 'warning', 'passive', 'bus_off' or 'active' (recovered)."""
        if kind == "bus_off":
            msg = can.Message(arbitration_id=CAN_ERR_BUSOFF, is_error_frame=True, data=bytes(8))
        else:
            flag = {"warning": CAN_ERR_CRTL_RX_WARNING, "passive": CAN_ERR_CRTL_RX_PASSIVE,
                    "active": CAN_ERR_CRTL_ACTIVE}[kind]
            msg = can.Message(arbitration_id=CAN_ERR_CRTL, is_error_frame=True,
                              data=bytes([0, flag, 0, 0, 0, 0, 0, 0]))
        t = self.clock()
        self.bus.send(msg)
        return t

    def first_safe_sync(self, after: float, joints=None) -> SyncRecord | None:
        """First SYNC after ``after`` at which the drives of ``joints`` (default all) apply zero torque."""
        idx = list(range(4)) if joints is None else list(joints)
        for rec in list(self.history):
            if rec.t >= after and all(rec.applied[i] == 0.0 for i in idx):
                return rec
        return None


class _HeartbeatTask:
    """One node's periodic heartbeat, in the shape canopen's NMT slave expects of ``send_periodic``."""

    def __init__(self, producer: "HeartbeatProducer", can_id: int, data, period: float) -> None:
        self.producer, self.can_id, self.period = producer, can_id, period
        self.data = bytes(data)
        self.due = time.monotonic()          # the first heartbeat at once, as python-can's cyclic task does

    def update(self, data) -> None:
        self.data = bytes(data)

    def stop(self) -> None:
        self.producer.remove(self)


class HeartbeatProducer:
    """The emulated nodes' heartbeat producer: ``send_due()`` sends every heartbeat whose time has come (called in
    the SYNC handler and by a thread that sleeps until the next one is due). A heartbeat late by more than a
    period is rescheduled from now, not sent in a burst."""

    def __init__(self, bus: can.BusABC) -> None:
        self.bus = bus
        self.tasks: list[_HeartbeatTask] = []
        self.cv = threading.Condition()
        self.sent = 0
        self._stop = False
        self.thread = threading.Thread(target=self._run, name="emu-heartbeat", daemon=True)

    def send_periodic(self, can_id: int, data, period: float, remote: bool = False) -> _HeartbeatTask:
        """canopen ``Network.send_periodic`` for the emulated nodes (heartbeats only)."""
        task = _HeartbeatTask(self, can_id, data, period)
        with self.cv:
            self.tasks.append(task)
            self.cv.notify()
        return task

    def remove(self, task: _HeartbeatTask) -> None:
        with self.cv:
            if task in self.tasks:
                self.tasks.remove(task)

    def send_due(self) -> None:
        with self.cv:
            now = time.monotonic()
            for t in self.tasks:
                if now >= t.due:
                    try:
                        self.bus.send(can.Message(arbitration_id=t.can_id, data=t.data, is_extended_id=False))
                        self.sent += 1
                    except can.CanError:
                        pass
                    t.due = t.due + t.period if now < t.due + t.period else now + t.period

    def _run(self) -> None:
        while True:
            with self.cv:
                if self._stop:
                    return
                wait = min((t.due for t in self.tasks), default=time.monotonic() + 0.5) - time.monotonic()
                if wait > 0:
                    self.cv.wait(min(wait, 0.5))
                    continue
            self.send_due()

    def start(self) -> None:
        self.thread.start()

    def stop(self) -> None:
        with self.cv:
            self._stop = True
            self.tasks.clear()
            self.cv.notify()
        if self.thread.is_alive():
            self.thread.join(timeout=2.0)


class _PlantWorker:
    """Steps a slow plant (e.g. ExoSim, ~1.5 ms a step here) outside the frame handler, so the drives answer each
    SYNC at once as real drives do. A request made while a step is still running replaces the pending one
    (latest torques, accumulated dt) and is counted in ``dropped``: the plant then runs slower than wall time."""

    def __init__(self, emu: "DriveNetworkEmulator") -> None:
        self.emu = emu
        self.cv = threading.Condition()
        self.pending: tuple[np.ndarray, float] | None = None
        self.dropped = 0
        self._stop = False
        self.thread = threading.Thread(target=self._run, name="emu-plant", daemon=True)

    def start(self) -> None:
        self.thread.start()

    def request(self, tau: np.ndarray, dt: float) -> None:
        with self.cv:
            if self.pending is not None:
                self.dropped += 1
            self.pending = (tau.copy(), dt)
            self.cv.notify()

    def _run(self) -> None:
        while True:
            with self.cv:
                while self.pending is None and not self._stop:
                    self.cv.wait(0.5)
                if self._stop:
                    return
                tau, dt = self.pending
                self.pending = None
            sample = self.emu.plant.step(tau, dt)
            with self.emu._lock:
                self.emu.last_sample = sample

    def stop(self) -> None:
        with self.cv:
            self._stop = True
            self.cv.notify()
        self.thread.join(timeout=2.0)


class _EmuListener(can.Listener):
    def __init__(self, emu: DriveNetworkEmulator) -> None:
        self.emu = emu

    def on_message_received(self, msg: can.Message) -> None:
        self.emu._on_frame(msg)
