"""The cable topology's motor layer (lead compensator, optional load-cell torque feedback), its start-up (the
stride fade-in of the controller over the treadmill ramp) and the cycle segmentation of the metrics."""

from pathlib import Path

import numpy as np
import pytest
import yaml
from exo_fes.core.allocator import AllocatorConfig, StimAllocator
from exo_fes.core.controller import FesControllerConfig, FesInput, HybridFesController
from exo_fes.core.evaluate import TrialSpec, gait_cycles, run_trial, trial_metrics
from exo_fes.core.safety import SafetyLimits
from exo_fes.core.trajectory import GaitReference
from exo_fes.nodes.fes_evaluate import CABLE, CABLE_CONTROLLER
from exo_sim.core.cable import CableDrives, CableParams
from scipy.signal import butter, sosfiltfilt

ROOT = Path(__file__).resolve().parents[2]
#: the load-cell torque feedback option (off in the shipped cable config, see fes_stim_allocator_cable.yaml)
TF = {"topology": "cable", "torque_feedback_gain": 4.0, "torque_feedback_reference_lag": 0.003}


def _cable_loop(cfg: AllocatorConfig, u_hip, n: int, cable_lag: float = 0.02) -> np.ndarray:
    """Allocator + the §7.2 cable model in closed loop on the load-cell torque; returns the left hip torque."""
    alloc = StimAllocator(cfg, SafetyLimits())
    drives = CableDrives(CableParams(cable_lag=cable_lag), 1e-3)
    out = np.zeros(n)
    for k in range(n):
        measured = drives.torque.copy()  # sensed before the step, as the rig does
        a = alloc.update(k * 1e-3, np.array([u_hip(k), 0.0, 0.0, 0.0]), np.zeros(2), measured)
        out[k] = drives.step(a.motor_current)[0]
    return out


def _rise_time(tau: np.ndarray, final: float) -> float:
    return float(np.argmax(tau >= 0.632 * final)) * 1e-3


def test_torque_feedback_shortens_the_cable_lag_at_unit_dc_gain():
    base = {"topology": "cable"}
    u = 10.0  # → 0.8 · 0.4 · 10 = 3.2 A → 12.8 N m nominal
    nominal = 0.8 * 0.4 * u * 4.0
    off = _cable_loop(AllocatorConfig.from_dict(base), lambda k: u, 300)
    on = _cable_loop(AllocatorConfig.from_dict(TF), lambda k: u, 300)
    assert off[-1] == pytest.approx(nominal, rel=0.01) and on[-1] == pytest.approx(nominal, rel=0.02)
    t_off, t_on = _rise_time(off, nominal), _rise_time(on, nominal)
    assert 0.018 <= t_off <= 0.026  # T_c + T_i of the model
    # T_f + T_c / (1 + k_T) = 3 + 4 ms (+ the current loop and the slew limit)
    assert t_on <= 0.5 * t_off, (t_on, t_off)
    assert np.max(on) <= 1.1 * nominal  # no large overshoot of the inner loop


def test_sign_chatter_is_not_amplified_by_the_filtered_reference():
    """(11)'s sgn term flips every tick; the inner loop must not multiply it by 1 + k_T (it ate the slew budget)."""
    chatter = lambda k: 1.0 * (1 if k % 2 else -1)  # noqa: E731  (±0.32 A: inside the slew limit)
    cfg_f = AllocatorConfig.from_dict(TF)
    cfg_raw = AllocatorConfig.from_dict({**TF, "torque_feedback_reference_lag": 0.0})
    spread = {}
    for tag, cfg in (("filtered", cfg_f), ("raw", cfg_raw)):
        alloc = StimAllocator(cfg, SafetyLimits())
        drives = CableDrives(CableParams(), 1e-3)
        steps = []
        for k in range(400):
            a = alloc.update(k * 1e-3, np.array([chatter(k), 0.0, 0.0, 0.0]), np.zeros(2), drives.torque.copy())
            drives.step(a.motor_current)
            net = a.motor_current[0] - a.motor_current[1]
            steps.append(net)
        spread[tag] = float(np.std(np.diff(steps[200:])))
    off = StimAllocator(AllocatorConfig.from_dict({"topology": "cable"}), SafetyLimits())
    base_steps = [(lambda a: a.motor_current[0] - a.motor_current[1])(
        off.update(k * 1e-3, np.array([chatter(k), 0.0, 0.0, 0.0]), np.zeros(2))) for k in range(400)]
    base = float(np.std(np.diff(base_steps[200:])))
    # filtered: gain 1 + k_T·|F| at the Nyquist rate (|F| = 0.2 for T_f = 3 ms at 1 kHz) = 1.8; raw: 1 + k_T = 5
    assert spread["filtered"] <= 2.0 * base
    assert spread["raw"] > 1.5 * spread["filtered"]


