"""Simplified baseline (App. A) and no-drive: the forward-model law, per-leg phase, saturation, and claim C12
(the simplified controller asks for torque/speed beyond the limits where WECC stays feasible)."""

import numpy as np
import pytest
from exo_common.samples import SensorSample
from exo_control.core.no_drive import NoDriveController
from exo_control.core.simplified import SimplifiedController, SimplifiedParams
from exo_control.core.torque_cmd import (
    DOUBLE_STANCE,
    FLIGHT,
    LEFT_STANCE,
    TABLE_IV_DOUBLE,
    TABLE_IV_SINGLE,
    GaitView,
    torque_bound,
)
from exo_control.core.wecc import WeccController, WeccParams

LS = GaitView(LEFT_STANCE, True, False, 1.0)
DS = GaitView(DOUBLE_STANCE, True, True, 0.5)


class LegModel:
    """Stand-in for ExoModel.simplified_leg_terms with chosen per-leg (M2, b2, g2), recording the phases asked."""

    def __init__(self):
        self.terms = {
            ("left", True): (np.array([[0.9, 0.2], [0.2, 0.3]]), np.array([0.1, -0.2]), np.array([30.0, 8.0])),
            ("left", False): (np.array([[0.6, 0.1], [0.1, 0.2]]), np.array([0.0, 0.1]), np.array([5.0, 2.0])),
            ("right", True): (np.array([[1.0, 0.3], [0.3, 0.4]]), np.array([0.2, 0.0]), np.array([25.0, 6.0])),
            ("right", False): (np.array([[0.5, 0.1], [0.1, 0.25]]), np.array([-0.1, 0.1]), np.array([4.0, 1.5])),
        }
        self.calls = []

    def simplified_leg_terms(self, q5, v5, leg, leg_in_stance):
        self.calls.append((leg, leg_in_stance))
        return self.terms[(leg, leg_in_stance)]


def sample(qd=(0.0, 0.0, 0.0, 0.0), q=(0.3, -0.4, -0.1, -0.2)):
    return SensorSample(0.0, np.array(q, float), np.array(qd, float), np.zeros(4), 0.0, 0.0)


def test_forward_model_law_per_leg_phase():
    model = LegModel()
    ctrl = SimplifiedController(model, SimplifiedParams(friction_scale=0.0))
    tau_int = np.array([9.0, 2.0, -1.0, 0.5, 0.3])
    tau_des = np.array([0.0, 0.5, 0.2, -0.1, 0.0])
    cmd = ctrl.update(sample(), LS, tau_int, tau_des)
    assert model.calls == [("left", True), ("right", False)]
    qdd_star = (tau_int - tau_des) / np.array(TABLE_IV_SINGLE)
    expected = np.empty(4)
    for leg, st, c, j in (("left", True, [1, 2], [0, 1]), ("right", False, [3, 4], [2, 3])):
        M2, b2, g2 = model.terms[(leg, st)]
        expected[j] = (M2 + 1.87 * np.eye(2)) @ qdd_star[c] + b2 + g2 - tau_int[c]
    np.testing.assert_allclose(cmd.torque, expected)
    assert cmd.status == "ok"
    # double stance: both legs use their stance model and the double-stance virtual masses
    model.calls.clear()
    cmd = ctrl.update(sample(), DS, tau_int, tau_des)
    assert model.calls == [("left", True), ("right", True)]
    np.testing.assert_allclose(cmd.qdd, (tau_int - tau_des) / np.array(TABLE_IV_DOUBLE))


def test_friction_compensation_added_in_direction_of_motion():
    model = LegModel()
    qd = np.array([0.4, -0.4, 0.8, -0.8])
    a = SimplifiedController(model).update(sample(qd=qd), LS, np.zeros(5), np.zeros(5)).torque
    b = SimplifiedController(model, SimplifiedParams(friction_scale=0.0)).update(
        sample(qd=qd), LS, np.zeros(5), np.zeros(5)).torque
    assert np.all(np.sign(a - b) == np.sign(qd))


