"""Unit tests of the FES knee-muscle model (hybrid FES spec §7.2): recruitment, delay, activation, fatigue."""

import math

import numpy as np
import pytest
from exo_sim.core.muscle import ChannelParams, KneeMuscles, MuscleParams

DT = 1e-3
FULL = [0.0, 0.0, 0.0, 0.0]
KNEE_60 = [-math.radians(60.0)] * 2  # 60° flexion (flexion negative)


def run(m: KneeMuscles, pw, n: int, cur=80.0, freq=60.0, q=KNEE_60, qd=(0.0, 0.0)) -> np.ndarray:
    out = np.zeros((n, 2))
    for k in range(n):
        out[k] = m.step(pw, [cur] * 4, [freq] * 4, q, qd)
    return out


def test_recruitment_threshold_saturation_current_frequency():
    m = KneeMuscles(MuscleParams(), DT)
    s = m.recruit(np.array([0.0, 50.0, 225.0, 400.0]), np.full(4, 80.0), np.full(4, 60.0))
    assert s == pytest.approx([0.0, 0.0, 0.5, 1.0])
    assert m.recruit(np.full(4, 600.0), np.full(4, 80.0), np.full(4, 60.0)) == pytest.approx(np.ones(4))
    # half the current needs twice the pulse width (charge)
    assert m.recruit(np.full(4, 450.0), np.full(4, 40.0), np.full(4, 60.0))[0] == pytest.approx(0.5)
    # no current, no frequency: nothing recruited
    assert m.recruit(np.full(4, 300.0), np.zeros(4), np.full(4, 60.0)) == pytest.approx(np.zeros(4))
    assert m.recruit(np.full(4, 300.0), np.full(4, 80.0), np.zeros(4)) == pytest.approx(np.zeros(4))
    # lower frequency gives less force, monotonically
    s20, s40, s60 = (m.recruit(np.full(4, 300.0), np.full(4, 80.0), np.full(4, f))[0] for f in (20, 40, 60))
    assert 0.0 < s20 < s40 < s60
    sig = KneeMuscles(MuscleParams.from_dict({"all": {"recruitment": "sigmoid"}}), DT)
    ss = sig.recruit(np.array([100.0, 225.0, 350.0, 400.0]), np.full(4, 80.0), np.full(4, 60.0))
    assert ss[1] == pytest.approx(0.5) and ss[0] < (100 - 50) / 350 and ss[2] > (350 - 50) / 350


def test_pure_delay_then_activation_and_signs():
    p = MuscleParams.from_dict({"all": {"emd": 0.050}, "stimulator_latency": 0.002, "fatigue": False})
    m = KneeMuscles(p, DT)
    tau = run(m, [400.0, 0.0, 0.0, 400.0], 600)
    onset = np.flatnonzero(np.abs(tau[:, 0]) > 1e-9)[0]
    assert onset == pytest.approx(52, abs=1)  # latency + EMD, in 1 ms steps
    assert np.all(tau[:, 0] >= 0.0) and np.all(tau[:, 1] <= 0.0)  # quadriceps extend (+), hamstrings flex (−)
    # first-order activation: 1 − e^{-1} of the final value one tau_rise (40 ms) after the onset
    final_l = 40.0 * 1.0  # FL = 1 at the quadriceps optimum (60°)
    assert tau[onset + 40, 0] == pytest.approx(final_l * (1 - math.exp(-1)), rel=0.03)
    assert tau[-1, 0] == pytest.approx(final_l, rel=0.01)


def test_second_order_activation_is_slower_and_response_time_in_paper_range():
    p1 = MuscleParams.from_dict({"fatigue": False})
    p2 = MuscleParams.from_dict({"fatigue": False, "all": {"activation_order": 2, "tau_rise": 0.04}})
    t1 = p1.response_times()
    assert np.all((t1 >= 0.1) & (t1 <= 0.3)), t1  # the paper's 100-300 ms muscle response (spec §6)
    m1, m2 = KneeMuscles(p1, DT), KneeMuscles(p2, DT)
    a = run(m1, [400.0] * 4, 60)[:, 0]
    b = run(m2, [400.0] * 4, 60)[:, 0]
    assert b[-1] < a[-1]  # S-shaped onset
    assert np.all(np.diff(b) >= -1e-12)


