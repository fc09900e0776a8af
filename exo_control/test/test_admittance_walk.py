"""Unit tests of the walking evaluation of the admittance-shaping hips (exo_control.tools.admittance_walk*)."""

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from exo_common.limits import JointLimits
from exo_control.core.admittance_controller import RuntimeConfig
from exo_control.core.admittance_model import AdmittanceGains, CoupledModel, LegExoParams
from exo_control.tools import admittance_walk_eval as cli
from exo_control.tools.admittance_walk import (
    AdmittanceHips,
    Design,
    WalkEvalError,
    WalkSeries,
    ZeroTorque,
    compare,
    cycle_figures,
    load_design,
    muscle_torque_per_angle,
    one_dof_prediction,
    phase_profile,
    plot_profiles,
)

ROOT = Path(__file__).resolve().parents[2]
SIM_HIP = ROOT / "config" / "admittance_gains_sim_hip.yaml"
T_CYCLE = 3.0


def synthetic(duration=20.0, amp=(0.3, 0.3), torque=(20.0, 20.0), dt=0.003, label="s") -> WalkSeries:
    """Both hips a sinusoid over their own gait cycle (right half a cycle later), torque likewise."""
    t = np.arange(0.0, duration, dt)
    ph = (t / T_CYCLE) % 1.0
    own = np.column_stack([ph, (ph - 0.5) % 1.0])
    ang = np.column_stack([0.1 + amp[i] * np.sin(2 * np.pi * own[:, i]) for i in range(2)])
    vel = np.column_stack([amp[i] * 2 * np.pi / T_CYCLE * np.cos(2 * np.pi * own[:, i]) for i in range(2)])
    tau = np.column_stack([torque[i] * np.cos(2 * np.pi * own[:, i]) for i in range(2)])
    motor = np.zeros((t.size, 4))
    swing = own > 0.7
    return WalkSeries(t, ph, ang, vel, tau, 0.9 * tau, motor, swing, np.zeros((t.size, 2)), False, label)


def test_cycle_figures_of_a_sinusoid():
    s = synthetic()
    f = cycle_figures(s, drop=5.0)
    # left: heel strikes at 6, 9, 12, 15, 18 s -> 4 whole cycles after 5 s (``cycles`` counts the left hip's)
    assert f.cycles == 4
    assert f.values["angle_rms"].size == 8      # right: 7.5, 10.5 ... 19.5 s -> 4 more
    assert np.allclose(f.values["angle_rms"], 0.3 / math.sqrt(2), rtol=1e-3)
    assert np.allclose(f.values["angle_range"], 0.6, rtol=1e-3)
    assert np.allclose(f.values["human_rms"], 20.0 / math.sqrt(2), rtol=1e-3)
    assert np.allclose(f.values["cuff_rms"], 0.9 * 20.0 / math.sqrt(2), rtol=1e-3)
    assert np.allclose(f.values["velocity_rms"], 0.3 * 2 * np.pi / T_CYCLE / math.sqrt(2), rtol=1e-3)
    # swing is own phase 70-100 %: cos over that part
    sw = np.linspace(0.7, 1.0, 10001)
    assert np.allclose(f.values["human_swing_rms"], 20.0 * math.sqrt(np.mean(np.cos(2 * np.pi * sw) ** 2)),
                       rtol=2e-3)


def test_compare_gives_the_ratio_of_a_scaled_condition():
    base = [cycle_figures(synthetic(label="b"))]
    more = [cycle_figures(synthetic(amp=(0.36, 0.36), torque=(15.0, 15.0)))]
    c = compare(base, more, "x")
    assert c.ratio["angle_rms"] == pytest.approx(1.2, rel=1e-3)
    assert c.ratio["human_rms"] == pytest.approx(0.75, rel=1e-3)
    assert c.ratio["motor_rms"] != c.ratio["motor_rms"] or math.isnan(c.ratio["motor_rms"])  # zero baseline: NaN


def test_too_short_or_inconsistent_series_are_clear_errors():
    with pytest.raises(WalkEvalError, match="no whole gait cycle"):
        cycle_figures(synthetic(duration=6.0), drop=5.0)
    s = synthetic()
    with pytest.raises(WalkEvalError, match="rows"):
        WalkSeries(s.t, s.phase[:-1], s.hip_angle, s.hip_velocity, s.human_torque, s.cuff_torque, s.motor_torque,
                   s.swing, s.knee_velocity, False)


