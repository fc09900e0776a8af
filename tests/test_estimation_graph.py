"""System test: the installed gait_state_node and estimator_node as two processes (their own ROS_DOMAIN_ID),
fed synthetic sensor topics at 333 Hz from the test process. The estimates must equal the core's for the same
samples (gait machine + estimator run here on the same data), bad joint_states must come out valid=false, and the
graph must recover."""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
import pytest
from builtin_interfaces.msg import Time
from exo_common.node_util import SENSOR_QOS
from exo_common.samples import SensorSample
from exo_tools.core.procs import installed_executable
from geometry_msgs.msg import WrenchStamped
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import Imu, JointState

pytestmark = pytest.mark.system
DT = 0.003
JOINTS = ["left_hip", "left_knee", "right_hip", "right_knee"]
N_SAMPLES = 200   # 0.6 s: half of the 1.2 s load cycle, LS -> DS -> RS
NAN_AT = 150


def _exe(name: str) -> Path:
    try:
        return installed_executable("exo_estimation", name)
    except FileNotFoundError as exc:
        pytest.skip(f"{exc}: run ros_ws/setup.sh")


def _params(name: str) -> str:
    from ament_index_python.packages import get_package_share_directory

    p = Path(get_package_share_directory("exo_config")) / "params" / name
    if not p.is_file():
        pytest.skip(f"{p} not installed: run ros_ws/setup.sh")
    return str(p)


def _stamp(t: float) -> Time:
    sec = int(math.floor(t))
    return Time(sec=sec, nanosec=int(round((t - sec) * 1e9)))


def _sample(k: int) -> SensorSample:
    """A slow synthetic walk: the load moves from the left foot to the right and back (LS -> DS -> RS ...)."""
    t = 1.0 + k * DT
    ph = 2 * math.pi * (k * DT) / 1.2
    share = min(max(0.5 + 0.8 * math.cos(ph), 0.0), 1.0)
    q = np.array([0.3 * math.sin(ph), -0.5 + 0.3 * math.cos(ph), -0.3 * math.sin(ph), -0.5 - 0.3 * math.cos(ph)])
    qd = np.array([0.3, -0.2, 0.1, 0.4]) * math.cos(ph)
    return SensorSample(t, q, qd, np.array([4.0, -2.0, 1.0, 3.0]) * math.sin(ph), 0.03 * math.sin(ph),
                        0.05 * math.cos(ph), np.array([3.0, 203.0 * share]), np.array([-3.0, 203.0 * (1 - share)]))


