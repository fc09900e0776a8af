"""The batch log is exactly what stepping the plant by hand gives, and the fast path's shortcuts read live data."""

import numpy as np
import pinocchio as pin
from exo_sim.core.batch import _TRUTH_FIELDS, JointPD, run_trial
from exo_sim.core.plant import ExoSim, SimConfig


def test_run_trial_log_equals_stepping_by_hand():
    cfg = SimConfig(seed=5)
    log = run_trial(ExoSim(cfg), JointPD(30.0, 1.5), 0.6, progress=False)
    sim, ctl = ExoSim(cfg), JointPD(30.0, 1.5)
    sample = sim.reset()
    assert log.steps == 200
    for k in range(log.steps):
        cmd = ctl.update(sample)
        sample = sim.step(cmd)
        assert log.t[k] == sample.t and log.pitch[k] == sample.pitch and log.pitch_rate[k] == sample.pitch_rate
        for name in ("q", "qd", "tau_joint", "grf_left", "grf_right"):
            assert np.array_equal(getattr(log, name)[k], getattr(sample, name)), name
        assert np.array_equal(log.command[k], cmd)
        tr = sim.truth
        for name in _TRUTH_FIELDS:
            assert np.array_equal(log.truth[name][k], getattr(tr, name)), name
    assert log.q.shape == (200, 4) and log.grf_left.shape == (200, 2) and log.truth["q"].shape == (200, 7)
    assert log.truth["left_contact"].dtype == bool and log.truth["events"].dtype.kind == "i"


class _SameBuffer:
    """A controller that hands back one buffer, rewritten every tick."""

    def __init__(self) -> None:
        self.out = np.zeros(4)
        self.k = 0

    def reset(self) -> None:
        self.k = 0

    def update(self, sample):
        self.k += 1
        self.out[:] = (self.k, -self.k, 0.5 * self.k, 0.0)
        return self.out


def test_log_keeps_each_command_of_a_controller_that_reuses_its_buffer():
    log = run_trial(ExoSim(SimConfig(drives_enabled=False)), _SameBuffer(), 0.03, progress=False)
    k = np.arange(1, log.steps + 1, dtype=float)
    assert np.array_equal(log.command, np.stack((k, -k, 0.5 * k, 0 * k), axis=1))


def test_too_short_trial_gives_empty_columns():
    log = run_trial(ExoSim(SimConfig()), JointPD(), 0.001, progress=False)
    assert log.steps == 0 and log.q.shape == (0, 4) and log.truth["q"].shape == (0,)


def test_ankle_position_views_follow_pinocchio_data():
    """The fast path reads the ankle positions through views into data.oMf: they must be live, not copies."""
    sim = ExoSim(SimConfig())
    fresh = sim.model.createData()
    rng = np.random.default_rng(0)
    for _ in range(3):
        q = sim.q + 0.2 * rng.standard_normal(7)
        pin.framesForwardKinematics(sim.model, sim.data, q)
        pin.framesForwardKinematics(sim.model, fresh, q)
        for view, fid in zip(sim._ankle_p, sim.plant.ankle_frames):
            assert np.array_equal(view, fresh.oMf[fid].translation)
