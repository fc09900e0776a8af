"""Unit tests of the hybrid FES cores: trajectories (§4), laws (11) and (15)-(18), allocator (§3.3-3.4), S1-S11."""

import math

import numpy as np
import pytest
from exo_fes.core.allocator import AllocatorConfig, StimAllocator, motor_names
from exo_fes.core.controller import (
    FesControllerConfig,
    FesInput,
    HybridFesController,
    VirtualKneeSpring,
    stiffness_coefficients,
)
from exo_fes.core.safety import (
    HoldTimer,
    OverCurrentMonitor,
    SafetyLatch,
    SafetyLimits,
    StartupSequencer,
    TrackingErrorMonitor,
    joint_angle_violations,
    knee_torque_sensor_violations,
    limit_pulse_widths,
    non_finite,
    stale,
    tension_violations,
)
from exo_fes.core.trajectory import NORMATIVE_HIP_DEG, NORMATIVE_KNEE_DEG, NORMATIVE_PHASE, GaitReference


def test_reference_fits_table_and_conventions():
    ref = GaitReference.for_speed(0.8)
    assert ref.period == 2.0 and GaitReference.for_speed(0.5).period == 3.1
    for ph, h, k in zip(NORMATIVE_PHASE, NORMATIVE_HIP_DEG, NORMATIVE_KNEE_DEG):
        s = ref.sample(ph * ref.period)
        assert math.degrees(s.q[2]) == pytest.approx(h, abs=1.5)      # right hip, flexion +
        assert math.degrees(s.q[3]) == pytest.approx(-k, abs=1.5)     # right knee, flexion −
        sl = ref.sample(((ph + 0.5) % 1.0) * ref.period)
        assert sl.q[0] == pytest.approx(s.q[2], abs=1e-9)              # left = right shifted by T/2
    # derivatives are consistent with finite differences
    a, b = ref.sample(0.3), ref.sample(0.3 + 1e-5)
    assert (b.q - a.q) / 1e-5 == pytest.approx(a.qd, rel=1e-3, abs=1e-3)
    ph = GaitReference(2.0, indexing="phase")
    assert ph.sample(0.0, phase=0.25).q == pytest.approx(ref.sample(0.5).q)


def test_virtual_knee_spring_series_and_range():
    half, b = stiffness_coefficients(10.0, 14.0, 30)
    assert half == 12.0 and np.allclose(b[1::2], 0.0) and b[0] == pytest.approx(8.0 / math.pi)
    k = VirtualKneeSpring(10.0, 14.0)
    lo, hi = k.range()
    assert lo == pytest.approx(9.641, abs=0.01) and hi == pytest.approx(14.359, abs=0.01)
    assert k(0.5)[1] == pytest.approx(14.0, abs=0.3) and k(1.5)[1] == pytest.approx(10.0, abs=0.3)
    assert k(0.5)[0] == pytest.approx(k(1.5)[1])  # K_L(t) = K_R(t − 1)
    lo4, hi4 = VirtualKneeSpring(10.0, 4.0).range()
    assert lo4 == pytest.approx(3.462, abs=0.01) and hi4 == pytest.approx(10.538, abs=0.01)


def _ctrl(**kw):
    return HybridFesController(FesControllerConfig.from_dict(kw), GaitReference.for_speed(0.8))


def test_kinematic_law_11_by_hand():
    c = _ctrl()
    c.enable(True, False)
    ref = c.reference.sample(0.0)
    q = ref.q - np.radians([1.0, -2.0, 0.5, 0.0])   # e = +1, −2, +0.5, 0 deg
    out = c.update(FesInput(0.0, q, ref.qd, np.zeros(2)))
    e = np.array([1.0, -2.0, 0.5, 0.0])
    r = 20.0 * e
    z = math.sqrt(e @ e + r @ r)
    expect = 0.4 * r + (0.35 + 0.002 * z + 0.0001 * z * z + 0.0) * np.sign(r)
    assert out.u_kappa == pytest.approx(expect, rel=1e-6)
    assert out.u_s == pytest.approx([0, 0]) and out.e_s == pytest.approx([0, 0])  # Remark 1, C4


