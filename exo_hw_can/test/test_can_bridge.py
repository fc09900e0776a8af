"""The bridge against the emulated drive network on a python-can virtual bus (one process, real CANopen frames):
start-up frame by frame, PDO round trip and units, every last-hop fault injected while a controller runs (time
from fault to safe state, nothing valid from a faulted drive), bad commands, bus-load refusal.

Every rig runs the bridge's default supervision (config/params/can_bridge.yaml: max_missed_cycles 2,
max_stalled_cycles 10, heartbeat 0.05 s with a 0.15 s consumer timeout): the emulated drives answer each SYNC in
the bridge's own send call (SynchronousVirtualBus), so a rig that trips before its injection is a failure, not a
retry."""

import contextlib
import math
import threading
import time
from dataclasses import replace

import can
import numpy as np
import pytest
from exo_common.joints import JOINT_NAMES
from exo_hw_can.core import cia402
from exo_hw_can.core.budget import BusLoadError
from exo_hw_can.core.cia402 import State
from exo_hw_can.core.loopback import build_loopback, default_config, default_safety

RATE = 200.0          # 5 ms periods keep the suite light on this shared machine (bench_faults.py runs 500 Hz)
PERIOD = 1.0 / RATE
NAMES = list(JOINT_NAMES)
CMD = np.array([8.0, -4.0, 6.0, -5.0])


class Controller:
    """Answers every joint sample with a command (as a controller node would), records what was published."""

    def __init__(self) -> None:
        self.samples = []
        self.active = True
        self.bridge = None
        self.t_last_command = -math.inf      # time.time() of the last command (the virtual bus's clock)
        self.lock = threading.Lock()

    def on_sample(self, s) -> None:
        with self.lock:
            self.samples.append(s)
        if self.active and self.bridge is not None:
            self.t_last_command = time.time()
            self.bridge.command(NAMES, CMD.tolist())

    def after(self, t: float):
        with self.lock:
            return [s for s in self.samples if s.t >= t]


@contextlib.contextmanager
def make_rig():
    """Bridge + emulator at RATE with a controller, started and enabled, every frame traced; always closed. The
    bridge's default supervision; a trip before the test fails it."""
    ctl = Controller()
    cfg = default_config(RATE)
    c = cfg
    assert (c.max_missed_cycles, c.max_stalled_cycles, c.heartbeat_period, c.heartbeat_timeout) == (2, 10, 0.05, 0.15)
    lb = build_loopback(cfg, default_safety(command_timeout=0.03, quick_stop_delay=0.3), on_sample=ctl.on_sample,
                        trace=True)
    ctl.bridge = lb.bridge
    try:
        assert lb.bridge.wait_enabled(3.0), lb.bridge.status()
        time.sleep(0.1)
        assert not lb.bridge.safety.latched, lb.bridge.safety.latched  # no false trip before the test
        yield lb, ctl
    finally:
        lb.close()


@pytest.fixture
def rig():
    with make_rig() as r:
        yield r