def test_series_roundtrip_and_phase_profile(tmp_path):
    s = synthetic()
    p = s.save(tmp_path / "s.npz")
    r = WalkSeries.load(p)
    assert np.array_equal(r.hip_angle, s.hip_angle) and r.label == s.label and r.fallen is False
    cut = s.until(12.0)
    assert cut.t[-1] <= 12.0 and cut.t.size == int(12.0 / 0.003) + 1 and cut.knee_velocity.shape == (cut.t.size, 2)
    prof = phase_profile([s, r], drop=5.0, bins=50, label="no-drive")
    # each hip against its own cycle: both hips give the same curve
    assert np.allclose(prof.hip_angle, 0.1 + 0.3 * np.sin(2 * np.pi * prof.percent / 100.0), atol=0.02)
    png = plot_profiles(tmp_path / "p.png", [prof, prof], "t")
    assert png.stat().st_size > 1000


def _direct_muscle_torque(params: LegExoParams, gains: AdmittanceGains, w: float) -> complex:
    """Human hip torque for θ_h = 1 at s = jω straight from (1)-(3) and (26): solve the exo for θ_e, then τ_c."""
    s = 1j * w
    p = params
    F = s * s + math.sqrt(2) * gains.omega_l0 * s + gains.omega_l0 ** 2
    U = gains.K_theta + gains.K_omega * s + gains.K_alpha * gains.omega_l0 ** 2 * s * s / F   # τ_e / θ_e
    C = p.b_c * s + p.k_c
    th_e = C / (p.I_e * s * s + p.b_e * s + p.k_e + C - U)            # (2) with τ_c = C (θ_h − θ_e)
    return p.I_h * s * s + C * (1.0 - th_e)


@pytest.mark.parametrize("w", [0.5, 2.1, 9.0])
def test_muscle_torque_per_angle_matches_the_equations(w):
    d = load_design(SIM_HIP)
    for g in (d.gains, AdmittanceGains.zero(d.gains.omega_l0)):
        got = muscle_torque_per_angle(CoupledModel(d.params, g), w)
        assert got == pytest.approx(_direct_muscle_torque(d.params, g, w), rel=1e-9)


def test_prediction_agrees_with_the_design_file():
    d = load_design(SIM_HIP)
    p = one_dof_prediction(d, 4.0)
    assert p.amplification_vs_leg == pytest.approx(d.margins["ratio_at_4rad_s"], rel=1e-6)
    assert math.isnan(p.muscle_ratio_gait)
    base = phase_profile([synthetic()], drop=5.0, bins=200)
    p2 = one_dof_prediction(d, 2 * math.pi / T_CYCLE, base)
    # a pure fundamental: the harmonic-weighted ratio is the ratio at the gait frequency
    assert p2.muscle_ratio_gait == pytest.approx(p2.muscle_ratio, rel=1e-3)


def test_design_errors(tmp_path):
    bad = tmp_path / "g.yaml"
    bad.write_text("admittance_gains: {K_theta: 1.0, K_omega: 1.0, K_alpha: 0.1, omega_l0: 10.0}\n")
    with pytest.raises(WalkEvalError, match="model"):
        load_design(bad)
    with pytest.raises(WalkEvalError):
        load_design(tmp_path / "missing.yaml")


class _Sample:
    def __init__(self, t, q, qd, grf_left=(0.0, 300.0), grf_right=(0.0, 300.0)):
        self.t, self.q, self.qd = t, np.asarray(q, float), np.asarray(qd, float)
        self.grf_left, self.grf_right = np.asarray(grf_left, float), np.asarray(grf_right, float)


