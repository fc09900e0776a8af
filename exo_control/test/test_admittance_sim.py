"""1-DOF time-domain simulation of the claims (spec admittance_shaping §8 items 7-11), with the runtime class."""

import math

import numpy as np
import pytest
from exo_control.core.admittance_model import AdmittanceGains, CoupledModel, LegExoParams
from exo_control.core.admittance_sim import OneDofSim, decoupled_run, fit_sinusoid, summarize

P = LegExoParams.paper()
G = {
    0.0: AdmittanceGains(0.344, 0.340, 0.0120, 52.2),
    0.02: AdmittanceGains(0.354, 0.783, 0.0113, 24.4),
    0.05: AdmittanceGains(0.350, 1.377, 0.0115, 19.0),
}
W = 4.0


def tau_sine(t):
    return 2.0 * math.sin(W * t)


@pytest.mark.parametrize("rate", [333.0, 1000.0])
def test_motion_amplification_same_human_torque(rate):
    bare = summarize(OneDofSim(P, rate, exo=False).run_torque(tau_sine, 20.0), W)
    assert bare.theta_h_amplitude == pytest.approx(0.1427, rel=0.005)
    unpowered = summarize(OneDofSim(P, rate).run_torque(tau_sine, 20.0), W)
    assert unpowered.theta_h_amplitude == pytest.approx(0.130, rel=0.01)
    a05 = summarize(OneDofSim(P, rate, G[0.05]).run_torque(tau_sine, 20.0), W)
    assert a05.theta_h_amplitude == pytest.approx(0.203, rel=0.03)
    # time domain agrees with the frequency response of the continuous design
    assert a05.theta_h_amplitude == pytest.approx(2.0 * abs(CoupledModel(P, G[0.05]).X_heu(W)), rel=0.005)
    assert a05.tau_e_amplitude == pytest.approx(1.13, rel=0.03)
    assert abs(a05.tau_e_phase_vs_omega_e) < 5.0      # negative-damper signature (§8 item 9)
    assert a05.saturated_fraction == 0.0


def test_torque_reduction_same_motion():
    def th(t):
        return 0.2 * math.sin(W * t)

    def wh(t):
        return 0.8 * math.cos(W * t)

    def ah(t):
        return -3.2 * math.sin(W * t)

    bare = summarize(OneDofSim(P, 1000.0, exo=False).run_motion(th, wh, ah, 20.0), W).tau_h_amplitude
    r05 = summarize(OneDofSim(P, 1000.0, G[0.05]).run_motion(th, wh, ah, 20.0), W).tau_h_amplitude / bare
    r02 = summarize(OneDofSim(P, 1000.0, G[0.02]).run_motion(th, wh, ah, 20.0), W).tau_h_amplitude / bare
    assert r05 == pytest.approx(0.70, rel=0.03)
    assert r02 == pytest.approx(0.87, rel=0.03)


def test_amplitude_ordering_with_gait_like_torque():
    """§8 item 10 (Fig. 12): unpowered < A_d = 0 < 0.02 < 0.05 for a periodic multi-harmonic τ_h near gait rates."""
    def tau(t):
        return 1.5 * math.sin(3.8 * t) + 0.5 * math.sin(7.6 * t + 0.4) + 0.2 * math.sin(11.4 * t + 1.0)

    def swing(sim):
        tr = sim.run_torque(tau, 25.0)
        m = tr.t > 10.0
        return float(np.ptp(tr.theta_h[m]))

    amps = [swing(OneDofSim(P, 1000.0))] + [swing(OneDofSim(P, 1000.0, G[a])) for a in (0.0, 0.02, 0.05)]
    assert amps == sorted(amps) and len(set(amps)) == 4


def test_decoupled_arm_trips_the_watchdog():
    t_trip, why = decoupled_run(P, G[0.05], 1000.0)
    assert t_trip < 1.0 and "watchdog" in why


def test_fit_sinusoid():
    t = np.linspace(0, 10, 5001)
    s = fit_sinusoid(t, 0.3 * np.sin(2 * t + 0.5) + 0.1, 2.0)
    assert s.amplitude == pytest.approx(0.3) and s.phase == pytest.approx(0.5) and s.offset == pytest.approx(0.1)
