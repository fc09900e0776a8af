"""The hot-path caches of ExoModel (one pinocchio pass per configuration, shared by the estimator and the
controller) give the same numbers as a fresh model, never leak between configurations, and hand out copies."""

import numpy as np
import pytest
from exo_estimation.core.model import ExoModel

RNG = np.random.default_rng(77)


@pytest.fixture(scope="module")
def model() -> ExoModel:
    return ExoModel.from_urdf()


def config(rng=RNG):
    q5 = np.array([rng.uniform(-0.3, 0.3), rng.uniform(-0.5, 1.0), rng.uniform(-1.2, -0.05),
                   rng.uniform(-0.5, 1.0), rng.uniform(-1.2, -0.05)])
    return q5, rng.uniform(-1.5, 1.5, 5)


@pytest.mark.parametrize("stance", ["left", "right"])
def test_stance_mass_bias_is_stance_terms(model, stance):
    for _ in range(10):
        q5, v5 = config()
        M, bg = model.stance_mass_bias(q5, v5, stance)
        M_ref, b_ref, g_ref = ExoModel.from_urdf().stance_terms(q5, v5, stance)
        assert np.array_equal(M, M_ref)                          # the same projection (29)
        assert np.allclose(bg, b_ref + g_ref, rtol=0, atol=1e-10)  # (30)+(31) via one RNEA: round-off only
        assert np.array_equal(bg, model.stance_bias(q5, v5, stance))


def test_double_stance_mass_bias_is_double_stance_terms(model):
    for alpha in (0.0, 0.3, 1.0, 1.7, -0.2):
        q5, v5 = config()
        M, bg = model.double_stance_mass_bias(q5, v5, alpha)
        M_ref, b_ref, g_ref = model.double_stance_terms(q5, v5, alpha)
        assert np.array_equal(M, M_ref)
        assert np.allclose(bg, b_ref + g_ref, rtol=0, atol=1e-10)
    with pytest.raises(ValueError):
        model.double_stance_mass_bias(q5, v5, float("nan"))


def test_no_leak_between_configurations(model):
    """A, B, A again, through every entry point in a hot-path order: each call equals a fresh model's."""
    (qa, va), (qb, vb) = config(), config()
    calls = [lambda m, q, v: m.stance_bias(q, v, "left"),
             lambda m, q, v: m.other_ankle_jacobian(q, "left"),
             lambda m, q, v: m.stance_mass_bias(q, v, "right")[0],
             lambda m, q, v: m.stance_terms(q, v, "left")[1],
             lambda m, q, v: m.double_stance_mass_bias(q, v, 0.4)[1],
             lambda m, q, v: m.simplified_leg_bias(q, v, "left", True),
             lambda m, q, v: m.simplified_leg_terms(q, v, "left", True)[0],
             lambda m, q, v: m.simplified_leg_terms(q, v, "right", False)[2]]
    for q, v in ((qa, va), (qb, vb), (qa, va), (qa, vb)):
        for f in calls:
            assert np.array_equal(f(model, q, v), f(ExoModel.from_urdf(), q, v))


def test_same_values_in_other_arrays_hit_the_cache_and_a_changed_entry_misses(model):
    q5, v5 = config()
    first = model.stance_bias(q5, v5, "left")
    assert np.array_equal(model.stance_bias(q5.copy(), v5.copy(), "left"), first)
    v2 = v5.copy()
    v2[3] += 1e-9
    assert not np.array_equal(model.stance_bias(q5, v2, "left"), first)
    assert np.array_equal(model.stance_bias(q5, v2, "left"), ExoModel.from_urdf().stance_bias(q5, v2, "left"))


def test_returned_arrays_are_copies(model):
    q5, v5 = config()
    bg = model.stance_bias(q5, v5, "left")
    M, bgm = model.stance_mass_bias(q5, v5, "left")
    M2, b2, g2 = model.simplified_leg_terms(q5, v5, "right", True)
    ref = (bg.copy(), M.copy(), M2.copy(), b2.copy())
    for a in (bg, M, bgm, M2, b2, g2):
        a[...] = np.nan
    assert np.array_equal(model.stance_bias(q5, v5, "left"), ref[0])
    assert np.array_equal(model.stance_mass_bias(q5, v5, "left")[0], ref[1])
    M3, b3, _ = model.simplified_leg_terms(q5, v5, "right", True)
    assert np.array_equal(M3, ref[2]) and np.array_equal(b3, ref[3])


def test_leg_cache_keys_on_the_phase(model):
    q5, v5 = config()
    stance = model.simplified_leg_bias(q5, v5, "left", True)
    swing = model.simplified_leg_bias(q5, v5, "left", False)
    assert not np.array_equal(stance, swing)
    assert np.array_equal(model.simplified_leg_bias(q5, v5, "left", True), stance)