def test_zero_order_hold_at_pulse_frequency():
    m = KneeMuscles(MuscleParams.from_dict({"fatigue": False}), DT)
    m.step([300.0] * 4, [80.0] * 4, [60.0] * 4, KNEE_60, [0, 0])
    s0 = m.recruitment.copy()
    assert s0[0] > 0
    # a change in command between pulses is not seen until the next pulse (1/60 s later)
    seen = []
    for _ in range(20):
        m.step([0.0] * 4, [80.0] * 4, [60.0] * 4, KNEE_60, [0, 0])
        seen.append(m.recruitment[0])
    first_zero = int(np.flatnonzero(np.array(seen) == 0.0)[0]) + 1
    assert 15 <= first_zero <= 17


def test_fatigue_decays_with_activity_and_recovers_at_rest():
    p = MuscleParams.from_dict({"all": {"fatigue_time": 20.0, "recovery_time": 5.0}})
    m = KneeMuscles(p, 0.01)  # slow dynamics: a coarse step keeps the test quick
    run(m, [400.0] * 4, 1000)
    f_active = m.fatigue.copy()
    assert np.all(f_active < 0.8) and np.all(f_active >= 0.2)
    run(m, [0.0] * 4, 1500)
    assert np.all(m.fatigue > f_active + 0.25)
    m.reset()
    assert np.all(m.fatigue == 1.0)


def test_fatigue_over_a_trial_is_small_with_defaults():
    """C16: default parameters lose < 20 % effectiveness over 3 min of gait-like (50 % duty) stimulation."""
    m = KneeMuscles(MuscleParams(), 0.005)
    for _cycle in range(90):  # 2-s cycles: 1 s on, 1 s off
        run(m, [300.0] * 4, 200)
        run(m, [0.0] * 4, 200)
    assert np.all(m.effectiveness_loss < 0.2) and np.all(m.effectiveness_loss > 0.0)


def test_force_length_and_velocity():
    m = KneeMuscles(MuscleParams(), DT)
    fl = m.force_length(np.radians([-60.0, -30.0]))
    assert fl[0] == pytest.approx(1.0) and fl[3] == pytest.approx(1.0)  # quads at 60°, hams at 30°
    assert m.force_length(np.radians([0.0, 0.0]))[0] < 0.6
    fv = m.force_velocity(np.array([2.0, 2.0]))  # knee extending at 2 rad/s
    assert fv[0] == pytest.approx(0.8) and fv[1] == pytest.approx(1.2)


def test_bad_input_is_safe_and_wrong_shape_is_an_error():
    m = KneeMuscles(MuscleParams(), DT)
    tau = m.step([math.nan, 300, math.inf, 0], [80] * 4, [60] * 4, [math.nan, 0], [0, 0])
    assert np.all(np.isfinite(tau)) and m.bad_input_count == 1
    with pytest.raises(ValueError):
        m.step([0, 0, 0], [80] * 4, [60] * 4, [0, 0], [0, 0])
    with pytest.raises(ValueError):
        MuscleParams.from_dict({"quadriceps": {"tau_maxx": 3}})
    with pytest.raises(ValueError):
        MuscleParams.from_dict({"all": {"pw_threshold": 500.0}})
    with pytest.raises(ValueError):
        KneeMuscles(MuscleParams(), 0.0)


def test_from_dict_precedence():
    p = MuscleParams.from_dict({"all": {"emd": 0.03}, "hamstrings": {"tau_max": 30.0},
                                "right_hamstrings": {"tau_max": 20.0}})
    assert [c.emd for c in p.channels] == [0.03] * 4
    assert [c.tau_max for c in p.channels] == [40.0, 30.0, 40.0, 20.0]
    assert p.with_emd(0.1).channels[2].emd == 0.1
    assert ChannelParams().response_time() > ChannelParams(emd=0.0).response_time()


def test_config_file_loads_and_matches_defaults():
    from pathlib import Path

    path = Path(__file__).resolve().parents[2] / "config" / "params" / "muscle.yaml"
    p = MuscleParams.from_yaml(str(path))
    assert p == MuscleParams()
