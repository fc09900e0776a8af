"""Claim C1 (spec §9.1): identities of the whole-exoskeleton model at random configurations.

Every check compares the model's projections with an independent route: pinocchio's kinetic and potential energy
with the ankle pinned (finite differences), closed-form 2R chains, or finite differences of ankle positions.
"""

import numpy as np
import pinocchio as pin
import pytest
from exo_estimation.core.model import ExoModel, ModelError

RNG = np.random.default_rng(1234)
N_CONFIGS = 12
G0 = 9.81


@pytest.fixture(scope="module")
def model() -> ExoModel:
    return ExoModel.from_urdf()


def random_q5(rng=RNG) -> np.ndarray:
    # walking-like ranges: theta0 +-0.3, hip -0.5..1.0, knee -1.2..-0.05
    return np.array([rng.uniform(-0.3, 0.3), rng.uniform(-0.5, 1.0), rng.uniform(-1.2, -0.05),
                     rng.uniform(-0.5, 1.0), rng.uniform(-1.2, -0.05)])


def random_v5(rng=RNG, scale=1.5) -> np.ndarray:
    return rng.uniform(-scale, scale, 5)


def ankle_world(model: ExoModel, q5, leg: str, base=(0.0, 0.0)) -> np.ndarray:
    """Ankle position from plain forward kinematics of the flight model (independent of the Jacobian code)."""
    m = model.model
    d = m.createData()
    q7 = np.concatenate((base, q5))
    pin.framesForwardKinematics(m, d, q7)
    return d.oMf[m.getFrameId(f"{leg}_ankle")].translation[:2].copy()


def pinned_base(model, q5, stance):
    return -ankle_world(model, q5, stance)


def pinned_base_velocity(model, q5, v5, stance, h=1e-6):
    # base velocity that keeps the stance ankle still: minus the ankle's velocity relative to the hip (FD)
    return -(ankle_world(model, q5 + h * v5, stance) - ankle_world(model, q5 - h * v5, stance)) / (2 * h)


def kinetic_energy_pinned(model, q5, v5, stance):
    m = model.model
    d = m.createData()
    q7 = np.concatenate((pinned_base(model, q5, stance), q5))
    v7 = np.concatenate((pinned_base_velocity(model, q5, v5, stance), v5))
    return pin.computeKineticEnergy(m, d, q7, v7)


def potential_energy_pinned(model, q5, stance):
    m = model.model
    d = m.createData()
    q7 = np.concatenate((pinned_base(model, q5, stance), q5))
    return pin.computePotentialEnergy(m, d, q7)


def composite(model: ExoModel, joint: str):
    """Mass, CoM distance along the link (m, positive down from the proximal joint), inertia about CoM."""
    inertia = model.model.inertias[model.model.getJointId(joint)]
    return inertia.mass, -inertia.lever[1], inertia.inertia[2, 2]


# ------------------------------------------------------------------------------------------------------ basics
def test_flight_mass_matrix_symmetric_positive_definite(model):
    for _ in range(N_CONFIGS):
        q7 = np.concatenate((RNG.uniform(-1, 1, 2), random_q5()))
        M, b, g = model.flight_terms(q7, RNG.uniform(-1, 1, 7))
        assert np.allclose(M, M.T, atol=1e-12)
        assert np.linalg.eigvalsh(M).min() > 1e-4
        # total mass on the translational block, gravity force = m g on y
        assert M[0, 0] == pytest.approx(20.7, abs=1e-9) and M[1, 1] == pytest.approx(20.7, abs=1e-9)
        assert g[1] == pytest.approx(20.7 * G0, rel=1e-12) and g[0] == pytest.approx(0.0, abs=1e-12)


def test_stance_mass_matrix_symmetric_positive_definite(model):
    for _ in range(N_CONFIGS):
        q5, v5 = random_q5(), random_v5()
        for stance in ("left", "right"):
            M, _, _ = model.stance_terms(q5, v5, stance)
            assert np.allclose(M, M.T, atol=1e-12)
            assert np.linalg.eigvalsh(M).min() > 1e-4


