"""Unit tests of the pure cores: units, PDO layouts, bus budget, CiA 402, last-hop safety (no bus, no ROS)."""

import math

import canopen
import numpy as np
import pytest
from exo_common.limits import JointLimits
from exo_hw_can.core import cia402
from exo_hw_can.core.budget import BusLoadError, cycle_budget, frame_bits
from exo_hw_can.core.cia402 import DriveStateMachine, State
from exo_hw_can.core.loopback import default_config, eds_dir
from exo_hw_can.core.pdo import PdoConfigError, PdoLayout
from exo_hw_can.core.safety import LastHopSafety, Level, SafetyConfig
from exo_hw_can.core.units import JointUnits


# --- units ------------------------------------------------------------------------------------------------
def test_units_link_side_conversions():
    u = JointUnits(counts_per_rev=8192, gear_ratio=122.5, velocity_unit=0.1, rated_torque=0.289, gauge_scale=0.01)
    # one link revolution = 8192 * 122.5 motor counts
    assert u.position(8192 * 122.5) == pytest.approx(2 * math.pi)
    assert u.velocity(10 * 8192 * 122.5) == pytest.approx(2 * math.pi)      # 0.1 counts/s units
    # 1000 per mille = rated torque at the motor = 0.289 * 122.5 Nm at the link
    assert u.torque(1000) == pytest.approx(0.289 * 122.5)
    assert u.permille(80.0) == round(80.0 / (0.289 * 122.5 / 1000))
    assert u.gauge(-1234) == pytest.approx(-12.34)
    for q in (-1.2, 0.0, 0.7):
        assert u.position(u.counts(q)) == pytest.approx(q, abs=u.rad_per_count)
    for tau in (-80.0, -3.3, 0.0, 12.5):
        assert u.torque(u.permille(tau)) == pytest.approx(tau, abs=u.nm_per_permille)


def test_units_direction_offset_saturation_and_bad_values():
    u = JointUnits(direction=-1, offset=0.5)
    assert u.position(0) == pytest.approx(0.5)
    assert u.position(u.counts(1.0)) == pytest.approx(1.0, abs=1e-5)
    assert u.torque(u.permille(10.0)) == pytest.approx(10.0, abs=0.05)
    assert u.permille(10.0) < 0
    assert u.permille(1e9) == -32768 and u.permille(float("nan")) == 0
    with pytest.raises(ValueError):
        JointUnits(gear_ratio=0.0)
    with pytest.raises(ValueError):
        JointUnits(direction=2)


# --- PDO layouts and budget ------------------------------------------------------------------------------
def test_frame_bits_match_design_arithmetic():
    assert [frame_bits(n) for n in (8, 6, 4, 0)] == [135, 115, 95, 55]
    with pytest.raises(ValueError):
        frame_bits(9)


def test_default_map_fits_500hz_and_1khz_is_refused():
    b = cycle_budget(1e6, 500, 4, [8, 6], [4])
    assert b.bits_per_second == pytest.approx(1435 * 500)          # DESIGN.md: 1,435 bits a cycle
    assert b.load == pytest.approx(0.7175)
    b.check(0.8)
    with pytest.raises(BusLoadError, match="exceeds the ceiling"):
        cycle_budget(1e6, 1000, 4, [8, 6], [4]).check(0.8)
    assert cycle_budget(1e6, 333, 4, [8, 6], [4]).load == pytest.approx(0.478, abs=1e-3)


def test_layout_from_eds_packs_and_rejects_bad_maps():
    od = canopen.import_od(str(eds_dir() / "exo_drive.eds"))
    t1 = PdoLayout.from_names("tpdo", 1, ["position", "statusword", "torque"], od)
    assert t1.size == 8 and t1.cob_id(3) == 0x183 and t1.map_index == 0x1A00
    assert t1.entries[0].map_value == 0x60640020
    assert t1.unpack(t1.pack(-123456, 0x0627, -42)) == (-123456, 0x0627, -42)
    r = PdoLayout.from_names("rpdo", 1, ["target_torque", "controlword"], od)
    assert r.size == 4 and r.cob_id(1) == 0x201 and r.comm_index == 0x1400
    with pytest.raises(PdoConfigError, match="do not fit"):
        PdoLayout.from_names("tpdo", 1, ["position", "velocity", "statusword"], od)
    with pytest.raises(PdoConfigError, match="unknown object"):
        PdoLayout.from_names("tpdo", 1, ["nonsense"], od)
    with pytest.raises(PdoConfigError, match="bytes"):
        t1.unpack(b"\x00" * 7)
    # a vendor object in the same role: link_torque read from another index
    alt = PdoLayout.from_names("tpdo", 2, ["velocity", "link_torque@0x6077"], od)
    assert alt.entries[1].index == 0x6077 and alt.names == ("velocity", "link_torque")
    with pytest.raises(PdoConfigError, match="not in the EDS"):
        PdoLayout.from_names("tpdo", 2, ["link_torque@0x2999"], od)
    with pytest.raises(PdoConfigError, match="bad object address"):
        PdoLayout.from_names("tpdo", 2, ["link_torque@zz"], od)


def test_default_bridge_config_budget_is_within_ceiling():
    import can  # noqa: PLC0415
    from exo_hw_can.core.bridge import CanBridge  # noqa: PLC0415

    bus = can.Bus(interface="virtual", channel="budget-test")
    try:
        b = CanBridge(bus, default_config(500.0), LastHopSafety(SafetyConfig(JointLimits.uniform(4, 80))),
                      log=lambda s: None)
        assert 0.72 < b.budget.load < 0.8, b.budget.report()
        assert "load" in b.budget.report()
    finally:
        bus.shutdown()


