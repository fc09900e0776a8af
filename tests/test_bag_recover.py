"""A recorder killed with SIGKILL loses at most its open chunk; bag_recover gets the rest back."""

from __future__ import annotations

import signal
import subprocess
import time

import pytest
from rclpy.qos import QoSProfile
from std_msgs.msg import UInt64

pytestmark = pytest.mark.system
RATE_HZ = 100.0
FLUSH_PERIOD = 0.2


def test_sigkilled_recorder_is_recovered_up_to_the_last_chunk(tmp_path, graph, graph_env, tool, ros_side):
    from exo_tools.core.bag import make_typestore
    from mcap_ros2.reader import read_ros2_messages
    from rosbags.rosbag2 import Reader

    bag = tmp_path / "killed"
    live = ros_side.listen("/heartbeat", UInt64, QoSProfile(depth=1000))
    rec = graph.start("record", [tool("record"), "--ros-args", "-p", f"output:={bag}",
                                 "-p", "topics:=[heartbeat, joint_states]", "-p", f"flush_period:={FLUSH_PERIOD}"],
                      graph_env)
    hb = graph.start("heartbeat", [tool("heartbeat"), "--ros-args", "-p", f"rate_hz:={RATE_HZ}"], graph_env)
    assert rec.wait_for_line("recording /heartbeat", 15), "\n".join(rec.lines)
    assert ros_side.wait_for(lambda: len(live) >= 150, 15), "\n".join(hb.lines)
    ts = make_typestore()
    rec.proc.send_signal(signal.SIGKILL)
    rec.proc.wait(timeout=5)
    with ros_side.lock:
        at_kill = ts.deserialize_cdr(live[-1], "std_msgs/msg/UInt64").data
    hb.stop()
    assert not (bag / "metadata.yaml").exists()  # a killed recorder writes no metadata

    info = subprocess.run([str(tool("bag_info")), str(bag)], env=graph_env, capture_output=True, text=True, timeout=30)
    assert info.returncode == 4 and f"bag_recover {bag}" in info.stderr

    out = subprocess.run([str(tool("bag_recover")), str(bag)], env=graph_env, capture_output=True, text=True,
                         timeout=60)
    assert out.returncode == 0, out.stderr
    assert "Recovered" in out.stdout and "/heartbeat" in out.stdout
    assert (bag / "killed.mcap.truncated").exists() and (bag / "metadata.yaml").exists()

    with Reader(bag) as reader:
        beats = [ts.deserialize_cdr(d, c.msgtype).data for c, _, d in reader.messages() if c.topic == "/heartbeat"]
        n_js = sum(1 for c, _, _ in reader.messages() if c.topic == "/joint_states")
    assert beats == list(range(beats[0], beats[0] + len(beats))), "recovered heartbeats have a gap"
    lost = at_kill - beats[-1]
    # at most the open chunk: what arrived in the last flush period (plus scheduling slack on a busy machine)
    print(f"SIGKILL at heartbeat {at_kill}: recovered {len(beats)} heartbeats up to {beats[-1]}, lost {lost}")
    assert 0 <= lost <= RATE_HZ * (FLUSH_PERIOD + 0.3), (at_kill, beats[-1])
    assert n_js >= len(beats) // 2
    via_mcap = [m for m in read_ros2_messages(str(bag / "killed.mcap")) if m.channel.topic == "/heartbeat"]
    assert [m.ros_msg.data for m in via_mcap] == beats


def test_sigterm_closes_a_complete_bag(tmp_path, graph, graph_env, tool):
    from rosbags.rosbag2 import Reader

    bag = tmp_path / "termed"
    rec = graph.start("record", [tool("record"), "--ros-args", "-p", f"output:={bag}", "-p", "topics:=[heartbeat]"],
                      graph_env)
    hb = graph.start("heartbeat", [tool("heartbeat"), "--ros-args", "-p", "rate_hz:=50.0"], graph_env)
    assert rec.wait_for_line("recording /heartbeat", 20), "\n".join(rec.lines)
    time.sleep(0.5)
    rec.proc.send_signal(signal.SIGTERM)
    assert rec.proc.wait(timeout=10) == 0, "\n".join(rec.lines)
    hb.stop()
    closed = next(ln for ln in rec.lines if "bag closed" in ln)
    with Reader(bag) as reader:  # metadata.yaml + a .mcap with its summary and footer
        n = sum(1 for _ in reader.messages())
        assert reader.message_count == n > 0
    assert f"({n} messages;" in closed
