"""System test (installed executables, own ROS_DOMAIN_ID): the controllers publish the same command type on the same
default topic, so one ``-r`` remap chooses which one drives; parameters load from the installed params files."""

import math
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.system

JOINTS = ["left_hip", "left_knee", "right_hip", "right_knee"]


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


def test_controllers_swap_by_remap(graph, graph_env, domain_id):
    import rclpy
    from builtin_interfaces.msg import Time
    from exo_common.node_util import COMMAND_QOS, SENSOR_QOS
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.signals import SignalHandlerOptions
    from sensor_msgs.msg import Imu, JointState

    from exo_msgs.msg import GaitState, InteractionTorque, JointTorqueCommand

    procs = [
        graph.start("haptic", [_exe("haptic_renderer_node"), "--ros-args", "--params-file",
                               _params("haptic_renderer.yaml")], env=graph_env),
        graph.start("wecc", [_exe("wecc_node"), "--ros-args", "--params-file", _params("wecc.yaml")], env=graph_env),
        graph.start("no_drive", [_exe("no_drive_node"), "--ros-args", "-r", "joint_torque_cmd:=joint_torque_cmd_idle"],
                    env=graph_env),
    ]
    for p in procs:
        assert p.wait_for_line("ready", timeout=60.0), f"{p.name} did not start: {p.lines[-10:]}"

    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain_id, signal_handler_options=SignalHandlerOptions.NO)
    node = Node("control_swap_test", context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    try:
        active, idle = [], []
        node.create_subscription(JointTorqueCommand, "joint_torque_cmd", active.append, COMMAND_QOS)
        node.create_subscription(JointTorqueCommand, "joint_torque_cmd_idle", idle.append, COMMAND_QOS)
        pubs = {name: node.create_publisher(t, name, SENSOR_QOS) for name, t in (
            ("joint_states", JointState), ("imu", Imu), ("gait_state", GaitState),
            ("interaction_torque", InteractionTorque))}
        sent = set()
        t_sim = 50.0
        deadline = time.monotonic() + 20.0
        while time.monotonic() < deadline and (len([c for c in active if any(c.torque)]) < 20 or len(idle) < 20):
            t_sim += 0.01
            stamp = Time(sec=int(t_sim), nanosec=int(round((t_sim % 1) * 1e9)) % 1000000000)
            imu = Imu()
            imu.header.stamp = stamp
            imu.orientation.w = 1.0
            pubs["imu"].publish(imu)
            g = GaitState(state=GaitState.LEFT_STANCE, left_stance=True, right_stance=False, alpha=1.0)
            g.header.stamp = stamp
            pubs["gait_state"].publish(g)
            tau = InteractionTorque(torque=[0.0, 3.0 * math.sin(t_sim), -2.0, 1.0, 0.5], valid=True)
            tau.header.stamp = stamp
            pubs["interaction_torque"].publish(tau)
            ex.spin_once(timeout_sec=0.003)
            js = JointState(name=JOINTS, position=[0.3, -0.4, -0.1, -0.2], velocity=[0.1, 0.0, -0.1, 0.0],
                            effort=[0.0] * 4)
            js.header.stamp = stamp
            pubs["joint_states"].publish(js)
            sent.add((stamp.sec, stamp.nanosec))
            end = time.monotonic() + 0.01
            while time.monotonic() < end:
                ex.spin_once(timeout_sec=0.002)
        assert len(idle) >= 20 and all(c.source == "no_drive" and not any(c.torque) for c in idle)
        assert active and all(c.source == "wecc" for c in active)          # only the active one on the default
        moving = [c for c in active if any(c.torque)]
        assert len(moving) >= 20, f"WECC produced {len(moving)} non-zero commands of {len(active)}"
        assert all(list(c.name) == JOINTS and max(abs(v) for v in c.torque) <= 80.0 for c in active)
        assert all((c.header.stamp.sec, c.header.stamp.nanosec) in sent for c in active)   # stamped with the sample
    finally:
        ex.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)
