"""Process management for graphs of nodes (no rclpy): used by the launch runner and by the system tests.

Each node is its own process, started from its installed executable; every output line is prefixed with the
node's name; stopping escalates SIGINT -> SIGTERM -> SIGKILL by PID (ENV.md: a signal in the first ~0.1 s of a
venv Python can be lost, so escalation is required, not optional).
"""

from __future__ import annotations

import itertools
import os
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, TextIO

_domain_counter = itertools.count()


def ros_env(domain_id: int | None = None, base: dict[str, str] | None = None, **extra: str) -> dict[str, str]:
    """Environment for a ROS process: DDS discovery on localhost only, optional ROS_DOMAIN_ID."""
    env = dict(os.environ if base is None else base)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env["PYTHONUNBUFFERED"] = "1"
    if domain_id is not None:
        if not 0 <= int(domain_id) <= 101:
            raise ValueError(f"ROS_DOMAIN_ID must be in 0..101, got {domain_id}")
        env["ROS_DOMAIN_ID"] = str(int(domain_id))
    env.update({k: str(v) for k, v in extra.items()})
    return env


def unique_domain_id() -> int:
    """A ROS_DOMAIN_ID (1..100) that differs between test graphs of this and of parallel test processes."""
    return 1 + (os.getpid() * 7 + next(_domain_counter) * 13) % 100


def installed_executable(package: str, executable: str) -> Path:
    """Path of ``ros2 run <package> <executable>``'s target: ``<prefix>/lib/<package>/<executable>``."""
    from ament_index_python.packages import PackageNotFoundError, get_package_prefix

    try:
        prefix = Path(get_package_prefix(package))
    except PackageNotFoundError as exc:
        raise FileNotFoundError(f"package '{package}' is not installed (did you build and source ros_ws?)") from exc
    lib = prefix / "lib" / package
    path = lib / executable
    if not path.exists():
        have = sorted(p.name for p in lib.glob("*")) if lib.is_dir() else []
        raise FileNotFoundError(f"no executable '{executable}' in package '{package}' "
                                f"(has: {', '.join(have) or 'none'})")
    return path


