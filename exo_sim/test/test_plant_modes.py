"""Checks of the plant's optional modes (issue 3, point 1): compliant cuffs and the compliant transmission.

Each test computes what the mode promises from the plant's state with its own means (pinocchio segment angles and
Jacobians, the configured stiffness and damping) rather than by re-reading the plant's code paths, and each one
fails if the mode is wired wrong (sign, mapping, tick averaging, a missing energy term). Quick: the whole file
runs in about 15 s on a loaded 2-core machine.
"""

import math

import numpy as np
import pinocchio as pin
import pytest
from exo_sim.core.batch import ZeroTorque, run_trial
from exo_sim.core.plant import (
    EVENT_LEFT_HEEL_STRIKE,
    EVENT_LEFT_TOE_OFF,
    EVENT_RIGHT_HEEL_STRIKE,
    EVENT_RIGHT_TOE_OFF,
    ExoSim,
    SimConfig,
)

# the person's segments in the order of cuff_stiffness: backpack (trunk), L thigh, L shank, R thigh, R shank; each
# exo segment is the body moved by this joint (joint 1 = the planar base composite, whose body is the backpack)
SEGMENT_JOINTS = (None, "left_hip", "left_knee", "right_hip", "right_knee")
NO_HUMAN = dict(human_joint_stiffness=[0.0] * 4, human_joint_damping=[0.0] * 4, human_backpack_stiffness=0.0,
                human_backpack_damping=0.0, human_learning_rate=0.0, human_feedforward="none")


def exo_segments(sim: ExoSim, q: np.ndarray, v: np.ndarray):
    """Absolute angles [5], angular rates [5] and angular-velocity Jacobian rows [5, 7] of the exo's backpack,
    thighs and shanks, from pinocchio's placements (independent of the plant's own angle map)."""
    model = sim.model
    data = model.createData()
    pin.computeJointJacobians(model, data, q)
    ang, rows = [], []
    for name in SEGMENT_JOINTS:
        jid = 1 if name is None else model.getJointId(name)
        R = data.oMi[jid].rotation
        ang.append(math.atan2(R[1, 0], R[0, 0]))
        rows.append(pin.getJointJacobian(model, data, jid, pin.LOCAL_WORLD_ALIGNED)[5])   # ω_z row
    Jw = np.array(rows)
    return np.array(ang), Jw @ v, Jw


class ConstantTorque:
    name = "constant"

    def __init__(self, tau):
        self.tau = np.asarray(tau, float)

    def reset(self):
        pass

    def update(self, sample):
        return self.tau


class SineTorque:
    """Smooth torques of 10-25 Nm at 0.8-2 Hz on the four joints (a drive exercising the transmission)."""

    name = "sine"

    def reset(self):
        pass

    def update(self, sample):
        t = sample.t
        return np.array([25.0 * math.sin(2 * math.pi * t), -15.0 * math.sin(3 * math.pi * t),
                         20.0 * math.sin(1.6 * math.pi * t + 1.0), 10.0 * math.sin(4 * math.pi * t)])


def rms(x, axis=0):
    return np.sqrt(np.mean(np.square(x), axis=axis))


# ==========================================================================================================
# compliant cuffs
# ==========================================================================================================
def test_cuffs_interaction_torque_is_the_cuff_spring_damper_torque():
    """τ_int = Σ_i J_ω,iᵀ c_i with c_i = K_c,i (φ_i − θ_i) + D_c,i (φ̇_i − θ̇_i): the cuff torque on exo segment i
    as generalized forces on [θ0, LH, LK, RH, RK]. One substep per tick (1 kHz), so the tick value is the
    substep's and must match to rounding, through a walking trial with the no-drive exo."""
    cfg = SimConfig(human_mode="cuffs", drives_enabled=False, control_rate=1000.0, internal_rate=1000.0)
    sim = ExoSim(cfg)
    assert sim.substeps == 1
    sim.reset()
    Kc, Dc = np.array(cfg.cuff_stiffness), np.array(cfg.cuff_damping)
    worst, peak, human_gap = 0.0, 0.0, 0.0
    for _ in range(int(1.5 / sim.dt)):
        q, v, phi, phid = sim.q.copy(), sim.v.copy(), sim.phi.copy(), sim.phid.copy()
        sim.step(np.zeros(4))
        theta, theta_d, Jw = exo_segments(sim, q, v)
        assert np.allclose(Jw[:, :2], 0.0)               # a pure rotation does no work on the base translation
        cuff = Kc * (phi - theta) + Dc * (phid - theta_d)
        expected = Jw[:, 2:].T @ cuff
        tr = sim.truth
        worst = max(worst, float(np.abs(tr.interaction_torque - expected).max()))
        peak = max(peak, float(np.abs(expected).max()))
        human_gap = max(human_gap, float(np.abs(tr.interaction_torque - tr.human_torque).max()))
    assert not sim.fallen
    assert peak > 20.0                   # the cuffs carry the gait's torques (tens of Nm)
    assert worst < 1e-9 * peak
    assert human_gap > 1.0               # and they are not the human torque: the person's segments have inertia


