"""In-process node tests (own rclpy Context, no signal handlers): the controller and renderer nodes publish from
good data, and for each bad input (issue 4 point 6) publish zero torque / invalid τ*, report on diagnostics, and
recover when good data returns."""

import math
import time

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from exo_common.node_util import COMMAND_QOS, SENSOR_QOS  # noqa: E402, I001
from exo_control.nodes.haptic_renderer_node import HapticRendererNode  # noqa: E402
from exo_control.nodes.no_drive_node import NoDriveNode  # noqa: E402
from exo_control.nodes.torque_cmd_io import LEVEL_ERROR, LEVEL_OK  # noqa: E402
from exo_control.nodes.wecc_node import WeccNode  # noqa: E402
from exo_tools.core.procs import unique_domain_id  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.signals import SignalHandlerOptions  # noqa: E402
from sensor_msgs.msg import Imu, JointState  # noqa: E402

from exo_msgs.msg import GaitState, InteractionTorque, JointTorqueCommand  # noqa: E402

JOINTS = ["left_hip", "left_knee", "right_hip", "right_knee"]


class Rig:
    """A helper node that plays the sensors/estimator/renderer and records what the node under test publishes."""

    def __init__(self, node_factory, **node_kwargs):
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx, domain_id=unique_domain_id(), signal_handler_options=SignalHandlerOptions.NO)
        self.node = node_factory(context=self.ctx, **node_kwargs)
        self.io = Node("test_rig", context=self.ctx)
        self.ex = SingleThreadedExecutor(context=self.ctx)
        self.ex.add_node(self.node)
        self.ex.add_node(self.io)
        self.pub_js = self.io.create_publisher(JointState, "joint_states", SENSOR_QOS)
        self.pub_imu = self.io.create_publisher(Imu, "imu", SENSOR_QOS)
        self.pub_gait = self.io.create_publisher(GaitState, "gait_state", SENSOR_QOS)
        self.pub_tau = self.io.create_publisher(InteractionTorque, "interaction_torque", SENSOR_QOS)
        self.pub_des = self.io.create_publisher(InteractionTorque, "interaction_torque_desired", SENSOR_QOS)
        self.cmds, self.diags, self.desired = [], [], []
        self.io.create_subscription(JointTorqueCommand, "joint_torque_cmd", self.cmds.append, COMMAND_QOS)
        self.io.create_subscription(DiagnosticArray, "diagnostics", self.diags.append, 10)
        self.io.create_subscription(InteractionTorque, "interaction_torque_desired", self.desired.append,
                                    SENSOR_QOS)
        self.t = 100.0
        self.spin(0.5)  # discovery

    def close(self):
        self.ex.shutdown()
        self.node.destroy_node()
        self.io.destroy_node()
        rclpy.try_shutdown(context=self.ctx)

    def spin(self, duration):
        end = time.monotonic() + duration
        while time.monotonic() < end:
            self.ex.spin_once(timeout_sec=0.01)

    def wait_for(self, pred, timeout=3.0):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if pred():
                return True
            self.ex.spin_once(timeout_sec=0.01)
        return False

    def stamp(self, t):
        from builtin_interfaces.msg import Time
        return Time(sec=int(t), nanosec=int(round((t - int(t)) * 1e9)))

    def send_inputs(self, t, *, gait=True, tau=True, des=True, imu_nan=False, tau_valid=True, state=1,
                    tau_value=(0.0, 4.0, -2.0, 1.0, 0.5)):
        imu = Imu()
        imu.header.stamp = self.stamp(t)
        imu.orientation.w, imu.orientation.z = math.cos(0.025), math.sin(0.025)  # pitch 0.05 rad
        imu.angular_velocity.z = float("nan") if imu_nan else 0.1
        self.pub_imu.publish(imu)
        if gait:
            g = GaitState()
            g.header.stamp = self.stamp(t)
            g.state = state
            g.left_stance, g.right_stance = state in (1, 3), state in (2, 3)
            g.alpha = 1.0 if state == 1 else (0.0 if state == 2 else 0.5)
            self.pub_gait.publish(g)
        if tau:
            m = InteractionTorque()
            m.header.stamp = self.stamp(t)
            m.torque = list(tau_value)
            m.valid = tau_valid
            m.gait_state = state
            self.pub_tau.publish(m)
        if des:
            m = InteractionTorque()
            m.header.stamp = self.stamp(t)
            m.torque = [0.0] * 5
            m.valid = True
            self.pub_des.publish(m)

    def send_js(self, t, names=JOINTS, q=(0.3, -0.4, -0.1, -0.2), qd=(0.2, -0.1, 0.1, 0.0)):
        js = JointState()
        js.header.stamp = self.stamp(t)
        js.name = list(names)
        js.position = [float(v) for v in q]
        js.velocity = [float(v) for v in qd]
        js.effort = [0.0] * len(names)
        self.pub_js.publish(js)

    def tick(self, **kw):
        """Inputs, a moment for them to arrive, then the joint_states sample; returns the command it caused."""
        self.t += 0.003
        js_kw = {k: kw.pop(k) for k in ("names", "q", "qd") if k in kw}
        if kw.pop("inputs", True):
            self.send_inputs(self.t - 0.003, **kw)
        self.spin(0.03)
        n = len(self.cmds)
        self.send_js(self.t, **js_kw)
        assert self.wait_for(lambda: len(self.cmds) > n), "no command published"
        return self.cmds[-1]

    def diag_with(self, lvl, text=""):
        """Wait for a diagnostics status of this level whose message contains ``text``."""
        def find():
            return next((d.status[0] for d in reversed(self.diags)
                         if level(d.status[0]) == lvl and text in d.status[0].message), None)
        assert self.wait_for(lambda: find() is not None), [d.status[0].message for d in self.diags[-5:]]
        return find()