def test_admittance_hips_commands_only_the_hips_and_goes_through_the_last_hop():
    g = AdmittanceGains(10.0, 2.0, 0.0, 50.0)
    lim = JointLimits.uniform(4, 80.0, velocity=3.0, velocity_damping=5.0)
    ctl = AdmittanceHips(g, RuntimeConfig(rate=333.33, torque_limit=40.0, ramp_time=0.0), lim)
    tau = None
    for k in range(20):
        tau = ctl.update(_Sample(k * 0.003, [0.2, -0.5, -0.1, -0.4], [0.5, 1.0, -0.5, 1.0]))
    assert tau[1] == 0.0 and tau[3] == 0.0
    assert tau[0] == pytest.approx(10.0 * 0.2 + 2.0 * 0.5, rel=1e-6)
    assert tau[2] == pytest.approx(10.0 * -0.1 + 2.0 * -0.5, rel=1e-6)
    # a knee beyond the velocity limit gets only damping against the motion, as sim_node's last hop gives it
    tau = ctl.update(_Sample(20 * 0.003, [0.2, -0.5, -0.1, -0.4], [0.5, 3.5, -0.5, 1.0]))
    assert tau[1] == pytest.approx(-5.0 * 0.5)
    z = ZeroTorque(lim).update(_Sample(0.0, np.zeros(4), [0.0, -4.0, 0.0, 0.0]))
    assert z[1] == pytest.approx(5.0) and z[0] == 0.0


def test_short_batch_trial_in_the_simulator():
    """One second of cuffs walking with the sim hip's A_d = 0.05 design: hips driven, knees zero, no fall."""
    d = load_design(SIM_HIP)
    params = dict(cli._node_params("sim"))
    params.update({"human_mode": "cuffs"})
    frozen = tuple(sorted((k, tuple(v) if isinstance(v, list) else v) for k, v in params.items()
                          if not isinstance(v, dict)))
    rt = RuntimeConfig(rate=333.33, torque_limit=40.0, ramp_time=0.2)
    s = cli.run_spec(cli.TrialSpec(d, 1, 1.0, 40.0, frozen, rt))
    assert s.t.size == 333 and not s.fallen
    assert np.abs(s.motor_torque[s.t > 0.5][:, [0, 2]]).max() > 0.5
    assert np.all(np.abs(s.motor_torque[:, [0, 2]]) <= 40.0)
    # knees: no torque but the last hop's damping beyond 3 rad/s (the right knee passes it at ~0.8 s)
    assert s.knee_torque_outside_damping(3.0) == 0.0
    fake = dataclasses.replace(s, motor_torque=s.motor_torque + np.array([0.0, 0.3, 0.0, 0.0]))
    assert fake.knee_torque_outside_damping(3.0) == pytest.approx(0.3)


def test_cli_rejects_bad_arguments(tmp_path, capsys):
    assert cli.main(["batch", "--duration", "6", "--drop", "5"]) == 2
    assert cli.main(["bags", "--baseline", str(tmp_path / "none"), "--assisted", str(tmp_path / "none")]) == 1
    assert "error" in capsys.readouterr().err
    assert cli.main(["batch", "--duration", "10", "--designs", str(tmp_path / "missing.yaml")]) == 2


def test_design_label_and_digest():
    d = load_design(SIM_HIP)
    assert isinstance(d, Design) and d.label == "A_d=0.05"
    assert len(d.digest()) == 10


# --- stance / swing figures, touch-downs, swing gating --------------------------------------------------------

def test_stance_figures_and_one_touch_down_per_cycle():
    s = synthetic()
    f = cycle_figures(s, drop=5.0)
    st = np.linspace(0.0, 0.7, 10001)
    assert np.allclose(f.values["human_stance_rms"], 20.0 * math.sqrt(np.mean(np.cos(2 * np.pi * st) ** 2)),
                       rtol=2e-3)
    assert np.allclose(f.values["heel_strikes"], 1.0)
    # a foot that lands, lifts 30 ms later and lands again: two touch-downs in that cycle, one in the others
    sw = s.swing.copy()
    i = int(np.searchsorted(s.t, 9.0 + 0.02))                      # left heel strike at 9 s (own phase 0)
    sw[i:i + 10, 0] = True
    f2 = cycle_figures(dataclasses.replace(s, swing=sw), drop=5.0)
    left = f2.values["heel_strikes"][:f2.cycles]
    assert sorted(left.tolist()) == [1.0, 1.0, 1.0, 2.0]


