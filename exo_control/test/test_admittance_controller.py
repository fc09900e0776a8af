"""Discrete admittance-shaping controller (spec admittance_shaping §7, §8 item 11) and the two-hip runtime."""

import dataclasses
import math

import numpy as np
import pytest
from exo_control.core.admittance_controller import (
    AdmittanceShapingController,
    HipAdmittanceRuntime,
    LegPhase,
    RuntimeConfig,
    acceleration_filter,
    sampled_closed_loop,
)
from exo_control.core.admittance_model import AdmittanceGains, CoupledModel, LegExoParams
from scipy.signal import lfilter

P = LegExoParams.paper()
# spec §3.5 reference rows (A_d = 0.02, 0.05, 0.14): the tests check properties, these are just inputs
REFS = {
    "A0.02": AdmittanceGains(0.354, 0.783, 0.0113, 24.4),
    "A0.05": AdmittanceGains(0.350, 1.377, 0.0115, 19.0),
    "A0.14": AdmittanceGains(7.027, 1.732, 0.1538, 18.5),
}
#: stated tolerance of the discrete vs continuous X_heu below 10 rad/s: magnitude 2 %, phase 2°, after removing
#: the half-sample lag of holding τ_h (a property of the test input, not of the controller). At 4 rad/s 0.5 % for
#: the A_d <= 0.05 designs (spec §8 item 11); the high-gain A_d = 0.14 design moves by 1.7 % at 333 Hz with the
#: one-sample delay (0.54 % at 1 kHz), so it is held to the 2 % band only.
MAG_TOL, PHASE_TOL_DEG, MAG_TOL_4 = 0.02, 2.0, 0.005


@pytest.mark.parametrize("rate", [333.0, 1000.0])
@pytest.mark.parametrize("vel", ["measured", "difference"])
@pytest.mark.parametrize("name", sorted(REFS))
def test_discrete_loop_stable_and_matches_continuous(rate, vel, name):
    g = REFS[name]
    loop = sampled_closed_loop(P, g, rate, delay_samples=1, velocity_source=vel)
    assert loop.is_stable(), f"spectral radius {loop.spectral_radius()}"
    w = np.linspace(0.1, 10.0, 100)
    Xc = CoupledModel(P, g).X_heu(w)
    Xd = loop.freq_response(w) * np.exp(1j * w / rate / 2.0)   # undo the ZOH half-sample lag of τ_h
    assert np.max(np.abs(np.abs(Xd) / np.abs(Xc) - 1.0)) < MAG_TOL
    assert np.degrees(np.max(np.abs(np.angle(Xd / Xc)))) < PHASE_TOL_DEG
    r4 = abs(loop.freq_response(4.0)[0]) / abs(CoupledModel(P, g).X_heu(4.0))
    assert abs(r4 - 1.0) < (MAG_TOL_4 if name != "A0.14" else MAG_TOL)


def test_decoupled_arm_is_unstable_in_discrete_time():
    """Not strapped to a leg (k_c = b_c = 0): the controlled exo diverges (spec §7 safety, §9)."""
    free = P.scaled(k_c=0.0, b_c=0.0)
    assert not sampled_closed_loop(free, REFS["A0.05"], 1000.0, 1).is_stable()


@pytest.mark.parametrize("prewarp", [True, False])
def test_filter_matches_scipy_lfilter_and_continuous_response(prewarp):
    g = REFS["A0.05"]
    rate = 333.0
    c = AdmittanceShapingController(g, rate, torque_limit=1e9, prewarp=prewarp)
    rng = np.random.default_rng(1)
    w = rng.normal(size=500)
    th = np.cumsum(w) / rate
    out = np.array([c.update(th[k], w[k]) for k in range(w.size)])
    b, a = acceleration_filter(g.omega_l0, rate, prewarp)
    af = lfilter(b, a, w)
    np.testing.assert_allclose(out, g.K_theta * th + g.K_omega * w + g.K_alpha * af, rtol=1e-10, atol=1e-12)
    # the biquad is s·H_l0(s); prewarped it is exact at ω_l0
    z = np.exp(1j * g.omega_l0 / rate)
    Gd = np.polyval(b, z) / np.polyval(a, z)
    Gc = g.omega_l0**2 * 1j * g.omega_l0 / ((1j * g.omega_l0) ** 2 + math.sqrt(2) * g.omega_l0**2 * 1j
                                             + g.omega_l0**2)
    assert abs(Gd - Gc) / abs(Gc) < (1e-9 if prewarp else 1e-3)


