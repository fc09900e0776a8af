"""System tests of the hybrid FES graph (issue 6 point 3): fes_controller_node + stim_allocator_node as processes,
a test node feeding joint_states / estop and watching stim_cmd, joint_torque_cmd and the safety states.

Each §8 stop is triggered in the running graph and its outputs are checked: all pulse widths 0 with ``stop`` set,
all motor torques 0, latched until the explicit ~/reset service call.
"""

from __future__ import annotations

import math
import threading
import time

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")

from exo_common.joints import JOINT_NAMES  # noqa: E402
from exo_common.node_util import COMMAND_QOS, SENSOR_QOS  # noqa: E402
from exo_fes.core.trajectory import GaitReference  # noqa: E402
from exo_tools.core.procs import installed_executable  # noqa: E402

pytestmark = pytest.mark.system

REFERENCE = GaitReference.for_speed(0.8)  # what fes_controller_node tracks with its default parameters
ARGS = ["--ros-args", "-p", "safety.watchdog:=0.3", "-p", "kinematic_delay:=2.0", "-p", "stiffness_delay:=0.3"]


class Probe:
    """In-process test node (own Context, no signal handlers) publishing sensors and recording outputs."""

    def __init__(self, domain_id: int) -> None:
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.signals import SignalHandlerOptions
        from sensor_msgs.msg import JointState
        from std_msgs.msg import Bool
        from std_srvs.srv import Trigger

        from exo_msgs.msg import JointTorqueCommand, SafetyState, StimulationCommand

        self.JointState, self.Bool, self.Trigger = JointState, Bool, Trigger
        self.ctx = Context()
        rclpy.init(context=self.ctx, domain_id=domain_id, signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node("fes_probe", context=self.ctx)
        self.pub_js = self.node.create_publisher(JointState, "joint_states", SENSOR_QOS)
        self.pub_estop = self.node.create_publisher(Bool, "estop", COMMAND_QOS)
        self.stim: list = []
        self.torque: list = []
        self.state: list = []
        self.lock = threading.Lock()
        self.node.create_subscription(StimulationCommand, "stim_cmd", lambda m: self._add(self.stim, m), COMMAND_QOS)
        self.node.create_subscription(JointTorqueCommand, "joint_torque_cmd", lambda m: self._add(self.torque, m),
                                      COMMAND_QOS)
        self.node.create_subscription(SafetyState, "fes/allocator_state", lambda m: self._add(self.state, m),
                                      COMMAND_QOS)
        self.reset_alloc = self.node.create_client(Trigger, "stim_allocator_node/reset")
        self.reset_ctrl = self.node.create_client(Trigger, "fes_controller_node/reset")
        self.ex = SingleThreadedExecutor(context=self.ctx)
        self.ex.add_node(self.node)
        self.spin = threading.Thread(target=self.ex.spin, daemon=True)
        self.spin.start()

    def _add(self, lst, m) -> None:
        with self.lock:
            lst.append((time.monotonic(), m))

    def publish_js(self, q_deg=None, effort=(0.0, 0.0, 0.0, 0.0)) -> None:
        """Publish joint_states: the reference gait at the stamp (1 deg off), with entries of ``q_deg`` overriding
        it where not None."""
        m = self.JointState()
        now = self.node.get_clock().now()
        m.header.stamp = now.to_msg()
        ref = REFERENCE.sample(now.nanoseconds * 1e-9)
        q = list(np.degrees(ref.q) - 1.0)
        for i, v in enumerate(q_deg or ()):
            if v is not None:
                q[i] = v
        m.name = list(JOINT_NAMES)
        m.position = [math.radians(x) if math.isfinite(x) else x for x in q]
        m.velocity = [float(x) for x in ref.qd]
        m.effort = [float(x) for x in effort]
        self.pub_js.publish(m)

    def feed(self, seconds: float, q_deg=None, rate: float = 200.0) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.publish_js(q_deg)
            time.sleep(1.0 / rate)

    def wait_for(self, pred, timeout: float) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if pred():
                return True
            time.sleep(0.01)
        return False

    def last_stim(self):
        with self.lock:
            return self.stim[-1][1] if self.stim else None

    def reasons(self) -> str:
        with self.lock:
            return " | ".join(r for _, m in self.state for r in m.reasons)

    def call(self, client) -> bool:
        if not client.wait_for_service(timeout_sec=5.0):
            return False
        fut = client.call_async(self.Trigger.Request())
        end = time.monotonic() + 5.0
        while not fut.done() and time.monotonic() < end:
            time.sleep(0.01)
        return fut.done() and fut.result().success

    def close(self) -> None:
        self.ex.shutdown()
        self.spin.join(timeout=5.0)
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.ctx)