# --- CiA 402 ------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("sw,state", [(0x0000, State.NOT_READY), (0x0040, State.SWITCH_ON_DISABLED),
                                      (0x0221, State.READY_TO_SWITCH_ON), (0x0233, State.SWITCHED_ON),
                                      (0x0637, State.OPERATION_ENABLED), (0x0217, State.QUICK_STOP_ACTIVE),
                                      (0x021F, State.FAULT_REACTION_ACTIVE), (0x0208, State.FAULT)])
def test_statusword_decoding(sw, state):
    assert cia402.decode(sw) == state


def test_enable_sequence_is_driven_by_the_reported_state():
    sm = DriveStateMachine()
    seen = []
    for _ in range(6):
        state = cia402.decode(sm.statusword)
        seen.append(state)
        sm.controlword(cia402.enable_step(state))
    assert seen[:4] == [State.SWITCH_ON_DISABLED, State.READY_TO_SWITCH_ON, State.SWITCHED_ON,
                        State.OPERATION_ENABLED]
    assert sm.torque_enabled
    sm.controlword(cia402.safe_step(State.OPERATION_ENABLED))
    assert sm.state == State.QUICK_STOP_ACTIVE and not sm.torque_enabled


def test_fault_reset_only_when_asked_and_condition_cleared():
    sm = DriveStateMachine()
    sm.fault()
    for _ in range(4):   # the master never resets by itself
        sm.controlword(cia402.enable_step(cia402.decode(sm.statusword), fault_reset=False))
    assert sm.state == State.FAULT
    cw = 0
    for _ in range(4):   # asked, but the cause persists
        cw = cia402.enable_step(State.FAULT, fault_reset=True, previous_cw=cw)
        sm.controlword(cw)
    assert sm.state == State.FAULT
    sm.fault_active = False
    cw = cia402.enable_step(State.FAULT, fault_reset=True, previous_cw=cw)
    sm.controlword(cw)
    if sm.state == State.FAULT:  # rising edge needed
        sm.controlword(cia402.enable_step(State.FAULT, fault_reset=True, previous_cw=cw))
    assert sm.state == State.SWITCH_ON_DISABLED


# --- last-hop safety -----------------------------------------------------------------------------------------
def _safety(**kw):
    return LastHopSafety(SafetyConfig(JointLimits.uniform(4, 80.0, 100.0, 3.0), **kw))


NAMES = ["left_hip", "left_knee", "right_hip", "right_knee"]


def test_limits_applied_to_every_command():
    s = _safety()
    assert s.command(NAMES, [200.0, -5.0, 70.0, 0.0], now=0.0) == []
    d = s.decide(np.array([0.0, 0.0, 2.0, 0.0]), now=0.001)
    assert d.torque[0] == 80.0 and d.torque[1] == -5.0
    assert d.torque[2] == pytest.approx(50.0)          # 100 W at 2 rad/s
    assert d.level == Level.LIMITING and any("torque limit on left_hip" in r for r in d.reasons)
    d = s.decide(np.array([0.0, 0.0, 0.0, 3.5]), now=0.002)   # over the velocity limit: only damping against it
    assert d.torque[3] < 0.0


def test_bad_commands_are_rejected_with_reasons():
    s = _safety()
    s.command(NAMES, [1.0, 2.0, 3.0, 4.0], now=0.0)
    assert "3 torques" in s.command(NAMES, [1.0, 2.0, 3.0], now=0.001)[0]
    assert "duplicate" in s.command(["left_hip", "left_hip"], [1.0, 1.0], now=0.001)[0]
    assert "unknown joint 'left_ankle'" in s.command(["left_ankle", "left_hip"], [9.0, 5.0], now=0.001)[0]
    assert "non-finite" in s.command(["right_hip"], [float("nan")], now=0.001)[0]
    assert s.command(["x"], ["not a number"], now=0.001)
    d = s.decide(np.zeros(4), now=0.002)
    assert d.torque.tolist() == [5.0, 2.0, 0.0, 4.0]       # NaN -> 0 on that joint, the rest kept
    assert d.level == Level.SAFE_STATE


def test_watchdog_zero_torque_then_latched_quick_stop():
    s = _safety(command_timeout=0.05, quick_stop_delay=0.1)
    s.command(["left_hip"], [10.0], now=0.0)
    assert s.decide(np.zeros(4), now=0.04).torque[0] == 10.0
    d = s.decide(np.zeros(4), now=0.06)
    assert d.torque[0] == 0.0 and d.enable and any("stale command left_hip" in r for r in d.reasons)
    d = s.decide(np.zeros(4), now=0.2)
    assert not d.enable and s.safe and "watchdog" in d.reasons[0]
    for t in (0.25, 0.3, 0.5):                             # latched once, not once per cycle it stays stale
        s.decide(np.zeros(4), now=t)
    assert s.latched == ("command watchdog: left_hip stale for 0.200 s -> quick stop",)
    s.command(["left_hip"], [10.0], now=0.21)               # fresh commands do not clear a latch
    assert not s.decide(np.zeros(4), now=0.22).enable
    assert s.reset()[0]
    assert s.decide(np.zeros(4), now=0.23).torque[0] == 0.0   # old command does not come back


def test_estop_latches_until_explicit_reset_with_input_released():
    s = _safety()
    s.command(NAMES, [5.0] * 4, now=0.0)
    s.estop(True)
    d = s.decide(np.zeros(4), now=0.001)
    assert d.level == Level.ESTOP and not d.enable and d.estop_latched and not d.torque.any()
    ok, msg = s.reset()
    assert not ok and "still active" in msg
    s.estop(False)
    assert s.decide(np.zeros(4), now=0.002).level == Level.ESTOP     # released input is not a reset
    assert s.reset()[0] and s.decide(np.zeros(4), now=0.003).level != Level.ESTOP
