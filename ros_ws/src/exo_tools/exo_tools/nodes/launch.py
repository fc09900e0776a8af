"""``launch``: run a ROS 2 YAML launch file without the ``launch`` package (which is not on PyPI).

    launch <file.launch.yaml> [name:=value ...]
    launch <package> <file.launch.yaml> [name:=value ...]     (searched in the package's share directory)
    launch --show-args <file>      list the declared arguments
    launch --print <file>          print the command lines, start nothing

Each node runs as its own process with ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST; each output line is prefixed with
``[node name]``. Ctrl-C/SIGTERM, or the exit of a node marked ``on_exit: shutdown``, stops all nodes (SIGINT, then
SIGTERM, then SIGKILL, by PID). Exit code: 0, 1 when a node failed, 2 for a bad launch file or argument.
"""

from __future__ import annotations

import argparse
import shlex
import signal
import sys
from pathlib import Path

from exo_tools.core.launch_file import LaunchFileError, find_launch_file, parse_launch_args, parse_launch_file
from exo_tools.core.runner import LaunchRunner


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    ap = argparse.ArgumentParser(prog="launch", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("target", nargs="+", help="<file> or <package> <file>, then name:=value launch arguments")
    ap.add_argument("--show-args", action="store_true", help="list the launch file's arguments and exit")
    ap.add_argument("--print", dest="print_only", action="store_true", help="print the commands, start nothing")
    ap.add_argument("--log-dir", type=Path, default=None, help="folder for nodes with output: log/both")
    ns = ap.parse_args(argv)
    positional = [t for t in ns.target if ":=" not in t]
    assignments = [t for t in ns.target if ":=" in t]
    if not 1 <= len(positional) <= 2:
        print(f"[launch] error: expected <file> or <package> <file>, got {positional}", file=sys.stderr)
        return 2
    try:
        path = find_launch_file(*positional)
        if ns.show_args:
            plan = parse_launch_file(path, _with_placeholders(path, parse_launch_args(assignments)))
            plan.cleanup()
            print(f"Arguments of {path}:")
            for a in plan.args.values():
                default = "(required)" if a.default is None else f"(default: {a.default!r})"
                print(f"    {a.name}:=  {default}  {a.description}")
            return 0
        plan = parse_launch_file(path, parse_launch_args(assignments))
    except LaunchFileError as exc:
        print(f"[launch] error: {exc}", file=sys.stderr)
        return 2
    if ns.print_only:
        for spec in plan.nodes:
            extra = " ".join(f"{k}={shlex.quote(v)}" for k, v in spec.env.items())
            print(f"[{spec.name}]{' (required)' if spec.required else ''} {extra + ' ' if extra else ''}"
                  f"{shlex.join(spec.cmd)}")
        if plan.tmpdir is not None:
            print(f"(inline parameters are kept in {plan.tmpdir})")
        return 0
    runner = LaunchRunner(plan, log_dir=ns.log_dir)

    def on_signal(signum, _frame):
        runner.request_stop(f"received {signal.Signals(signum).name}")

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    runner.say(f"{path}: {len(plan.nodes)} node(s)")
    return runner.run()


def _with_placeholders(path: Path, given: dict[str, str]) -> dict[str, str]:
    """For --show-args: give required arguments a placeholder so the file can be read without them."""
    import yaml

    out = dict(given)
    try:
        doc = yaml.safe_load(path.read_text(encoding="utf-8")) or {}
    except (OSError, yaml.YAMLError):
        return out
    for entry in doc.get("launch", []) if isinstance(doc, dict) else []:
        if isinstance(entry, dict) and isinstance(entry.get("arg"), dict):
            name = entry["arg"].get("name")
            if isinstance(name, str) and entry["arg"].get("default") is None:
                out.setdefault(name, "<required>")
    return out


def cli() -> None:
    sys.exit(main())


if __name__ == "__main__":
    cli()
