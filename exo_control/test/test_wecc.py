"""WECC core: claim C10 (limits never violated; analytic solution when no limit is active), the fixed-pattern
warm-started OSQP problem, velocity-bound clamping, the fallback path, friction sign and bad inputs."""

import math

import numpy as np
import pytest
from exo_common.samples import SensorSample
from exo_control.core.torque_cmd import (
    DOUBLE_STANCE,
    FLIGHT,
    LEFT_STANCE,
    RIGHT_STANCE,
    TABLE_IV_DOUBLE,
    TABLE_IV_SINGLE,
    GaitView,
    VirtualMass,
    VirtualMassSchedule,
    torque_bound,
)
from exo_control.core.wecc import WeccController, WeccParams

G = 1.87


class RandomModel:
    """Stand-in for ExoModel with chosen (M, b, g): lets the tests control which limits become active."""

    def __init__(self, rng, scale_bg=20.0):
        self.rng = rng
        self.scale_bg = scale_bg
        self.draw()

    def draw(self):
        a = self.rng.normal(size=(5, 5))
        self.M = a @ a.T / 5 + np.diag([8.0, 2.0, 0.5, 2.0, 0.5])
        self.b = self.rng.normal(size=5)
        self.g = self.rng.normal(size=5) * self.scale_bg
        self.calls = []

    def rotor_matrix(self):
        return np.diag([0.0, G, G, G, G])

    def stance_terms(self, q5, v5, stance):
        self.calls.append(stance)
        return self.M, self.b, self.g

    def double_stance_terms(self, q5, v5, alpha):
        self.calls.append(("ds", alpha))
        return self.M, self.b, self.g


def sample(qd=(0.0, 0.0, 0.0, 0.0), q=(0.3, -0.4, -0.1, -0.2), pitch=0.05, pitch_rate=0.0):
    return SensorSample(0.0, np.array(q, float), np.array(qd, float), np.zeros(4), pitch, pitch_rate)


LS = GaitView(LEFT_STANCE, True, False, 1.0)
RS = GaitView(RIGHT_STANCE, False, True, 0.0)
DS = GaitView(DOUBLE_STANCE, True, True, 0.4)


def analytic(model, ctrl, smp, gait, tau_int, tau_des):
    """§4.3 unconstrained check: q̈ = q̈* + m0 (β0 − m0ᵀq̈*)/(m0ᵀm0), τ from rows 1..4 of (24)."""
    Mt = model.M + model.rotor_matrix()
    mv = np.array(TABLE_IV_DOUBLE if gait.state == DOUBLE_STANCE else TABLE_IV_SINGLE)
    qdd_star = (tau_int - tau_des) / mv
    b_eom = -model.b - model.g + tau_int
    b_eom[1:] -= ctrl.friction.compensation(smp.qd)
    m0 = Mt[0]
    qdd = qdd_star + m0 * (b_eom[0] - m0 @ qdd_star) / (m0 @ m0)
    return qdd, (Mt @ qdd - b_eom)[1:]


@pytest.mark.parametrize("gait", [LS, RS, DS], ids=["ls", "rs", "ds"])
def test_c10_matches_analytic_projection_when_no_limit_active(gait):
    rng = np.random.default_rng(10)
    model = RandomModel(rng, scale_bg=5.0)
    ctrl = WeccController(model, WeccParams(eps_tau=1e-9, osqp_eps_abs=1e-7, osqp_eps_rel=1e-7))
    checked = 0
    for _ in range(60):
        model.draw()
        smp = sample(qd=rng.uniform(-1.0, 1.0, 4))
        tau_int = rng.normal(size=5) * 3.0
        tau_des = rng.normal(size=5) * 1.0
        qdd, tau = analytic(model, ctrl, smp, gait, tau_int, tau_des)
        lo, hi = ctrl.velocity_bounds(smp.qd)
        bound = torque_bound(smp.qd, 80.0, 100.0, 1e-3)
        if np.any(np.abs(tau) > 0.95 * bound) or np.any(qdd[1:] < lo * 0.95) or np.any(qdd[1:] > hi * 0.95):
            continue   # a limit would be active: not this test's case
        cmd = ctrl.update(smp, gait, tau_int, tau_des)
        assert cmd.status == "ok", cmd.reason
        np.testing.assert_allclose(cmd.qdd, qdd, atol=2e-3)
        np.testing.assert_allclose(cmd.torque, tau, atol=2e-2)
        checked += 1
    assert checked >= 40
    assert ctrl.counters.ok == checked


