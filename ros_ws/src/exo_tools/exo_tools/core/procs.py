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
    path = prefix / "lib" / package / executable
    if not path.exists():
        have = sorted(p.name for p in (prefix / "lib" / package).glob("*")) if (prefix / "lib" / package).is_dir() else []
        raise FileNotFoundError(f"no executable '{executable}' in package '{package}' (has: {', '.join(have) or 'none'})")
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
    proc: subprocess.Popen | None = field(default=None, init=False)
    lines: list[str] = field(default_factory=list, init=False)
    _reader: threading.Thread | None = field(default=None, init=False)

    def start(self) -> "ManagedProcess":
        self.proc = subprocess.Popen(self.cmd, env=self.env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                     stdin=subprocess.DEVNULL, text=True, bufsize=1, start_new_session=True)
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
        for sig, wait in ((signal.SIGINT, grace), (signal.SIGTERM, term_grace), (signal.SIGKILL, 5.0)):
            if self.proc.poll() is not None:
                break
            try:
                self.proc.send_signal(sig)
            except ProcessLookupError:
                break
            deadline = time.monotonic() + wait
            while time.monotonic() < deadline and self.proc.poll() is None:
                time.sleep(0.02)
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
              on_line: Callable[[str, str], None] | None = None) -> ManagedProcess:
        p = ManagedProcess(name, [str(c) for c in cmd], env, required, self.out, on_line)
        self.procs.append(p)
        return p.start()

    def first_exit(self) -> ManagedProcess | None:
        """The first process that has exited, if any."""
        for p in self.procs:
            if p.poll() is not None:
                return p
        return None

    def stop_all(self, grace: float = 5.0) -> dict[str, int | None]:
        """Stop in reverse start order; returns name -> exit code."""
        codes: dict[str, int | None] = {}
        for p in reversed(self.procs):
            codes[p.name] = p.stop(grace=grace)
        return codes

    def __enter__(self) -> "ProcessGroup":
        return self

    def __exit__(self, *exc) -> None:
        self.stop_all()