@pytest.fixture
def wecc_rig():
    rig = Rig(WeccNode)
    try:
        yield rig
    finally:
        rig.close()


def level(status):
    return status.level[0] if isinstance(status.level, bytes) else int(status.level)


def test_wecc_node_good_path(wecc_rig):
    cmd = wecc_rig.tick()
    assert list(cmd.name) == JOINTS and cmd.source == "wecc"
    assert cmd.header.stamp.sec == int(wecc_rig.t)  # stamped with the sample
    assert np.max(np.abs(cmd.torque)) > 1.0 and np.all(np.abs(cmd.torque) <= 80.0)
    assert wecc_rig.node.status_counts.get("ok", 0) >= 1


BAD_CASES = {
    "nan_joint_states": dict(q=(float("nan"), 0, 0, 0)),
    "inf_velocity": dict(qd=(0, float("inf"), 0, 0)),
    "wrong_joint_names": dict(names=["hip_l", "knee_l", "hip_r", "knee_r"]),
    "nan_imu": dict(imu_nan=True),
    "missing_gait": dict(gait=False),
    "invalid_estimate": dict(tau_valid=False),
    "nan_estimate": dict(tau_value=(0.0, float("nan"), 0, 0, 0)),
}


@pytest.mark.parametrize("case", list(BAD_CASES))
def test_wecc_node_bad_input_zero_then_recovers(case):
    rig = Rig(WeccNode)
    try:
        if case == "missing_gait":   # never received at all
            cmd = rig.tick(gait=False)
        else:
            assert np.max(np.abs(rig.tick().torque)) > 1.0
            cmd = rig.tick(**BAD_CASES[case])
        assert list(cmd.torque) == [0.0, 0.0, 0.0, 0.0], case
        rig.diag_with(LEVEL_ERROR, "zero torque")
        rig.diags.clear()
        good = rig.tick()
        assert np.max(np.abs(good.torque)) > 1.0, "did not recover"
        rig.diag_with(LEVEL_OK)
    finally:
        rig.close()


def test_wecc_node_stale_inputs_zero_then_recovers(wecc_rig):
    rig = wecc_rig
    assert np.max(np.abs(rig.tick().torque)) > 1.0
    rig.t += 0.2                          # inputs stop; joint_states continue 200 ms later
    cmd = rig.tick(inputs=False)
    assert list(cmd.torque) == [0.0] * 4
    rig.diag_with(LEVEL_ERROR, "stale")
    assert np.max(np.abs(rig.tick().torque)) > 1.0


def test_no_drive_node_zero_on_every_sample():
    rig = Rig(NoDriveNode)
    try:
        for _ in range(3):
            cmd = rig.tick(inputs=False)
            assert list(cmd.torque) == [0.0] * 4 and cmd.source == "no_drive"
        assert rig.node.status_counts == {"ok": 3}
    finally:
        rig.close()


def test_haptic_renderer_node_rendering_and_bad_input():
    from rclpy.parameter import Parameter
    rig = Rig(HapticRendererNode, parameter_overrides=[Parameter("mode", value="rendering"),
                                                       Parameter("cutoff_hz", value=0.0)])
    try:
        def tick_des(**kw):
            rig.t += 0.003
            rig.send_inputs(rig.t - 0.003, tau=False, des=False)
            rig.spin(0.03)
            n = len(rig.desired)
            rig.send_js(rig.t, **kw)
            assert rig.wait_for(lambda: len(rig.desired) > n)
            return rig.desired[-1]
        m = tick_des(q=(math.radians(35), math.radians(-55), math.radians(15), math.radians(-35)), qd=(0, 0, 0, 0))
        assert m.valid
        np.testing.assert_allclose(m.torque, [0.0, 50 * math.radians(10), 30 * math.radians(-10),
                                              30 * math.radians(-10), 25 * math.radians(10)], atol=1e-9)
        bad = tick_des(q=(float("nan"), 0, 0, 0))
        assert not bad.valid and list(bad.torque) == [0.0] * 5
        rig.diag_with(LEVEL_ERROR, "NaN")
        assert tick_des().valid
    finally:
        rig.close()