@pytest.mark.parametrize("slack", ["off", "fallback", "always"])
def test_c10_limits_never_violated_over_random_inputs(slack):
    rng = np.random.default_rng(11)
    model = RandomModel(rng)
    p = WeccParams(velocity_slack=slack)
    ctrl = WeccController(model, p)
    gaits = [LS, RS, DS]
    active = 0
    for k in range(400):
        model.draw()
        qd = rng.uniform(-3.0, 3.0, 4)
        smp = sample(qd=qd)
        tau_int = rng.normal(size=5) * rng.choice([2.0, 30.0, 150.0])
        tau_des = rng.normal(size=5) * 5.0
        cmd = ctrl.update(smp, gaits[k % 3], tau_int, tau_des)
        bound = torque_bound(qd, p.tau_max, p.p_max, p.eps_v)
        assert np.all(np.isfinite(cmd.torque))
        assert np.all(np.abs(cmd.torque) <= bound + 1e-9), (cmd, bound)          # (25), (26)
        assert np.all(np.abs(cmd.torque * qd) <= p.p_max + 1e-6)
        if cmd.status == "ok" and slack != "always":
            next_qd = qd + cmd.qdd[1:] * p.dt
            assert np.all(np.abs(next_qd) <= p.qd_max + 1e-3), next_qd           # (27)
            # (24) holds: (M + G) q̈ − Sᵀτ = b_EOM
            b_eom = -model.b - model.g + tau_int
            b_eom[1:] -= ctrl.friction.compensation(qd)
            resid = (model.M + model.rotor_matrix()) @ cmd.qdd - np.concatenate(([0.0], cmd.demand)) - b_eom
            assert np.max(np.abs(resid)) < 0.05 * (1 + np.max(np.abs(b_eom)))
        if np.any(np.abs(cmd.torque) >= bound - 1e-6):
            active += 1
    assert active > 20          # the random inputs did drive the QP into its limits
    c = ctrl.counters
    assert c.ticks == 400 and c.ok + c.slack + c.hold == 400


def test_fixed_pattern_and_warm_start():
    rng = np.random.default_rng(3)
    model = RandomModel(rng)
    ctrl = WeccController(model)
    solver = ctrl._hard.solver
    smp = sample(qd=[0.2, -0.1, 0.3, 0.0])
    tau_int = np.array([1.0, 2.0, -1.0, 0.5, 0.3])
    first = ctrl.update(smp, LS, tau_int, np.zeros(5))
    again = ctrl.update(smp, LS, tau_int, np.zeros(5))
    assert ctrl._hard.solver is solver                       # set up once
    assert again.qp_iterations <= first.qp_iterations        # warm start from the previous solution
    np.testing.assert_allclose(again.torque, first.torque, atol=1e-3)
    # a zero M entry keeps its place in the pattern: the value update still solves correctly
    model.M = np.diag(np.diag(model.M))
    cmd = ctrl.update(smp, LS, tau_int, np.zeros(5))
    qdd, tau = analytic(model, ctrl, smp, LS, tau_int, np.zeros(5))
    np.testing.assert_allclose(cmd.torque, tau, atol=5e-2)


def test_velocity_bounds_clamped_never_invert():
    ctrl = WeccController(RandomModel(np.random.default_rng(0)))
    qd = np.array([4.0, -5.0, 2.9, 0.0])
    lo, hi = ctrl.velocity_bounds(qd)
    assert np.all(lo <= 0.0) and np.all(hi >= 0.0) and np.all(lo < hi)
    assert hi[0] == 0.0 and lo[1] == 0.0            # beyond the limit: no further acceleration that way
    np.testing.assert_allclose(hi[2], (3.0 - 2.9) / 0.003)
    # the raw (27) bound would demand -333 rad/s^2 at joint 0 (infeasible with 80 Nm); clamped, the QP solves
    rng = np.random.default_rng(5)
    model = RandomModel(rng, scale_bg=2.0)
    ctrl = WeccController(model, WeccParams(velocity_slack="off"))
    cmd = ctrl.update(sample(qd=[3.5, 0.0, 0.0, 0.0]), LS, np.array([0.0, 5.0, 0.0, 0.0, 0.0]), np.zeros(5))
    assert cmd.status == "ok", cmd.reason
    assert cmd.qdd[1] <= 1e-3                         # not accelerating further beyond q̇_max


def infeasible_inputs():
    """Joint 0 at 2.999 rad/s (may gain 0.33 rad/s^2 at most) pushed hard forward by the user: no torque within
    80 Nm can keep (27)."""
    return sample(qd=[2.999, 0.0, 0.0, 0.0]), np.array([0.0, 600.0, 0.0, 0.0, 0.0])


