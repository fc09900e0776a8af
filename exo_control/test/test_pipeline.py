"""ControlPipeline: the same objects in the graph's order with the graph's one-tick latency, determinism after
reset, parameters from the shared YAML files, bad samples."""

import dataclasses

import numpy as np
import pytest
from exo_common.samples import SensorSample

pytest.importorskip("exo_estimation.core.estimator")
from exo_control.core.haptic import HapticParams, HapticRenderer  # noqa: E402
from exo_control.core.pipeline import ControlPipeline, load_node_params  # noqa: E402
from exo_control.core.wecc import WeccController, WeccParams  # noqa: E402
from exo_estimation.core.estimator import EstimatorParams, InteractionTorqueEstimator  # noqa: E402
from exo_estimation.core.gait import GaitParams, GaitStateMachine, gamma_from_grf  # noqa: E402
from exo_estimation.core.model import ExoModel  # noqa: E402


@pytest.fixture(scope="module")
def model():
    return ExoModel.from_urdf()


def walk(n=400, dt=0.003, seed=0):
    """A slow synthetic sequence: joints swing gently, the load moves from the left foot to both to the right."""
    rng = np.random.default_rng(seed)
    out = []
    for k in range(n):
        t = k * dt
        ph = 2 * np.pi * t / 1.2
        q = np.array([0.2 + 0.2 * np.sin(ph), -0.3 - 0.2 * np.sin(ph + 1), -0.1 + 0.2 * np.sin(ph + 3),
                      -0.2 - 0.1 * np.sin(ph + 2)])
        qd = np.array([0.2 * np.cos(ph), -0.2 * np.cos(ph + 1), 0.2 * np.cos(ph + 3), -0.1 * np.cos(ph + 2)]) * (
            2 * np.pi / 1.2)
        share = min(max(0.5 + 0.8 * np.sin(2 * np.pi * t / 1.2), 0.0), 1.0)
        tau = rng.normal(size=4) * 2.0 + np.array([10.0, -5.0, 8.0, -4.0])
        out.append(SensorSample(t, q, qd, tau, 0.05 + 0.02 * np.sin(ph), 0.02 * np.cos(ph),
                                np.array([5.0, 203.0 * share]), np.array([-3.0, 203.0 * (1 - share)])))
    return out


@pytest.mark.parametrize("name", ["wecc", "simplified", "no_drive"])
def test_pipeline_runs_each_controller(model, name):
    pipe = ControlPipeline(name, model, mode="rendering", record=True)
    torques = np.array([pipe.update(s) for s in walk()])
    assert torques.shape == (400, 4) and np.all(np.isfinite(torques))
    np.testing.assert_array_equal(torques[0], np.zeros(4))            # no estimate yet on the first tick
    assert pipe.history["status"][0] == ("ok" if name == "no_drive" else "invalid")
    if name == "no_drive":
        assert np.all(torques == 0.0)
    else:
        assert np.max(np.abs(torques)) > 1.0 and np.all(np.abs(torques) <= 80.0)
        assert pipe.history["status"].count("ok") > 350
    assert pipe.estimator.params.use_simplified == (name == "simplified")
    assert set(pipe.history["gait_state"]) >= {1, 3, 2}
    assert np.max(np.abs(np.array(pipe.history["tau_int_desired"]))) > 0.5   # rendering mode


def test_pipeline_equals_the_graph_order_with_one_tick_latency(model):
    """Chaining the same core objects by hand, as the nodes do (each ticks on the sample, what another node computes
    from the same sample arrives one tick later), gives the pipeline's output exactly."""
    samples = walk(300)
    pipe = ControlPipeline("wecc", model, mode="rendering",
                           overrides={"estimator": {"lowpass_hz": 10.0}, "gait_state": {}})
    got = np.array([pipe.update(s) for s in samples])
    gsm = GaitStateMachine(GaitParams(**{k: v for k, v in load_node_params("gait_state").items()
                                         if k in GaitParams.__dataclass_fields__}))
    est_params = {k: v for k, v in load_node_params("estimator").items() if k in EstimatorParams.__dataclass_fields__}
    est_params.update(lowpass_hz=10.0, use_simplified=False)
    est = InteractionTorqueEstimator(model, EstimatorParams(**est_params))
    ren = HapticRenderer(HapticParams.from_dict({**load_node_params("haptic_renderer"), "mode": "rendering"}))
    ctrl = WeccController(model, WeccParams.from_dict(load_node_params("wecc")))
    gait_prev, est_prev, des_prev = None, None, None
    want = []
    for s in samples:
        gait = gsm.update(s.t, s.grf_left, s.grf_right)
        g_est = gait_prev
        if g_est is not None:   # estimator_node: state and alpha from the message, gamma from the sample's foot force
            g_est = dataclasses.replace(g_est, gamma=gamma_from_grf(s.grf_left, 1.0) if g_est.state == 3 else 0.0)
        e = est.update(s, g_est)
        d = ren.update(s.t, s, gait_prev)
        cmd = ctrl.update(s, gait_prev, est_prev.torque if est_prev is not None and est_prev.valid else None,
                          des_prev)
        want.append(cmd.torque)
        gait_prev, est_prev, des_prev = gait, e, d
    np.testing.assert_array_equal(got, np.array(want))
    # and the latency matters: without it the result differs (the comparison above can fail)
    no_delay = ControlPipeline("wecc", model, mode="rendering", gait_latency=0, estimate_latency=0)
    assert np.max(np.abs(np.array([no_delay.update(s) for s in samples]) - got)) > 1e-3


def test_reset_reproduces_the_same_trial(model):
    pipe = ControlPipeline("wecc", model)
    a = np.array([pipe.update(s) for s in walk(200)])
    pipe.reset()
    b = np.array([pipe.update(s) for s in walk(200)])
    np.testing.assert_allclose(a, b, atol=1e-9)


def test_overrides_and_yaml(model):
    pipe = ControlPipeline("wecc", model, overrides={"wecc": {"tau_max": 40.0}})
    assert pipe.controller.params.tau_max == 40.0
    assert pipe.controller.params.m_virt_single == tuple(load_node_params("wecc")["m_virt_single"])
    assert pipe.mode == load_node_params("haptic_renderer")["mode"]
    with pytest.raises(ValueError):
        ControlPipeline("pd", model)


def test_bad_sample_gives_zero_and_recovers(model):
    pipe = ControlPipeline("wecc", model)
    samples = walk(120)
    for s in samples[:100]:
        pipe.update(s)
    assert pipe.last_command.status == "ok"
    s = samples[100]
    bad = SensorSample(s.t, np.array([np.nan, 0, 0, 0]), s.qd, s.tau_joint, s.pitch, s.pitch_rate, s.grf_left,
                       s.grf_right)
    np.testing.assert_array_equal(pipe.update(bad), np.zeros(4))
    statuses = []
    for s in samples[101:]:
        pipe.update(s)
        statuses.append(pipe.last_command.status)
    assert statuses[-1] == "ok"
