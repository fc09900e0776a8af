"""Unit tests of the YAML launch-file parser (no ROS processes, no install needed: resolvers are injected)."""

from __future__ import annotations

import textwrap
from pathlib import Path

import pytest
import yaml
from exo_tools.core.launch_file import (
    LaunchFileError,
    find_launch_file,
    parse_launch_args,
    parse_launch_file,
)

SHARE = {"exo_config": Path("/opt/share/exo_config"), "demo": Path("/opt/share/demo")}


def resolver(pkg: str, exe: str) -> Path:
    if pkg == "nopkg":
        raise FileNotFoundError(f"package '{pkg}' is not installed (did you build and source ros_ws?)")
    return Path(f"/opt/lib/{pkg}/{exe}")


def share(pkg: str) -> Path:
    if pkg not in SHARE:
        raise FileNotFoundError(f"package '{pkg}' is not installed (did you build and source ros_ws?)")
    return SHARE[pkg]


def parse(tmp_path: Path, text: str, args: dict | None = None, name: str = "t.launch.yaml"):
    f = tmp_path / name
    f.write_text(textwrap.dedent(text))
    return parse_launch_file(f, args, resolver=resolver, share_finder=share, prefix_finder=share,
                             params_dir=tmp_path)


def ros_args(cmd: list[str]) -> list[str]:
    return cmd[cmd.index("--ros-args") + 1:]


def test_node_command_line_like_ros2_launch(tmp_path):
    pfile = tmp_path / "p.yaml"
    pfile.write_text("x: {ros__parameters: {a: 1}}\n")
    plan = parse(tmp_path, f"""
        launch:
          - arg: {{name: rate, default: "333.0", description: control rate}}
          - node:
              pkg: exo_control
              exec: wecc
              name: controller
              namespace: exo
              args: "--verbose --tag 'a b'"
              ros_args: "--log-level debug"
              param:
                - {{from: {pfile}}}
                - {{name: rate_hz, value: "$(var rate)"}}
                - {{name: label, value: hello}}
                - {{name: gains, value: [1.0, 2.0]}}
                - {{name: qp, param: [{{name: eps, value: 1.0e-6}}, {{name: warm, value: true}}]}}
              remap:
                - {{from: joint_states, to: /sim/joint_states}}
        """)
    try:
        (node,) = plan.nodes
        assert node.name == "controller" and not node.required
        assert node.cmd[:4] == ["/opt/lib/exo_control/wecc", "--verbose", "--tag", "a b"]
        r = ros_args(node.cmd)
        assert r[:6] == ["--log-level", "debug", "-r", "__node:=controller", "-r", "__ns:=/exo"]
        files = [r[i + 1] for i, a in enumerate(r) if a == "--params-file"]
        assert files[0] == str(pfile)  # files first, inline values after them (they win), as in launch_ros
        inline = yaml.safe_load(Path(files[1]).read_text())
        assert inline == {"/**": {"ros__parameters": {"rate_hz": 333.0, "label": "hello", "gains": [1.0, 2.0],
                                                      "qp": {"eps": 1.0e-6, "warm": True}}}}
        assert r[-2:] == ["-r", "joint_states:=/sim/joint_states"]
    finally:
        tmpdir = plan.tmpdir
        plan.cleanup()
    assert tmpdir is not None and not tmpdir.exists()


def test_launch_args_override_defaults_and_required_args(tmp_path):
    text = """
        launch:
          - arg: {name: bag}
          - arg: {name: mode, default: sim, choices: [{value: sim}, {value: hw}]}
          - node: {pkg: exo_tools, exec: record, name: "rec_$(var mode)", param: [{name: output, value: $(var bag)}]}
        """
    plan = parse(tmp_path, text, {"bag": "/tmp/b1", "mode": "hw"})
    assert plan.nodes[0].name == "rec_hw" and plan.configuration["bag"] == "/tmp/b1"
    assert plan.args["bag"].default is None and plan.args["mode"].choices == ("sim", "hw")
    plan.cleanup()
    with pytest.raises(LaunchFileError, match=r"launch\[0\] arg: launch argument 'bag' is required .* bag:=value"):
        parse(tmp_path, text)
    with pytest.raises(LaunchFileError, match="must be one of sim, hw"):
        parse(tmp_path, text, {"bag": "x", "mode": "real"})