def test_fallback_hold_when_qp_infeasible_and_slack_off():
    rng = np.random.default_rng(6)
    model = RandomModel(rng, scale_bg=2.0)
    ctrl = WeccController(model, WeccParams(velocity_slack="off"))
    good = ctrl.update(sample(qd=[0.5, 0, 0, 0]), LS, np.array([0.0, 3.0, 1.0, 0.0, 0.0]), np.zeros(5))
    assert good.status == "ok"
    smp, tau_int = infeasible_inputs()
    bound = torque_bound(smp.qd, 80.0, 100.0, 1e-3)
    cmds = [ctrl.update(smp, LS, tau_int, np.zeros(5)) for _ in range(40)]
    assert all(c.status == "fallback" for c in cmds)
    assert "infeasible" in cmds[0].reason
    decay = math.exp(-0.003 / 0.05)
    np.testing.assert_allclose(cmds[0].torque, np.clip(good.torque * decay, -bound, bound), atol=1e-9)
    assert np.all(np.abs(cmds[-1].torque) < np.abs(cmds[0].torque) + 1e-12)
    assert np.max(np.abs(cmds[-1].torque)) < 0.15 * max(np.max(np.abs(good.torque)), 1e-9) + 1e-9
    assert ctrl.counters.hold == 40 and ctrl.counters.slack == 0
    assert "infeasible" in ctrl.counters.last_failure
    # recovery: good data gives 'ok' again
    assert ctrl.update(sample(qd=[0.5, 0, 0, 0]), LS, np.array([0.0, 3.0, 1.0, 0.0, 0.0]), np.zeros(5)).status == "ok"


def test_fallback_slackened_qp_when_infeasible():
    rng = np.random.default_rng(6)
    model = RandomModel(rng, scale_bg=2.0)
    ctrl = WeccController(model, WeccParams(velocity_slack="fallback"))
    smp, tau_int = infeasible_inputs()
    cmd = ctrl.update(smp, LS, tau_int, np.zeros(5))
    assert cmd.status == "fallback" and "slackened" in cmd.reason
    bound = torque_bound(smp.qd, 80.0, 100.0, 1e-3)
    assert np.all(np.abs(cmd.torque) <= bound + 1e-9)
    assert cmd.torque[0] == pytest.approx(-bound[0], abs=1e-3)  # brakes as hard as the power limit allows
    assert ctrl.counters.slack == 1 and ctrl.counters.hold == 0


def test_fallback_hold_when_solver_fails():
    model = RandomModel(np.random.default_rng(7))
    ctrl = WeccController(model, WeccParams(osqp_max_iter=1, velocity_slack="off"))
    cmd = ctrl.update(sample(qd=[0.1, 0.2, 0.0, 0.0]), LS, np.ones(5), np.zeros(5))
    assert cmd.status == "fallback" and "maximum iterations" in cmd.reason
    np.testing.assert_array_equal(cmd.torque, np.zeros(4))   # nothing feasible yet: zero
    assert ctrl.counters.hold == 1


def test_flight_holds_and_decays_to_zero():
    model = RandomModel(np.random.default_rng(8), scale_bg=2.0)
    ctrl = WeccController(model)
    good = ctrl.update(sample(), LS, np.array([0.0, 4.0, 2.0, -1.0, 1.0]), np.zeros(5))
    assert good.status == "ok" and np.max(np.abs(good.torque)) > 1.0
    fl = GaitView(FLIGHT, False, False, 0.5)
    cmds = [ctrl.update(sample(), fl, None, np.zeros(5)) for _ in range(200)]  # no estimate in flight
    assert all(c.status == "fallback" and "flight" in c.reason for c in cmds)
    assert np.max(np.abs(cmds[-1].torque)) < 1e-4 * np.max(np.abs(good.torque))
    assert ctrl.counters.flight == 200


def test_friction_compensation_has_the_physical_sign():
    """§10 item 3: the motor ADDS c0 sign(q̇) + c1 q̇ (in the direction of motion)."""
    model = RandomModel(np.random.default_rng(9), scale_bg=2.0)
    qd = np.array([0.5, -0.5, 1.0, -1.0])
    with_f = WeccController(model, WeccParams(eps_tau=1e-9)).update(sample(qd=qd), LS, np.ones(5), np.zeros(5))
    without = WeccController(model, WeccParams(eps_tau=1e-9, friction_scale=0.0)).update(
        sample(qd=qd), LS, np.ones(5), np.zeros(5))
    expected = np.array([5.01, 4.30, 3.26, 4.45]) * np.tanh(qd / 0.02) + np.array([4.58, 3.25, 4.67, 5.16]) * qd
    np.testing.assert_allclose(with_f.torque - without.torque, expected, atol=2e-2)
    assert np.all(np.sign(with_f.torque - without.torque) == np.sign(qd))


