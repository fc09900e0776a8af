"""System test (installed admittance_node, own ROS_DOMAIN_ID): hip-only commands, disabled by default, ramp on
enable, zero on bad and stale input and on e-stop (spec admittance_shaping §7 "Safety")."""

import math
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.system

JOINTS = ["left_hip", "left_knee", "right_hip", "right_knee"]
RATE = 333.0


def _exe(name):
    from exo_tools.core.procs import installed_executable
    try:
        return installed_executable("exo_control", name)
    except FileNotFoundError as exc:
        pytest.skip(f"{exc}: run ros_ws/setup.sh")


def _params(name):
    from ament_index_python.packages import get_package_share_directory
    path = Path(get_package_share_directory("exo_config")) / "params" / name
    if not path.is_file():
        pytest.skip(f"{path} not installed: run ros_ws/setup.sh")
    return path


def test_admittance_node_safety_and_ramp(graph, graph_env, domain_id):
    import rclpy
    from builtin_interfaces.msg import Time
    from exo_common.node_util import COMMAND_QOS, SENSOR_QOS
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.signals import SignalHandlerOptions
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Bool

    from exo_msgs.msg import JointTorqueCommand

    proc = graph.start("admittance", [_exe("admittance_node"), "--ros-args", "--params-file",
                                      _params("admittance.yaml"), "-p", f"rate:={RATE}", "-p", "ramp_time:=0.3",
                                      "-p", "stale_samples:=10.0"], env=graph_env)
    assert proc.wait_for_line("ready", timeout=60.0), f"admittance_node did not start: {proc.lines[-10:]}"

    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain_id, signal_handler_options=SignalHandlerOptions.NO)
    node = Node("admittance_node_test", context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    try:
        cmds: list = []
        node.create_subscription(JointTorqueCommand, "joint_torque_cmd", cmds.append, COMMAND_QOS)
        js_pub = node.create_publisher(JointState, "joint_states", SENSOR_QOS)
        en_pub = node.create_publisher(Bool, "admittance_node/enable", 10)
        estop_pub = node.create_publisher(Bool, "estop", 10)
        t_sim = [100.0]

        def spin_for(dt):
            end = time.monotonic() + dt
            while time.monotonic() < end:
                ex.spin_once(timeout_sec=0.001)

        def send(n, velocity=0.5, bad=False):
            for _ in range(n):
                t_sim[0] += 1.0 / RATE
                t = t_sim[0]
                js = JointState(name=JOINTS, position=[0.1 * math.sin(t), -0.3, -0.1 * math.sin(t), -0.3],
                                velocity=[float("nan") if bad else velocity, 0.0, -velocity, 0.0], effort=[0.0] * 4)
                js.header.stamp = Time(sec=int(t), nanosec=int(round((t % 1) * 1e9)) % 1000000000)
                js_pub.publish(js)
                spin_for(1.0 / RATE)

        # wait for discovery, then: disabled by default → zero hip torque, hips only
        deadline = time.monotonic() + 20.0
        while time.monotonic() < deadline and len(cmds) < 30:
            send(10)
        assert len(cmds) >= 30, "no commands from admittance_node"
        assert all(list(c.name) == ["left_hip", "right_hip"] and c.source == "admittance" for c in cmds)
        assert all(c.torque[0] == 0.0 and c.torque[1] == 0.0 for c in cmds)

        # enable by topic: torque ramps up (0.3 s), positive feedback of each hip's own velocity
        for _ in range(20):
            en_pub.publish(Bool(data=True))
            spin_for(0.005)
            if proc.wait_for_line("ENABLE", timeout=0.01):
                break
        cmds.clear()
        send(int(RATE * 0.8))
        left = [c.torque[0] for c in cmds]
        right = [c.torque[1] for c in cmds]
        assert len(left) > 100
        assert max(left) > 0.5 and min(right) < -0.5, f"no assistance torque: {max(left)}, {min(right)}"
        ramp_part = [v for v in left[:40] if v != 0.0]
        assert ramp_part and ramp_part[0] < 0.5 * max(left), "torque did not ramp"
        assert max(abs(v) for v in left + right) <= 6.0

        # bad input → zero at once
        cmds.clear()
        send(5, bad=True)
        assert cmds and all(c.torque[0] == 0.0 and c.torque[1] == 0.0 for c in cmds)

        # stale input (no samples): an explicit zero command from the watchdog
        send(int(RATE * 0.5))
        cmds.clear()
        spin_for(0.3)
        assert cmds and all(c.torque[0] == 0.0 and c.torque[1] == 0.0 for c in cmds)

        # e-stop: zero and disabled, stays zero with good input
        send(int(RATE * 0.5))
        estop_pub.publish(Bool(data=True))
        spin_for(0.2)
        cmds.clear()
        send(60)
        assert cmds and all(c.torque[0] == 0.0 and c.torque[1] == 0.0 for c in cmds)
        assert proc.alive()
    finally:
        ex.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)
