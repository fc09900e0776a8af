"""Haptic renderer (§6): Table V values per leg phase, the 5 Hz first-order filter, transparency, bad input."""

import math

import numpy as np
import pytest
from exo_common.samples import SensorSample
from exo_control.core.haptic import HapticParams, HapticRenderer, lowpass_coefficient
from exo_control.core.torque_cmd import DOUBLE_STANCE, LEFT_STANCE, RIGHT_STANCE, GaitView

LS = GaitView(LEFT_STANCE, True, False, 1.0)
RS = GaitView(RIGHT_STANCE, False, True, 0.0)
DS = GaitView(DOUBLE_STANCE, True, True, 0.5)
D = math.radians


def sample(q, qd):
    return SensorSample(0.0, np.array(q, float), np.array(qd, float), np.zeros(4), 0.1, 0.3)


@pytest.mark.parametrize("gait,left_st,right_st", [(LS, True, False), (RS, False, True), (DS, True, True)])
def test_table_v_values_per_leg_phase(gait, left_st, right_st):
    r = HapticRenderer(HapticParams(mode="rendering", cutoff_hz=0.0))
    q = [D(35.0), D(-55.0), D(15.0), D(-35.0)]           # 10° from q* everywhere
    qd = [0.5, -0.2, 1.0, 0.4]
    tau = r.update(0.0, sample(q, qd), gait)
    table = {("hip", True): (50, 10), ("hip", False): (30, 6), ("knee", True): (30, 6), ("knee", False): (25, 5)}
    expected = [0.0]
    for j, (joint, st) in enumerate((("hip", left_st), ("knee", left_st), ("hip", right_st), ("knee", right_st))):
        k, c = table[(joint, st)]
        q_star = D(25.0) if joint == "hip" else D(-45.0)
        expected.append(k * (q[j] - q_star) + c * qd[j])         # (28)
    np.testing.assert_allclose(tau, expected)
    assert tau[0] == 0.0 and r.valid


def test_transparency_is_zero():
    r = HapticRenderer(HapticParams(mode="transparency"))
    for t in range(5):
        np.testing.assert_array_equal(r.update(t * 0.003, sample([1, -1, 0.5, -0.5], [2, 2, 2, 2]), LS), 0.0)


def test_first_order_5hz_filter_step_and_switch_without_jump():
    p = HapticParams(mode="rendering")
    a = lowpass_coefficient(0.003, 5.0)
    assert a == pytest.approx(2 * math.pi * 0.003 * 5 / (2 * math.pi * 0.003 * 5 + 1))
    r = HapticRenderer(p)
    smp = sample([D(35.0), D(-55.0), D(15.0), D(-35.0)], [0, 0, 0, 0])
    raw_ls = HapticRenderer(HapticParams(mode="rendering", cutoff_hz=0)).update(0, smp, LS)
    ys = [r.update(k * 0.003, smp, LS) for k in range(400)]
    n = 10
    np.testing.assert_allclose(ys[n - 1], raw_ls * (1 - (1 - a) ** n), rtol=1e-9)  # starts from zero: fade-in
    np.testing.assert_allclose(ys[-1], raw_ls, rtol=1e-6)
    # phase switch LS -> RS: the raw target jumps, the filtered output moves by at most a * jump per tick
    raw_rs = HapticRenderer(HapticParams(mode="rendering", cutoff_hz=0)).update(0, smp, RS)
    jump = np.abs(raw_rs - raw_ls)
    assert jump.max() > 1.0
    prev = ys[-1]
    for k in range(400, 420):
        y = r.update(k * 0.003, smp, RS)
        assert np.all(np.abs(y - prev) <= a * jump + 1e-6)
        prev = y
    # 63 % of the step after one time constant 1/(2π·5 Hz) = 31.8 ms (≈ 10.6 ticks)
    frac = np.abs(prev - raw_ls)[1] / jump[1]
    assert 0.6 < frac < 0.9


def test_bad_input_holds_and_flags_then_recovers():
    r = HapticRenderer(HapticParams(mode="rendering"))
    good = sample([D(35.0), D(-55.0), D(15.0), D(-35.0)], [0, 0, 0, 0])
    y = r.update(0.0, good, LS)
    held = r.update(0.003, sample([np.nan, 0, 0, 0], [0, 0, 0, 0]), LS)
    assert not r.valid and "NaN" in r.reason
    np.testing.assert_array_equal(held, y)
    r.update(0.006, good, None)
    assert not r.valid and "gait" in r.reason
    r.update(0.009, good, LS)
    assert r.valid


def test_params_validation():
    with pytest.raises(ValueError):
        HapticParams(mode="assist")
    with pytest.raises(ValueError):
        HapticParams(hip_stance_k=-1.0)
    assert HapticParams.from_dict({"mode": "rendering", "cutoff_hz": 3.0, "x": 1}).cutoff_hz == 3.0
