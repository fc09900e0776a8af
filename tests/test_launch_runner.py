"""System tests of the `launch` runner with real nodes: Ctrl-C, a required node that dies, bad launch files."""

from __future__ import annotations

import signal
import subprocess
import textwrap
import time

import pytest

pytestmark = pytest.mark.system


def _write(tmp_path, text: str, name: str = "g.launch.yaml"):
    f = tmp_path / name
    f.write_text(textwrap.dedent(text))
    return f


def test_sigint_stops_every_node_cleanly(tmp_path, graph, graph_env, tool):
    f = _write(tmp_path, """
        launch:
          - node: {pkg: exo_tools, exec: heartbeat, name: hb_a}
          - node: {pkg: exo_tools, exec: heartbeat, name: hb_b, param: [{name: rate_hz, value: 5.0}]}
        """)
    runner = graph.start("launch", [tool("launch"), f], graph_env)
    assert runner.wait_for_line("[hb_a] [INFO]", 15) and runner.wait_for_line("[hb_b] [INFO]", 15)
    runner.proc.send_signal(signal.SIGINT)
    assert runner.proc.wait(timeout=15) == 0, "\n".join(runner.lines)
    text = "\n".join(runner.lines)
    assert "stopping: received SIGINT" in text and "hb_a=0" in text and "hb_b=0" in text
    pids = [int(ln.split("pid ")[1].split(")")[0]) for ln in runner.lines if "started '" in ln]
    assert len(pids) == 2
    for pid in pids:  # the children are gone (reaped by the runner)
        assert subprocess.run(["kill", "-0", str(pid)], capture_output=True).returncode != 0


def test_required_node_death_stops_the_graph_with_failure(tmp_path, graph, graph_env, tool):
    f = _write(tmp_path, """
        launch:
          - node: {pkg: exo_tools, exec: heartbeat, name: server}
          - node:
              pkg: exo_tools
              exec: heartbeat
              name: critical
              on_exit: shutdown
              param: [{name: count, value: 10}, {name: rate_hz, value: 20.0}, {name: exit_code, value: 7}]
        """)
    runner = graph.start("launch", [tool("launch"), f], graph_env)
    assert runner.proc.wait(timeout=25) == 1, "\n".join(runner.lines)
    text = "\n".join(runner.lines)
    assert "'critical' failed with exit code 7" in text
    assert "stopping: required node 'critical' exited" in text and "server=0" in text


def test_launch_args_reach_the_nodes(tmp_path, graph, graph_env, tool):
    f = _write(tmp_path, """
        launch:
          - arg: {name: ticks, default: "1000"}
          - node:
              pkg: exo_tools
              exec: heartbeat
              name: counted
              on_exit: shutdown
              param: [{name: count, value: $(var ticks)}, {name: rate_hz, value: 100.0}]
        """)
    runner = graph.start("launch", [tool("launch"), f, "ticks:=5"], graph_env)
    assert runner.proc.wait(timeout=20) == 0, "\n".join(runner.lines)
    assert any("published 5 ticks" in ln for ln in runner.lines)


BAD = {
    "unknown key": ("launch:\n  - node: {pkg: exo_tools, exec: heartbeat, nmae: x}\n",
                    ["launch[0] node", "unknown key 'nmae'"]),
    "bad yaml": ("launch:\n  - node: {pkg: exo_tools, exec: heartbeat\n", ["not valid YAML", "line"]),
    "unknown substitution": ("launch:\n  - node: {pkg: exo_tools, exec: heartbeat, name: $(bogus x)}\n",
                             ["launch[0] node", "unknown substitution '$(bogus ...)'"]),
    "unknown executable": ("launch:\n  - node: {pkg: exo_tools, exec: nope}\n",
                           ["no executable 'nope' in package 'exo_tools'"]),
    "missing argument": ("launch:\n  - arg: {name: bag}\n", ["launch argument 'bag' is required"]),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_malformed_launch_file_is_a_clear_error(case, tmp_path, graph_env, tool):
    text, needles = BAD[case]
    f = _write(tmp_path, text)
    t0 = time.monotonic()
    out = subprocess.run([str(tool("launch")), str(f)], env=graph_env, capture_output=True, text=True, timeout=30)
    assert out.returncode == 2, out
    assert str(f) in out.stderr and "Traceback" not in out.stderr + out.stdout
    for needle in needles:
        assert needle in out.stderr, out.stderr
    assert time.monotonic() - t0 < 10


def test_missing_launch_file_and_package(tmp_path, graph_env, tool):
    out = subprocess.run([str(tool("launch")), str(tmp_path / "none.yaml")], env=graph_env, capture_output=True,
                         text=True, timeout=30)
    assert out.returncode == 2 and "does not exist" in out.stderr
    out = subprocess.run([str(tool("launch")), "exo_config", "nothing.launch.yaml"], env=graph_env,
                         capture_output=True, text=True, timeout=30)
    assert out.returncode == 2 and "no launch file 'nothing.launch.yaml' in package 'exo_config'" in out.stderr
