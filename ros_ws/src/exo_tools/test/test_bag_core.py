"""Unit tests of exo_tools.core.bag: writing with the small-chunk policy, reading, summary, recovery (no ROS)."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
from exo_tools.core.bag import (
    BagError,
    BagWriter,
    UnknownTypeError,
    adapt_qos,
    bag_summary,
    ensure_type,
    make_typestore,
    read_bag,
    read_bag_raw,
    recover_bag,
)
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.typesys import Stores, get_typestore

INF = QosTime(2147483647, 4294967295)
RELIABLE = Qos(QosHistory.UNKNOWN, 0, QosReliability.RELIABLE, QosDurability.VOLATILE, INF, INF,
               QosLiveliness.AUTOMATIC, INF, False)
BEST_EFFORT = RELIABLE._replace(reliability=QosReliability.BEST_EFFORT)


class FakeClock:
    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


def _ts():
    return get_typestore(Stores.ROS2_JAZZY)


def _joint_state(ts, k: int) -> bytes:
    JointState = ts.types["sensor_msgs/msg/JointState"]
    Header = ts.types["std_msgs/msg/Header"]
    Time = ts.types["builtin_interfaces/msg/Time"]
    msg = JointState(Header(Time(k, 0), "base"), ["left_hip", "left_knee", "right_hip", "right_knee"],
                     np.full(4, 0.1 * k), np.zeros(4), np.full(4, float(k)))
    return bytes(ts.serialize_cdr(msg, "sensor_msgs/msg/JointState"))


def _u64(ts, k: int) -> bytes:
    return bytes(ts.serialize_cdr(ts.types["std_msgs/msg/UInt64"](k), "std_msgs/msg/UInt64"))


def write_bag(path: Path, n: int = 20, **kw) -> BagWriter:
    ts = _ts()
    w = BagWriter(path, ts, **kw).open()
    w.add_topic("/joint_states", "sensor_msgs/msg/JointState", [BEST_EFFORT])
    w.add_topic("/heartbeat", "std_msgs/msg/UInt64", [RELIABLE])
    for k in range(n):
        w.write("/joint_states", 1_000_000_000 + k * 10_000_000, _joint_state(ts, k))
        w.write("/heartbeat", 1_000_000_000 + k * 10_000_000 + 1, _u64(ts, k))
    return w


def test_write_read_summary_roundtrip(tmp_path):
    w = write_bag(tmp_path / "b", 20)
    w.close()
    raw = list(read_bag_raw(tmp_path / "b"))
    assert len(raw) == 40 and [m.topic for m in raw[:2]] == ["/joint_states", "/heartbeat"]
    assert [m.t_ns for m in raw] == sorted(m.t_ns for m in raw)
    msgs = list(read_bag(tmp_path / "b", ["heartbeat"], typestore=_ts()))
    assert [m.msg.data for m in msgs] == list(range(20)) and all(m.topic == "/heartbeat" for m in msgs)
    s = bag_summary(tmp_path / "b")
    assert s.message_count == 40 and s.storage == "mcap" and s.files == ("b.mcap",)
    assert {t.topic: t.count for t in s.topics} == {"/joint_states": 20, "/heartbeat": 20}
    assert {t.topic: t.qos[0].reliability for t in s.topics}["/heartbeat"] == QosReliability.RELIABLE
    assert s.duration_ns == 190_000_001 + 1  # rosbags counts the end inclusively
    assert "/joint_states" in s.format() and "Messages:  40" in s.format()
    with pytest.raises(BagError, match="has no topic /nope"):
        list(read_bag_raw(tmp_path / "b", ["/nope"]))


def test_existing_path_is_an_error_and_nothing_is_touched(tmp_path):
    (tmp_path / "b").mkdir()
    (tmp_path / "b" / "keep.txt").write_text("x")
    with pytest.raises(BagError, match="exists already: not overwriting"):
        BagWriter(tmp_path / "b", _ts()).open()
    assert (tmp_path / "b" / "keep.txt").read_text() == "x"
    with pytest.raises(BagError, match="parent folder"):
        BagWriter(tmp_path / "missing" / "b", _ts()).open()


def test_chunk_policy_by_size_and_by_age(tmp_path):
    clock = FakeClock()
    ts = _ts()
    w = BagWriter(tmp_path / "b", ts, chunk_bytes=4096, flush_period=0.5, clock=clock).open()
    w.add_topic("/joint_states", "sensor_msgs/msg/JointState", [BEST_EFFORT])
    one = len(_joint_state(ts, 0))
    k = 0
    while w.chunks_written == 0:
        w.write("/joint_states", k + 1, _joint_state(ts, k))
        k += 1
    # closed as soon as the chunk (messages + the schema and channel records, ~1.5 kB) reached chunk_bytes
    assert (k - 1) * one < 4096 <= k * (one + 31) + 2000
    w.write("/joint_states", k + 1, _joint_state(ts, k))
    w.tick()
    assert w.chunks_written == 1  # young chunk stays open
    clock.t = 0.6
    w.tick()
    assert w.chunks_written == 2  # old enough: closed
    clock.t = 1.2
    w.tick()
    assert w.chunks_written == 2  # nothing new: no empty chunk
    w.close()
    assert len(list(read_bag_raw(tmp_path / "b"))) == k + 1
    with pytest.raises(ValueError):
        BagWriter(tmp_path / "c", ts, chunk_bytes=10)


def test_unknown_type_is_a_clear_error(tmp_path):
    w = BagWriter(tmp_path / "b", _ts()).open()
    with pytest.raises(UnknownTypeError, match="no_such_msgs"):
        w.add_topic("/x", "no_such_msgs/msg/Thing", [])
    with pytest.raises(UnknownTypeError, match="not of the form"):
        ensure_type(_ts(), "Thing", share_finder=lambda p: tmp_path)
    w.close()


def test_ensure_type_loads_installed_msg_files_with_dependencies(tmp_path):
    (tmp_path / "demo_msgs" / "msg").mkdir(parents=True)
    (tmp_path / "demo_msgs" / "msg" / "Outer.msg").write_text(
        "# a comment\nint32 LIMIT=3\nstd_msgs/Header header\nInner[] inner\nfloat64[4] values\nstring<=8 tag\n")
    (tmp_path / "demo_msgs" / "msg" / "Inner.msg").write_text("uint8 id\n")
    ts = _ts()
    ensure_type(ts, "demo_msgs/msg/Outer", share_finder=lambda p: tmp_path / p)
    assert "demo_msgs/msg/Inner" in ts.fielddefs
    msgdef, _ = ts.generate_msgdef("demo_msgs/msg/Outer", ros_version=2)
    assert "MSG: demo_msgs/Inner" in msgdef


def test_exo_msgs_are_registered():
    try:
        ts = make_typestore()
    except UnknownTypeError:
        pytest.skip("exo_msgs is not installed (build ros_ws)")
    assert "exo_msgs/msg/InteractionTorque" in ts.fielddefs
    assert ts.hash_rihs01("exo_msgs/msg/InteractionTorque").startswith("RIHS01_")


def test_adapt_qos():
    assert adapt_qos([RELIABLE, RELIABLE]).reliability == QosReliability.RELIABLE
    assert adapt_qos([RELIABLE, BEST_EFFORT]).reliability == QosReliability.BEST_EFFORT
    tl = RELIABLE._replace(durability=QosDurability.TRANSIENT_LOCAL)
    assert adapt_qos([tl]).durability == QosDurability.TRANSIENT_LOCAL
    assert adapt_qos([tl, RELIABLE]).durability == QosDurability.VOLATILE
    assert adapt_qos([], depth=7).depth == 7
    assert adapt_qos([]).reliability == QosReliability.RELIABLE  # none stored: the ROS default


def _killed_copy(tmp_path: Path, n: int, extra: int) -> tuple[Path, BagWriter]:
    """What a SIGKILL leaves: the .mcap as the OS has it (flushed chunks), no summary, no metadata.yaml."""
    w = write_bag(tmp_path / "live", n)
    w.flush()
    ts = _ts()
    for k in range(n, n + extra):  # these sit in the open chunk (in memory) when the process dies
        w.write("/heartbeat", 2_000_000_000 + k, _u64(ts, k))
    killed = tmp_path / "killed"
    killed.mkdir()
    shutil.copy(tmp_path / "live" / "live.mcap", killed / "killed.mcap")
    return killed, w


def test_recover_in_place_after_kill(tmp_path):
    killed, w = _killed_copy(tmp_path, 15, 5)
    with pytest.raises(BagError, match="bag_recover"):
        list(read_bag_raw(killed))
    rep = recover_bag(killed)
    assert rep.messages == 30 and rep.per_topic == {"/joint_states": 15, "/heartbeat": 15}
    assert rep.backup == killed / "killed.mcap.truncated" and rep.backup.exists()
    assert [m.msg.data for m in read_bag(killed, ["/heartbeat"], typestore=_ts())] == list(range(15))
    s = bag_summary(killed)
    assert {t.topic: t.qos[0].reliability for t in s.topics}["/heartbeat"] == QosReliability.RELIABLE
    w.close()


def test_recover_truncated_mid_chunk_loses_only_that_chunk(tmp_path):
    w = write_bag(tmp_path / "live", 10)
    w.flush()  # chunk 1: 20 messages
    size_after_first = (tmp_path / "live" / "live.mcap").stat().st_size
    ts = _ts()
    for k in range(10, 20):
        w.write("/heartbeat", 2_000_000_000 + k, _u64(ts, k))
    w.flush()  # chunk 2: 10 messages
    data = (tmp_path / "live" / "live.mcap").read_bytes()
    assert len(data) > size_after_first + 40
    (tmp_path / "cut").mkdir()
    (tmp_path / "cut" / "cut.mcap").write_bytes(data[: size_after_first + 40])  # dies while writing chunk 2
    out = tmp_path / "fixed"
    rep = recover_bag(tmp_path / "cut", out)
    assert rep.messages == 20 and rep.truncated_at is not None and "fixed" in str(rep.bag)
    assert (tmp_path / "cut" / "cut.mcap").exists() and not (tmp_path / "cut" / "metadata.yaml").exists()
    assert len(list(read_bag_raw(out))) == 20
    with pytest.raises(BagError, match="exists already"):
        recover_bag(tmp_path / "cut", out)
    w.close()


def test_damaged_bags_are_clear_errors(tmp_path):
    w = write_bag(tmp_path / "b", 5)
    w.close()
    mcap = tmp_path / "b" / "b.mcap"
    data = mcap.read_bytes()
    mcap.write_bytes(data[: len(data) // 2])
    with pytest.raises(BagError, match=r"cannot open bag .*b"):
        list(read_bag_raw(tmp_path / "b"))
    (tmp_path / "b" / "metadata.yaml").write_text("rosbag2_bagfile_information: [unclosed\n")
    with pytest.raises(BagError, match="cannot open bag"):
        bag_summary(tmp_path / "b")
    with pytest.raises(BagError, match="does not exist"):
        list(read_bag_raw(tmp_path / "nothing"))
    (tmp_path / "empty").mkdir()
    with pytest.raises(BagError, match="no .mcap file"):
        recover_bag(tmp_path / "empty")
    (tmp_path / "junk").mkdir()
    (tmp_path / "junk" / "junk.mcap").write_bytes(b"not an mcap file at all")
    with pytest.raises(BagError, match="nothing to recover"):
        recover_bag(tmp_path / "junk")