def test_total_mass_and_link_lengths():
    m = ExoModel.from_urdf(thigh_length=(0.45, 0.35), shank_length=(0.42, 0.38))
    assert m.total_mass == pytest.approx(20.7, abs=1e-9)
    left, right = m.ankle_positions(np.zeros(5), "left")
    assert np.allclose(left, 0.0)
    assert right == pytest.approx([0.0, (0.45 + 0.42) - (0.35 + 0.38)], abs=1e-12)
    assert m.hip_position(np.zeros(5), "right") == pytest.approx([0.0, 0.73], abs=1e-12)
    # hip flexion swings the leg forward, knee flexion (negative) bends the shank back: ankle behind the knee
    q = np.array([0.0, 0.5, -0.8, 0.0, 0.0])
    hip = m.hip_position(q, "right")
    left_ankle, _ = m.ankle_positions(q, "right")
    knee = hip + 0.45 * np.array([np.sin(0.5), -np.cos(0.5)])
    assert left_ankle - knee == pytest.approx(0.42 * np.array([np.sin(-0.3), -np.cos(-0.3)]), abs=1e-12)


def test_bad_arguments_raise_model_error(model, tmp_path):
    with pytest.raises(ModelError):
        ExoModel.from_urdf(thigh_length=(0.0, 0.39))
    with pytest.raises(ModelError):
        ExoModel.from_urdf(shank_length=(np.nan, 0.4))
    with pytest.raises(ModelError):
        ExoModel.from_urdf(tmp_path / "missing.urdf")
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'/>")
    with pytest.raises(ModelError):
        ExoModel.from_urdf(bad)
    with pytest.raises(ModelError):
        model.stance_terms(np.zeros(4), np.zeros(5), "left")
    with pytest.raises(ModelError):
        model.stance_terms(np.zeros(5), np.zeros(5), "both")
    assert np.array_equal(model.rotor_matrix(), np.diag([0, 1.87, 1.87, 1.87, 1.87]))


# ------------------------------------------------------------------------- stance projections vs energies
@pytest.mark.parametrize("stance", ["left", "right"])
def test_stance_mass_matrix_equals_pinned_kinetic_energy(model, stance):
    for _ in range(N_CONFIGS):
        q5 = random_q5()
        M, _, _ = model.stance_terms(q5, np.zeros(5), stance)
        E = np.eye(5)
        ke = np.array([kinetic_energy_pinned(model, q5, E[i], stance) for i in range(5)])
        for i in range(5):
            assert M[i, i] == pytest.approx(2 * ke[i], rel=1e-6, abs=1e-8)
            for j in range(i + 1, 5):
                kij = kinetic_energy_pinned(model, q5, E[i] + E[j], stance)
                assert M[i, j] == pytest.approx(kij - ke[i] - ke[j], rel=1e-6, abs=1e-7)


@pytest.mark.parametrize("stance", ["left", "right"])
def test_stance_gravity_is_gradient_of_pinned_potential(model, stance):
    h = 1e-6
    for _ in range(N_CONFIGS):
        q5 = random_q5()
        _, _, g = model.stance_terms(q5, np.zeros(5), stance)
        fd = np.array([(potential_energy_pinned(model, q5 + h * e, stance)
                        - potential_energy_pinned(model, q5 - h * e, stance)) / (2 * h) for e in np.eye(5)])
        assert g == pytest.approx(fd, abs=2e-6)


@pytest.mark.parametrize("stance", ["left", "right"])
def test_stance_coriolis_matches_lagrange(model, stance):
    """b = Mdot qdot - 1/2 d/dq (qdot' M qdot), by finite differences of the (energy-checked) M."""
    h = 1e-6
    for _ in range(N_CONFIGS):
        q5, v5 = random_q5(), random_v5()
        _, b, _ = model.stance_terms(q5, v5, stance)
        Mp, _, _ = model.stance_terms(q5 + h * v5, np.zeros(5), stance)
        Mm, _, _ = model.stance_terms(q5 - h * v5, np.zeros(5), stance)
        mdot_v = (Mp - Mm) @ v5 / (2 * h)
        dT = np.zeros(5)
        for k, e in enumerate(np.eye(5)):
            Mkp, _, _ = model.stance_terms(q5 + h * e, np.zeros(5), stance)
            Mkm, _, _ = model.stance_terms(q5 - h * e, np.zeros(5), stance)
            dT[k] = 0.5 * v5 @ (Mkp - Mkm) @ v5 / (2 * h)
        assert b == pytest.approx(mdot_v - dT, abs=1e-5)


