"""The per-tick fast paths (plain-float bounds, the combined (M, b + g) model terms, buffers reused between ticks)
compute what the plain formulas compute."""

import math

import numpy as np
import pytest
from exo_common.samples import SensorSample
from exo_control.core.torque_cmd import (
    DOUBLE_STANCE,
    LEFT_STANCE,
    RIGHT_STANCE,
    GaitView,
    finite_vector,
    torque_bound,
)
from exo_control.core.wecc import WeccController, WeccParams
from exo_estimation.core.model import ExoModel

RNG = np.random.default_rng(5)


class TermsOnly:
    """ExoModel seen only through model_terms' interface (stance_terms / double_stance_terms)."""

    def __init__(self, model):
        self.m = model

    def rotor_matrix(self):
        return self.m.rotor_matrix()

    def stance_terms(self, q5, v5, stance):
        return self.m.stance_terms(q5, v5, stance)

    def double_stance_terms(self, q5, v5, alpha):
        return self.m.double_stance_terms(q5, v5, alpha)


def test_torque_bound_matches_the_array_formula():
    for _ in range(500):
        qd = RNG.normal(size=4) * 3
        qd[RNG.random(4) < 0.2] = 0.0
        ref = np.minimum(80.0, 100.0 / np.maximum(np.abs(qd), 1e-3))
        assert np.array_equal(torque_bound(qd, 80.0, 100.0, 1e-3), ref)
    out = torque_bound(np.array([0.1, np.nan, 0.0, np.inf]), 80.0, 100.0, 1e-3)
    assert math.isnan(out[1]) and out[0] == 80.0 and out[3] == 0.0   # NaN propagates, inf speed: zero torque
    assert np.array_equal(torque_bound([0.0, 2.0, -4.0, 1.0], 80.0, 100.0, 1e-3), [80.0, 50.0, 25.0, 80.0])


def test_velocity_bounds_match_the_array_formula():
    ctrl = WeccController(ExoModel.from_urdf())
    p = ctrl.params
    for _ in range(500):
        qd = RNG.normal(size=4) * 3
        qd_c = np.minimum(np.maximum(qd, -p.qd_max), p.qd_max)
        lo, hi = ctrl.velocity_bounds(qd)
        assert np.array_equal(lo, (-p.qd_max - qd_c) / p.dt)
        assert np.array_equal(hi, (p.qd_max - qd_c) / p.dt)


def test_finite_vector_fast_path():
    x = np.arange(5.0)
    assert finite_vector(x, 5) is not None and np.array_equal(finite_vector(x, 5), x)
    for bad in (np.array([0.0, np.nan, 0, 0, 0]), np.array([np.inf, 0, 0, 0, 0.0]), np.zeros(4), np.zeros(6)):
        assert finite_vector(bad, 5) is None
    assert np.array_equal(finite_vector(np.ones((1, 5)), 5), np.ones(5))   # any shape of 5 values, as before
    assert np.array_equal(finite_vector([1, 2, 3, 4, 5], 5), [1.0, 2, 3, 4, 5])
    assert finite_vector("abcde", 5) is None


@pytest.mark.parametrize("gait", [GaitView(LEFT_STANCE, True, False, 1.0), GaitView(RIGHT_STANCE, False, True, 0.0),
                                  GaitView(DOUBLE_STANCE, True, True, 0.35)], ids=["ls", "rs", "ds"])
def test_wecc_combined_terms_equal_the_generic_path(gait):
    """WECC on ExoModel (b + g from the estimator's pass) vs the same model through model_terms only."""
    model = ExoModel.from_urdf()
    fast = WeccController(model, WeccParams())
    generic = WeccController(TermsOnly(model), WeccParams())
    assert fast._mass_bias is not None and generic._mass_bias is None
    worst = 0.0
    for k in range(150):
        q = np.array([0.2, -0.4, -0.1, -0.3]) + 0.2 * np.sin(0.05 * k + np.arange(4))
        qd = 1.5 * np.cos(0.05 * k + np.arange(4))
        s = SensorSample(0.003 * k, q, qd, RNG.normal(size=4), 0.05 * np.sin(0.03 * k), 0.1, np.zeros(2),
                         np.zeros(2))
        tau_int = RNG.normal(size=5) * 3
        a, b = fast.update(s, gait, tau_int, np.zeros(5)), generic.update(s, gait, tau_int, np.zeros(5))
        assert a.status == b.status == "ok"
        worst = max(worst, float(np.max(np.abs(a.torque - b.torque))))
    assert worst <= 1e-8   # round-off of b + g, through the QP's tolerance-free map at identical iterations


def test_wecc_buffers_do_not_alias_between_ticks():
    """The command of tick k keeps its values after tick k+1 (sensor buffers are reused, commands are not)."""
    ctrl = WeccController(ExoModel.from_urdf())
    gait = GaitView(LEFT_STANCE, True, False, 1.0)
    s1 = SensorSample(0.0, np.array([0.2, -0.3, 0.0, -0.2]), np.zeros(4), np.zeros(4), 0.0, 0.0)
    s2 = SensorSample(0.003, np.array([0.5, -0.9, 0.1, -0.5]), np.ones(4), np.ones(4), 0.1, 0.2)
    c1 = ctrl.update(s1, gait, np.ones(5), np.zeros(5))
    kept = (c1.torque.copy(), c1.qdd.copy(), c1.demand.copy())
    ctrl.update(s2, gait, -np.ones(5), np.zeros(5))
    assert np.array_equal(c1.torque, kept[0]) and np.array_equal(c1.qdd, kept[1])
    assert np.array_equal(c1.demand, kept[2])