def test_lead_compensator_cancels_the_cable_lag_small_signal():
    u = 10.0
    nominal = 0.8 * 0.4 * u * 4.0
    step = lambda k: u if k >= 50 else 0.0  # noqa: E731  (the lead starts from the first command it sees)
    off = _cable_loop(AllocatorConfig.from_dict({"topology": "cable"}), step, 350)[50:]
    lead = _cable_loop(AllocatorConfig.from_dict(CABLE), step, 350)[50:]
    assert lead[-1] == pytest.approx(nominal, rel=0.01)  # unit DC gain
    # (1 + 20 ms s)/(1 + 5 ms s) · 1/(1 + 20 ms s): what is left is T_f + T_i, and the slew limit / I_max clamp
    assert _rise_time(lead, nominal) <= 0.75 * _rise_time(off, nominal)  # 21 -> 14 ms here


def test_lead_acts_before_the_current_clamp_so_saturated_swings_reverse_earlier():
    """A hip command 3x beyond I_max at 3 Hz: the clamped current's zero crossings come ~T_lead − T_f earlier."""
    w = 2 * np.pi * 3.0
    u = lambda k: 3 * 31.25 * np.sin(w * k * 1e-3)  # noqa: E731  (31.25 units = 10 A)
    crossings = {}
    for tag, cfg in (("off", {"topology": "cable"}), ("lead", CABLE)):
        alloc = StimAllocator(AllocatorConfig.from_dict(cfg), SafetyLimits())
        net = np.array([(lambda a: a.motor_current[0] - a.motor_current[1])(
            alloc.update(k * 1e-3, np.array([u(k), 0.0, 0.0, 0.0]), np.zeros(2))) for k in range(1000)])
        assert np.abs(net).max() <= 10.0 + 1e-9  # S3 clamp still holds
        crossings[tag] = np.flatnonzero(np.diff(np.sign(net[200:])) != 0)[:3] + 200
    advance = (crossings["off"] - crossings["lead"]) * 1e-3
    # phase lead of (1 + 0.02 s)/(1 + 0.005 s) at 3 Hz: 15.3° ≈ 14 ms
    assert np.all((advance > 0.008) & (advance < 0.02)), advance


def test_bad_load_cell_torque_stops_s11():
    alloc = StimAllocator(AllocatorConfig.from_dict(TF), SafetyLimits())
    ok = alloc.update(0.0, np.full(4, 5.0), np.zeros(2), np.zeros(4))
    assert not ok.safe_state and np.any(ok.motor_current > 0)
    out = alloc.update(0.001, np.full(4, 5.0), np.zeros(2), np.array([0.0, np.nan, 0.0, 0.0]))
    assert out.safe_state and alloc.stopped and np.all(out.motor_current == 0) and out.stim.stop
    assert np.all(alloc.update(0.002, np.full(4, 5.0), np.zeros(2), np.zeros(4)).motor_current == 0)  # latched


def test_joint_drives_ignore_the_torque_feedback_by_default():
    cfg = AllocatorConfig()  # bidirectional, feedback off: a measured torque changes nothing
    a, b = StimAllocator(cfg, SafetyLimits()), StimAllocator(cfg, SafetyLimits())
    for k in range(50):
        u = np.array([3.0, -20.0, -4.0, 15.0]) * np.sin(k / 7)
        oa = a.update(k * 1e-3, u, np.array([0.3, -0.2]))
        ob = b.update(k * 1e-3, u, np.array([0.3, -0.2]), np.full(4, 7.0))
        assert np.array_equal(oa.motor_current, ob.motor_current)