def test_torque_loop_uses_previous_us_and_si_cross_term():
    c = _ctrl()
    c.enable(True, True)
    ref = c.reference.sample(0.0)
    q = ref.q - np.radians([0.0, 2.0, 0.0, 0.0])
    o1 = c.update(FesInput(0.0, q, ref.qd, np.zeros(2)))
    assert o1.u_kappa[0] == pytest.approx(0.0, abs=1e-12)  # e = 0 at the hip: sgn(0) = 0
    # (16): e_s after one tick = (τ_d − τ_k) dt
    assert o1.e_s[0] == pytest.approx(o1.tau_d[0] * 1e-3)
    u_kk = o1.u_kappa[[1, 3]] * math.pi / 180.0
    ek = o1.e[[1, 3]]
    expect = 0.05 * o1.e_s + (6.5 * np.linalg.norm(ek) + 0.05 * np.linalg.norm(u_kk)) * np.sign(o1.e_s)
    assert o1.u_s == pytest.approx(expect)
    # next tick: (11) sees ‖u_s‖ of the previous tick (D17)
    ref1 = c.reference.sample(0.001)
    o2 = c.update(FesInput(0.001, ref1.q - np.radians([0.0, 2.0, 0.0, 0.0]), ref1.qd, np.zeros(2)))
    e = np.degrees(o2.e)
    r = np.degrees(ref1.qd - ref1.qd) + 20 * e
    z = math.sqrt(e @ e + r @ r)
    robust = 0.35 + 0.002 * z + 0.0001 * z * z + 0.05 * np.linalg.norm(o1.u_s)
    assert o2.u_kappa[1] == pytest.approx(0.4 * r[1] + robust * np.sign(r[1]), rel=1e-6)


def test_startup_order_and_anti_windup():
    c = _ctrl(anti_windup=True, es_max=0.01)
    with pytest.raises(ValueError):
        c.enable(False, True)
    ref = c.reference.sample(0.0)
    out = c.update(FesInput(0.0, ref.q, ref.qd, np.zeros(2)))
    assert np.all(out.u_kappa == 0) and np.all(out.u_s == 0)  # both loops off before start
    c.enable(True, True)
    for k in range(200):
        out = c.update(FesInput(k * 1e-3, ref.q - 0.2, ref.qd, np.full(2, -50.0)))
    assert np.all(np.abs(out.e_s) <= 0.01 + 1e-12)
    frozen = c.e_s.copy()
    c.update(FesInput(0.2, ref.q - 0.2, ref.qd, np.zeros(2)), freeze=np.array([True, True]))
    assert c.e_s == pytest.approx(frozen)


def test_config_rejects_bad_values():
    for bad in ({"kin_angle_unit": "grad"}, {"alpha": -1.0}, {"nope": 1}, {"k1": float("nan")}):
        with pytest.raises(ValueError):
            FesControllerConfig.from_dict(bad)
    assert FesControllerConfig().to_dict()["stiffness_k2"] == 14.0


# ---- allocator ------------------------------------------------------------------------------------------

def _alloc(**kw):
    return StimAllocator(AllocatorConfig.from_dict(kw), SafetyLimits())


def test_switching_rule_and_allocation_20_21():
    a = _alloc()
    out = a.update(0.0, np.array([1.0, 12.0, -2.0, -20.0]), np.array([0.5, -0.25]))
    # knee rows of u_κ → muscles: left + → quadriceps 120 us, right − → hamstrings 200 us
    assert out.stim.pulse_width == pytest.approx([120.0, 0.0, 0.0, 200.0])
    assert out.stim.current == pytest.approx([80.0, 0.0, 0.0, 80.0]) and np.all(out.stim.frequency == 60.0)
    assert out.sigma_m == pytest.approx([1, 0, 0, 1])
    # (20): u_e = k_e [u_κ,LH, u_s,L, u_κ,RH, u_s,R]
    assert out.u_e == pytest.approx(0.8 * np.array([1.0, 0.5, -2.0, -0.25]))
    assert out.motor_current == pytest.approx([0.32, 0.4, -0.64, -0.2])
    assert out.joint_torque == pytest.approx(4.0 * out.motor_current)


