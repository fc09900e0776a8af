"""Player timing (rate factor), /clock from bag time, topic selection; recorder `all` with late topics."""

from __future__ import annotations

import time

import numpy as np
import pytest
from rclpy.qos import QoSProfile
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

pytestmark = pytest.mark.system
N = 40
DT_NS = 25_000_000  # 40 messages over 1.0 s
T0 = 1_700_000_000 * 10**9


@pytest.fixture
def timed_bag(tmp_path):
    from exo_tools.core.bag import BagWriter
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_JAZZY)
    T = ts.types
    w = BagWriter(tmp_path / "timed", ts).open()
    w.add_topic("/joint_states", "sensor_msgs/msg/JointState", [])
    w.add_topic("/heartbeat", "std_msgs/msg/UInt64", [])
    for k in range(N):
        js = T["sensor_msgs/msg/JointState"](T["std_msgs/msg/Header"](T["builtin_interfaces/msg/Time"](k, 0), ""),
                                             ["left_hip"], np.array([0.01 * k]), np.zeros(1), np.zeros(1))
        w.write("/joint_states", T0 + k * DT_NS, bytes(ts.serialize_cdr(js, "sensor_msgs/msg/JointState")))
        w.write("/heartbeat", T0 + k * DT_NS + 1, bytes(ts.serialize_cdr(T["std_msgs/msg/UInt64"](k),
                                                                         "std_msgs/msg/UInt64")))
    w.close()
    return tmp_path / "timed"


def _arrivals(ros_side, topic, cls):
    stamps: list[float] = []
    n = ros_side.node(f"timer_{len(ros_side.nodes)}")

    def cb(_msg):
        stamps.append(time.monotonic())

    n.create_subscription(cls, topic, cb, QoSProfile(depth=100))
    return stamps


def test_rate_factor_and_clock_from_bag_time(timed_bag, graph, graph_env, tool, ros_side):
    arrivals = _arrivals(ros_side, "/joint_states", JointState)
    clock: list[int] = []
    n = ros_side.node("clock_listener")
    n.create_subscription(Clock, "/clock", lambda m: clock.append(m.clock.sec * 10**9 + m.clock.nanosec),
                          QoSProfile(depth=1000))
    player = graph.start("play", [tool("play"), "--ros-args", "-p", f"bag:={timed_bag}", "-p", "rate:=2.0",
                                  "-p", "clock:=true", "-p", "topics:=[/joint_states]",
                                  "-p", "wait_for_subscribers:=1", "-p", "start_delay:=0.2"], graph_env)
    assert player.proc.wait(timeout=20) == 0, "\n".join(player.lines)
    assert ros_side.wait_for(lambda: len(arrivals) >= N, 3.0)
    span = arrivals[-1] - arrivals[0]
    assert 0.975 / 2 * 0.8 < span < 0.975 / 2 + 0.3, span  # 0.975 s of bag at rate 2
    gaps = np.diff(arrivals)
    assert np.median(gaps) == pytest.approx(DT_NS / 1e9 / 2, abs=0.006)
    # /clock: bag time, monotonic, spanning the bag
    assert len(clock) >= 20
    assert all(b >= a for a, b in zip(clock, clock[1:]))
    assert T0 <= clock[0] <= T0 + DT_NS and clock[-1] >= T0 + (N - 2) * DT_NS
    assert clock[-1] <= T0 + N * DT_NS
    assert not any("/heartbeat ->" in ln for ln in player.lines)  # topics selects


def test_recorder_all_picks_up_topics_that_appear_later(tmp_path, graph, graph_env, tool):
    from exo_tools.core.bag import bag_summary

    bag = tmp_path / "late"
    rec = graph.start("record", [tool("record"), "--ros-args", "-p", f"output:={bag}", "-p", "all:=true",
                                 "-p", "discovery_period:=0.2"], graph_env)
    assert rec.wait_for_line("recording into", 15), "\n".join(rec.lines)
    time.sleep(0.5)
    assert not any("recording /heartbeat" in ln for ln in rec.lines)
    hb = graph.start("heartbeat", [tool("heartbeat"), "--ros-args", "-p", "rate_hz:=50.0"], graph_env)
    assert rec.wait_for_line("recording /heartbeat", 20) and rec.wait_for_line("recording /joint_states", 20), \
        "\n".join(rec.lines)
    time.sleep(0.8)
    assert hb.stop() == 0
    assert rec.stop() == 0, "\n".join(rec.lines)
    topics = {t.topic: t for t in bag_summary(bag).topics}
    assert "/heartbeat" in topics and "/joint_states" in topics
    assert "/rosout" not in topics and "/parameter_events" not in topics  # the default `exclude`
    assert topics["/heartbeat"].count >= 10
