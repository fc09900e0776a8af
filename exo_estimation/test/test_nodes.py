"""In-process tests of gait_state_node and estimator_node (issue 4 point 6): every bad-input case publishes no
estimate derived from bad data (gait: nothing; estimator: valid=false), says why on diagnostics, and recovers.
Each test has its own rclpy Context and ROS_DOMAIN_ID, no signal handlers, and shuts down even on failure."""

import math
import time

import numpy as np
import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from exo_common.node_util import SENSOR_QOS
from exo_common.samples import SensorSample
from exo_estimation.core.estimator import EstimatorParams, InteractionTorqueEstimator
from exo_estimation.core.gait import DOUBLE_STANCE, FLIGHT, LEFT_STANCE, GaitParams, GaitStateMachine
from exo_estimation.core.model import ExoModel
from exo_estimation.nodes.estimator_node import EstimatorNode
from exo_estimation.nodes.gait_state_node import GaitStateNode
from exo_estimation.nodes.msg_io import LEVEL_ERROR, LEVEL_OK, gait_msg
from exo_tools.core.procs import unique_domain_id
from geometry_msgs.msg import WrenchStamped
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import Imu, JointState

from exo_msgs.msg import GaitState, InteractionTorque

pytestmark = pytest.mark.system
JOINTS = ["left_hip", "left_knee", "right_hip", "right_knee"]
Q = np.array([0.3, -0.4, -0.1, -0.2])
QD = np.array([0.5, -0.3, 0.2, 0.4])
TAU = np.array([3.0, -2.0, 1.0, 4.0])
PITCH, RATE = 0.05, 0.1


def stamp(t):
    from builtin_interfaces.msg import Time
    sec = int(math.floor(t))
    return Time(sec=sec, nanosec=int(round((t - sec) * 1e9)))


class Harness:
    def __init__(self, ctx, nodes):
        self.ctx = ctx
        self.node = rclpy.create_node("tester", context=ctx)
        self.ex = SingleThreadedExecutor(context=ctx)
        self.nodes = nodes
        for n in nodes + [self.node]:
            self.ex.add_node(n)
        n = self.node
        self.pub_js = n.create_publisher(JointState, "joint_states", SENSOR_QOS)
        self.pub_imu = n.create_publisher(Imu, "imu", SENSOR_QOS)
        self.pub_l = n.create_publisher(WrenchStamped, "foot_force/left", SENSOR_QOS)
        self.pub_r = n.create_publisher(WrenchStamped, "foot_force/right", SENSOR_QOS)
        self.pub_gait = n.create_publisher(GaitState, "gait_state_in", SENSOR_QOS)
        self.tau: list[InteractionTorque] = []
        self.gait: list[GaitState] = []
        self.diag: list = []
        n.create_subscription(InteractionTorque, "interaction_torque", self.tau.append, SENSOR_QOS)
        n.create_subscription(GaitState, "gait_state", self.gait.append, SENSOR_QOS)
        n.create_subscription(DiagnosticArray, "diagnostics", lambda m: self.diag.extend(m.status), 50)

    def spin_until(self, pred, timeout=3.0):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            self.ex.spin_once(timeout_sec=0.01)
            if pred():
                return True
        return False

    def spin_for(self, dt):
        end = time.monotonic() + dt
        while time.monotonic() < end:
            self.ex.spin_once(timeout_sec=0.005)

    def wait_connected(self):
        assert self.spin_until(lambda: all(p.get_subscription_count() > 0 for p in
                                           (self.pub_js, self.pub_imu, self.pub_l, self.pub_r)), 5.0)

    def foot(self, side, t, fx, fy):
        m = WrenchStamped()
        m.header.stamp = stamp(t)
        m.wrench.force.x, m.wrench.force.y = float(fx), float(fy)
        (self.pub_l if side == "left" else self.pub_r).publish(m)

    def imu(self, t, pitch=PITCH, rate=RATE):
        m = Imu()
        m.header.stamp = stamp(t)
        m.orientation.w, m.orientation.z = math.cos(pitch / 2), math.sin(pitch / 2)
        m.angular_velocity.z = float(rate)
        self.pub_imu.publish(m)

    def joints(self, t, q=Q, qd=QD, tau=TAU, names=JOINTS):
        m = JointState()
        m.header.stamp = stamp(t)
        m.name = list(names)
        m.position, m.velocity, m.effort = [float(v) for v in q], [float(v) for v in qd], [float(v) for v in tau]
        self.pub_js.publish(m)

    def gait_state(self, t, state=LEFT_STANCE, alpha=1.0):
        g = GaitStateMachine(GaitParams()).update(t, [0.0, 200.0 * alpha], [0.0, 200.0 * (1 - alpha)])
        msg = gait_msg(g, stamp(t))
        msg.state = state
        msg.alpha = alpha
        self.pub_gait.publish(msg)

    def last_diag(self, name):
        mine = [s for s in self.diag if s.name == name]
        return mine[-1] if mine else None