def test_cuffs_transmit_the_human_torque_at_rest():
    """Standing still (default 333 Hz, 3 substeps averaged per tick), the person's segments do not accelerate,
    so the cuffs pass the human joint torques and backpack moment through unchanged: τ_int = τ_h in the same
    generalized-force convention as the torque-source human (spec §9.2)."""
    sim = ExoSim(SimConfig(human_mode="cuffs", gait="stand"))
    log = run_trial(sim, ZeroTorque(), 2.0, progress=False)
    assert not sim.fallen
    last = slice(-50, None)
    tau_int = log.truth["interaction_torque"][last].mean(axis=0)
    tau_h = log.truth["human_torque"][last].mean(axis=0)
    assert np.abs(tau_h).max() > 5.0     # the person holds the exo's posture against gravity and friction
    assert np.allclose(tau_int, tau_h, atol=0.05), (tau_int, tau_h)


def _cuff_vs_rigid_walk(scale: float, rate: float, duration: float = 1.0):
    """RMS joint-angle [deg] and interaction-torque [Nm] differences between a cuffs walk (cuff stiffness 1905 /
    scale, segment inertia default * scale: same damping ratio with the reference 9.47 Nm s/rad) and the rigid
    torque-source human at the same internal rate."""
    base = dict(drives_enabled=False, internal_rate=rate)
    inertia = list(np.array(SimConfig().human_segment_inertia) * scale)
    rigid = run_trial(ExoSim(SimConfig(**base)), ZeroTorque(), duration, progress=False)
    cuffs = run_trial(ExoSim(SimConfig(human_mode="cuffs", cuff_stiffness=[1905.0 / scale] * 5,
                                       human_segment_inertia=inertia, **base)), ZeroTorque(), duration,
                      progress=False)
    assert not rigid.meta["fallen"] and not cuffs.meta["fallen"]
    dq = np.degrees(rms(cuffs.truth["q"][:, 2:] - rigid.truth["q"][:, 2:])).max()
    dtau = rms(cuffs.truth["interaction_torque"] - rigid.truth["interaction_torque"]).max()
    return dq, dtau


def test_stiff_light_cuffs_approach_the_rigid_human():
    """The torque-source human is the limit of stiff cuffs on massless person segments. Scaling the cuff
    stiffness by 10 and the segment inertia by 1/10 (cuff mode 10x faster, same damping ratio; 10 kHz to resolve
    it) brings the walking trajectory about 10x closer to the rigid human's (measured: 1.1 -> 0.15 deg RMS)."""
    dq_ref, dtau_ref = _cuff_vs_rigid_walk(1.0, 1000.0)
    dq_stiff, dtau_stiff = _cuff_vs_rigid_walk(0.1, 10000.0)
    assert dq_ref > 0.2                  # the reference cuffs are noticeably compliant
    assert dq_stiff < 0.25 * dq_ref, (dq_stiff, dq_ref)
    assert dq_stiff < 0.3
    assert dtau_stiff < 0.75 * dtau_ref, (dtau_stiff, dtau_ref)


def test_cuffs_at_the_reference_point_walk_without_falling_or_chatter():
    """1905 Nm/rad, 9.47 Nm s/rad (admittance-shaping paper), no-drive exo: 8.5 s (almost 3 gait cycles) with
    every heel strike and toe-off within 0.2 s of the reference gait's plan and no extra ones (a rebounding or
    chattering foot adds events), joint tracking < 1.5 deg RMS."""
    cfg = SimConfig(human_mode="cuffs", drives_enabled=False)
    sim = ExoSim(cfg)
    duration = 8.5
    log = run_trial(sim, ZeroTorque(), duration, progress=False)
    assert not sim.fallen and log.steps == int(round(duration / sim.dt))
    assert log.truth["q"][:, 1].min() > 0.65                     # the hip stays up
    T, beta = cfg.gait_cycle, cfg.stance_fraction
    first = {EVENT_LEFT_HEEL_STRIKE: T, EVENT_RIGHT_HEEL_STRIKE: 0.5 * T, EVENT_LEFT_TOE_OFF: beta * T,
             EVENT_RIGHT_TOE_OFF: (beta - 0.5) * T}
    for bit, t0 in first.items():
        planned = np.arange(t0, duration, T)
        seen = log.t[(log.truth["events"] & bit) > 0]
        assert seen.size == planned.size, (bit, seen, planned)
        assert np.abs(seen - planned).max() < 0.2, (bit, seen, planned)
    ref = np.array([sim.gait.sample(t).q for t in log.t])
    late = log.t > 1.0
    err = np.degrees(rms(log.truth["q"][late, 2:] - ref[late, 2:]))
    assert err.max() < 1.5, err