@pytest.fixture
def fes_graph(graph, graph_env, domain_id):
    for exe in ("fes_controller_node", "stim_allocator_node"):
        # S3 is tested on its own below; here the probe's crude sensor data must not trip it first
        p = graph.start(exe, [installed_executable("exo_fes", exe), *ARGS, "-p", "safety.current_stop_factor:=1000.0"],
                        env=graph_env)
        assert p.wait_for_line("ready", 20.0), f"{exe} did not start"
    probe = Probe(domain_id)
    try:
        assert probe.wait_for(lambda: probe.pub_js.get_subscription_count() >= 2
                              and probe.node.count_publishers("stim_cmd") >= 1
                              and probe.node.count_publishers("fes/joint_command") >= 1
                              and probe.node.count_subscribers("fes/joint_command") >= 1, 15.0), "graph not discovered"
        time.sleep(0.5)
        yield probe
    finally:
        probe.close()


def _is_safe(m) -> bool:
    return m is not None and m.stop and all(c.pulse_width == 0.0 and c.current == 0.0 for c in m.channels)


def _running(probe: Probe) -> None:
    """Feed until the kinematic loop runs and stimulation flows (S9: stimulation off at first)."""
    end = time.monotonic() + 5.0
    while probe.last_stim() is None and time.monotonic() < end:  # the two nodes may still be discovering each other
        probe.feed(0.05)
    with probe.lock:
        first = probe.stim[0][1] if probe.stim else None
    assert first is not None, "no stim_cmd in answer to joint_states"
    assert not first.stop and all(c.pulse_width == 0.0 for c in first.channels), \
        ("stimulation before the kinematic loop", probe.reasons())
    probe.feed(2.5)
    with probe.lock:
        assert any(c.pulse_width > 0 for _, m in probe.stim for c in m.channels), \
            ("no stimulation once running", probe.reasons())
        last = probe.stim[-1][1]
    assert not last.stop
    for m in [m for _, m in probe.stim]:
        for leg in ("left", "right"):
            pw = {c.name: c.pulse_width for c in m.channels}
            assert pw[f"{leg}_quadriceps"] * pw[f"{leg}_hamstrings"] == 0.0  # S6
        assert all(c.pulse_width == 0 or 20 <= c.pulse_width <= 300 for c in m.channels)  # S5
        assert all(c.current in (0.0, 80.0) and c.frequency == 60.0 for c in m.channels)  # S4


def test_startup_order_then_estop_latched_and_explicit_reset(fes_graph):
    probe = fes_graph
    _running(probe)
    probe.pub_estop.publish(probe.Bool(data=True))
    assert probe.wait_for(lambda: _is_safe(probe.last_stim()), 1.0), "e-stop did not stop stimulation"
    with probe.lock:
        assert all(v == 0.0 for v in probe.torque[-1][1].torque)
    probe.feed(0.5)  # latched: sensors keep coming, outputs stay safe
    assert _is_safe(probe.last_stim())
    assert "e-stop" in probe.reasons()
    assert probe.call(probe.reset_ctrl) and probe.call(probe.reset_alloc)
    probe.feed(0.2)
    assert probe.wait_for(lambda: probe.last_stim() is not None and not probe.last_stim().stop, 1.0)