def test_fast_bias_paths_equal_full_terms(model):
    for _ in range(N_CONFIGS):
        q5, v5 = random_q5(), random_v5()
        for stance in ("left", "right"):
            _, b, g = model.stance_terms(q5, v5, stance)
            assert model.stance_bias(q5, v5, stance) == pytest.approx(b + g, abs=1e-10)
            _, b2, g2 = model.simplified_leg_terms(q5, v5, stance, stance == "left")
            assert model.simplified_leg_bias(q5, v5, stance, stance == "left") == pytest.approx(b2 + g2, abs=1e-10)
        # fresh model, other call order: no stale cache
        fresh = ExoModel.from_urdf()
        assert fresh.stance_bias(q5, v5, "right") == pytest.approx(model.stance_bias(q5, v5, "right"), abs=1e-12)


def test_cache_does_not_leak_between_samples(model):
    q1, v1, q2, v2 = random_q5(), random_v5(), random_q5(), random_v5()
    a = model.stance_terms(q1, v1, "left")
    model.stance_terms(q2, v2, "left")
    b = model.stance_terms(q1.copy(), v1.copy(), "left")
    for x, y in zip(a, b):
        assert np.array_equal(x, y)
    fresh = ExoModel.from_urdf().stance_terms(q1, v1, "left")
    for x, y in zip(a, fresh):
        assert np.allclose(x, y, atol=1e-12)


# ------------------------------------------------------------------------------- Jacobians, App. C and D
def test_other_ankle_jacobian_by_finite_differences(model):
    h = 1e-6
    for _ in range(N_CONFIGS):
        q5 = random_q5()
        J_r_ls = model.other_ankle_jacobian(q5, "left")
        J_l_rs = model.other_ankle_jacobian(q5, "right")
        assert np.allclose(J_l_rs, -J_r_ls, atol=1e-14)  # C1: J_l^(rs) = -J_r^(ls)
        fd = np.column_stack([(model.ankle_positions(q5 + h * e, "left")[1]
                               - model.ankle_positions(q5 - h * e, "left")[1]) / (2 * h) for e in np.eye(5)])
        assert J_r_ls == pytest.approx(fd, abs=1e-7)


def closed_chain_velocity(J, rng=RNG):
    # q-dot in the null space of the other-ankle Jacobian (both ankles still: closed chain, DESIGN.md)
    _, _, Vt = np.linalg.svd(J)
    H = Vt[2:].T
    return H @ rng.uniform(-1, 1, 3), H


def test_38_double_stance_identity_with_closed_chain_motion(model):
    """App. D (37)-(38): H'(M q'' + b + g) is the same in ls, rs and ds(alpha) for closed-chain motion."""
    h = 1e-6
    for _ in range(N_CONFIGS):
        q5 = random_q5()
        J = model.other_ankle_jacobian(q5, "left")
        v5, H = closed_chain_velocity(J)
        assert np.abs(J @ v5).max() < 1e-12
        # closed-chain acceleration: J q'' = -Jdot qdot (Jdot by finite differences), plus a null-space part
        Jdot_v = (model.other_ankle_jacobian(q5 + h * v5, "left") - model.other_ankle_jacobian(q5 - h * v5, "left")
                  ) @ v5 / (2 * h)
        qdd = -np.linalg.pinv(J) @ Jdot_v + H @ RNG.uniform(-2, 2, 3)
        Ml, bl, gl = model.stance_terms(q5, v5, "left")
        Mr, br, gr = model.stance_terms(q5, v5, "right")
        xl = H.T @ (Ml @ qdd + bl + gl)
        xr = H.T @ (Mr @ qdd + br + gr)
        assert xl == pytest.approx(xr, abs=1e-6)
        assert H.T @ gl == pytest.approx(H.T @ gr, abs=1e-9)  # gravity alone: any configuration
        for alpha in (0.0, 0.3, 0.77, 1.0):
            Md, bd, gd = model.double_stance_terms(q5, v5, alpha)
            assert H.T @ (Md @ qdd + bd + gd) == pytest.approx(xl, abs=1e-6)