def _cuff_energy_trial(damping: float, duration: float = 2.0):
    """Exo + person segments + cuff springs, no gravity, ground, friction or human impedance; the person's
    segments start spinning against the exo's. Returns the total and the cuff-side (segments + springs) energy."""
    cfg = SimConfig(human_mode="cuffs", gait="stand", contact_enabled=False, gravity=0.0, friction_factor=0.0,
                    cuff_damping=[damping] * 5, **NO_HUMAN)
    sim = ExoSim(cfg)
    sim.reset()
    sim.phid = sim.phid + np.array([1.0, -2.0, 3.0, 2.0, -3.0])
    Kc, Ih = np.array(cfg.cuff_stiffness), np.array(cfg.human_segment_inertia)
    total, cuff_side = [], []
    for _ in range(int(duration / sim.dt)):
        theta, _, _ = exo_segments(sim, sim.q, sim.v)
        e_person = 0.5 * float(Ih @ sim.phid ** 2) + 0.5 * float(Kc @ (sim.phi - theta) ** 2)
        total.append(sim.energy() + e_person)
        cuff_side.append(e_person)
        sim.step(np.zeros(4))
    assert not sim.fallen
    return np.array(total), np.array(cuff_side)


def test_cuffs_energy_is_conserved_without_damping_and_decays_with_it():
    """Undamped cuffs exchange energy between the person's segments and the exo (the cuff-side share swings by
    ~1.5 J of 3.55 J) with the total within 5 % of its start over 2 s and no drift (< 0.5 % between the first and
    the last half second; measured: 3.9 % and 0.1 %). A wrong sign or map in the coupling, or an energy term
    missing, breaks this. With the reference damping (9.47 Nm s/rad) the total never rises and loses most of
    the relative motion's energy."""
    e, side = _cuff_energy_trial(0.0)
    e0 = e[0]
    assert np.ptp(side) > 0.3 * e0                                 # real exchange, not a resting system
    assert np.abs(e - e0).max() < 0.05 * e0
    quarter = e.size // 4
    assert abs(e[-quarter:].mean() - e[:quarter].mean()) < 0.005 * e0
    e, _ = _cuff_energy_trial(9.47)
    assert np.diff(e).max() < 1e-3 * e0
    assert e[-1] < 0.5 * e0


@pytest.mark.parametrize("override", [dict(human_joint_damping=[200.0] * 4), dict(cuff_damping=[200.0] * 5),
                                      dict(human_segment_inertia=[2.0, 0.1, 0.05, 0.1, 0.05])],
                         ids=["human_damping_200", "cuff_damping_200", "light_segments"])
def test_cuffs_config_is_rejected_or_runs(override):
    """Every value here is inside its documented range. The plant must either refuse the configuration with a
    clear error at construction or run it: standing for 0.5 s may not end in a numerical failure."""
    try:
        sim = ExoSim(SimConfig(human_mode="cuffs", gait="stand", drives_enabled=False, **override))
    except ValueError as exc:
        assert "cuffs" in str(exc)
        return
    log = run_trial(sim, ZeroTorque(), 0.5, progress=False)
    assert not sim.fallen and np.isfinite(log.truth["q"]).all()


# ==========================================================================================================
# compliant transmission
# ==========================================================================================================
def test_gauge_reads_the_transmission_spring_torque():
    """link_torque = k (q_m − q) + d (q̇_m − q̇) of the state, and the sensor without noise and quantization
    reports exactly it; one substep per tick so the tick value is the substep's. The spring torque is not the
    motor torque while the rotor accelerates (the point of the mode)."""
    cfg = SimConfig(transmission="compliant", control_rate=1000.0, internal_rate=1000.0, gait="stand",
                    gauge_noise=[0.0] * 4, gauge_resolution=[0.0] * 4)
    sim = ExoSim(cfg)
    assert sim.substeps == 1
    sim.reset()
    k, d = cfg.transmission_stiffness, cfg.transmission_damping
    ctrl = SineTorque()
    sample = sim.last_sample
    worst, peak, motor_gap = 0.0, 0.0, 0.0
    for _ in range(int(1.0 / sim.dt)):
        qm, vm, q, v = sim.qm.copy(), sim.vm.copy(), sim.q[3:].copy(), sim.v[3:].copy()
        sample = sim.step(ctrl.update(sample))
        expected = k * (qm - q) + d * (vm - v)
        tr = sim.truth
        worst = max(worst, float(np.abs(tr.link_torque - expected).max()))
        peak = max(peak, float(np.abs(expected).max()))
        assert np.array_equal(sample.tau_joint, tr.link_torque)
        motor_gap = max(motor_gap, float(np.abs(tr.link_torque - tr.motor_torque).max()))
    assert peak > 10.0
    assert worst < 1e-9 * peak
    assert motor_gap > 1.0