def level(status):
    return int.from_bytes(status.level, "little") if isinstance(status.level, bytes) else int(status.level)


@pytest.fixture
def ctx():
    c = Context()
    rclpy.init(context=c, domain_id=unique_domain_id(), signal_handler_options=SignalHandlerOptions.NO)
    try:
        yield c
    finally:
        rclpy.try_shutdown(context=c)


@pytest.fixture
def estimator(ctx):
    node = EstimatorNode(context=ctx, parameter_overrides=[Parameter("lowpass_hz", value=0.0),
                                                           Parameter("diagnostics_period", value=0.2)],
                         cli_args=["--ros-args", "-r", "gait_state:=gait_state_in"])
    h = Harness(ctx, [node])
    h.wait_connected()
    try:
        yield h
    finally:
        h.ex.shutdown()
        node.destroy_node()
        h.node.destroy_node()


def feed(h, t, *, state=LEFT_STANCE, alpha=1.0, imu=True, gait=True, feet=True, **js):
    """Publish one full sample (other inputs first), then joint_states; wait for its estimate."""
    n = len(h.tau)
    if gait:
        h.gait_state(t, state, alpha)
    if imu:
        h.imu(t)
    if feet:
        h.foot("left", t, 5.0, 200.0 * alpha)
        h.foot("right", t, -5.0, 200.0 * (1 - alpha))
    h.spin_for(0.03)
    h.joints(t, **js)
    assert h.spin_until(lambda: len(h.tau) > n), "no interaction_torque for the sample"
    return h.tau[-1]


def expected(state=LEFT_STANCE, alpha=1.0, t=1.0):
    model = ExoModel.from_urdf()
    est = InteractionTorqueEstimator(model, EstimatorParams(lowpass_hz=0.0))
    s = SensorSample(t, Q, QD, TAU, PITCH, RATE, np.array([5.0, 200.0 * alpha]), np.array([-5.0, 200 * (1 - alpha)]))
    g = GaitStateMachine().update(t, s.grf_left, s.grf_right)
    assert g.state == state
    return est.update(s, g).torque


def test_estimator_good_data_matches_core(estimator):
    h = estimator
    m = feed(h, 1.0)
    assert m.valid and m.gait_state == LEFT_STANCE
    assert np.allclose(m.torque, expected(), atol=1e-6)
    assert (m.header.stamp.sec, m.header.stamp.nanosec) == (1, 0)
    m = feed(h, 1.003, state=DOUBLE_STANCE, alpha=0.6)
    assert m.valid and m.gait_state == DOUBLE_STANCE
    assert np.allclose(m.torque, expected(DOUBLE_STANCE, 0.6, 1.003), atol=1e-6)
    assert h.spin_until(lambda: h.last_diag("estimator_node") is not None
                        and level(h.last_diag("estimator_node")) == LEVEL_OK)


@pytest.mark.parametrize("case, kwargs, why", [
    ("nan_joint", dict(q=[0.3, math.nan, -0.1, -0.2]), "NaN"),
    ("inf_effort", dict(tau=[0.0, 0.0, math.inf, 0.0]), "NaN/inf"),
    ("wrong_names", dict(names=["left_hip", "left_knee", "right_hip", "rk"]), "lacks joint"),
    ("flight", dict(state=FLIGHT, alpha=0.5), "flight"),
])
def test_estimator_bad_joint_states_and_flight(estimator, case, kwargs, why):
    h = estimator
    assert feed(h, 1.0).valid
    m = feed(h, 1.003, **kwargs)
    assert not m.valid and not any(m.torque)
    assert h.spin_until(lambda: h.last_diag("estimator_node") is not None
                        and why in h.last_diag("estimator_node").message)
    assert level(h.last_diag("estimator_node")) == LEVEL_ERROR
    m = feed(h, 1.006)  # recovery
    assert m.valid and np.allclose(m.torque, expected(), atol=1e-6)
    assert h.spin_until(lambda: level(h.last_diag("estimator_node")) == LEVEL_OK)


def test_estimator_missing_and_stale_inputs(estimator):
    h = estimator
    m = feed(h, 1.0, gait=False)  # no gait state at all yet
    assert not m.valid
    assert h.spin_until(lambda: "no gait_state" in h.last_diag("estimator_node").message)
    assert feed(h, 1.003).valid
    # gait state stops: after stale_timeout (50 ms of stamps) the estimate is invalid
    m = feed(h, 1.2, gait=False)
    assert not m.valid
    assert h.spin_until(lambda: "gait_state stale" in h.last_diag("estimator_node").message)
    assert feed(h, 1.203).valid
    m = feed(h, 1.5, imu=False, gait=True)
    assert not m.valid
    assert h.spin_until(lambda: "imu stale" in h.last_diag("estimator_node").message)
    m = feed(h, 1.8, feet=False)
    assert not m.valid
    assert h.spin_until(lambda: "foot_force/left stale" in h.last_diag("estimator_node").message)
    assert feed(h, 1.803).valid


