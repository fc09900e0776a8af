"""Unit tests of the process supervision (procs + runner) with plain Python child processes (no ROS)."""

from __future__ import annotations

import io
import sys
import threading
import time

from exo_tools.core.launch_file import LaunchPlan, NodeSpec
from exo_tools.core.procs import ProcessGroup
from exo_tools.core.runner import LaunchRunner

PY = sys.executable
FOREVER = "import time\nprint('up', flush=True)\nwhile True: time.sleep(0.05)\n"
STUBBORN = ("import signal, time\nsignal.signal(signal.SIGINT, signal.SIG_IGN)\nprint('up', flush=True)\n"
            "while True: time.sleep(0.05)\n")
FAIL_SOON = "import sys, time\nprint('working', flush=True)\ntime.sleep(0.3)\nsys.exit(3)\n"


def spec(name: str, code: str, **kw) -> NodeSpec:
    return NodeSpec(name=name, cmd=[PY, "-S", "-c", code], env={}, **kw)


def test_stop_escalates_sigint_sigterm_by_pid():
    out = io.StringIO()
    with ProcessGroup(out=out) as g:
        a = g.start("polite", [PY, "-S", "-c", FOREVER])
        b = g.start("stubborn", [PY, "-S", "-c", STUBBORN])
        assert a.wait_for_line("up", 10) and b.wait_for_line("up", 10)
        t0 = time.monotonic()
        codes = g.stop_all(grace=0.5, term_grace=2.0)
        took = time.monotonic() - t0
    assert a.stopped_by == "SIGINT" and codes["polite"] != 0
    assert b.stopped_by == "SIGTERM" and codes["stubborn"] == -15
    assert took < 2.0  # in parallel: one grace period, not one per process
    assert "[polite] up\n" in out.getvalue() and "[stubborn] up\n" in out.getvalue()


def test_required_node_exit_stops_the_graph_and_fails():
    out = io.StringIO()
    plan = LaunchPlan([spec("worker", FOREVER), spec("boss", FAIL_SOON, required=True)], {}, {})
    t0 = time.monotonic()
    code = LaunchRunner(plan, out=out).run()
    text = out.getvalue()
    assert code == 1
    assert time.monotonic() - t0 < 8.0
    assert "'boss' failed with exit code 3" in text and "stopping: required node 'boss' exited" in text
    assert "[boss] working" in text and "[worker] up" in text
    assert "worker=" in text  # the worker was stopped by the runner


def test_clean_exit_and_stop_request(tmp_path):
    out = io.StringIO()
    plan = LaunchPlan([spec("one_shot", "print('hello')"), spec("server", FOREVER, output="log")], {}, {})
    runner = LaunchRunner(plan, out=out, log_dir=tmp_path)
    threading.Timer(1.5, runner.request_stop, args=("test asks",)).start()
    code = runner.run()
    text = out.getvalue()
    assert code == 0, text
    assert "'one_shot' finished (exit code 0)" in text and "stopping: test asks" in text
    assert "[server]" not in text and (tmp_path / "server.log").read_text().startswith("up")


def test_non_required_failure_is_reported_in_the_exit_code():
    out = io.StringIO()
    code = LaunchRunner(LaunchPlan([spec("flaky", FAIL_SOON)], {}, {}), out=out).run()
    assert code == 1 and "all nodes have exited" in out.getvalue()


def test_missing_executable_is_a_failure_not_a_crash():
    out = io.StringIO()
    plan = LaunchPlan([NodeSpec(name="ghost", cmd=["/nonexistent/exe"], env={}), spec("after", FOREVER)], {}, {})
    code = LaunchRunner(plan, out=out).run()
    assert code == 1 and "cannot start 'ghost'" in out.getvalue()