def test_model_selected_by_gait_state():
    model = RandomModel(np.random.default_rng(1))
    ctrl = WeccController(model)
    for gait in (LS, RS, DS):
        ctrl.update(sample(), gait, np.zeros(5), np.zeros(5))
    assert model.calls == ["left", "right", ("ds", 0.4)]


def test_virtual_mass_schedule_and_blend():
    vm = VirtualMass(VirtualMassSchedule(), 0.003)
    e = np.ones(5)
    np.testing.assert_allclose(vm.desired_acceleration(LEFT_STANCE, e, np.zeros(5)), 1 / np.array(TABLE_IV_SINGLE))
    np.testing.assert_allclose(vm.desired_acceleration(DOUBLE_STANCE, 2 * e, e), 1 / np.array(TABLE_IV_DOUBLE))
    blended = VirtualMass(VirtualMassSchedule(blend_time=0.05), 0.003)
    blended.diagonal(LEFT_STANCE)
    m1 = blended.diagonal(DOUBLE_STANCE)
    assert np.all(m1 > np.array(TABLE_IV_SINGLE)) and np.all(m1 < np.array(TABLE_IV_DOUBLE))
    for _ in range(200):
        m = blended.diagonal(DOUBLE_STANCE)
    np.testing.assert_allclose(m, TABLE_IV_DOUBLE, rtol=1e-4)


@pytest.mark.parametrize("case", ["nan_sample", "inf_velocity", "no_gait", "bad_alpha", "nan_tau_int",
                                  "short_tau_int", "no_desired"])
def test_bad_inputs_give_zero_invalid_command(case):
    model = RandomModel(np.random.default_rng(2))
    ctrl = WeccController(model)
    smp, gait, ti, td = sample(qd=[0.3, 0.2, 0.1, 0.0]), LS, np.ones(5), np.zeros(5)
    ok = ctrl.update(smp, gait, ti, td)
    assert ok.status == "ok"
    if case == "nan_sample":
        smp = sample(q=[np.nan, 0, 0, 0])
    elif case == "inf_velocity":
        smp = sample(qd=[0, np.inf, 0, 0])
    elif case == "no_gait":
        gait = None
    elif case == "bad_alpha":
        gait = GaitView(DOUBLE_STANCE, True, True, float("nan"))
    elif case == "nan_tau_int":
        ti = np.array([0, 1, np.nan, 0, 0])
    elif case == "short_tau_int":
        ti = np.ones(4)
    elif case == "no_desired":
        td = None
    cmd = ctrl.update(smp, gait, ti, td)
    assert cmd.status == "invalid" and cmd.reason
    np.testing.assert_array_equal(cmd.torque, np.zeros(4))
    assert ctrl.counters.invalid == 1
    # recovers with good data, without reusing the torque from before the bad data in a later fallback
    assert ctrl.update(sample(qd=[0.3, 0.2, 0.1, 0.0]), LS, np.ones(5), np.zeros(5)).status == "ok"


def test_params_validation():
    with pytest.raises(ValueError):
        WeccParams(m_virt_single=(1, 2, 3))
    with pytest.raises(ValueError):
        WeccParams(tau_max=-1)
    with pytest.raises(ValueError):
        WeccParams(velocity_slack="sometimes")
    with pytest.raises(ValueError):
        WeccParams(friction_coulomb=(-1, 0, 0, 0))
    p = WeccParams.from_dict({"tau_max": 70.0, "unknown_key": 1, "m_virt_single": [2, 0.7, 0.5, 0.7, 0.5]})
    assert p.tau_max == 70.0 and p.m_virt_single == TABLE_IV_SINGLE


def test_with_the_exo_model():
    """The real model (exo_estimation): at a standing posture with no limit active WECC equals the projection."""
    model_mod = pytest.importorskip("exo_estimation.core.model")
    model = model_mod.ExoModel.from_urdf()
    ctrl = WeccController(model, WeccParams(eps_tau=1e-9, osqp_eps_abs=1e-7, osqp_eps_rel=1e-7))
    rng = np.random.default_rng(4)
    for gait, stance in ((LS, "left"), (RS, "right")):
        smp = sample(q=[0.2, -0.3, -0.1, -0.2], qd=rng.uniform(-0.5, 0.5, 4), pitch_rate=0.1)
        M, b, g = model.stance_terms(smp.q5, smp.qd5, stance)
        tau_int = g * 0.5 + rng.normal(size=5)
        cmd = ctrl.update(smp, gait, tau_int, np.zeros(5))
        fake = type("F", (), {})()
        fake.M, fake.b, fake.g, fake.rotor_matrix = M, b, g, model.rotor_matrix
        qdd, tau = analytic(fake, ctrl, smp, gait, tau_int, np.zeros(5))
        assert cmd.status == "ok"
        np.testing.assert_allclose(cmd.torque, tau, atol=5e-2)