def test_cable_params_file_is_the_evaluated_configuration():
    p = yaml.safe_load((ROOT / "config/params/fes_stim_allocator_cable.yaml").read_text())
    params = p["stim_allocator_node"]["ros__parameters"]
    for k, v in CABLE.items():
        assert params[k] == v, k


def test_cable_controller_params_file_is_the_evaluated_configuration():
    base = yaml.safe_load((ROOT / "config/params/fes_controller.yaml").read_text())["fes_controller_node"]
    cable = yaml.safe_load((ROOT / "config/params/fes_controller_cable.yaml").read_text())["fes_controller_node"]
    base, cable = base["ros__parameters"], cable["ros__parameters"]
    assert base["stride_fade_in_cycles"] == FesControllerConfig().stride_fade_in_cycles == 0.0  # joint drives: off
    for k, v in CABLE_CONTROLLER.items():
        assert cable[k] == v, k
    assert {k: v for k, v in cable.items() if k not in CABLE_CONTROLLER} == \
        {k: v for k, v in base.items() if k not in CABLE_CONTROLLER}  # nothing else differs


def test_stride_fade_in_starts_at_the_measured_posture_and_ends_on_the_reference():
    ref = GaitReference.for_speed(0.8)
    c = HybridFesController(FesControllerConfig.from_dict({"stride_fade_in_cycles": 2.0}), ref)
    plain = HybridFesController(FesControllerConfig(), ref)
    q0 = ref.sample(0.05).q + np.radians([3.0, -4.0, 2.0, 1.0])  # the leg is not exactly on the reference
    c.enable(True, False)
    plain.enable(True, False)
    o = c.update(FesInput(0.05, q0, np.zeros(4), np.zeros(2)))
    assert o.q_d == pytest.approx(q0) and o.e == pytest.approx(np.zeros(4), abs=1e-12)  # no step at the start
    # halfway: q_0 + 0.5 (q_ref − q_0), and q̇_d is the time derivative of that (finite difference)
    t = 0.05 + 0.5 * 2.0 * ref.period
    qd_num = (c.update(FesInput(t + 1e-4, q0, np.zeros(4), np.zeros(2))).q_d
              - c.update(FesInput(t - 1e-4, q0, np.zeros(4), np.zeros(2))).q_d) / 2e-4
    o = c.update(FesInput(t, q0, np.zeros(4), np.zeros(2)))
    assert o.q_d == pytest.approx(q0 + 0.5 * (ref.sample(t).q - q0))
    assert o.qd_d == pytest.approx(qd_num, rel=1e-4, abs=1e-6)
    # after the fade-in the command is the paper's law on the plain reference, bit for bit
    t = 0.05 + 2.0 * ref.period + 0.3
    x = FesInput(t, q0, np.zeros(4), np.zeros(2))
    assert np.array_equal(c.update(x).u_kappa, plain.update(x).u_kappa)
    # switching the kinematic loop off and on again fades in afresh from the posture then
    c.enable(False, False)
    c.enable(True, False)
    q1 = ref.sample(t).q + np.radians([-2.0, 5.0, 0.0, 0.0])
    assert c.update(FesInput(t + 0.001, q1, np.zeros(4), np.zeros(2))).q_d == pytest.approx(q1)