def test_38_fails_without_closed_chain_velocities(model):
    """The identity needs closed-chain velocities (DESIGN.md): the check above is not vacuous."""
    q5 = random_q5()
    J = model.other_ankle_jacobian(q5, "left")
    _, H = closed_chain_velocity(J)
    v5 = np.linalg.pinv(J) @ np.array([1.0, 0.5])  # relative ankle velocity 1.1 m/s
    Ml, bl, gl = model.stance_terms(q5, v5, "left")
    Mr, br, gr = model.stance_terms(q5, v5, "right")
    assert np.abs(H.T @ (bl - br)).max() > 1e-2


def test_39_to_43_alpha_splits_gravity_like_vertical_grf(model):
    mg = model.total_mass * G0
    for _ in range(N_CONFIGS):
        q5 = random_q5()
        fp = model.flight_pass(q5, np.zeros(5))
        g_hat = fp.g[2:]
        Jl, Jr = model.ankle_jacobians(q5)
        _, _, g_ls = model.stance_terms(q5, np.zeros(5), "left")
        _, _, g_rs = model.stance_terms(q5, np.zeros(5), "right")
        assert g_ls == pytest.approx(g_hat - Jl[1] * mg, abs=1e-9)  # (39)
        assert g_rs == pytest.approx(g_hat - Jr[1] * mg, abs=1e-9)
        for alpha in RNG.uniform(0, 1, 3):
            _, _, g_ds = model.double_stance_terms(q5, np.zeros(5), alpha)
            f_ly, f_ry = alpha * mg, (1 - alpha) * mg  # (8) with F_ly + F_ry = m g
            assert g_ds == pytest.approx(g_hat - Jl[1] * f_ly - Jr[1] * f_ry, abs=1e-9)  # (40) = (7)


def two_link_hanging(m1, c1, I1, m2, c2, I2, l1, th0, qh, qk, g0=G0):
    """Closed-form 2R pendulum hanging from a fixed hip (swing leg, App. C)."""
    p1, p2 = th0 + qh, th0 + qh + qk
    A = np.array([[1.0, 0.0], [1.0, 1.0]])  # absolute angles from [hip, knee]
    Mp = np.array([[I1 + m1 * c1**2 + m2 * l1**2, m2 * l1 * c2 * np.cos(p2 - p1)],
                   [m2 * l1 * c2 * np.cos(p2 - p1), I2 + m2 * c2**2]])
    g = np.array([m1 * g0 * c1 * np.sin(p1) + m2 * g0 * (l1 * np.sin(p1) + c2 * np.sin(p2)),
                  m2 * g0 * c2 * np.sin(p2)])
    return A.T @ Mp @ A, g


def two_link_inverted(m1, c1, I1, m2, c2, I2, l1, l2, th0, qh, qk, g0=G0):
    """Closed-form inverted 2R chain standing on a pinned ankle (stance leg, App. C)."""
    p1, p2 = th0 + qh, th0 + qh + qk
    A = np.array([[1.0, 0.0], [1.0, 1.0]])
    d1, d2 = l1 - c1, l2 - c2  # thigh CoM from the knee, shank CoM from the ankle
    Mp = np.array([[I1 + m1 * d1**2, m1 * l2 * d1 * np.cos(p1 - p2)],
                   [m1 * l2 * d1 * np.cos(p1 - p2), I2 + m2 * d2**2 + m1 * l2**2]])
    g_abs = np.array([-m1 * g0 * d1 * np.sin(p1), -(m2 * d2 + m1 * l2) * g0 * np.sin(p2)])  # dV/d(absolute)
    return A.T @ Mp @ A, A.T @ g_abs


