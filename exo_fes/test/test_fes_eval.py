"""Closed-loop tests of the evaluation pieces: metrics as in §6, a short trial on the rig, C15, the ExoSim plant."""

import json
from dataclasses import asdict

import numpy as np
import pytest
from exo_fes.core.evaluate import TrialSpec, moving_integral, moving_rms, run_trial, trial_metrics
from exo_fes.core.exosim_plant import exosim_available
from exo_fes.nodes.fes_evaluate import _same_spec


def test_moving_window_metrics():
    x = np.array([1.0, -1.0, 1.0, -1.0, 3.0])
    assert moving_rms(x, 2) == pytest.approx([1.0, 1.0, 1.0, np.sqrt(5.0)])
    assert moving_integral(np.ones(5), 2, 0.5) == pytest.approx([1.0] * 4)


def test_closed_loop_invariants_on_the_rig():
    spec = TrialSpec(speed_mph=0.8, duration=5.0, seed=4)
    log = run_trial(spec)
    assert not log.stopped.any(), log.stop_reasons
    pw = log.pw
    assert not np.any((pw[:, 0] > 0) & (pw[:, 1] > 0)) and not np.any((pw[:, 2] > 0) & (pw[:, 3] > 0))
    assert np.all((pw == 0) | ((pw >= 20) & (pw <= 300)))
    assert np.all(np.abs(np.diff(log.current, axis=0)) <= 1000.0 * 1e-3 + 1e-9)
    assert np.abs(log.e[1000:]).max() < np.radians(30.0)


@pytest.mark.slow
def test_short_closed_loop_trial_on_the_rig_is_safe_and_tracks():
    spec = TrialSpec(speed_mph=0.8, duration=24.0, seed=3)
    log = run_trial(spec)
    m = trial_metrics(log, spec, log.period)
    assert not m["stopped"], m["stop_reasons"]
    assert m["c1_coactivation_samples"] == 0 and m["c2_pw_violations"] == 0
    assert m["c3_current_violations"] == 0 and m["c3_slew_violations"] == 0
    assert m["c4_initial_ok"] and m["c4_finite"]
    assert 0.0 < m["hip_rms"] < m["knee_rms"] < 12.0  # C6 ordering; bounded
    assert np.all(log.pw[:40] == 0)  # S9: stimulation off before the kinematic loop starts (50 ms)


def test_estop_trial_zero_from_the_estop_sample_c15():
    spec = TrialSpec(speed_mph=0.8, duration=3.0, estop_at=2.0)
    log = run_trial(spec)
    k0 = 2000
    assert np.any(log.pw[:k0] > 0) and np.any(log.current[:k0] != 0)
    assert np.all(log.pw[k0:] == 0) and np.all(log.current[k0:] == 0) and log.stopped[k0:].all()


def test_resume_accepts_specs_recorded_before_new_fields():
    spec = TrialSpec(speed_mph=0.5, seed=2)
    saved = json.loads(json.dumps({k: v for k, v in asdict(spec).items() if k not in ("plant", "sim")}))
    assert _same_spec(saved, spec)
    assert not _same_spec({**saved, "seed": 3}, spec)


@pytest.mark.skipif(not exosim_available(), reason="exo_sim.core.plant not available")
def test_exosim_passive_leg_plant_runs_the_fes_loop():
    spec = TrialSpec(duration=1.5, plant="exo_sim")
    log = run_trial(spec)
    assert not log.stopped.any(), log.stop_reasons
    assert np.all(np.isfinite(log.q)) and np.any(log.pw > 0)
    assert np.abs(log.e[500:, [0, 2]]).max() < np.radians(10.0)