def test_substitutions(tmp_path, monkeypatch):
    monkeypatch.setenv("EXO_T_SET", "from_env")
    monkeypatch.delenv("EXO_T_UNSET", raising=False)
    plan = parse(tmp_path, """
        launch:
          - let: {name: inner, value: demo}
          - let: {name: p, value: "$(find-pkg-share $(var inner))/params"}
          - node:
              pkg: exo_tools
              exec: heartbeat
              name: hb
              args: "$(env EXO_T_SET) $(env EXO_T_UNSET 'fall back') $(optenv EXO_T_UNSET) $(var p) $(dirname)"
        """)
    assert plan.nodes[0].cmd[1:6] == ["from_env", "fall back", "", "/opt/share/demo/params", str(tmp_path)]
    with pytest.raises(LaunchFileError, match="environment variable 'EXO_T_UNSET' is not set"):
        parse(tmp_path, "launch:\n  - let: {name: x, value: $(env EXO_T_UNSET)}\n")
    with pytest.raises(LaunchFileError, match=r"launch\[0\] let: launch argument 'nope' has no value"):
        parse(tmp_path, "launch:\n  - let: {name: x, value: $(var nope)}\n")
    with pytest.raises(LaunchFileError, match="package 'ghost' is not installed"):
        parse(tmp_path, "launch:\n  - let: {name: x, value: $(find-pkg-share ghost)}\n")


def test_errors_name_file_entry_and_key(tmp_path):
    f = str(tmp_path / "t.launch.yaml")
    with pytest.raises(LaunchFileError) as e:
        parse(tmp_path, "launch:\n  - arg: {name: a, default: '1'}\n  - node: {pkg: p, exec: e, nmae: x}\n")
    assert str(e.value).startswith(f"{f}: launch[1] node: unknown key 'nmae'")
    with pytest.raises(LaunchFileError, match=r"launch\[0\] nod: unknown entity 'nod'"):
        parse(tmp_path, "launch:\n  - nod: {pkg: p, exec: e}\n")
    with pytest.raises(LaunchFileError, match=r"unknown substitution '\$\(evil \.\.\.\)'"):
        parse(tmp_path, "launch:\n  - node: {pkg: p, exec: e, name: $(evil x)}\n")
    with pytest.raises(LaunchFileError, match=r"not valid YAML \(line 3, column 1\): expected .,. or .}."):
        parse(tmp_path, "launch:\n  - node: {pkg: p, exec: e\n")
    with pytest.raises(LaunchFileError, match="single key 'launch'"):
        parse(tmp_path, "nodes: []\n")
    with pytest.raises(LaunchFileError, match="unterminated substitution"):
        parse(tmp_path, "launch:\n  - node: {pkg: p, exec: e, name: $(var x}\n")
    with pytest.raises(LaunchFileError, match="missing required key 'exec'"):
        parse(tmp_path, "launch:\n  - node: {pkg: p}\n")
    with pytest.raises(LaunchFileError, match="package 'nopkg' is not installed"):
        parse(tmp_path, "launch:\n  - node: {pkg: nopkg, exec: e}\n")
    with pytest.raises(LaunchFileError, match="'respawn': true is not supported"):
        parse(tmp_path, "launch:\n  - node: {pkg: p, exec: e, respawn: true}\n")
    with pytest.raises(LaunchFileError, match="'launch-prefix' is valid for ros2 launch but not supported"):
        parse(tmp_path, "launch:\n  - node: {pkg: p, exec: e, launch-prefix: gdb}\n")
    with pytest.raises(LaunchFileError, match="'required'"):  # not a ros2 launch key: on_exit: shutdown is
        parse(tmp_path, "launch:\n  - node: {pkg: p, exec: e, required: true}\n")
    with pytest.raises(LaunchFileError, match="on_exit' must be 'shutdown'"):
        parse(tmp_path, "launch:\n  - node: {pkg: p, exec: e, on_exit: restart}\n")
    with pytest.raises(LaunchFileError, match="parameter file .* does not exist"):
        parse(tmp_path, "launch:\n  - node: {pkg: p, exec: e, param: [{from: missing.yaml}]}\n")
    with pytest.raises(LaunchFileError, match="remap': each entry is"):
        parse(tmp_path, "launch:\n  - node: {pkg: p, exec: e, remap: [{from: a}]}\n")


def test_required_output_env_timeouts(tmp_path):
    plan = parse(tmp_path, """
        launch:
          - set_env: {name: EXO_A, value: "1"}
          - node:
              pkg: p
              exec: e
              on_exit: shutdown
              output: log
              sigterm_timeout: 2.5
              env: [{name: EXO_B, value: "2"}]
          - node: {pkg: p, exec: e}
        """)
    a, b = plan.nodes
    assert a.required and a.output == "log" and a.sigterm_timeout == 2.5 and a.env == {"EXO_A": "1", "EXO_B": "2"}
    assert a.cmd == ["/opt/lib/p/e"]  # no ROS arguments at all when none are asked for
    assert (a.name, b.name) == ("e", "e-2") and not b.required