def test_clip_and_bad_input():
    c = AdmittanceShapingController(REFS["A0.05"], 1000.0, torque_limit=6.0)
    assert c.update(0.0, 100.0) == 6.0 and c.saturated
    assert c.update(0.0, -100.0) == -6.0
    assert c.update(float("nan"), 0.0) == 0.0
    assert c.accel_filtered == 0.0   # reset
    assert c.update(0.0, 0.0) == 0.0 and not c.saturated
    with pytest.raises(ValueError):
        AdmittanceShapingController(REFS["A0.05"], 1000.0, velocity_source="kalman")
    with pytest.raises(ValueError, match="Nyquist"):
        acceleration_filter(2000.0, 333.0)


def _run(rt: HipAdmittanceRuntime, t0: float, n: int, rate: float, omega: float = 1.0):
    outs = []
    for k in range(n):
        outs.append(rt.step(t0 + k / rate, [0.1, -0.1], [omega, -omega]))
    return outs


def test_runtime_ramps_on_enable_and_disable():
    rate = 1000.0
    rt = HipAdmittanceRuntime(REFS["A0.05"], RuntimeConfig(rate=rate, ramp_time=0.5))
    outs = _run(rt, 0.0, 100, rate)
    assert all(np.all(o.torque == 0.0) for o in outs) and outs[-1].state == "disabled"
    rt.set_enabled(True)
    outs = _run(rt, 0.1, 600, rate)
    ramps = np.array([o.ramp for o in outs])
    assert np.all(np.diff(ramps) >= 0) and ramps[124] == pytest.approx(0.25, abs=0.01)
    assert ramps[498] < 1.0 and ramps[-1] == 1.0
    assert outs[-1].state == "active"
    tau = outs[-1].torque
    assert tau[0] > 0 and tau[1] < 0   # independent hips, each positive feedback of its own motion
    assert abs(outs[124].torque[0]) == pytest.approx(0.25 * abs(outs[124].raw_torque[0]), rel=0.05)
    rt.set_enabled(False)
    outs = _run(rt, 0.7, 600, rate)
    assert outs[250].state == "ramping_down" and 0.0 < outs[250].ramp < 1.0 and outs[-1].state == "disabled"
    assert np.all(outs[-1].torque == 0.0)


def test_runtime_stale_and_bad_input_give_zero_torque():
    rate = 333.0
    rt = HipAdmittanceRuntime(REFS["A0.05"], RuntimeConfig(rate=rate, ramp_time=0.0))
    rt.set_enabled(True)
    outs = _run(rt, 0.0, 10, rate)
    assert np.all(outs[-1].torque != 0.0)
    t_last = 9 / rate
    assert rt.check_stale(t_last + 1.5 / rate) is None
    out = rt.check_stale(t_last + 2.5 / rate)
    assert out is not None and np.all(out.torque == 0.0) and "stale input" in out.reasons
    # next good sample: filters restarted, torque from a reset state (ramp restarts from 0, here instant)
    out = rt.step(t_last + 3 / rate, [0.1, -0.1], [1.0, -1.0])
    assert out.ramp == 1.0
    # a gap seen from the sample times resets too
    out = rt.step(t_last + 20 / rate, [0.1, -0.1], [1.0, -1.0])
    assert any("sample gap" in r for r in out.reasons)
    out = rt.step(t_last + 21 / rate, [float("nan"), 0.0], [1.0, -1.0])
    assert np.all(out.torque == 0.0) and any("non-finite" in r for r in out.reasons)
    out = rt.step(t_last + 22 / rate, [0.1], [1.0])
    assert np.all(out.torque == 0.0) and out.state == "fault"