def test_robust_terms_per_leg_keep_one_knee_error_out_of_the_other_hip():
    ref = GaitReference.for_speed(0.8)
    e = np.array([0.0, 0.0, 1.0, -20.0])  # deg: only the right leg is off (a delayed right knee)
    out = {}
    for norm in ("joint", "leg"):
        c = HybridFesController(FesControllerConfig.from_dict({"robust_norm": norm}), ref)
        c.enable(True, False)
        s = ref.sample(0.3)
        out[norm] = c.update(FesInput(0.3, s.q - np.radians(e), s.qd, np.zeros(2)))
    r = 20.0 * e
    z = np.sqrt(e @ e + r @ r)
    shared = 0.35 + 0.002 * z + 0.0001 * z * z
    assert out["joint"].u_kappa == pytest.approx(0.4 * r + shared * np.sign(r), rel=1e-6)  # the paper's (11)
    z_r = np.sqrt(e[2:] @ e[2:] + r[2:] @ r[2:])
    per_leg = np.array([0.35, 0.35, 0.35 + 0.002 * z_r + 0.0001 * z_r ** 2, 0.35 + 0.002 * z_r + 0.0001 * z_r ** 2])
    assert out["leg"].u_kappa == pytest.approx(0.4 * r + per_leg * np.sign(r), rel=1e-6)
    assert out["leg"].u_kappa[[0, 1]] == pytest.approx([0.0, 0.0])  # sgn(0) = 0: the left leg is left alone


def test_cable_start_at_the_spec_lag_does_not_trip_seed_100():
    """0.8 mph, T_c = 20 ms, seed 100 (the EMD sweep's seed), 6 s: the start-up with the treadmill ramp. With the
    full-speed stride from the first tick the left hip's raw command passes I_stop for 50 ms at ~2.3 s and S3 stops
    the run (whether or not the stiffness loop is on); the cable config fades the stride in over the ramp."""
    base = dict(speed_mph=0.8, seed=100, duration=6.0, allocator=CABLE, cable={"cable_lag": 0.02})
    log = run_trial(TrialSpec(**base, controller=CABLE_CONTROLLER))
    assert not log.stopped.any(), log.stop_reasons
    assert np.degrees(np.abs(log.e[100:])).max() < 15.0  # the start stays near the (faded-in) reference
    old = run_trial(TrialSpec(**{**base, "duration": 2.5}))  # the scenario is a real test: without it, S3 trips
    assert old.stopped.any() and any("over-current" in r for r in old.stop_reasons), old.stop_reasons


def test_gait_cycles_leave_out_cycles_with_a_missed_heel_strike():
    period, dt = 2.0, 1e-3
    edges = np.array([0, 2000, 4010, 8000, 10000, 12005])  # 4010 → 8000 holds two strides
    cycles, missed = gait_cycles(edges, 11000, period, dt)
    assert cycles == [(0, 2000), (2000, 4010), (8000, 10000)] and missed == 1  # the last one ends after `end`


@pytest.mark.slow
def test_cable_topology_at_the_spec_lag_neither_trips_nor_oscillates():
    """25 s on the paper's rig with T_c = 20 ms. Without the lead compensator this trips S3 after ~22 s (seed 9)
    and the hips bang between ±I_max from the first seconds on (a ~5 Hz limit cycle)."""
    spec = TrialSpec(speed_mph=0.8, seed=9, duration=25.0, allocator=CABLE)
    log = run_trial(spec)
    assert not log.stopped.any(), log.stop_reasons
    a = 10000  # after the belt ramp
    e = np.degrees(log.e[a:])
    rms = np.sqrt((e ** 2).mean(axis=0))
    assert rms[[0, 2]].max() < 4.7 and rms[[1, 3]].max() < 8.5, rms
    # limit-cycle signature: hip error in the 3-8 Hz band (the ~5 Hz oscillation). Measured over 10-20 s at 0.8 mph:
    # joint drives 0.71-0.76°, cable with the lead 0.82-0.84°, cable without it 1.12-1.20° (then the S3 stop)
    band = sosfiltfilt(butter(2, [3.0, 8.0], btype="band", fs=1000.0, output="sos"), e, axis=0)
    osc = np.sqrt((band[:, [0, 2]] ** 2).mean(axis=0))
    assert osc.max() < 1.0, osc
    m = trial_metrics(log, spec, log.period)
    assert m["c1_multi_lead_samples"] == 0 and m["c3_negative_cable_current"] == 0 and m["c3_slew_violations"] == 0