def test_pulse_width_limits_s5_and_fixed_amplitude_s4():
    a = _alloc()
    pw = a.update(0.0, np.array([0, 1.5, 0, -1000.0]), np.zeros(2)).stim.pulse_width
    assert pw == pytest.approx([0.0, 0.0, 0.0, 300.0])  # 15 us → 0 (below 20), 10000 → PW_max
    with pytest.raises(ValueError):
        SafetyLimits.from_dict({"pw_max_left_quadriceps": 600.0})
    with pytest.raises(ValueError):
        SafetyLimits.from_dict({"stim_current": 200.0})


def test_antagonist_exclusion_s6_last_check():
    pw, reasons = limit_pulse_widths(np.array([100.0, 100.0, 0.0, 50.0]), SafetyLimits())
    assert pw == pytest.approx([0.0, 0.0, 0.0, 50.0]) and any("antagonists" in r for r in reasons)


def test_current_saturation_and_slew_s3():
    a = _alloc()
    cur = [a.update(k * 1e-3, np.array([100.0, 0, 0, 0]), np.zeros(2)).motor_current[0] for k in range(20)]
    assert np.max(np.abs(np.diff([0.0] + cur))) <= 1000.0 * 1e-3 + 1e-9   # slew 1000 A/s
    cur += [a.update(0.02 + k * 1e-3, np.array([30.0, 0, 0, 0]), np.zeros(2)).motor_current[0] for k in range(20)]
    assert max(cur) <= 10.0 + 1e-9
    # raw command beyond I_stop for longer than t_hold → latched stop
    b = _alloc()
    outs = [b.update(k * 1e-3, np.array([200.0, 0, 0, 0]), np.zeros(2)) for k in range(80)]
    assert outs[-1].safe_state and any("over-current" in r for r in outs[-1].reasons)
    assert not outs[10].safe_state


def test_estop_s1_latched_and_explicit_reset():
    a = _alloc()
    a.update(0.0, np.array([5.0, 20.0, 5.0, -20.0]), np.array([1.0, 1.0]))
    a.trip("e-stop", 0.001)
    out = a.update(0.001, np.array([5.0, 20.0, 5.0, -20.0]), np.array([1.0, 1.0]))
    assert out.safe_state and out.stim.stop and np.all(out.stim.pulse_width == 0) and np.all(out.motor_current == 0)
    for k in range(5):  # latched: commands do not resume it
        assert a.update(0.002 + k * 1e-3, np.ones(4), np.ones(2)).safe_state
    a.reset()
    assert not a.update(0.01, np.ones(4), np.ones(2)).safe_state


def test_non_finite_command_s11():
    a = _alloc()
    out = a.update(0.0, np.array([np.nan, 0, 0, 0]), np.zeros(2))
    assert out.safe_state and "non-finite" in out.reasons[0]
    assert non_finite(q=[0.0, np.inf]) == ["non-finite value in q"]


def test_cable_topology_lead_follower():
    a = _alloc(topology="cable")
    assert motor_names("cable")[:4] == ("left_hip_flexion", "left_hip_extension", "left_knee_extension",
                                        "left_knee_flexion")
    for k in range(50):
        out = a.update(k * 1e-3, np.array([2.0, 0.0, -2.0, 0.0]), np.array([1.0, -1.0]))
    cur = out.motor_current
    assert np.all(cur >= 0)
    # per joint: exactly one lead, the follower at pretension
    assert out.sigma_e.reshape(4, 2).sum(axis=1) == pytest.approx([1, 1, 1, 1])
    assert cur[1] == pytest.approx(0.2) and cur[0] == pytest.approx(0.2 + 0.8 * 0.4 * 2.0)  # LH flexion leads
    assert cur[4] == pytest.approx(0.2) and cur[5] == pytest.approx(0.2 + 0.8 * 0.4 * 2.0)  # RH extension leads
    assert out.joint_torque[0] > 0 > out.joint_torque[2]


def test_hysteresis_and_dwell_options():
    a = _alloc(dwell=0.05)
    a.update(0.0, np.array([0, 10.0, 0, 0]), np.zeros(2))
    out = a.update(0.001, np.array([0, -10.0, 0, 0]), np.zeros(2))
    assert np.all(out.stim.pulse_width == 0)  # no switch to the antagonist before the dwell time
    out = a.update(0.06, np.array([0, -10.0, 0, 0]), np.zeros(2))
    assert out.stim.pulse_width[1] == pytest.approx(100.0)


