"""Bad input to the bag tools: an existing output path, a type that cannot be imported, corrupted bags.
Each is one clear line on stderr and a non-zero exit code, never a traceback."""

from __future__ import annotations

import subprocess

import pytest

pytestmark = pytest.mark.system


def _run(cmd, env, timeout=30):
    out = subprocess.run([str(c) for c in cmd], env=env, capture_output=True, text=True, timeout=timeout)
    assert "Traceback" not in out.stdout + out.stderr, out.stdout + out.stderr
    return out


def _make_bag(path, msgtype="std_msgs/msg/UInt64", extra_def: str | None = None, n: int = 5):
    from exo_tools.core.bag import BagWriter
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    ts = get_typestore(Stores.ROS2_JAZZY)
    if extra_def is not None:
        ts.register(get_types_from_msg(extra_def, msgtype))
    w = BagWriter(path, ts).open()
    w.add_topic("/thing", msgtype, [])
    w.add_topic("/beat", "std_msgs/msg/UInt64", [])
    cls = ts.types[msgtype]
    for k in range(n):
        w.write("/thing", 10**9 + k * 10**6, bytes(ts.serialize_cdr(cls(k), msgtype)))
        w.write("/beat", 10**9 + k * 10**6 + 1, bytes(ts.serialize_cdr(ts.types["std_msgs/msg/UInt64"](k),
                                                                        "std_msgs/msg/UInt64")))
    w.close()
    return path


def test_recorder_refuses_an_existing_path(tmp_path, graph_env, tool):
    (tmp_path / "taken").mkdir()
    (tmp_path / "taken" / "precious.txt").write_text("keep me")
    out = _run([tool("record"), "--ros-args", "-p", f"output:={tmp_path / 'taken'}", "-p", "all:=true"], graph_env)
    assert out.returncode == 2
    assert f"output path {tmp_path / 'taken'} exists already: not overwriting" in out.stderr
    assert (tmp_path / "taken" / "precious.txt").read_text() == "keep me"
    assert sorted(p.name for p in (tmp_path / "taken").iterdir()) == ["precious.txt"]


def test_recorder_needs_something_to_record(tmp_path, graph_env, tool):
    out = _run([tool("record"), "--ros-args", "-p", f"output:={tmp_path / 'b'}"], graph_env)
    assert out.returncode == 2 and "nothing to record" in out.stderr and not (tmp_path / "b").exists()


def test_player_refuses_a_type_that_cannot_be_imported(tmp_path, graph_env, tool):
    bag = _make_bag(tmp_path / "alien", "alien_msgs/msg/Probe", "uint64 data\n")
    out = _run([tool("play"), "--ros-args", "-p", f"bag:={bag}", "-p", "start_delay:=0.0"], graph_env)
    assert out.returncode == 3, out
    assert "topic /thing" in out.stderr and "'alien_msgs/msg/Probe' cannot be imported" in out.stderr
    # opt-in: play the rest, with a warning naming the topic
    out = _run([tool("play"), "--ros-args", "-p", f"bag:={bag}", "-p", "start_delay:=0.0",
                "-p", "skip_unknown_types:=true"], graph_env)
    assert out.returncode == 0, out
    assert "skipping /thing" in out.stdout + out.stderr and "played 5 messages" in out.stdout + out.stderr


@pytest.mark.parametrize("damage", ["truncated mcap", "garbage metadata", "no metadata", "missing bag"])
def test_player_and_bag_info_refuse_a_corrupted_bag(damage, tmp_path, graph_env, tool):
    bag = _make_bag(tmp_path / "hurt")
    mcap = bag / "hurt.mcap"
    if damage == "truncated mcap":
        data = mcap.read_bytes()
        mcap.write_bytes(data[: len(data) * 2 // 3])
        needle = "cannot open bag"
    elif damage == "garbage metadata":
        (bag / "metadata.yaml").write_text("rosbag2_bagfile_information: {version: [oops\n")
        needle = "cannot open bag"
    elif damage == "no metadata":
        (bag / "metadata.yaml").unlink()
        needle = f"bag_recover {bag}"
    else:
        bag = tmp_path / "nowhere"
        needle = "does not exist"
    out = _run([tool("play"), "--ros-args", "-p", f"bag:={bag}"], graph_env)
    assert out.returncode == 4, out
    assert str(bag) in out.stderr and needle in out.stderr, out.stderr
    out = _run([tool("bag_info"), bag], graph_env)
    assert out.returncode == 4 and str(bag) in out.stderr and needle in out.stderr, out.stderr


def test_player_requires_a_bag_and_known_topics(tmp_path, graph_env, tool):
    out = _run([tool("play")], graph_env)
    assert out.returncode == 2 and "parameter 'bag' is required" in out.stderr
    bag = _make_bag(tmp_path / "ok")
    out = _run([tool("play"), "--ros-args", "-p", f"bag:={bag}", "-p", "topics:=[/nope]"], graph_env)
    assert out.returncode == 2 and "has no topic /nope" in out.stderr