def wait_for(cond, timeout=1.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if cond():
            return True
        time.sleep(0.002)
    return cond()


def assert_running(lb):
    rec = lb.emulator.history[-1]
    assert np.allclose(rec.applied, CMD, atol=0.05), rec


#: the goal of issue 7: every fault -> safe state within two control periods
GOAL_PERIODS = 2


def periods_to_safe(lb, fault, **kw):
    """Control periods from the fault to the safe state counted on the bus: SYNC frames from the reference (the
    earliest moment the bridge can know, bustrace.py) to the first all-zero command frames of every drive.
    A count of frames, deterministic on the virtual bus: no wall-clock bound is asserted."""
    found = []

    def measured() -> bool:
        m = lb.safe_state_periods(fault, **kw)
        if m is not None:
            found.append(m)
        return m is not None
    assert wait_for(measured, 1.0), f"{fault}: no safe state on the bus"
    return found[-1]


# --- start-up --------------------------------------------------------------------------------------------------
def _sdo_requests(frames, node_id):
    """Decode the expedited SDO client requests to one node: ('r'|'w', index, sub, value)."""
    out = []
    for f in frames:
        if f.arbitration_id != 0x600 + node_id:
            continue
        cmd, index, sub = f.data[0], int.from_bytes(f.data[1:3], "little"), f.data[3]
        if cmd == 0x40:
            out.append(("r", index, sub, None))
        elif cmd & 0xE0 == 0x20:
            n = 4 - ((cmd >> 2) & 0x3) if cmd & 0x1 else 4
            out.append(("w", index, sub, int.from_bytes(f.data[4:4 + n], "little")))
    return out


def test_startup_sequence_frame_by_frame():
    cfg = default_config(RATE)
    lb = build_loopback(cfg, start=False)
    sniffer = can.Bus(interface="virtual", channel=lb.buses[0].channel_id)
    frames = []
    stop = threading.Event()

    def sniff():
        while not stop.is_set():
            m = sniffer.recv(0.05)
            if m is not None:
                frames.append(m)
    th = threading.Thread(target=sniff, daemon=True)
    th.start()
    try:
        lb.bridge.start()
        from exo_hw_can.core.bridge import CycleRunner  # noqa: PLC0415
        lb.runner = CycleRunner(lb.bridge.tick, RATE).start()
        assert lb.bridge.wait_enabled(3.0)
        time.sleep(0.05)
        assert not lb.bridge.safety.latched, lb.bridge.safety.latched
    finally:
        stop.set()
        th.join()
        sniffer.shutdown()
        lb.close()
    ids = [f.arbitration_id for f in frames]
    # 1. NMT reset of all nodes first, then the boot-up of every node
    assert ids[0] == 0x000 and bytes(frames[0].data) == bytes([0x81, 0])
    node_ids = [1, 2, 3, 4, 10]
    i_pre = next(i for i, f in enumerate(frames) if f.arbitration_id == 0 and f.data[0] == 0x80)
    boots = {f.arbitration_id - 0x700 for f in frames[:i_pre] if 0x701 <= f.arbitration_id <= 0x77F
             and f.data[0] == 0}
    assert boots == set(node_ids)
    # 2. pre-operational, then SDO configuration, then NMT start, then the first SYNC
    i_start = next(i for i, f in enumerate(frames) if f.arbitration_id == 0 and f.data[0] == 0x01)
    i_sync = ids.index(0x080)
    assert i_pre < i_start < i_sync
    assert not any(0x600 < i < 0x680 for i in ids[i_start:]), "SDO after NMT start"
    assert not any(0x180 < i < 0x580 for i in ids[:i_start]), "PDO before NMT start"
    for nid in (1, 2, 3, 4):
        sdo = _sdo_requests(frames[i_pre:i_start], nid)
        writes = [(ix, sb, v) for k, ix, sb, v in sdo if k == "w"]
        assert ("r", 0x1000, 0, None) == sdo[0]                    # check it is a CiA 402 device first
        assert (0x6060, 0, 10) in writes                           # cyclic synchronous torque
        assert writes.index((0x6060, 0, 10)) < sdo.index(("r", 0x6061, 0, None)) - 0  # then read back
        assert (0x1017, 0, 10) not in writes and (0x1017, 0, round(cfg.heartbeat_period * 1e3)) in writes
        assert (0x6072, 0, 2260) in writes                          # 80 Nm link = 2260 per mille of 0.289 Nm
        tpdo1 = [(0x1800, 1, 0x80000180 + nid), (0x1800, 2, 1), (0x1A00, 0, 0), (0x1A00, 1, 0x60640020),
                 (0x1A00, 2, 0x60410010), (0x1A00, 3, 0x60770010), (0x1A00, 0, 3), (0x1800, 1, 0x180 + nid)]
        assert [w for w in writes if w[0] in (0x1800, 0x1A00)] == tpdo1
        rpdo1 = [(0x1400, 1, 0x80000200 + nid), (0x1400, 2, 1), (0x1600, 0, 0), (0x1600, 1, 0x60710010),
                 (0x1600, 2, 0x60400010), (0x1600, 0, 2), (0x1400, 1, 0x200 + nid)]
        assert [w for w in writes if w[0] in (0x1400, 0x1600)] == rpdo1
    hub = [(ix, sb, v) for k, ix, sb, v in _sdo_requests(frames[i_pre:i_start], 10) if k == "w"]
    assert (0x1A01, 1, 0x22100010) in hub and (0x1801, 2, 2 if RATE > 400 else 1) in hub
    # 3. the enable sequence follows the reported statusword: each controlword answers the last statusword
    # (the sniffer may see a TPDO a moment before the bridge has parsed it: a controlword answers the last or
    # the one-before-last reported state; before any report the bridge waits with DISABLE VOLTAGE)
    for nid in (1, 2, 3, 4):
        last_state, prev_state = State.UNKNOWN, State.UNKNOWN
        cws = []
        for f in frames[i_start:]:
            if f.arbitration_id == 0x180 + nid:
                st = cia402.decode(int.from_bytes(f.data[4:6], "little"))
                if st != last_state:
                    prev_state, last_state = last_state, st
            elif f.arbitration_id == 0x200 + nid:
                cw = int.from_bytes(f.data[2:4], "little")
                tq = int.from_bytes(f.data[0:2], "little", signed=True)
                assert cw in (cia402.enable_step(last_state), cia402.enable_step(prev_state)), \
                    (nid, prev_state, last_state, hex(cw))
                if State.OPERATION_ENABLED not in (last_state, prev_state):
                    assert tq == 0
                if not cws or cws[-1] != cw:
                    cws.append(cw)
        assert cws[-3:] == [cia402.CW_SHUTDOWN, cia402.CW_SWITCH_ON, cia402.CW_ENABLE_OPERATION], cws
        assert last_state == State.OPERATION_ENABLED


def test_startup_refuses_a_configuration_over_the_bus_ceiling():
    lb = build_loopback(default_config(1000.0, hub=False), start=False)
    try:
        with pytest.raises(BusLoadError, match="exceeds the ceiling"):
            lb.bridge.start()
        assert lb.bridge.cycle == 0 and not lb.bridge.operational
    finally:
        lb.close()


def test_startup_names_a_missing_drive():
    cfg = default_config(RATE, hub=False, boot_timeout=0.3)
    cfg = replace(cfg, drives=cfg.drives[:3] + (replace(cfg.drives[3], node_id=9),))
    lb = build_loopback(default_config(RATE, hub=False), start=False)
    from exo_hw_can.core.bridge import CanBridge, StartupError  # noqa: PLC0415
    bus = lb.buses[0]
    lb.bridge = CanBridge(bus, cfg, default_safety(), log=lambda s: None)
    try:
        with pytest.raises(StartupError, match=r"right_knee \(node 9\)"):
            lb.bridge.start()
    finally:
        lb.close()


# --- PDO round trip ----------------------------------------------------------------------------------------------
def test_pdo_round_trip_and_unit_conversion(rig):
    lb, ctl = rig
    emu, br = lb.emulator, lb.bridge
    assert_running(lb)
    s = ctl.samples[-1]
    truth = emu.last_sample
    u = br.drives[0].units
    assert s.valid.all()
    assert np.allclose(s.q, truth.q, atol=2 * u.rad_per_count + 0.05)    # one cycle apart at most
    # exact check on one frame: what the emulator encoded is what the bridge decoded
    d0 = emu.drive(0)
    raw = d0.values[(0x6064, 0)]
    assert u.position(raw) == pytest.approx(u.position(d0.units.counts(u.position(raw))))
    # command: link Nm -> per mille on the wire -> applied link Nm
    rec = emu.history[-1]
    assert rec.target_pm[0] == u.permille(CMD[0]) and rec.target_pm[1] == u.permille(CMD[1])
    assert rec.applied[0] == pytest.approx(CMD[0], abs=u.nm_per_permille)
    # the sensor hub: pitch and foot forces arrive scaled
    got = {}
    br.on_imu = lambda r: got.setdefault("imu", r)
    br.on_feet = lambda r: got.setdefault("feet", r)
    assert wait_for(lambda: "imu" in got and "feet" in got)
    assert got["feet"].left[1] == pytest.approx(truth.grf_left[1], abs=0.1)
    st = br.status()
    assert st.bus_state == "active" and all(d.state == State.OPERATION_ENABLED for d in st.drives)
    assert st.decision.level in (0, 1)


# --- faults while the controller runs --------------------------------------------------------------------------
def _no_valid_after(ctl, t0, joint, settle=0.0):
    bad = [s for s in ctl.after(t0 + settle) if s.valid[joint] or math.isfinite(s.q[joint])]
    assert not bad, f"valid data published from a faulted drive after the fault: {bad[:1]}"


@pytest.mark.parametrize("emcy", [True, False], ids=["emcy", "statusword-only"])
def test_drive_fault_sends_all_drives_to_safe_state(rig, emcy):
    lb, ctl = rig
    assert_running(lb)
    t_before = time.time()
    t0 = lb.emulator.inject_fault(1, code=0x2310, emcy=emcy)
    # EMCY: zero frames at once (0 SYNCs). Statusword only: seen in the TPDO answering the next SYNC (0-1 SYNCs)
    m = periods_to_safe(lb, "emcy" if emcy else "statusword", joint=1, after=t_before)
    assert m.periods <= GOAL_PERIODS, m
    time.sleep(0.1)
    _no_valid_after(ctl, t0, 1)
    reasons = " ".join(lb.bridge.safety.latched)
    assert "left_knee (node 2)" in reasons
    if emcy:
        assert "0x2310" in reasons
    st = lb.bridge.status()
    assert st.drives[1].fault and st.drives[1].state == State.FAULT
    assert all(d.state == State.QUICK_STOP_ACTIVE for i, d in enumerate(st.drives) if i != 1)
    assert not lb.emulator.history[-1].applied.any()
    # explicit reset: the cause persists -> the drive stays in FAULT and the bridge re-latches
    ok, _ = lb.bridge.reset()
    assert ok
    assert wait_for(lambda: lb.bridge.safety.safe, 2.0)
    assert not lb.emulator.history[-1].applied.any()
    # cause cleared + reset -> fault reset, enable sequence, the controller drives again
    lb.emulator.clear_fault(1)
    assert lb.bridge.reset()[0]
    assert lb.bridge.wait_enabled(2.0), lb.bridge.status()
    assert wait_for(lambda: np.allclose(lb.emulator.history[-1].applied, CMD, atol=0.05), 1.0)


def test_drive_silence_is_detected_from_the_missing_pdos(rig):
    lb, ctl = rig
    t0 = lb.emulator.silence(2)
    time.sleep(0.05)
    # only the silent drive is taken for lost: no other drive's answer came late
    assert lb.bridge.safety.latched and all("right_hip (node 3)" in r for r in lb.bridge.safety.latched), \
        lb.bridge.safety.latched
    # reference: the first SYNC right_hip leaves unanswered. Its miss counts at the end of that SYNC's cycle, the
    # second (max_missed_cycles = 2) at the end of the next: zero frames before the third SYNC -> 2 periods
    m = periods_to_safe(lb, "silence", joint=2)
    c = lb.bridge.config
    assert m.periods <= c.max_missed_cycles <= GOAL_PERIODS, m
    time.sleep(0.05)
    _no_valid_after(ctl, t0 + PERIOD, 2)
    assert any("right_hip (node 3) lost" in r for r in lb.bridge.safety.latched)
    time.sleep(lb.bridge.config.heartbeat_timeout)        # silent = no frame for longer than the heartbeat timeout
    ok, msg = lb.bridge.reset()
    assert not ok and "right_hip" in msg                  # refused while the node is silent
    lb.emulator.restore(2)
    assert wait_for(lambda: lb.bridge.reset()[0], 1.0)
    assert lb.bridge.wait_enabled(2.0)


def test_heartbeat_loss(rig):
    lb, ctl = rig
    t0 = lb.emulator.mute_heartbeat(0)
    # reference: the last heartbeat on the bus + the consumer timeout; checked at every tick (0-1 SYNCs)
    assert wait_for(lambda: lb.bridge.safety.safe, 2.0)
    m = periods_to_safe(lb, "heartbeat", joint=0)
    assert m.periods <= GOAL_PERIODS, m
    assert any("left_hip (node 1) lost: no heartbeat" in r for r in lb.bridge.safety.latched)
    time.sleep(0.05)
    _no_valid_after(ctl, t0 + lb.bridge.config.heartbeat_timeout + 2 * PERIOD, 0)


@pytest.mark.parametrize("kind", ["passive", "bus_off"])
def test_bus_error_passive_and_bus_off(rig, kind):
    lb, ctl = rig
    t_before = time.time()
    lb.emulator.inject_bus_error(kind)
    m = periods_to_safe(lb, "bus_error", after=t_before)     # reference: the error frame
    assert m.periods <= GOAL_PERIODS, m
    st = lb.bridge.status()
    assert st.bus_state == kind and st.bus_errors >= 1
    assert not lb.bridge.reset()[0]                       # refused until the controller reports error-active
    lb.emulator.inject_bus_error("active")
    assert wait_for(lambda: lb.bridge.status().bus_state == "active")
    assert lb.bridge.reset()[0] and lb.bridge.wait_enabled(2.0)


def test_bus_warning_is_reported_not_tripped(rig):
    lb, ctl = rig
    lb.emulator.inject_bus_error("warning")
    assert wait_for(lambda: lb.bridge.status().bus_state == "warning")
    time.sleep(0.05)
    assert not lb.bridge.safety.safe
    assert_running(lb)


def test_estop_is_latched_until_reset(rig):
    lb, ctl = rig
    t0 = time.time()
    lb.bridge.estop(True)
    m = periods_to_safe(lb, "time", reference_time=t0)       # reference: the e-stop input
    assert m.periods <= GOAL_PERIODS, m
    lb.bridge.estop(False)
    time.sleep(0.05)
    assert not lb.emulator.history[-1].applied.any()      # release is not a reset
    assert lb.bridge.status().decision.level == 3
    assert lb.bridge.reset()[0]
    assert lb.bridge.wait_enabled(2.0), (lb.bridge.safety.latched, lb.bridge.status())
    assert wait_for(lambda: np.allclose(lb.emulator.history[-1].applied, CMD, atol=0.05))


def test_command_watchdog_zero_torque_then_quick_stop(rig):
    lb, ctl = rig
    assert_running(lb)
    ctl.active = False
    time.sleep(2 * PERIOD)                                 # a command already under way has been sent
    cfg = lb.bridge.safety.config
    # reference: the last command + the command timeout (the stale command's zero torque, drives still enabled)
    m = periods_to_safe(lb, "time", reference_time=ctl.t_last_command + cfg.command_timeout)
    assert m.periods <= GOAL_PERIODS, m
    t_safe_mono = time.monotonic() - (time.time() - m.t_safe)
    rec = lb.emulator.first_safe_sync(t_safe_mono)
    assert rec is not None and all(st == State.OPERATION_ENABLED for st in rec.states), rec   # zero torque first
    assert wait_for(lambda: all(d.state == State.QUICK_STOP_ACTIVE for d in lb.bridge.status().drives), 1.0)
    assert any("watchdog" in r for r in lb.bridge.safety.latched)


# --- bad commands -----------------------------------------------------------------------------------------------
def test_bad_commands_never_reach_the_drives(rig):
    lb, ctl = rig
    ctl.active = False
    br, emu = lb.bridge, lb.emulator
    lim = lb.bridge.drives[0].units

    def settle(names, torques):
        problems = br.command(names, torques)
        time.sleep(3 * PERIOD)
        br.command(names, torques)
        time.sleep(2 * PERIOD)
        return problems, emu.history[-1]

    p, rec = settle(NAMES, [float("nan"), 5.0, float("inf"), -5.0])
    assert any("non-finite" in x for x in p)
    assert rec.applied[0] == 0.0 and rec.applied[2] == 0.0 and rec.applied[1] == pytest.approx(5.0, abs=0.05)
    p, rec = settle(NAMES, [500.0, -500.0, 0.0, 0.0])         # out of limits: clamped to 80 Nm
    assert abs(rec.applied[0]) <= 80.0 + lim.nm_per_permille and rec.applied[0] > 79.0
    assert rec.applied[1] < -79.0
    p, rec2 = settle(NAMES[:3], [1.0, 2.0])                     # wrong lengths: whole message rejected
    assert "3 names but 2 torques" in p[0]
    assert rec2.target_pm[0] != lim.permille(1.0) and rec2.target_pm[1] != lim.permille(2.0)   # old or watchdog 0
    p, _ = settle(["left_ankle"], [3.0])
    assert "unknown joint 'left_ankle'" in p[0]
    assert br.reset()[0] if br.safety.safe else True                  # (a slow machine may have let it go stale)
    assert br.wait_enabled(2.0)
    br.command(NAMES, [1.0, 2.0, 3.0, 4.0])
    p, rec = settle(["right_knee"], [-7.0])                     # a subset: the latest per joint is kept
    assert p == [] and rec.applied[3] == pytest.approx(-7.0, abs=0.05)
    assert rec.applied[0] in (0.0, pytest.approx(1.0, abs=0.05))     # kept, or zero once stale (watchdog)