def test_gait_and_estimator_processes_match_core(graph, graph_env, domain_id, ros_side):
    from exo_estimation.core.estimator import EstimatorParams, InteractionTorqueEstimator
    from exo_estimation.core.gait import GaitStateMachine
    from exo_estimation.core.model import ExoModel

    from exo_msgs.msg import GaitState, InteractionTorque

    gait = graph.start("gait", [str(_exe("gait_state_node")), "--ros-args", "--params-file",
                                _params("gait_state.yaml")], graph_env)
    est = graph.start("estimator", [str(_exe("estimator_node")), "--ros-args", "--params-file",
                                    _params("estimator.yaml"), "-p", "lowpass_hz:=0.0", "-p", "stale_timeout:=0.5"],
                      graph_env)
    assert gait.wait_for_line("gait state machine ready", 20.0), "\n".join(gait.lines)
    assert est.wait_for_line("estimator ready", 20.0), "\n".join(est.lines)

    node = ros_side.node("feeder")
    pubs = {t: node.create_publisher(c, t, SENSOR_QOS) for t, c in
            (("joint_states", JointState), ("imu", Imu), ("foot_force/left", WrenchStamped),
             ("foot_force/right", WrenchStamped))}
    taus = ros_side.listen("interaction_torque", InteractionTorque, SENSOR_QOS)
    gaits = ros_side.listen("gait_state", GaitState, SENSOR_QOS)
    deadline = time.monotonic() + 15.0
    while time.monotonic() < deadline and not all(p.get_subscription_count() >= 1 for p in pubs.values()):
        time.sleep(0.05)

    def publish_inputs(s: SensorSample):
        st = _stamp(s.t)
        for side, f in (("left", s.grf_left), ("right", s.grf_right)):
            m = WrenchStamped()
            m.header.stamp = st
            m.wrench.force.x, m.wrench.force.y = float(f[0]), float(f[1])
            pubs[f"foot_force/{side}"].publish(m)
        m = Imu()
        m.header.stamp = st
        m.orientation.w, m.orientation.z = math.cos(s.pitch / 2), math.sin(s.pitch / 2)
        m.angular_velocity.z = s.pitch_rate
        pubs["imu"].publish(m)

    def publish_joints(s: SensorSample, q=None):
        js = JointState()
        js.header.stamp = _stamp(s.t)
        js.name = JOINTS
        js.position = [float(v) for v in (s.q if q is None else q)]
        js.velocity = [float(v) for v in s.qd]
        js.effort = [float(v) for v in s.tau_joint]
        pubs["joint_states"].publish(js)

    # lock-step, so that every estimate is computed from the inputs of its own sample: feet + imu, wait for the
    # gait state of that stamp, then joint_states, wait for the estimate (best effort: retry a lost message once)
    samples = [_sample(k) for k in range(N_SAMPLES)]
    for k, s in enumerate(samples):
        for _ in range(2):
            n_g = len(gaits)
            publish_inputs(s)
            if ros_side.wait_for(lambda n_g=n_g: len(gaits) > n_g, 1.0):
                break
        # the estimator's copy of the gait state arrives about when the test's does; on a loaded 2-core machine it
        # can lag by milliseconds, and a sample estimated with the previous gait state would not match the core
        time.sleep(0.02)
        for _ in range(2):
            n_t = len(taus)
            publish_joints(s, q=[math.nan, 0.0, 0.0, 0.0] if k == NAN_AT else None)
            if ros_side.wait_for(lambda n_t=n_t: len(taus) > n_t, 1.0):
                break
    with ros_side.lock:
        tau_msgs = [deserialize_message(b, InteractionTorque) for b in taus]
        gait_msgs = [deserialize_message(b, GaitState) for b in gaits]
    assert len(tau_msgs) >= 0.95 * N_SAMPLES and len(gait_msgs) >= 0.95 * N_SAMPLES
    assert {g.state for g in gait_msgs} >= {1, 2, 3}  # LS, RS and DS all seen

    # the core on the same data: gait state per stamp as published, estimator per sample
    model = ExoModel.from_urdf()
    by_t = {round(g.header.stamp.sec + 1e-9 * g.header.stamp.nanosec, 6): g for g in gait_msgs}
    machine = GaitStateMachine()
    core_gaits = {round(s.t, 6): machine.update(s.t, s.grf_left, s.grf_right) for s in samples}
    agree = sum(1 for t, g in by_t.items() if core_gaits[t].state == g.state)
    assert agree >= 0.98 * len(by_t)

    core = InteractionTorqueEstimator(model, EstimatorParams(lowpass_hz=0.0))  # stateless without the low-pass
    checked = invalid_at_nan = 0
    for m in tau_msgs:
        t = round(m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec, 6)
        k = int(round((t - 1.0) / DT))
        if k == NAN_AT:
            invalid_at_nan += 1
            assert not m.valid and not any(m.torque)
            continue
        assert m.valid, f"sample {k} invalid"
        g = core_gaits[round(samples[k].t, 6)]
        e = core.update(samples[k], g)
        assert np.allclose(m.torque, e.torque, atol=1e-6), f"sample {k}: {m.torque} vs {e.torque}"
        assert m.gait_state == g.state
        checked += 1
    assert invalid_at_nan == 1 and checked >= 0.9 * N_SAMPLES