def test_runtime_velocity_watchdog_trips():
    rt = HipAdmittanceRuntime(REFS["A0.05"], RuntimeConfig(rate=1000.0, ramp_time=0.0, velocity_limit=5.0))
    rt.set_enabled(True)
    _run(rt, 0.0, 5, 1000.0)
    out = rt.step(0.005, [0.1, 0.1], [6.0, 0.0])
    assert out.state == "tripped" and np.all(out.torque == 0.0) and "watchdog" in out.reasons[-1]
    out = rt.step(0.006, [0.1, 0.1], [1.0, 0.0])
    assert np.all(out.torque == 0.0)   # stays off until enabled again
    rt.set_enabled(True)
    out = rt.step(0.007, [0.1, 0.1], [1.0, 0.0])
    assert out.state == "active" and out.torque[0] != 0.0


# --- swing phase gating (walking) -----------------------------------------------------------------------------

def _gated(rate=333.33, gate_ramp=0.1, **kw):
    rt = HipAdmittanceRuntime(REFS["A0.05"], RuntimeConfig(rate=rate, ramp_time=0.0, gating="swing",
                                                           gate_ramp_time=gate_ramp, **kw))
    rt.set_enabled(True)
    return rt


def test_gating_passes_the_swing_leg_and_ramps_the_stance_leg_to_zero():
    rate = 333.33
    rt = _gated(rate)
    dt = 1.0 / rate
    left_swing = LegPhase(0.0, left_stance=False, right_stance=True)
    outs = []
    for k in range(60):
        t = k * dt
        outs.append(rt.step(t, [0.1, -0.1], [1.0, -1.0], dataclasses.replace(left_swing, t=t - dt)))
    gates = np.array([o.gate for o in outs])
    # the swing leg's gate rises 0 -> 1 over gate_ramp_time (0.1 s = 33.3 samples), the stance leg's stays 0
    assert gates[0, 0] == pytest.approx(dt / 0.1, rel=1e-6)
    assert np.all(np.diff(gates[:, 0]) >= 0.0) and gates[32, 0] < 1.0 and gates[34, 0] == 1.0
    assert np.all(gates[:, 1] == 0.0)
    assert np.all([o.torque[1] == 0.0 for o in outs]) and outs[-1].torque[0] == pytest.approx(outs[-1].raw_torque[0])
    assert outs[-1].raw_torque[1] != 0.0      # the stance leg's law keeps running (filters warm for its swing)
    # the left leg lands: its torque ramps to zero within gate_ramp_time, never jumps
    t0 = 60 * dt
    both = LegPhase(t0, True, True)
    tau = [rt.step(t0 + k * dt, [0.1, -0.1], [1.0, -1.0], dataclasses.replace(both, t=t0 + (k - 1) * dt)).torque[0]
           for k in range(40)]
    assert tau[0] > 0.0 and np.all(np.diff(tau) < 0.0 + 1e-12) and tau[-1] == 0.0


@pytest.mark.parametrize("phase, why", [(None, "no gait state"), (LegPhase(-1.0, False, False), "stale"),
                                        (LegPhase(0.5, False, False, flight=True), "FLIGHT")])
def test_gating_zero_torque_on_missing_stale_or_flight_gait_state(phase, why):
    rate = 333.33
    rt = _gated(rate, gate_ramp=0.0)
    ok = rt.step(0.5, [0.1, -0.1], [1.0, -1.0], LegPhase(0.5, False, False))
    assert np.all(ok.torque != 0.0) and ok.gate == (1.0, 1.0)
    out = rt.step(0.5 + 1.0 / rate, [0.1, -0.1], [1.0, -1.0], phase)
    assert np.all(out.torque == 0.0) and out.gate == (0.0, 0.0)
    assert any(why in r for r in out.reasons), out.reasons


def test_gating_none_ignores_the_gait_state_and_bad_config_is_rejected():
    rt = HipAdmittanceRuntime(REFS["A0.05"], RuntimeConfig(rate=333.33, ramp_time=0.0))
    rt.set_enabled(True)
    out = rt.step(0.0, [0.1, -0.1], [1.0, -1.0], None)
    assert np.all(out.torque != 0.0) and out.gate == (1.0, 1.0)
    with pytest.raises(ValueError, match="gating"):
        RuntimeConfig(gating="stance")
    with pytest.raises(ValueError, match="gait_stale_time"):
        RuntimeConfig(gating="swing", gait_stale_time=0.0)