def coriolis_fd(Mfun, q, qd, h=1e-6):
    mdot_v = (Mfun(q + h * qd) - Mfun(q - h * qd)) @ qd / (2 * h)
    dT = np.array([0.5 * qd @ (Mfun(q + h * e) - Mfun(q - h * e)) @ qd / (2 * h) for e in np.eye(2)])
    return mdot_v - dT


@pytest.mark.parametrize("leg", ["left", "right"])
def test_simplified_legs_match_closed_form_2r_chains(model, leg):
    m1, c1, I1 = composite(model, f"{leg}_hip")
    m2, c2, I2 = composite(model, f"{leg}_knee")
    assert m1 == pytest.approx(2.84) and m2 == pytest.approx(2.36)  # spec §7 composites
    l1, l2 = 0.39, 0.40
    i, k = (1, 2) if leg == "left" else (3, 4)
    for _ in range(N_CONFIGS):
        q5, v5 = random_q5(), random_v5()
        th0 = q5[0]
        qd = v5[[i, k]]
        # swing: hanging pendulum
        M2, b2, g2 = model.simplified_leg_terms(q5, v5, leg, leg_in_stance=False)
        Mc, gc = two_link_hanging(m1, c1, I1, m2, c2, I2, l1, th0, q5[i], q5[k])
        assert M2 == pytest.approx(Mc, abs=1e-9) and g2 == pytest.approx(gc, abs=1e-9)
        bc = coriolis_fd(lambda x, t=th0: two_link_hanging(m1, c1, I1, m2, c2, I2, l1, t, *x)[0], q5[[i, k]], qd)
        assert b2 == pytest.approx(bc, abs=1e-6)
        # stance: inverted chain on the ankle
        M2, b2, g2 = model.simplified_leg_terms(q5, v5, leg, leg_in_stance=True)
        Mc, gc = two_link_inverted(m1, c1, I1, m2, c2, I2, l1, l2, th0, q5[i], q5[k])
        assert M2 == pytest.approx(Mc, abs=1e-9) and g2 == pytest.approx(gc, abs=1e-9)
        bc = coriolis_fd(lambda x, t=th0: two_link_inverted(m1, c1, I1, m2, c2, I2, l1, l2, t, *x)[0], q5[[i, k]], qd)
        assert b2 == pytest.approx(bc, abs=1e-6)


@pytest.mark.parametrize("stance", ["left", "right"])
def test_35_36_whole_body_vs_simplified(model, stance):
    """(35): swing-leg g and M blocks equal the simplified ones. (36): the stance difference is the weight of
    the backpack + swing leg acting through the hip: m_other g d(y_hip)/dq_stance."""
    swing = "right" if stance == "left" else "left"
    st = [1, 2] if stance == "left" else [3, 4]
    sw = [3, 4] if stance == "left" else [1, 2]
    m_other = model.total_mass - 2.84 - 2.36
    assert m_other == pytest.approx(15.5)
    for _ in range(N_CONFIGS):
        q5 = random_q5()
        v5 = np.zeros(5)
        v5[sw] = RNG.uniform(-1, 1, 2)  # only the swing leg moves: b blocks comparable too
        M, b, g = model.stance_terms(q5, v5, stance)
        M_sw, b_sw, g_sw = model.simplified_leg_terms(q5, v5, swing, leg_in_stance=False)
        assert g[sw] == pytest.approx(g_sw, abs=1e-9)
        assert M[np.ix_(sw, sw)] == pytest.approx(M_sw, abs=1e-9)
        assert b[sw] == pytest.approx(b_sw, abs=1e-9)
        _, _, g_st = model.simplified_leg_terms(q5, v5, stance, leg_in_stance=True)
        p1 = q5[0] + q5[st[0]]
        p2 = p1 + q5[st[1]]
        dy_hip = np.array([-0.39 * np.sin(p1) - 0.40 * np.sin(p2), -0.40 * np.sin(p2)])
        assert g[st] - g_st == pytest.approx(m_other * G0 * dy_hip, abs=1e-9)
