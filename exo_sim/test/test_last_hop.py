"""The simulator's last hop (exo_sim.core.last_hop): what the plant gets whatever the controllers send."""

import math

import numpy as np
import pytest
from exo_common.limits import JointLimits
from exo_sim.core.last_hop import LastHop, LastHopConfig, Level

Z4 = np.zeros(4)


def hop(**kw):
    return LastHop(LastHopConfig(JointLimits.uniform(4, 80.0, 100.0, 3.0), **kw))


def test_subset_commands_keep_the_latest_per_joint_and_unarmed_joints_stay_zero():
    h = hop()
    assert h.command(["left_hip", "right_hip"], [5.0, -4.0], 0.0) == []
    assert h.command(["right_hip"], [2.0], 0.01) == []
    d = h.decide(Z4, 0.02)
    assert np.allclose(d.torque, [5.0, 0.0, 2.0, 0.0]) and d.level == Level.OK and d.stale == ()


@pytest.mark.parametrize("names, torques, why", [
    (["left_hip", "right_knee"], [20.0, math.nan], "non-finite"),
    (["left_hip"], [math.inf], "non-finite"),
    (["left_hip", "left_ankle"], [20.0, 1.0], "unknown joint 'left_ankle'"),
    (["left_hip", "right_hip"], [20.0], "2 names but 1 torques"),
    (["left_hip", "left_hip"], [20.0, 20.0], "duplicate"),
    ([], [], "no joints"),
    (["left_hip"], ["x"], "rejected"),
])
def test_bad_messages_are_rejected_whole_and_the_previous_good_value_stays(names, torques, why):
    h = hop()
    h.command(["left_hip"], [5.0], 0.0)
    problems = h.command(names, torques, 0.01)
    assert problems and why in " ".join(problems)
    d = h.decide(Z4, 0.02)
    assert np.allclose(d.torque, [5.0, 0, 0, 0])
    assert any(why in r for r in d.reasons) and h.rejected_commands == 1
    # ... until its watchdog expires
    d = h.decide(Z4, 0.0 + 0.051)
    assert np.allclose(d.torque, 0.0) and d.stale == ("left_hip",) and d.level == Level.SAFE_STATE


def test_watchdog_is_per_joint():
    h = hop(command_timeout=0.05)
    h.command(["left_hip", "left_knee"], [5.0, 3.0], 0.0)
    h.command(["left_hip"], [6.0], 0.04)
    d = h.decide(Z4, 0.08)
    assert np.allclose(d.torque, [6.0, 0.0, 0.0, 0.0]) and d.stale == ("left_knee",)


def test_limits_apply_torque_power_velocity():
    h = hop()
    h.command(["left_hip", "left_knee", "right_hip"], [500.0, 50.0, 10.0], 0.0)
    d = h.decide(np.array([0.0, 2.5, 3.5, 0.0]), 0.0)
    assert d.torque[0] == pytest.approx(80.0)
    assert d.torque[1] == pytest.approx(100.0 / 2.5)                # power limit
    assert d.torque[2] <= 0.0                                       # beyond the velocity limit: only damping
    assert d.level == Level.LIMITING


def test_estop_latches_until_reset_with_the_input_released():
    h = hop()
    h.command(["left_hip"], [5.0], 0.0)
    h.stim(["left_quadriceps"], [200.0], [80.0], [60.0], False, 0.0)
    h.estop(True)
    h.command(["left_hip"], [5.0], 0.01)
    d = h.decide(Z4, 0.01)
    assert np.allclose(d.torque, 0.0) and d.level == Level.ESTOP and d.estop_latched
    assert not np.any(h.stim_decide(0.01)[0].pulse_width)
    ok, why = h.reset()
    assert not ok and "still active" in why
    h.estop(False)
    assert np.allclose(h.decide(Z4, 0.02).torque, 0.0)              # released input alone: still latched
    ok, _ = h.reset()
    assert ok and not h.estop_latched
    assert np.allclose(h.decide(Z4, 0.02).torque, 0.0)              # old commands do not come back
    h.command(["left_hip"], [5.0], 0.03)
    assert h.decide(Z4, 0.03).torque[0] == pytest.approx(5.0)


def test_stimulation_clamped_stale_and_stop():
    h = hop(stim_timeout=0.1, max_pulse_width=500.0, max_current=100.0)
    assert h.stim(["right_hamstrings", "left_quadriceps"], [700.0, 200.0], [120.0, 80.0], [60.0, 60.0], False,
                  0.0) == []
    s, why = h.stim_decide(0.05)
    assert why == "" and np.allclose(s.pulse_width, [200.0, 0.0, 0.0, 500.0])
    assert np.allclose(s.current, [80.0, 0.0, 0.0, 100.0])
    s, why = h.stim_decide(0.2)
    assert not np.any(s.pulse_width) and "stale" in why
    assert h.stim(["left_quadriceps"], [math.nan], [80.0], [60.0], False, 0.3)
    assert h.stim(["left_biceps"], [100.0], [80.0], [60.0], False, 0.3)
    h.stim(["left_quadriceps"], [200.0], [80.0], [60.0], False, 0.3)
    h.stim([], [], [], [], True, 0.31)
    s, why = h.stim_decide(0.32)
    assert not np.any(s.pulse_width) and why == "stop requested"
