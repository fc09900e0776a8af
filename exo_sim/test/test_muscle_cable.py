"""Unit tests of the cable-pair actuation of the FES rig (hybrid FES spec §7.2 "Motor/cable model")."""


import numpy as np
import pytest
from exo_sim.core.cable import MOTOR_NAMES, CableDrives, CableParams


def test_motor_order_and_pull_only():
    assert MOTOR_NAMES[:4] == ("left_hip_flexion", "left_hip_extension", "left_knee_extension", "left_knee_flexion")
    d = CableDrives(CableParams(), 1e-3)
    for _ in range(300):
        tau = d.step([-5.0, 0, 0, 0, 0, 0, 0, 0])  # a negative current cannot push
    assert np.all(d.tension >= 0) and np.allclose(tau, 0.0)


def test_steady_torque_is_joint_gain_times_current_difference_with_lags():
    p = CableParams(joint_gain=4.0)
    d = CableDrives(p, 1e-3)
    cmd = [2.0, 0.5, 0.5, 1.5, 0, 0, 0, 0]
    first = d.step(cmd)
    assert abs(first[0]) < 0.5 * 4.0 * 1.5  # lagged, not instantaneous
    for _ in range(500):
        tau = d.step(cmd)
    assert tau[0] == pytest.approx(4.0 * 1.5, rel=1e-3)    # hip: flexion cable wins, + torque
    assert tau[1] == pytest.approx(-4.0 * 1.0, rel=1e-3)   # knee: flexion cable wins, − torque (flexion −)
    assert np.max(d.tension) == pytest.approx(p.efficiency * p.k_tau * 2.0, rel=1e-3)


def test_slack_takes_up_current_and_bad_input():
    d = CableDrives(CableParams(slack_current=0.3), 1e-3)
    for _ in range(500):
        d.step([0.2] * 8)
    assert np.allclose(d.tension, 0.0)
    d.step([np.nan] * 8)
    assert np.all(np.isfinite(d.tension))
    with pytest.raises(ValueError):
        d.step([0.0] * 4)
    with pytest.raises(ValueError):
        CableParams.from_dict({"efficiency": 1.5})
