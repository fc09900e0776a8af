"""The main job's trial summary: phases, steps and units computed right on data with known answers."""

import numpy as np
import pytest
from exo_tools.core.trial_summary import SUBJECT_MASS, summarize_arrays


def _trial():
    t = np.arange(0, 6.0, 0.003)
    phase = (t % 3.0) / 3.0
    left = phase < 0.7                            # left stance for 70 % of the cycle
    right = ((phase + 0.5) % 1.0) < 0.7
    tau = np.zeros((t.size, 5))
    tau[:, 0] = -2.0                              # backpack
    tau[:, 1] = np.where(left, 10.0, -4.0)        # left hip: 10 Nm in stance, 4 Nm in swing
    tau[:, 2] = 1.0
    tau[:, 3] = np.where(right, 6.0, 3.0)
    tau[:, 4] = np.where(right, -8.0, 0.5)
    ev = np.zeros(t.size, dtype=int)
    hs_l = np.flatnonzero(left[1:] & ~left[:-1]) + 1
    hs_r = np.flatnonzero(right[1:] & ~right[:-1]) + 1
    ev[hs_l] |= 1
    ev[hs_r] |= 4
    gait = np.where(left & right, 3, np.where(left, 1, 2))
    return t, tau, left, right, ev, gait


def test_phase_means_and_counts():
    t, tau, left, right, ev, gait = _trial()
    s = summarize_arrays(t, tau, left, right, ev, np.zeros(t.size, bool), gait_states=gait)
    assert s.mean_abs_tau["left_hip"]["stance"] == pytest.approx(10.0)
    assert s.mean_abs_tau["left_hip"]["swing"] == pytest.approx(4.0)
    assert s.mean_abs_tau["right_knee"]["stance"] == pytest.approx(8.0)
    assert s.mean_abs_tau["right_knee"]["swing"] == pytest.approx(0.5)
    assert s.mean_abs_tau["backpack"]["all"] == pytest.approx(2.0)
    assert s.heel_strikes == (1, 2)               # left strikes at 3 s; right at 1.5 s and 4.5 s
    assert s.detected_steps == int(np.sum((gait[1:] == 3) & (gait[:-1] != 3)))
    assert s.duration == pytest.approx(t[-1])
    text = s.format()
    assert f"({10.0 / SUBJECT_MASS:.3f})" in text and "FELL" not in text


def test_fall_and_skip_are_reported():
    t, tau, left, right, ev, _ = _trial()
    fallen = t > 5.0
    s = summarize_arrays(t, tau, left, right, ev, fallen, skip=3.0)
    assert s.fallen and "FELL" in s.format()
    assert s.detected_steps is None


def test_empty_trial_is_an_error():
    with pytest.raises(ValueError, match="no ground-truth"):
        summarize_arrays(np.array([]), np.zeros((0, 5)), np.array([]), np.array([]), np.array([]), np.array([]))