def test_group_namespace_conditions_and_include(tmp_path):
    (tmp_path / "child.launch.yaml").write_text(textwrap.dedent("""
        launch:
          - arg: {name: who, default: nobody}
          - node: {pkg: p, exec: e, name: "child_$(var who)"}
        """))
    plan = parse(tmp_path, """
        launch:
          - arg: {name: use_b, default: "false"}
          - group:
              launch:
                - push-ros-namespace: {namespace: left}
                - let: {name: scoped_only, value: "1"}
                - node: {pkg: p, exec: e, name: a}
          - node: {pkg: p, exec: e, name: b, if: $(var use_b)}
          - node: {pkg: p, exec: e, name: c, unless: $(var use_b)}
          - node: {pkg: p, exec: e, name: d, namespace: /abs}
          - include: {file: child.launch.yaml, arg: [{name: who, value: me}]}
        """)
    names = {n.name: n for n in plan.nodes}
    assert set(names) == {"a", "c", "d", "child_me"}
    assert "__ns:=/left" in ros_args(names["a"].cmd)
    assert "__ns:=/abs" in ros_args(names["d"].cmd)
    assert not any(a.startswith("__ns") for a in ros_args(names["c"].cmd))
    assert "scoped_only" not in plan.configuration and "who" not in plan.configuration
    with pytest.raises(LaunchFileError, match="condition must be"):
        parse(tmp_path, "launch:\n  - node: {pkg: p, exec: e, if: maybe}\n")
    (tmp_path / "loop.launch.yaml").write_text("launch:\n  - include: {file: loop.launch.yaml}\n")
    with pytest.raises(LaunchFileError, match="would recurse"):
        parse_launch_file(tmp_path / "loop.launch.yaml", resolver=resolver, share_finder=share)


def test_parse_launch_args_and_find_file(tmp_path):
    assert parse_launch_args(["a:=1", "b:=x:=y", "c:="]) == {"a": "1", "b": "x:=y", "c": ""}
    with pytest.raises(LaunchFileError, match="not of the form name:=value"):
        parse_launch_args(["oops"])
    (tmp_path / "launch").mkdir()
    f = tmp_path / "launch" / "g.launch.yaml"
    f.write_text("launch: []\n")
    assert find_launch_file("demo", "g.launch.yaml", share_finder=lambda p: tmp_path) == f
    assert find_launch_file("demo", "launch/g.launch.yaml", share_finder=lambda p: tmp_path) == f
    assert find_launch_file(str(f)) == f
    with pytest.raises(LaunchFileError, match="no launch file 'x.yaml' in package 'demo'"):
        find_launch_file("demo", "x.yaml", share_finder=lambda p: tmp_path)
    with pytest.raises(LaunchFileError, match="does not exist"):
        find_launch_file(str(tmp_path / "nothing.yaml"))


def test_repository_launch_files_parse(tmp_path):
    """Every launch file under config/launch parses against the source tree (executables are not run):
    exo_config's share is config/ itself, exo_tools' params/ is ros_ws/src/exo_tools/config/."""
    root = Path(__file__).resolve().parents[4]
    (tmp_path / "exo_tools").mkdir()
    (tmp_path / "exo_tools" / "params").symlink_to(root / "ros_ws" / "src" / "exo_tools" / "config")

    def source_share(pkg: str) -> Path:
        if pkg == "exo_config":
            return root / "config"
        if pkg == "exo_tools":
            return tmp_path / "exo_tools"
        if (root / pkg / "package.xml").exists():
            return root / pkg
        raise FileNotFoundError(f"package '{pkg}' is not in the source tree")

    files = sorted((root / "config" / "launch").glob("*.yaml"))
    assert any(f.name == "test_graph.launch.yaml" for f in files)
    for f in files:
        args = {}
        doc = yaml.safe_load(f.read_text())
        for e in doc["launch"]:
            if "arg" in e and e["arg"].get("default") is None:
                args[e["arg"]["name"]] = str(tmp_path / "value")
        plan = parse_launch_file(f, args, resolver=resolver, share_finder=source_share, prefix_finder=source_share,
                                 params_dir=tmp_path)
        assert plan.nodes, f
        plan.cleanup()
