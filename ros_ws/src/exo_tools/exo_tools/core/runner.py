"""Run a :class:`~exo_tools.core.launch_file.LaunchPlan`: one process per node, output prefixed with the node name,
everything stopped (SIGINT -> SIGTERM -> SIGKILL by PID) on request or when a required node exits. No rclpy."""

from __future__ import annotations

import sys
import threading
import time
from pathlib import Path
from typing import TextIO

from .launch_file import LaunchPlan, NodeSpec
from .procs import ManagedProcess, ProcessGroup, ros_env


class _LogLines:
    """Writes the lines of one node with ``output: log`` (or ``both``) to ``<log_dir>/<name>.log``."""

    def __init__(self, path: Path) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        self.file = path.open("a", encoding="utf-8")
        self.lock = threading.Lock()

    def __call__(self, name: str, line: str) -> None:
        with self.lock:
            if not self.file.closed:
                self.file.write(line + "\n")
                self.file.flush()

    def close(self) -> None:
        with self.lock:
            self.file.close()


class LaunchRunner:
    """Starts the nodes of a plan and supervises them until :meth:`request_stop` or a required node exits."""

    def __init__(self, plan: LaunchPlan, out: TextIO = sys.stdout, log_dir: Path | None = None,
                 base_env: dict[str, str] | None = None, poll_period: float = 0.05) -> None:
        self.plan = plan
        self.out = out
        self.log_dir = log_dir
        self.base_env = base_env
        self.poll_period = poll_period
        self.group = ProcessGroup(out=out)
        self.stop_event = threading.Event()
        self.failed: list[tuple[str, int]] = []
        self._logs: list[_LogLines] = []

    def say(self, msg: str) -> None:
        try:
            self.out.write(f"[launch] {msg}\n")
            self.out.flush()
        except ValueError:
            pass

    def request_stop(self, reason: str = "") -> None:
        if not self.stop_event.is_set() and reason:
            self.say(f"stopping: {reason}")
        self.stop_event.set()

    def _start(self, spec: NodeSpec) -> ManagedProcess:
        env = ros_env(base=self.base_env, **spec.env)
        on_line = None
        out: TextIO | None = self.out
        if spec.output in ("log", "both"):
            log_dir = self.log_dir or Path("/tmp") / "exo_launch_logs"
            log = _LogLines(log_dir / f"{spec.name.replace('/', '_')}.log")
            self._logs.append(log)
            on_line = log
            if spec.output == "log":
                out = None
        return self.group.start(spec.name, spec.cmd, env, spec.required, on_line, out=out, cwd=spec.cwd,
                                sigterm_timeout=spec.sigterm_timeout, sigkill_timeout=spec.sigkill_timeout)

    def run(self) -> int:
        """Start everything, supervise, stop everything. Returns 0, or 1 when a node failed."""
        reported: set[int] = set()
        try:
            for spec in self.plan.nodes:
                try:
                    p = self._start(spec)
                except OSError as exc:
                    self.say(f"error: cannot start '{spec.name}' ({spec.cmd[0]}): {exc.strerror or exc}")
                    self.failed.append((spec.name, 127))
                    self.request_stop("a node could not be started")
                    break
                self.say(f"started '{spec.name}' (pid {p.pid}){' [required]' if spec.required else ''}")
            if not self.plan.nodes:
                self.say("the launch file starts no node")
            while not self.stop_event.is_set():
                for i, p in enumerate(self.group.procs):
                    code = p.poll()
                    if code is None or i in reported:
                        continue
                    reported.add(i)
                    p.finish()
                    if code != 0:
                        self.failed.append((p.name, code))
                        self.say(f"'{p.name}' failed with exit code {code}")
                    else:
                        self.say(f"'{p.name}' finished (exit code 0)")
                    if p.required:
                        self.request_stop(f"required node '{p.name}' exited")
                if len(reported) == len(self.group.procs):
                    if self.group.procs:
                        self.say("all nodes have exited")
                    break
                self.stop_event.wait(self.poll_period)
        finally:
            running = [p for p in self.group.procs if p.alive()]
            t0 = time.monotonic()
            codes = self.group.stop_all()
            for p in running:
                if p.stopped_by in ("SIGTERM", "SIGKILL"):
                    self.say(f"'{p.name}' did not stop on SIGINT, needed {p.stopped_by}")
            if running:
                self.say(f"stopped {len(running)} node(s) in {time.monotonic() - t0:.1f} s: "
                         + ", ".join(f"{p.name}={codes[p.name]}" for p in running))
            for log in self._logs:
                log.close()
            self.plan.cleanup()
        return 1 if self.failed else 0
