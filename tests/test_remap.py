"""Remapping takes effect: `--ros-args -r` on the command line, `remap:` in a launch file, and the player's
`remap` parameter / `-r` rules."""

from __future__ import annotations

import numpy as np
import pytest
from exo_common.node_util import SENSOR_QOS
from rclpy.qos import QoSProfile
from sensor_msgs.msg import JointState
from std_msgs.msg import UInt64

pytestmark = pytest.mark.system


def _publishers(ros_side, topic: str) -> int:
    n = ros_side.nodes[0] if ros_side.nodes else ros_side.node("graph_probe")
    return len(n.get_publishers_info_by_topic(topic))


def test_command_line_remap(graph, graph_env, tool, ros_side):
    got = ros_side.listen("/beat_cli", UInt64, QoSProfile(depth=100))
    hb = graph.start("heartbeat", [tool("heartbeat"), "--ros-args", "-r", "heartbeat:=beat_cli",
                                   "-p", "rate_hz:=20.0"], graph_env)
    assert ros_side.wait_for(lambda: len(got) >= 3, 15.0), "\n".join(hb.lines)
    assert _publishers(ros_side, "/heartbeat") == 0  # the original name is not published any more
    assert _publishers(ros_side, "/beat_cli") == 1


def test_launch_file_remap_with_namespace_and_args(graph, graph_env, tool, ros_side):
    env = dict(graph_env, EXO_TEST_NS="ns_remap")
    got = ros_side.listen("/ns_remap/custom_beat", UInt64, QoSProfile(depth=100))
    got_js = ros_side.listen("/remapped/joint_states", JointState, SENSOR_QOS)
    runner = graph.start("launch", [tool("launch"), "exo_config", "test_remap.launch.yaml",
                                    "beat_topic:=custom_beat"], env)
    assert ros_side.wait_for(lambda: len(got) >= 3 and len(got_js) >= 1, 15.0), "\n".join(runner.lines)
    assert _publishers(ros_side, "/ns_remap/heartbeat") == 0
    assert _publishers(ros_side, "/ns_remap/beat_from_launch") == 0  # the launch argument overrode the default


@pytest.fixture
def small_bag(tmp_path):
    """A bag made with rosbags alone: 20 JointStates on /joint_states (reliable) over 0.2 s."""
    from exo_tools.core.bag import BagWriter
    from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_JAZZY)
    inf = QosTime(2147483647, 4294967295)
    qos = Qos(QosHistory.KEEP_LAST, 10, QosReliability.RELIABLE, QosDurability.VOLATILE, inf, inf,
              QosLiveliness.AUTOMATIC, inf, False)
    w = BagWriter(tmp_path / "small", ts).open()
    w.add_topic("/joint_states", "sensor_msgs/msg/JointState", [qos])
    T = ts.types
    data = []
    for k in range(20):
        msg = T["sensor_msgs/msg/JointState"](T["std_msgs/msg/Header"](T["builtin_interfaces/msg/Time"](k, 0), ""),
                                              ["left_hip"], np.array([0.01 * k]), np.zeros(1), np.zeros(1))
        data.append(bytes(ts.serialize_cdr(msg, "sensor_msgs/msg/JointState")))
        w.write("/joint_states", 10**9 + k * 10**7, data[-1])
    w.close()
    return tmp_path / "small", data


@pytest.mark.parametrize("how", ["param", "ros_args"])
def test_player_remap(how, small_bag, graph, graph_env, tool, ros_side):
    bag, data = small_bag
    got = ros_side.listen("/replayed/joint_states", JointState, QoSProfile(depth=100))
    remap = (["-p", "remap:=['/joint_states:=/replayed/joint_states']"] if how == "param"
             else ["-r", "joint_states:=/replayed/joint_states"])
    player = graph.start("play", [tool("play"), "--ros-args", "-p", f"bag:={bag}", "-p", "wait_for_subscribers:=1",
                                  "-p", "start_delay:=0.2", *remap], graph_env)
    assert player.proc.wait(timeout=20) == 0, "\n".join(player.lines)
    assert ros_side.wait_for(lambda: len(got) >= len(data), 3.0), "\n".join(player.lines)
    assert got == data