def test_stale_sensors_watchdog_stops(fes_graph):
    probe = fes_graph
    _running(probe)
    t_stop = time.monotonic()
    assert probe.wait_for(lambda: _is_safe(probe.last_stim()), 2.0), "no stop after the sensors went quiet"
    assert time.monotonic() - t_stop < 1.0
    # the reason comes on safety_state, a topic of its own: it may arrive just after the stimulation stop
    assert probe.wait_for(lambda: "stale" in probe.reasons(), 1.0), probe.reasons()


@pytest.mark.parametrize("q_deg, needle", [((None, None, None, 15.0), "joint-angle limit"),
                                           ((None, float("nan"), None, None), "non-finite")])
def test_joint_limit_and_non_finite_stop(fes_graph, q_deg, needle):
    probe = fes_graph
    _running(probe)
    probe.feed(0.1, q_deg)
    assert probe.wait_for(lambda: _is_safe(probe.last_stim()), 1.0)
    probe.feed(0.2)
    assert _is_safe(probe.last_stim()), "not latched"
    assert probe.wait_for(lambda: needle in probe.reasons(), 1.0), probe.reasons()


def test_tracking_error_runaway_stops(fes_graph):
    probe = fes_graph
    _running(probe)
    probe.feed(1.5, (-30.0, None, None, None))  # left hip held far from its reference (> 30 deg most of the cycle)
    assert probe.wait_for(lambda: _is_safe(probe.last_stim()), 1.0)
    assert probe.wait_for(lambda: "tracking-error" in probe.reasons(), 1.0), probe.reasons()


def test_allocator_output_layer_enforces_limits_whatever_the_command(graph, graph_env, domain_id):
    """A hostile upper-layer command: antagonists never together, pw capped, then a NaN stops everything."""
    from exo_msgs.msg import JointTorqueCommand

    p = graph.start("stim_allocator_node", [installed_executable("exo_fes", "stim_allocator_node"), *ARGS],
                    env=graph_env)
    assert p.wait_for_line("ready", 20.0)
    probe = Probe(domain_id)
    try:
        pub = probe.node.create_publisher(JointTorqueCommand, "fes/joint_command", COMMAND_QOS)
        assert probe.wait_for(lambda: pub.get_subscription_count() >= 1
                              and probe.node.count_publishers("stim_cmd") >= 1, 15.0), "graph not discovered"
        names = list(JOINT_NAMES) + ["left_knee/stiffness", "right_knee/stiffness"]

        def send(values):
            m = JointTorqueCommand()
            m.header.stamp = probe.node.get_clock().now().to_msg()
            m.name = names
            m.torque = [float(v) for v in values]
            m.source = "test"
            pub.publish(m)

        end = time.monotonic() + 1.0
        while time.monotonic() < end:
            probe.publish_js()
            send([5.0, 1e4, -5.0, -1e4, 1.0, -1.0])
            time.sleep(0.005)
        m = probe.last_stim()
        assert m is not None and not m.stop, probe.reasons()
        with probe.lock:
            msgs = [x for _, x in probe.stim]
        for x in msgs:
            pw = {c.name: c.pulse_width for c in x.channels}
            assert pw["left_quadriceps"] * pw["left_hamstrings"] == 0 and max(pw.values()) <= 300.0
        probe.publish_js()
        send([0, float("nan"), 0, 0, 0, 0])
        assert probe.wait_for(lambda: _is_safe(probe.last_stim()), 1.0)
        assert "non-finite" in probe.reasons()
        assert np.all(np.array(probe.torque[-1][1].torque) == 0.0)
        # S3: a raw current command beyond I_stop for longer than t_hold latches the stop
        assert probe.call(probe.reset_alloc)
        with probe.lock:
            probe.stim.clear()
            probe.state.clear()
        end = time.monotonic() + 1.0
        while time.monotonic() < end and not _is_safe(probe.last_stim()):
            probe.publish_js()
            send([1e4, 0.0, 0.0, 0.0, 0.0, 0.0])
            time.sleep(0.005)
        assert _is_safe(probe.last_stim()) and "over-current on left_hip" in probe.reasons()
    finally:
        probe.close()
