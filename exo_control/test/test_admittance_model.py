"""Coupled leg-exo model (spec admittance_shaping §1, §8 items 1, 2, 4): polynomial form, margins, limits."""

import math

import numpy as np
import pytest
from exo_control.core.admittance_design import evaluate
from exo_control.core.admittance_model import AdmittanceGains, CoupledModel, LegExoParams
from scipy.optimize import brentq

P = LegExoParams.paper()
A05 = AdmittanceGains(0.350, 1.377, 0.0115, 19.0)   # spec §3.5 reference row A_d = 0.05


def chain_X_heu(p: LegExoParams, g: AdmittanceGains, w: np.ndarray) -> np.ndarray:
    """(6)-(13) literally, as rational functions of s (singular at s = 0, so only for w > 0)."""
    s = 1j * w
    Yh = s / (p.I_h * s**2 + p.b_h * s + p.k_h)
    Ye = s / (p.I_e * s**2 + p.b_e * s + p.k_e)
    Zc = (p.b_c * s + p.k_c) / s
    H = g.omega_l0**2 / (s**2 + math.sqrt(2) * g.omega_l0 * s + g.omega_l0**2)
    Ue = g.K_alpha * H * s + g.K_omega + g.K_theta / s
    Yeu = Ye / (1 - Ye * Ue)
    Zceu = Zc / (1 + Zc * Yeu)
    Yheu = Yh / (1 + Yh * Zceu)
    return Yheu / s, Yh * Zceu


@pytest.mark.parametrize("g", [AdmittanceGains.zero(), A05, AdmittanceGains(0.0, 0.0, 1.0, 10.0)])
def test_polynomial_form_equals_transfer_function_chain(g):
    w = np.logspace(-1, 3, 200)
    m = CoupledModel(P, g)
    X, L = chain_X_heu(P, g, w)
    np.testing.assert_allclose(m.X_heu(w), X, rtol=1e-8)
    np.testing.assert_allclose(m.L_heu(w), L, rtol=1e-8)
    # Δ is the characteristic polynomial of the 6-state model (§1.4)
    A, *_ = m.state_space()
    np.testing.assert_allclose(np.sort_complex(m.closed_loop_poles()), np.sort_complex(np.linalg.eigvals(A)),
                               rtol=1e-6)
    # no s = 0 singularity: DC is finite
    assert np.isfinite(m.X_heu(0.0))


def test_bare_leg_figures():
    m = CoupledModel(P, AdmittanceGains.zero())
    assert abs(m.X_h(0.0)) == pytest.approx(0.01828, abs=1e-5)
    assert abs(m.X_h(4.0)) == pytest.approx(0.07136, abs=5e-5)
    w = np.linspace(3.5, 4.5, 10001)
    mag = np.abs(m.X_h(w))
    assert mag.max() == pytest.approx(0.07162, abs=5e-5)
    assert w[np.argmax(mag)] == pytest.approx(3.956, abs=0.005)
    np.testing.assert_allclose(np.sort_complex(P.leg_poles), [-0.5178 - 3.9894j, -0.5178 + 3.9894j], atol=1e-3)
    assert P.leg_damping_ratio == pytest.approx(0.1287, abs=1e-4)


def test_unpowered_exo_resists():
    r = evaluate(P, AdmittanceGains.zero())
    assert r.A == pytest.approx(0.0, abs=1e-6)
    assert r.R == pytest.approx(0.018, abs=0.002)
    assert r.ratio_at_4 == pytest.approx(0.91, abs=0.01)
    assert r.stable and r.passive


@pytest.mark.parametrize("K_alpha, gm_paper, stable", [(1.0, 1.318, True), (1.5, 0.858, False)])
def test_fig5_gain_margins(K_alpha, gm_paper, stable):
    m = CoupledModel(P, AdmittanceGains(0.0, 0.0, K_alpha, 10.0))
    assert m.gain_margin() == pytest.approx(gm_paper, abs=0.01)
    assert m.is_stable() is stable
    # L_heu has no unstable poles (the paper's Nyquist argument), so GM > 1 ⟺ stable here
    assert np.all(m.clamped_exo_poles().real < 0)
    if not stable:
        rhp = m.closed_loop_poles()
        rhp = rhp[rhp.real > 0]
        assert rhp.size == 2
        assert rhp[0].real == pytest.approx(0.13, abs=0.02) and abs(rhp[0].imag) == pytest.approx(4.8, abs=0.1)


def _k_alpha_crit(omega_l0: float, hi: float) -> float:
    def f(k):
        return CoupledModel(P, AdmittanceGains(0.0, 0.0, k, omega_l0)).closed_loop_poles().real.max()
    return brentq(f, 1e-4, hi, xtol=1e-6)


def test_acceleration_only_stability_limit():
    k = _k_alpha_crit(10.0, 1.5)
    assert 1.2 < k < 1.3          # paper 1.22, re-impl 1.294 (spec §9 item 5)
    # GM crosses 1 at the same gain: the margin and the pole test agree
    assert CoupledModel(P, AdmittanceGains(0, 0, k - 1e-3, 10.0)).gain_margin() > 1.0
    assert CoupledModel(P, AdmittanceGains(0, 0, k + 1e-3, 10.0)).gain_margin() < 1.0


def test_unfiltered_limit_tends_to_exo_inertia():
    """Appendix B (B.12): as ω_l0 → ∞ the limit on K_α tends to I_e, whatever the leg."""
    k = _k_alpha_crit(1e4, 0.1)
    assert k == pytest.approx(P.I_e, rel=0.06)


def test_bad_parameters_are_rejected():
    with pytest.raises(ValueError, match="finite"):
        LegExoParams(I_h=float("nan"))
    with pytest.raises(ValueError, match="positive"):
        LegExoParams(I_e=0.0)
    with pytest.raises(ValueError, match="omega_l0"):
        AdmittanceGains(0, 0, 0, -1.0)
    with pytest.raises(ValueError, match="unknown"):
        LegExoParams.from_dict({"I_hip": 1.0})
