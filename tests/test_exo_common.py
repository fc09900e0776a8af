"""The shared last-hop limiter and sensor sample: every reason the limiter acts for has a test."""

import math

import numpy as np
from exo_common.joints import ANTAGONISTS, COORD_NAMES, JOINT_INDEX, JOINT_NAMES, STIM_CHANNELS
from exo_common.limits import JointLimits, limit
from exo_common.samples import SensorSample

LIM = JointLimits(torque=np.full(4, 80.0), power=np.full(4, 100.0), velocity=np.full(4, 3.0), velocity_damping=5.0)


def test_joint_order_is_the_project_convention():
    assert JOINT_NAMES == ("left_hip", "left_knee", "right_hip", "right_knee")
    assert COORD_NAMES[0] == "backpack_pitch" and COORD_NAMES[1:] == JOINT_NAMES
    assert JOINT_INDEX["right_hip"] == 2
    for a, b in ANTAGONISTS:
        assert a in STIM_CHANNELS and b in STIM_CHANNELS and a.split("_")[0] == b.split("_")[0]


def test_within_limits_passes_unchanged():
    cmd = np.array([10.0, -20.0, 30.0, -40.0])
    safe, reasons = limit(cmd, np.zeros(4), LIM, JOINT_NAMES)
    np.testing.assert_array_equal(safe, cmd)
    assert reasons == []


def test_torque_limit_clamps_and_says_which_joint():
    safe, reasons = limit(np.array([120.0, 0, 0, -95.0]), np.zeros(4), LIM, JOINT_NAMES)
    np.testing.assert_array_equal(safe, [80.0, 0, 0, -80.0])
    assert any("torque limit on left_hip" in r for r in reasons)
    assert any("torque limit on right_knee" in r for r in reasons)


def test_power_limit_bounds_torque_by_speed():
    safe, reasons = limit(np.array([60.0, 0, 0, 0]), np.array([2.0, 0, 0, 0]), LIM, JOINT_NAMES)
    assert math.isclose(safe[0], 50.0)  # 100 W / 2 rad/s
    assert any("power limit on left_hip" in r for r in reasons)


def test_power_limit_is_bounded_near_zero_speed():
    safe, _ = limit(np.array([60.0, 0, 0, 0]), np.array([1e-9, 0, 0, 0]), LIM, JOINT_NAMES)
    assert safe[0] == 60.0  # P / max(|qd|, 1e-3) is huge: the torque limit governs


def test_non_finite_command_gives_zero_on_that_joint_only():
    safe, reasons = limit(np.array([np.nan, np.inf, 5.0, -np.inf]), np.zeros(4), LIM, JOINT_NAMES)
    np.testing.assert_array_equal(safe, [0.0, 0.0, 5.0, 0.0])
    assert sum("non-finite" in r for r in reasons) == 3


def test_over_speed_joint_gets_only_braking_torque():
    no_power = JointLimits.uniform(4, torque=80.0, velocity=3.0, velocity_damping=5.0)
    safe, reasons = limit(np.array([30.0, -30.0, 0, 0]), np.array([3.5, 3.5, 0, 0]), no_power, JOINT_NAMES)
    assert safe[0] < 0.0  # the push along the motion is removed, damping brakes it
    assert safe[1] == -30.0 - 5.0 * 0.5  # a torque against the motion is kept, plus damping
    assert any("velocity limit on left_hip" in r for r in reasons)


def test_non_finite_velocity_does_not_poison_the_command():
    safe, _ = limit(np.array([10.0, 0, 0, 0]), np.array([np.nan, 0, 0, 0]), LIM, JOINT_NAMES)
    assert np.all(np.isfinite(safe))


def test_sensor_sample_stance_coordinates_and_finiteness():
    s = SensorSample(t=0.0, q=np.array([0.1, -0.2, 0.3, -0.4]), qd=np.zeros(4), tau_joint=np.zeros(4),
                     pitch=0.05, pitch_rate=0.5)
    np.testing.assert_allclose(s.q5, [0.05, 0.1, -0.2, 0.3, -0.4])
    assert s.qd5[0] == 0.5 and s.is_finite()
    bad = SensorSample(t=0.0, q=np.array([0.1, np.nan, 0, 0]), qd=np.zeros(4), tau_joint=np.zeros(4),
                       pitch=0.0, pitch_rate=0.0)
    assert not bad.is_finite()


def test_latest_input_gives_the_message_of_a_requested_stamp_or_says_why():
    from exo_common.sensor_io import LatestInput

    inp = LatestInput(depth=4)
    assert inp.get("imu", 0.0, 0.05) == (None, "no imu received")
    for k in range(6):
        inp.set(0.003 * k, ("bad sample" if k == 2 else k))
    assert inp.get("imu", 0.015, 0.05) == (5, "")                  # latest
    assert inp.get("imu", 0.015, 0.05, at=0.009) == (3, "")        # exact: that stamp, not the latest
    assert inp.get("imu", 0.015, 0.05, at=0.006) == (None, "bad sample")
    assert not inp.has(0.003) and inp.has(0.012)                  # only the last 4 are kept
    assert inp.get("imu", 0.5, 0.05)[1].startswith("imu stale")


def test_lockstep_gate_waits_for_inputs_in_order_and_releases_late_ones():
    from exo_common.sensor_io import LockstepGate

    have: set[float] = set()
    gate = LockstepGate(max_wait=0.5)

    def missing(t, t_prev):
        if t not in have:
            return "imu"
        return "" if t_prev is None or ("est", t_prev) in have else "interaction_torque"

    assert gate.push("s0", 0.0, now=0.0)
    assert not gate.push("s0 again", 0.0, now=0.001)              # a re-sent sample is not a second tick
    assert gate.pop(0.01, missing) == []                          # imu of sample 0 not there yet
    have.add(0.0)
    assert gate.pop(0.02, missing) == [("s0", 0.0, None, False)]
    gate.push("s1", 0.003, now=0.03)
    gate.push("s2", 0.006, now=0.04)
    have.update({0.003, 0.006, ("est", 0.0)})
    assert gate.pop(0.05, missing) == [("s1", 0.003, 0.0, False)]  # s2 waits for the estimate of s1, in order
    assert gate.pop(0.6, missing) == [("s2", 0.006, 0.003, True)]  # never came: released late, counted
    assert gate.late == {"interaction_torque": 1} and "interaction_torque 1" in gate.summary()


def test_realtime_priority_zero_is_a_no_op_and_refusal_is_a_reason_not_an_error(monkeypatch):
    import os

    from exo_common.node_util import apply_realtime_priority

    calls = []
    monkeypatch.setattr(os, "sched_setscheduler", lambda *a: calls.append(a))
    assert apply_realtime_priority(0) == "" and not calls

    def refuse(*_a):
        raise PermissionError(1, "Operation not permitted")

    monkeypatch.setattr(os, "sched_setscheduler", refuse)
    why = apply_realtime_priority(50)
    assert "not permitted" in why and "CAP_SYS_NICE" in why

    monkeypatch.setattr(os, "sched_setscheduler", lambda *a: calls.append(a))
    assert apply_realtime_priority(50) == ""
    threads = {int(t) for t in os.listdir("/proc/self/task")}
    assert {c[0] for c in calls} >= threads and all(c[1] == os.SCHED_FIFO and c[2].sched_priority == 50
                                                    for c in calls)