# ---- safety rules ---------------------------------------------------------------------------------------

def test_s2_watchdog_staleness():
    assert stale(1.0, None, 0.01) and stale(1.02, 1.0, 0.01) and not stale(1.005, 1.0, 0.01)


def test_s7_joint_angle_limits_project_convention():
    lim = SafetyLimits()
    assert joint_angle_violations(np.radians([0.0, -45.0, 10.0, -5.0]), lim) == []
    assert joint_angle_violations(np.radians([0.0, -96.0, 0.0, 0.0]), lim)[0].startswith(
        "joint-angle limit on left_knee")
    assert "right_knee" in joint_angle_violations(np.radians([0.0, 0.0, 0.0, 11.0]), lim)[0]
    assert "left_hip" in joint_angle_violations(np.radians([-36.0, 0.0, 0.0, 0.0]), lim)[0]


def test_s8_runaway_needs_hold_time():
    m = TrackingErrorMonitor(SafetyLimits())
    e = np.radians([0.0, 35.0, 0.0, 0.0])
    assert m.update(0.0, e) == [] and m.update(0.15, e) == []
    assert "left_knee" in m.update(0.25, e)[0]
    assert m.update(0.26, np.zeros(4)) == []


def test_s3_s10_monitors():
    oc = OverCurrentMonitor(np.array([1.0]), 0.05, ("x",))
    assert oc.update(0.0, np.array([2.0])) == [] and oc.update(0.06, np.array([2.0]))
    lim = SafetyLimits()
    assert tension_violations(np.array([10.0, 400.0, -50.0]), lim, ("a", "b", "c"))[0].startswith("cable tension")
    assert len(tension_violations(np.array([10.0, 400.0, -50.0]), lim, ("a", "b", "c"))) == 2
    assert knee_torque_sensor_violations(np.array([0.0, 500.0]), lim)[0].startswith("knee torque sensor right")
    h = HoldTimer(0.1)
    assert not h.update(0.0, True) and h.update(0.11, True)


def test_s9_sequencer_and_latch():
    s = StartupSequencer(0.5, 1.0)
    assert s.update(0.0) == (False, False)
    s.start(0.0)
    assert s.update(0.4) == (False, False) and s.update(0.6) == (True, False) and s.update(1.6) == (True, True)
    latch = SafetyLatch()
    latch.trip("a", 1.0)
    latch.trip("b", 2.0)
    assert latch.tripped and latch.reasons == ["a", "b"] and latch.trip_time == 1.0
    latch.reset()
    assert not latch.tripped


def test_delay_aware_variant_feedforward_and_predictor_act_on_knees_only():
    paper = _ctrl()
    aware = _ctrl(delay_compensation="feedforward", ff_hip=False)
    for c in (paper, aware):
        c.enable(True, False)
    ref = paper.reference.sample(0.4)
    q = ref.q - np.radians([1.0, -1.0, 1.0, -1.0])
    qd = ref.qd - np.radians([5.0, 5.0, 5.0, 5.0])
    a = paper.update(FesInput(0.4, q, qd, np.zeros(2)))
    b = aware.update(FesInput(0.4, q, qd, np.zeros(2)))
    assert np.all(a.u_ff == 0) and np.all(b.u_ff[[0, 2]] == 0) and np.any(b.u_ff[[1, 3]] != 0)
    # predictor: knee r = ė + α (e + T_p ė); hips unchanged except through ‖z‖
    assert b.r[[1, 3]] == pytest.approx(a.r[[1, 3]] + 20.0 * 0.06 * np.degrees(ref.qd - qd)[[1, 3]])
    assert b.r[[0, 2]] == pytest.approx(a.r[[0, 2]])
    # feedforward pulse width of the nominal muscle: threshold + share of the span, signed like u_m
    ff = aware.feedforward
    assert ff.pulse_width_for(20.0) == pytest.approx(50.0 + 0.5 * 350.0)
    assert ff.pulse_width_for(-25.0) == pytest.approx(-400.0) and ff.pulse_width_for(0.0) == 0.0