def test_estimator_bad_imu_and_foot_force(estimator):
    h = estimator
    assert feed(h, 1.0).valid
    h.imu(1.003, pitch=math.nan)
    h.spin_for(0.03)
    m = feed(h, 1.003, imu=False)
    assert not m.valid
    assert h.spin_until(lambda: "imu has NaN/inf" in h.last_diag("estimator_node").message)
    h.gait_state(1.006)
    h.imu(1.006)
    h.foot("left", 1.006, math.nan, 100.0)
    h.foot("right", 1.006, 0.0, 100.0)
    h.spin_for(0.03)
    m = feed(h, 1.006, imu=False, gait=False, feet=False)
    assert not m.valid
    assert h.spin_until(lambda: "foot_force/left has NaN/inf" in h.last_diag("estimator_node").message)
    assert feed(h, 1.009).valid


def test_estimator_reports_missing_joint_states(estimator):
    h = estimator
    assert feed(h, 1.0).valid
    assert h.spin_until(lambda: "joint_states stale" in (h.last_diag("estimator_node").message or ""), 3.0)


# ------------------------------------------------------------------------------------------------ gait node
@pytest.fixture
def gait_node(ctx, request):
    sync = getattr(request, "param", "exact")
    node = GaitStateNode(context=ctx, parameter_overrides=[Parameter("sync", value=sync),
                                                           Parameter("diagnostics_period", value=0.2)])
    h = Harness(ctx, [node])
    assert h.spin_until(lambda: h.pub_l.get_subscription_count() > 0 and h.pub_r.get_subscription_count() > 0)
    try:
        yield h
    finally:
        h.ex.shutdown()
        node.destroy_node()
        h.node.destroy_node()


def step(h, t, fl, fr, expect=True, stamp_right=None):
    n = len(h.gait)
    h.foot("left", t, 0.0, fl)
    h.spin_for(0.01)
    h.foot("right", t if stamp_right is None else stamp_right, 0.0, fr)
    got = h.spin_until(lambda: len(h.gait) > n, 0.5 if expect else 0.15)
    assert got == expect
    return h.gait[-1] if got else None


def test_gait_node_exact_sync_states_and_dwell(gait_node):
    h = gait_node
    g = step(h, 1.0, 200.0, 0.0)
    assert g.state == LEFT_STANCE and g.alpha == 1.0 and g.left_stance and not g.right_stance
    assert (g.header.stamp.sec, g.header.stamp.nanosec) == (1, 0)
    g = step(h, 1.003, 100.0, 100.0)
    assert g.state == LEFT_STANCE  # within the 150 ms dwell
    g = step(h, 1.2, 120.0, 80.0)
    assert g.state == DOUBLE_STANCE and g.alpha == pytest.approx(0.6)
    step(h, 1.203, 120.0, 80.0, expect=False, stamp_right=1.2035)  # stamps differ: nothing published


def test_gait_node_bad_force_withholds_and_recovers(gait_node):
    h = gait_node
    assert step(h, 1.0, 200.0, 0.0).state == LEFT_STANCE
    step(h, 1.003, math.nan, 0.0, expect=False)
    assert h.spin_until(lambda: h.last_diag("gait_state_node") is not None
                        and "NaN/inf" in h.last_diag("gait_state_node").message)
    assert level(h.last_diag("gait_state_node")) == LEVEL_ERROR
    assert step(h, 1.006, 200.0, 0.0).state == LEFT_STANCE
    assert h.spin_until(lambda: level(h.last_diag("gait_state_node")) == LEVEL_OK)
    # one foot stops: nothing is published, the watchdog says so
    n = len(h.gait)
    h.foot("left", 1.009, 0.0, 200.0)
    assert h.spin_until(lambda: "no gait state published" in h.last_diag("gait_state_node").message, 2.0)
    assert len(h.gait) == n


@pytest.mark.parametrize("gait_node", ["latest"], indirect=True)
def test_gait_node_latest_sync(gait_node):
    h = gait_node
    n = len(h.gait)
    h.foot("left", 1.0, 0.0, 200.0)
    h.spin_for(0.02)
    h.foot("right", 1.001, 0.0, 0.0)
    assert h.spin_until(lambda: len(h.gait) > n)
    g = h.gait[-1]
    assert g.state == LEFT_STANCE and (g.header.stamp.sec, g.header.stamp.nanosec) == (1, 1_000_000)
    n = len(h.gait)
    h.foot("left", 1.5, 0.0, 200.0)  # right foot 0.5 s old: stale
    assert not h.spin_until(lambda: len(h.gait) > n, 0.2)
    assert h.spin_until(lambda: "foot_force/right stale" in h.last_diag("gait_state_node").message)
