"""Optimizer (28) and its output properties (spec admittance_shaping §3, §8 items 3, 5, 6, 7)."""

import numpy as np
import pytest
from exo_control.core.admittance_design import (
    DesignSettings,
    assistance_function,
    evaluate,
    ratios,
    resistance_function,
    synthesize,
)
from exo_control.core.admittance_model import AdmittanceGains, CoupledModel, LegExoParams

P = LegExoParams.paper()
DENSE = np.logspace(-3, 5, 40001)


@pytest.fixture(scope="module")
def design_005():
    return synthesize(0.05, P)


def check_properties(rep, target, epsilon=0.4):
    """spec §8 item 5, checked independently of the optimizer's own bookkeeping."""
    m = CoupledModel(P, rep.gains)
    assert abs(rep.A - target) <= 1e-3 and rep.R <= 1e-3
    assert np.all(m.closed_loop_poles().real < 0)
    assert rep.gain_margin > 1.0
    X = m.X_heu(DENSE)
    assert np.max(X.imag) <= 0.0, "passivity (17) violated on the dense grid"
    assert abs(m.damping_ratio() - P.leg_damping_ratio) / P.leg_damping_ratio < epsilon
    assert np.all(m.clamped_exo_poles().real < 0)          # leg-clamped controlled exo stable
    assert np.any(m.free_exo_poles().real > 0)             # the free controlled exo is unstable by design


def test_ratio_functions():
    w = np.linspace(0, 10, 11)
    Xh = np.ones(11)
    Xheu = np.concatenate((np.full(5, 0.5), np.full(6, 2.0)))
    np.testing.assert_allclose(assistance_function(Xheu, Xh), np.where(Xheu > 1, 1.0, 0.0))
    np.testing.assert_allclose(resistance_function(Xheu, Xh), np.where(Xheu < 1, 0.5, 0.0))
    A, R = ratios(w, Xheu, Xh, 10.0)
    assert A > 0 and R > 0    # assisted and resisted bands can coexist (spec §2)


def test_design_005_properties(design_005):
    assert design_005.feasible
    rep = design_005.report
    check_properties(rep, 0.05)
    # motion amplification near 1.4 at 4 rad/s (spec §3.5: 1.425; §8 item 7 tolerance ±3 %)
    assert rep.ratio_at_4 == pytest.approx(1.425, rel=0.03)
    # generic check: the ratio is 1 + AF(ω), and its mean over [0, 10] rad/s is A_d
    m = CoupledModel(P, rep.gains)
    w = np.linspace(0, 10, 4001)
    ratio = np.abs(m.X_heu(w)) / np.abs(m.X_h(w))
    assert np.trapezoid(np.maximum(ratio - 1, 0), w) / 10 == pytest.approx(0.05, abs=1e-3)
    # near DC and above ~8 rad/s the ratio is ≈ 1.00-1.02 for A_d ≤ 0.05
    assert np.all(np.abs(ratio[w < 0.5] - 1) < 0.02) and np.all(np.abs(ratio[w > 8] - 1) < 0.02)
    # the continuation visited every step and each was met
    assert [round(s.target, 2) for s in design_005.steps] == [0.0, 0.01, 0.02, 0.03, 0.04, 0.05]
    assert all(s.accepted for s in design_005.steps)


def test_design_0_is_transparent(design_005):
    rep = design_005.steps[0].report
    m = CoupledModel(P, rep.gains)
    w = np.linspace(0, 10, 2001)
    assert np.max(np.abs(np.abs(m.X_heu(w)) / np.abs(m.X_h(w)) - 1)) < 0.005
    # impedance cancellation: K ≈ (k_e, b_e, I_e)
    assert rep.gains.K_theta == pytest.approx(P.k_e, rel=0.05)
    assert rep.gains.K_omega == pytest.approx(P.b_e, rel=0.05)
    assert rep.gains.K_alpha == pytest.approx(P.I_e, rel=0.05)


def test_infeasible_target_reports_best_feasible():
    # coarse steps and no multi-start keep this quick (and stop early: the reporting is what is checked here)
    res = synthesize(0.3, P, DesignSettings(step=0.1, maxfev=1500, restarts=False))
    assert not res.feasible
    assert res.best_feasible_A is not None and 0.0 < res.best_feasible_A < 0.3
    assert "best feasible assistance ratio" in res.message
    assert res.report.feasible and res.report.A == pytest.approx(res.best_feasible_A)


def test_heavy_exo_cannot_be_made_transparent():
    """An arm as heavy as the simulated X2's hip (≈ 1.9 kg m²): even A_d = 0 (R = 0) is out of reach."""
    heavy = LegExoParams(I_e=1.9, b_e=1.0, k_e=0.0)
    res = synthesize(0.02, heavy, DesignSettings(maxfev=1500, restarts=False))
    assert not res.feasible and res.best_feasible_A is None
    assert "cannot be made transparent" in res.message
    assert res.report.feasible and res.report.R > 0.1


def test_bad_target():
    with pytest.raises(ValueError):
        synthesize(float("nan"), P)
    with pytest.raises(ValueError):
        synthesize(-0.1, P)


def test_report_flags_violations():
    rep = evaluate(P, AdmittanceGains(0.0, 0.0, 1.5, 10.0))
    assert not rep.stable and not rep.feasible
    assert any("unstable" in v for v in rep.violations)


@pytest.mark.slow
def test_passive_maximum_assistance():
    """spec §8 item 6 / §9 item 6: with passivity (ε = 0.4) the continuation reaches A_d = 0.14 (paper 0.1422);
    the maximum it finds lies in 0.12-0.24."""
    res = synthesize(1.0, P)
    assert not res.feasible
    assert 0.12 <= res.best_feasible_A <= 0.24
    s014 = next(s for s in res.steps if abs(s.target - 0.14) < 1e-9)
    assert s014.accepted
    check_properties(s014.report, 0.14)


@pytest.mark.slow
def test_without_passivity_stable_but_not_passive():
    """spec §8 item 6: without (17) the stable solutions go on past the passive limit and fail the test."""
    res = synthesize(0.3, P, DesignSettings(passivity=False))
    assert res.feasible
    rep = res.report
    assert rep.stable and rep.gain_margin > 1
    assert not rep.passive
