"""Checks of the simulated plant that users rely on (issue 3, point 4). Quick unless marked slow."""

import numpy as np
import pytest
from exo_sim.core.batch import JointPD, ZeroTorque, run_trial
from exo_sim.core.gait import ReferenceGait
from exo_sim.core.plant import EVENT_LEFT_HEEL_STRIKE, EVENT_RIGHT_HEEL_STRIKE, ExoSim, SimConfig, StimInput

G = 9.81


def test_config_rejects_bad_values_with_a_clear_message():
    with pytest.raises(ValueError, match="control_rate"):
        SimConfig(control_rate=250.0)
    with pytest.raises(ValueError, match="human_mode"):
        SimConfig(human_mode="robot")
    with pytest.raises(ValueError, match="friction_coulomb"):
        SimConfig(friction_coulomb=[1.0, 2.0])
    with pytest.raises(ValueError, match="finite"):
        SimConfig(gait_speed=float("nan"))
    assert SimConfig().dt == 0.003 and SimConfig(control_rate=1000.0).dt == 0.001


def test_from_yaml_reads_the_ros_params_layout(tmp_path):
    f = tmp_path / "sim.yaml"
    f.write_text("sim_node:\n  ros__parameters:\n    control_rate: 500\n    seed: 7\n    sim_time_mode: true\n")
    cfg = SimConfig.from_yaml(f)
    assert cfg.control_rate == 500.0 and isinstance(cfg.control_rate, float) and cfg.seed == 7


def test_step_rejects_bad_commands():
    sim = ExoSim(SimConfig(drives_enabled=False))
    with pytest.raises(ValueError, match="4 entries"):
        sim.step(np.zeros(3))
    with pytest.raises(ValueError, match="non-finite"):
        sim.step(np.array([0.0, np.nan, 0.0, 0.0]))


def test_reference_gait_is_consistent_with_pinned_stance_and_within_limits():
    cfg = SimConfig()
    gait = ReferenceGait(cfg)
    assert gait.max_joint_speed < 3.0           # the QP's velocity limit (DESIGN.md: smoothstep swing < 3 rad/s)
    assert gait.min_knee_flexion > np.radians(5)  # never through the straight-knee singularity
    sim = ExoSim(cfg)
    import pinocchio as pin
    m, d = sim.model, sim.model.createData()
    for t in np.arange(0.0, 3.0, 0.05):
        ref = gait.sample(t)
        pin.computeJointJacobians(m, d, ref.q)
        pin.updateFramePlacements(m, d)
        for leg, stance in enumerate((ref.left_stance, ref.right_stance)):
            fid = sim.plant.ankle_frames[leg]
            J = pin.getFrameJacobian(m, d, fid, pin.LOCAL_WORLD_ALIGNED)[:2]
            if stance:  # the stance ankle is on the belt and does not move
                assert abs(d.oMf[fid].translation[1]) < 1e-9
                assert np.abs(J @ ref.v).max() < 5e-3


def test_energy_is_conserved_without_contact_friction_or_input():
    """Free flight with gravity, rotor inertia, no contact, friction, human or motor: the semi-implicit Euler
    step keeps the mechanical energy within 1 % of its kinetic+potential swing over 2 s."""
    cfg = SimConfig(contact_enabled=False, friction_factor=0.0, human_joint_stiffness=[0.0] * 4,
                    human_joint_damping=[0.0] * 4, human_backpack_stiffness=0.0, human_backpack_damping=0.0,
                    human_learning_rate=0.0, one_cycle_delay=False)
    sim = ExoSim(cfg)
    sim.reset()
    e = [sim.energy()]
    ke = []
    for _ in range(int(2.0 / sim.dt)):
        sim.step(np.zeros(4))
        e.append(sim.energy())
        ke.append(0.5 * float(sim.v[:2] @ sim.v[:2]) * sim.plant.total_mass)
    e = np.array(e)
    swing = max(ke) - min(ke)          # about m g * fall height: hundreds of J
    assert swing > 100.0
    assert np.abs(e - e[0]).max() < 0.01 * swing


def _stand(**kw):
    cfg = SimConfig(gait="stand", **kw)
    sim = ExoSim(cfg)
    log = run_trial(sim, ZeroTorque(), 2.0, progress=False)
    return sim, log


@pytest.mark.parametrize("offsets", [(0.08, -0.08), (0.15, -0.05)])
def test_standing_grf_sums_to_weight_and_splits_by_geometry(offsets):
    sim, log = _stand(stand_foot_offset=list(offsets), drives_enabled=False)
    last = slice(-100, None)
    fl = log.truth["grf_left"][last].mean(axis=0)
    fr = log.truth["grf_right"][last].mean(axis=0)
    w = sim.plant.total_mass * G
    assert fl[1] + fr[1] == pytest.approx(w, rel=0.01)
    assert abs(fl[0] + fr[0]) < 0.01 * w       # no net horizontal force at rest
    # moment balance about the left ankle: (x_r - x_l) F_ry = (x_c - x_l) W - tau_backpack (pure moment, CCW +)
    ank = sim.ankle_positions()
    xc = sim.com()[0]
    tau0 = log.truth["human_torque"][last, 0].mean()
    expected_fr = ((xc - ank[0, 0]) * w - tau0) / (ank[1, 0] - ank[0, 0])
    assert fr[1] == pytest.approx(expected_fr, abs=0.01 * w)