@dataclass
class ManagedProcess:
    """One child process whose output is forwarded line by line with a name prefix."""

    name: str
    cmd: list[str]
    env: dict[str, str] | None = None
    required: bool = False
    out: TextIO = sys.stdout
    on_line: Callable[[str, str], None] | None = None
    cwd: str | None = None
    sigterm_timeout: float | None = None   # s from SIGINT to SIGTERM (None: the caller's grace)
    sigkill_timeout: float | None = None   # s from SIGTERM to SIGKILL (None: the caller's term_grace)
    proc: subprocess.Popen | None = field(default=None, init=False)
    lines: list[str] = field(default_factory=list, init=False)
    stopped_by: str | None = field(default=None, init=False)  # the last signal sent by stop()
    _reader: threading.Thread | None = field(default=None, init=False)

    def start(self) -> "ManagedProcess":
        self.proc = subprocess.Popen(self.cmd, env=self.env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                     stdin=subprocess.DEVNULL, text=True, bufsize=1, start_new_session=True,
                                     cwd=self.cwd, errors="replace")
        self._reader = threading.Thread(target=self._pump, name=f"out-{self.name}", daemon=True)
        self._reader.start()
        return self

    def _pump(self) -> None:
        assert self.proc is not None and self.proc.stdout is not None
        for line in self.proc.stdout:
            line = line.rstrip("\n")
            self.lines.append(line)
            if self.on_line is not None:
                self.on_line(self.name, line)
            if self.out is not None:
                try:
                    self.out.write(f"[{self.name}] {line}\n")
                    self.out.flush()
                except ValueError:  # output closed during interpreter shutdown
                    pass

    @property
    def pid(self) -> int | None:
        return self.proc.pid if self.proc else None

    def poll(self) -> int | None:
        return None if self.proc is None else self.proc.poll()

    def alive(self) -> bool:
        return self.proc is not None and self.proc.poll() is None

    def stop(self, grace: float = 5.0, term_grace: float = 3.0) -> int | None:
        """SIGINT, then SIGTERM, then SIGKILL, each to this PID only; returns the exit code."""
        if self.proc is None:
            return None
        for step in range(3):
            if not self.signal_step(step):
                break
            wait = self._step_wait(step, grace, term_grace)
            deadline = time.monotonic() + wait
            while time.monotonic() < deadline and self.proc.poll() is None:
                time.sleep(0.02)
        return self.finish()

    _STEPS = (signal.SIGINT, signal.SIGTERM, signal.SIGKILL)

    def _step_wait(self, step: int, grace: float, term_grace: float) -> float:
        if step == 0:
            return grace if self.sigterm_timeout is None else self.sigterm_timeout
        if step == 1:
            return term_grace if self.sigkill_timeout is None else self.sigkill_timeout
        return 5.0

    def signal_step(self, step: int) -> bool:
        """Send escalation step 0/1/2 (SIGINT/SIGTERM/SIGKILL) to this PID if it still runs; True if sent."""
        if self.proc is None or self.proc.poll() is not None:
            return False
        sig = self._STEPS[step]
        try:
            self.proc.send_signal(sig)
        except ProcessLookupError:
            return False
        self.stopped_by = sig.name
        return True

    def finish(self) -> int | None:
        """Reap the process and its output reader; returns the exit code."""
        if self.proc is None:
            return None
        code = self.proc.wait()
        if self._reader is not None:
            self._reader.join(timeout=2.0)
        return code

    def wait_for_line(self, needle: str, timeout: float) -> bool:
        """Wait until an output line contains ``needle`` (for start-up handshakes in tests)."""
        deadline = time.monotonic() + timeout
        seen = 0
        while time.monotonic() < deadline:
            while seen < len(self.lines):
                if needle in self.lines[seen]:
                    return True
                seen += 1
            if not self.alive() and seen >= len(self.lines):
                return False
            time.sleep(0.02)
        return False


class ProcessGroup:
    """Processes started together and always stopped together (context manager)."""

    def __init__(self, out: TextIO | None = sys.stdout) -> None:
        self.procs: list[ManagedProcess] = []
        self.out = out

    def start(self, name: str, cmd: list[str], env: dict[str, str] | None = None, required: bool = False,
              on_line: Callable[[str, str], None] | None = None, *, out: TextIO | None | str = "group",
              cwd: str | None = None, sigterm_timeout: float | None = None,
              sigkill_timeout: float | None = None) -> ManagedProcess:
        """Start one process; ``out`` overrides the group's output stream (None: do not forward lines)."""
        p = ManagedProcess(name, [str(c) for c in cmd], env, required, self.out if out == "group" else out,
                           on_line, cwd, sigterm_timeout, sigkill_timeout)
        self.procs.append(p)
        return p.start()

    def first_exit(self) -> ManagedProcess | None:
        """The first process that has exited, if any."""
        for p in self.procs:
            if p.poll() is not None:
                return p
        return None

    def stop_all(self, grace: float = 5.0, term_grace: float = 3.0) -> dict[str, int | None]:
        """Stop all at once: SIGINT to every running one, SIGTERM to those still running after their grace,
        then SIGKILL; each by PID. Returns name -> exit code (in reverse start order)."""
        procs = list(reversed(self.procs))
        for step in range(3):
            sent = [p for p in procs if p.signal_step(step)]
            if not sent:
                break
            deadline = time.monotonic() + max(p._step_wait(step, grace, term_grace) for p in sent)
            while time.monotonic() < deadline and any(p.poll() is None for p in sent):
                time.sleep(0.02)
        return {p.name: p.finish() for p in procs}

    def __enter__(self) -> "ProcessGroup":
        return self

    def __exit__(self, *exc) -> None:
        self.stop_all()