@pytest.mark.parametrize("k", [3.0e3, 3.0e4])
def test_constant_motor_torque_deflects_the_transmission_by_tau_over_k(k):
    """The exo hung by its backpack, the person holding the legs; a constant motor torque settles (3 s) to the
    static deflection q_m − q = τ / k, and the gauge then reads τ (0.1 %)."""
    tau = np.array([20.0, -10.0, 15.0, 8.0])
    sim = ExoSim(SimConfig(transmission="compliant", transmission_stiffness=k, suspended=True, gait="stand"))
    log = run_trial(sim, ConstantTorque(tau), 3.0, progress=False)
    assert np.abs(sim.v).max() < 1e-3 and np.abs(sim.vm).max() < 1e-3           # settled
    assert np.allclose(sim.qm - sim.q[3:], tau / k, rtol=1e-3, atol=0.0)
    assert np.allclose(log.truth["link_torque"][-1], tau, rtol=1e-3, atol=0.0)


def test_stiff_transmission_approaches_the_rigid_one():
    """Same drive torques on the hung exo: as k grows 3e3 -> 1e4 -> 3e4 Nm/rad the joint angles and the gauge
    approach the rigid transmission's (measured: 0.054 -> 0.018 -> 0.008 deg RMS; the floor beyond ~3e4 is the
    1 kHz discretization, it falls with the internal step)."""
    base = dict(suspended=True, gait="stand")
    rigid = run_trial(ExoSim(SimConfig(**base)), SineTorque(), 2.0, progress=False)
    assert np.degrees(np.ptp(rigid.truth["q"][:, 3:], axis=0)).min() > 0.3        # the joints do move
    dq, dg = [], []
    for k in (3.0e3, 1.0e4, 3.0e4):
        log = run_trial(ExoSim(SimConfig(transmission="compliant", transmission_stiffness=k, **base)), SineTorque(),
                        2.0, progress=False)
        dq.append(np.degrees(rms(log.truth["q"][:, 3:] - rigid.truth["q"][:, 3:])).max())
        dg.append(rms(log.truth["link_torque"] - rigid.truth["link_torque"]).max())
    assert dq[0] > dq[1] > dq[2] and dg[0] > dg[1] > dg[2], (dq, dg)
    assert dq[2] < 0.25 * dq[0] and dq[2] < 0.01, dq
    assert dg[2] < 0.5 * dg[0] and dg[2] < 0.5, dg


def _transmission_energy(rate: float, duration: float = 1.0, check_energy_api: bool = False):
    """Links + rotors + transmission springs (computed here) over a free flight without gravity, friction or
    damping in which the rotors start spinning against the links; optionally checks ``ExoSim.energy`` on it."""
    cfg = SimConfig(transmission="compliant", gait="stand", contact_enabled=False, gravity=0.0,
                    friction_factor=0.0, transmission_damping=0.0, internal_rate=rate, **NO_HUMAN)
    sim = ExoSim(cfg)
    sim.reset()
    sim.vm = sim.vm + np.array([1.0, -1.5, 2.0, -1.0])     # the rotors start spinning against the links
    k, G = cfg.transmission_stiffness, cfg.rotor_inertia
    e = []
    model = sim.model.copy()
    model.armature[:] = 0.0
    data = model.createData()
    for _ in range(int(duration / sim.dt)):
        M = pin.crba(model, data, sim.q)
        M = np.triu(M) + np.triu(M, 1).T
        mine = (0.5 * float(sim.v @ M @ sim.v) + 0.5 * G * float(sim.vm @ sim.vm)
                + 0.5 * k * float((sim.qm - sim.q[3:]) @ (sim.qm - sim.q[3:])))
        if check_energy_api:
            assert sim.energy() == pytest.approx(mine, rel=1e-9)   # links + rotors + springs (no gravity)
        e.append(mine)
        sim.step(np.zeros(4))
    return np.array(e)


def test_energy_counts_links_rotors_and_transmission_springs():
    """ExoSim.energy() in the compliant mode is the links' kinetic energy (no rotor armature on them), the rotors'
    ½ G q̇_m² and the springs' ½ k (q_m − q)²: the quantity the conservation check below is about."""
    e = _transmission_energy(1000.0, duration=0.3, check_energy_api=True)
    assert e.min() > 0.5 * e[0]


def test_compliant_transmission_energy_is_conserved_without_damping_or_friction():
    """Links + rotors + transmission springs, free flight without gravity, friction or damping: the total stays
    within 1 % of its start over 1 s at the default 1 kHz internal rate."""
    e = _transmission_energy(1000.0)
    assert np.abs(e - e[0]).max() < 0.01 * e[0], (e[0], e.min(), e.max())
