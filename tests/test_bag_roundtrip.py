"""System test of issue 2's record/replay: a graph launched from a YAML launch file with the runner, recorded by
the recorder, checked with rosbags and mcap_ros2, replayed by the player into a fresh subscriber."""

from __future__ import annotations

import subprocess
import time

import pytest
from exo_common.node_util import SENSOR_QOS
from exo_tools.core.procs import ProcessGroup, ros_env, unique_domain_id
from rclpy.qos import QoSProfile
from sensor_msgs.msg import JointState
from std_msgs.msg import UInt64

pytestmark = pytest.mark.system
COUNT = 100  # heartbeat ticks at 50 Hz: 2 s of data


@pytest.fixture(scope="module")
def recorded_bag(tmp_path_factory, tool):
    """Run config/launch/test_graph.launch.yaml (recorder + finite heartbeat) and stop it: a closed bag.
    Module-scoped: the three tests below read the same bag."""
    bag = tmp_path_factory.mktemp("roundtrip") / "roundtrip"
    with ProcessGroup() as group:
        runner = group.start("launch", [tool("launch"), "exo_config", "test_graph.launch.yaml", f"bag:={bag}",
                                        f"count:={COUNT}"], ros_env(unique_domain_id()))
        assert runner.wait_for_line("[launch] 'heartbeat' finished (exit code 0)", 20.0), "\n".join(runner.lines)
        time.sleep(0.5)  # last messages reach the recorder
        assert runner.stop(grace=10.0) == 0, "\n".join(runner.lines)
    assert any("[recorder] [record] bag closed" in ln for ln in runner.lines), "\n".join(runner.lines)
    # output of each node is prefixed with its name
    assert any(ln.startswith("[heartbeat] ") for ln in runner.lines)
    return bag


def _rosbags_raw(bag):
    from rosbags.rosbag2 import Reader

    with Reader(bag) as reader:
        return [(c.topic, c.msgtype, t, bytes(d)) for c, t, d in reader.messages()]


def test_bag_is_complete_and_readable_by_rosbags_and_mcap_ros2(recorded_bag):
    from exo_tools.core.bag import make_typestore
    from mcap.reader import make_reader
    from mcap_ros2.reader import read_ros2_messages

    assert (recorded_bag / "metadata.yaml").is_file()
    mcap = recorded_bag / f"{recorded_bag.name}.mcap"
    raw = _rosbags_raw(recorded_bag)
    topics = {t for t, *_ in raw}
    assert topics == {"/heartbeat", "/joint_states"}
    beats = [r for r in raw if r[0] == "/heartbeat"]
    assert len(beats) >= 10  # the recorder subscribes once discovery has seen the talker (~0.2-1 s)

    ts = make_typestore()
    decoded = [ts.deserialize_cdr(d, typ) for _, typ, _, d in raw]
    counters = [m.data for m, r in zip(decoded, raw) if r[0] == "/heartbeat"]
    assert counters == list(range(counters[0], counters[0] + len(counters))), "a gap in a reliable topic"
    assert counters[-1] == COUNT

    # mcap_ros2: message for message, same topics, times and content
    via_mcap = list(read_ros2_messages(str(mcap)))
    assert len(via_mcap) == len(raw)
    for (topic, typ, t, _), m, mine in zip(raw, via_mcap, decoded):
        assert m.channel.topic == topic and m.log_time_ns == t and m.schema.name == typ
        if topic == "/heartbeat":
            assert m.ros_msg.data == mine.data
        else:
            assert list(m.ros_msg.name) == list(mine.name) and list(m.ros_msg.effort) == list(mine.effort)
    # and the same bytes through the plain mcap reader
    with open(mcap, "rb") as f:
        plain = [bytes(msg.data) for _, _, msg in make_reader(f).iter_messages(log_time_order=True)]
    assert plain == [d for *_, d in raw]

    # QoS profiles are stored in the channel metadata in rosbag2's YAML form
    with open(mcap, "rb") as f:
        summary = make_reader(f).get_summary()
    qos = {ch.topic: ch.metadata["offered_qos_profiles"] for ch in summary.channels.values()}
    assert "reliability: reliable" in qos["/heartbeat"] and "reliability: best_effort" in qos["/joint_states"]


def test_replay_is_byte_identical_and_in_order(recorded_bag, graph, graph_env, tool, ros_side):
    raw = _rosbags_raw(recorded_bag)
    want = {t: [d for topic, _, _, d in raw if topic == t] for t in ("/heartbeat", "/joint_states")}
    # a fresh subscriber with the QoS a live consumer would use
    got_beat = ros_side.listen("/heartbeat", UInt64, QoSProfile(depth=1000))
    got_js = ros_side.listen("/joint_states", JointState, QoSProfile(depth=1000, reliability=SENSOR_QOS.reliability))
    player = graph.start("play", [tool("play"), "--ros-args", "-p", f"bag:={recorded_bag}",
                                  "-p", "wait_for_subscribers:=1", "-p", "start_delay:=0.3"], graph_env)
    t0 = time.monotonic()
    assert player.proc.wait(timeout=20) == 0, "\n".join(player.lines)
    elapsed = time.monotonic() - t0
    assert ros_side.wait_for(lambda: len(got_beat) >= len(want["/heartbeat"])
                             and len(got_js) >= len(want["/joint_states"]), 3.0)
    assert got_beat == want["/heartbeat"]
    assert got_js == want["/joint_states"]
    # original timing: the replay takes about as long as the bag spans (plus start-up)
    span = (raw[-1][2] - raw[0][2]) / 1e9
    assert elapsed >= span, (elapsed, span)
    assert any("played" in ln for ln in player.lines)


def test_bag_info_prints_topics_counts_duration(recorded_bag, tool):
    out = subprocess.run([str(tool("bag_info")), str(recorded_bag)], capture_output=True, text=True, timeout=30)
    assert out.returncode == 0, out.stderr
    n_beat = sum(1 for r in _rosbags_raw(recorded_bag) if r[0] == "/heartbeat")
    assert "/heartbeat" in out.stdout and "/joint_states" in out.stdout and "Duration:" in out.stdout
    line = next(ln for ln in out.stdout.splitlines() if "/heartbeat" in ln)
    assert line.split()[:3] == ["/heartbeat", str(n_beat), "std_msgs/msg/UInt64"]