def test_saturates_at_tau_max():
    ctrl = SimplifiedController(LegModel())
    cmd = ctrl.update(sample(), LS, np.array([0, 100.0, 0, 0, 0]), np.zeros(5))
    assert cmd.demand[0] > 80.0 and cmd.torque[0] == 80.0
    assert "saturated" in cmd.reason and ctrl.saturated_ticks == 1


@pytest.mark.parametrize("bad", ["nan", "no_gait", "no_tau"])
def test_bad_inputs_zero_and_flight_decays(bad):
    ctrl = SimplifiedController(LegModel())
    good = ctrl.update(sample(), LS, np.ones(5), np.zeros(5))
    args = [sample(), LS, np.ones(5), np.zeros(5)]
    if bad == "nan":
        args[0] = sample(qd=[np.nan, 0, 0, 0])
    elif bad == "no_gait":
        args[1] = None
    else:
        args[2] = None
    cmd = ctrl.update(*args)
    assert cmd.status == "invalid"
    np.testing.assert_array_equal(cmd.torque, 0.0)
    ctrl.update(sample(), LS, np.ones(5), np.zeros(5))
    fl = [ctrl.update(sample(), GaitView(FLIGHT, False, False, 0.5), None, np.zeros(5)) for _ in range(100)]
    assert fl[0].status == "fallback" and np.all(np.abs(fl[0].torque) <= np.abs(good.torque) + 1e-12)
    assert np.max(np.abs(fl[-1].torque)) < 0.01 * np.max(np.abs(good.torque))


def test_no_drive_is_zero_whatever_the_input():
    ctrl = NoDriveController()
    for args in ((sample(), LS, np.ones(5) * 50, np.zeros(5)), (None, None, None, None)):
        cmd = ctrl.update(*args)
        np.testing.assert_array_equal(cmd.torque, np.zeros(4))
        assert cmd.status == "ok"


def test_c12_simplified_exceeds_limits_where_wecc_stays_feasible():
    """A user pushing the stance-leg knee and hip hard while the hip already moves at 2.9 rad/s: the simplified law
    asks for more than 80 Nm and for a speed beyond 3 rad/s; WECC's QP stays within torque, power and speed."""
    model_mod = pytest.importorskip("exo_estimation.core.model")
    model = model_mod.ExoModel.from_urdf()
    qd = np.array([2.9, -0.5, 0.3, 0.2])
    smp = SensorSample(0.0, np.array([0.2, -0.3, -0.1, -0.2]), qd, np.zeros(4), 0.05, 0.0)
    tau_des = np.zeros(5)
    simplified = SimplifiedController(model)
    wecc = WeccController(model)
    exceeded = 0
    rng = np.random.default_rng(12)
    for _ in range(20):
        tau_int = np.array([0.0, 25.0, -45.0, 5.0, 5.0]) + rng.normal(size=5)
        s_cmd = simplified.update(smp, LS, tau_int, tau_des)
        w_cmd = wecc.update(smp, LS, tau_int, tau_des)
        over_torque = np.any(np.abs(s_cmd.demand) > 80.0)
        over_speed = np.any(np.abs(qd + s_cmd.qdd[1:] * 0.003) > 3.0)
        exceeded += bool(over_torque and over_speed)
        assert w_cmd.status == "ok", w_cmd.reason
        assert np.all(np.abs(w_cmd.torque) <= torque_bound(qd, 80.0, 100.0, 1e-3) + 1e-9)
        assert np.all(np.abs(qd + w_cmd.qdd[1:] * 0.003) <= 3.0 + 1e-3)
    assert exceeded == 20
    assert simplified.saturated_ticks == 20 and simplified.overspeed_ticks == 20


def test_params_from_dict_and_validation():
    p = SimplifiedParams.from_dict({"tau_max": 60.0, "rotor_inertia": 0.0, "other": 3})
    assert p.tau_max == 60.0 and p.rotor_inertia == 0.0
    with pytest.raises(ValueError):
        SimplifiedParams(rotor_inertia=-1.0)
    with pytest.raises(ValueError):
        SimplifiedParams(m_virt_double=(1.0,))
    assert WeccParams().qd_max == 3.0