def test_walking_alpha_moves_continuously_from_foot_to_foot_in_double_stance():
    sim = ExoSim(SimConfig(drives_enabled=False))
    log = run_trial(sim, ZeroTorque(), 9.0, progress=False)
    tr = log.truth
    ds = tr["left_contact"] & tr["right_contact"]
    late = log.t > 3.0
    alpha = tr["alpha"]
    # double-stance intervals in the second and third cycle
    edges = np.flatnonzero(np.diff(ds.astype(int)) != 0) + 1
    spans = [(a, b) for a, b in zip(edges[:-1], edges[1:]) if ds[a] and late[a] and b - a > 50]
    assert len(spans) >= 3
    for a, b in spans:
        seg = alpha[a + 1:b]                               # first tick: touch-down inside the tick (averaged)
        assert np.abs(np.diff(seg)).max() < 0.1           # continuous: < 0.1 per 3 ms tick
        assert seg.max() - seg.min() > 0.5                 # the load moves from one foot to the other
        trend = seg[-5:].mean() - seg[:5].mean()
        assert abs(trend) > 0.4


@pytest.mark.slow
def test_no_drive_exo_with_human_tracks_the_reference_for_60_s_without_falling_or_chatter():
    """Stated figures: RMS joint tracking error < 1 deg after the first 10 s; one heel strike per leg per
    cycle (contact chatter would add extra touch-downs) after the human's feedforward has adapted (20 s). A touch-down
    is the plant's own contact activation (no load threshold or debounce), so a real rebound would count; the
    person's loading response (human_landing_load) is what keeps an early-landing foot on the belt."""
    sim = ExoSim(SimConfig(drives_enabled=False))
    log = run_trial(sim, ZeroTorque(), 60.0, progress=False)
    assert not sim.fallen and log.steps == int(round(60.0 / sim.dt))
    tr = log.truth
    gait = sim.gait
    ref = np.array([gait.sample(t).q for t in log.t])
    m = log.t > 10.0
    rms = np.degrees(np.sqrt(np.mean((tr["q"][m, 2:] - ref[m, 2:]) ** 2, axis=0)))
    assert rms.max() < 1.0, rms
    late = log.t > 20.0
    cycles = (60.0 - 20.0) / sim.config.gait_cycle
    for bit in (EVENT_LEFT_HEEL_STRIKE, EVENT_RIGHT_HEEL_STRIKE):
        strikes = int(((tr["events"][late] & bit) > 0).sum())
        assert abs(strikes - cycles) <= 1, (bit, strikes, cycles)


def test_gauge_resolution_and_noise_as_stated():
    sim, log = _stand(drives_enabled=True)
    res = np.array(sim.config.gauge_resolution)
    tau = log.tau_joint
    k = np.round(tau / res)
    assert np.allclose(tau, k * res, atol=1e-9)               # quantized to 0.3 Nm hip, 0.1 Nm knee
    err = tau - log.truth["link_torque"]
    std = err[100:].std(axis=0)
    expected = np.sqrt(np.array(sim.config.gauge_noise) ** 2 + res ** 2 / 12.0)
    assert np.allclose(std, expected, rtol=0.15), (std, expected)
    pitch_err = log.pitch - log.truth["q"][:, 2]
    assert pitch_err.std() == pytest.approx(sim.config.imu_pitch_noise, rel=0.15)


def test_same_seed_gives_identical_runs_and_other_seeds_differ():
    def run(seed):
        sim = ExoSim(SimConfig(seed=seed))
        return run_trial(sim, JointPD(20.0, 1.0), 1.0, progress=False)
    a, b, c = run(3), run(3), run(4)
    assert np.array_equal(a.tau_joint, b.tau_joint) and np.array_equal(a.truth["q"], b.truth["q"])
    assert not np.array_equal(a.tau_joint, c.tau_joint)


def test_fast_path_follows_the_general_contact_solver():
    """The default plant steps through a fast path (one KKT solve per substep while the contacts stick); the general
    active-set solver must give the same walk, touch-downs and toe-offs included."""
    logs = []
    for fast in (True, False):
        sim = ExoSim(SimConfig(seed=2))
        assert sim.fast
        sim.fast = fast
        logs.append((run_trial(sim, JointPD(20.0, 1.0), 4.0, progress=False), list(sim.heel_strikes)))
    (a, hs_a), (b, hs_b) = logs
    assert hs_a == hs_b and sum(hs_a) >= 2
    assert np.abs(a.truth["q"] - b.truth["q"]).max() < 1e-9
    assert np.abs(a.truth["grf_left"] - b.truth["grf_left"]).max() < 1e-3 * 700.0
    assert np.array_equal(a.truth["left_contact"], b.truth["left_contact"])


def test_torque_limit_and_one_cycle_delay():
    sim = ExoSim(SimConfig(gait="stand"))
    sim.reset()
    sim.step(np.array([500.0, 0.0, 0.0, 0.0]))
    assert np.all(sim.truth.motor_torque == 0.0)            # applied one tick late
    sim.step(np.zeros(4))
    assert sim.truth.motor_torque[0] == pytest.approx(80.0)  # clamped to the drive limit


def test_muscles_act_at_the_knee_in_passive_leg_mode():
    sim = ExoSim(SimConfig(human_mode="passive_leg", gait="stand"))
    if sim.muscles is None:
        pytest.skip(sim.muscle_status)
    sim.reset()
    on = StimInput(np.array([300.0, 0.0, 300.0, 0.0]), np.full(4, 80.0), np.full(4, 60.0))
    for _ in range(int(0.5 / sim.dt)):
        sim.step(np.zeros(4), on)
    tr = sim.truth
    assert np.all(tr.muscle_torque > 1.0)                   # quadriceps extend the knees (+)
    assert tr.interaction_torque[2] == pytest.approx(tr.human_torque[2])


def test_params_file_holds_the_defaults():
    from pathlib import Path
    path = Path(__file__).resolve().parents[2] / "config/params/sim.yaml"
    assert SimConfig.from_yaml(path) == SimConfig()