def test_gated_admittance_hips_zero_the_stance_leg_from_the_foot_forces():
    """The batch controller runs the gait-state machine on the foot forces and gates with the previous sample's
    estimate (as the node gets gait_state k after joint_states k): the loaded (stance) leg gets no torque."""
    from exo_estimation.core.gait import GaitParams

    g = AdmittanceGains(10.0, 2.0, 0.0, 50.0)
    rt = RuntimeConfig(rate=333.33, torque_limit=40.0, ramp_time=0.0, gating="swing", gate_ramp_time=0.0)
    ctl = AdmittanceHips(g, rt, None, gait=GaitParams())
    q, qd = [0.2, -0.5, -0.1, -0.4], [0.5, 1.0, -0.5, 1.0]
    first = ctl.update(_Sample(0.0, q, qd, (0.0, 0.0), (0.0, 600.0)))   # no gait state yet: zero torque
    assert np.all(first == 0.0)
    tau = [ctl.update(_Sample(k * 0.003, q, qd, (0.0, 0.0), (0.0, 600.0))) for k in range(1, 5)]
    assert tau[-1][0] == pytest.approx(10.0 * 0.2 + 2.0 * 0.5) and tau[-1][2] == 0.0   # left swings, right stands
    # a non-finite foot force: no gait state for the next sample, zero torque
    ctl.update(_Sample(0.015, q, qd, (np.nan, 0.0), (0.0, 600.0)))
    assert np.all(ctl.update(_Sample(0.018, q, qd, (0.0, 0.0), (0.0, 600.0))) == 0.0)


def _walk(design, gating, duration):
    params = dict(cli._node_params("sim"))
    params.update({"human_mode": "cuffs", "control_rate": 333.33})
    frozen = tuple(sorted((k, tuple(v) if isinstance(v, list) else v) for k, v in params.items()
                          if not isinstance(v, dict)))
    rt = cli.runtime_config(333.33, 40.0, gating)
    return cli.run_spec(cli.TrialSpec(design, 1, duration, 40.0, frozen, rt,
                                      cli.gait_params_items() if gating != "none" else ()))


@pytest.fixture(scope="module")
def walks():
    """14 s of cuffs walking (3 gait cycles per hip scored after 5 s): no-drive, the A_d = 0.05 design of the
    simulated hip ungated and swing-gated (the launch file's default). ~10 s of CPU."""
    d = load_design(SIM_HIP)
    return {"off": _walk(None, "none", 14.0), "none": _walk(d, "none", 14.0), "swing": _walk(d, "swing", 14.0)}


def test_swing_gated_hips_assist_walking_against_no_drive(walks):
    """What a user of the walking launch file relies on: for the same reference motion the person needs less hip
    torque than with no-drive in swing AND over the whole cycle, the hip moves as much, and each foot lands once
    per cycle."""
    base = [cycle_figures(walks["off"])]
    c = compare(base, [cycle_figures(walks["swing"])], "swing")
    assert not walks["swing"].fallen
    assert c.ratio["human_swing_rms"] < 0.98, c.ratio
    assert c.ratio["human_rms"] < 0.98, c.ratio             # no increase over the whole cycle
    assert c.ratio["human_stance_rms"] < 1.0, c.ratio
    assert abs(c.ratio["angle_rms"] - 1.0) < 0.03 and abs(c.ratio["swing_angle_range"] - 1.0) < 0.03, c.ratio
    assert np.all(cycle_figures(walks["swing"]).values["heel_strikes"] == 1.0)
    assert c.condition["motor_rms"] > 5.0                   # the hips really were driven


def test_swing_gating_gives_zero_hip_torque_in_mid_stance(walks):
    s = walks["swing"]
    keep = s.t > 5.0
    for leg, j in ((0, 0), (1, 2)):
        own = (s.phase - (0.0, 0.5)[leg]) % 1.0
        mid = keep & (own > 0.2) & (own < 0.65)             # stance, past the heel-strike ramp, before push-off
        assert np.all(~s.swing[mid, leg])
        assert np.all(s.motor_torque[mid, j] == 0.0), np.abs(s.motor_torque[mid, j]).max()
        swing = keep & s.swing[:, leg]
        assert np.abs(s.motor_torque[swing, j]).max() > 10.0


def test_ungated_law_raises_the_whole_cycle_effort(walks):
    """Why the walking default is gated: ungated, the same design lowers the swing torque but pushes on the stance
    leg, and the person's whole-cycle hip torque rises above no-drive."""
    base = [cycle_figures(walks["off"])]
    c = compare(base, [cycle_figures(walks["none"])], "none")
    assert c.ratio["human_swing_rms"] < 0.95 and c.ratio["human_stance_rms"] > 1.05, c.ratio
