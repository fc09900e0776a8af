#!/usr/bin/env python3
"""Graph rates benchmark (issue 4 point 5): missed control ticks and sample -> command latency of the whole
simulated graph (simulator, gait-state machine, estimator, haptic renderer, controller, recorder) in wall-clock
real time, at 333 Hz and at 1 kHz, in two set-ups: every node its own process, and the composed hot path (exo_control
``hot_path``: the four nodes in one process on one executor). In the same run, the raw rclpy round trip of a
ping/echo pair of processes (sensor_msgs/JointState, best effort, depth 1) at the same rates, for comparison.

    . ros_ws/env.sh && python ros_ws/scripts/bench_graph.py                  # 60 s per graph (about 6 min)
    python ros_ws/scripts/bench_graph.py --duration 15 --rates 1000 --setups composed

Each graph runs from the launch files config/launch/sim_graph.launch.yaml / sim_graph_1khz.launch.yaml through the
exo_tools launch runner, with its own ROS_DOMAIN_ID and ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST; its processes are
always stopped (SIGINT, then SIGTERM, then SIGKILL, by PID), also on Ctrl-C or an error here.

What is measured, and by whom:
- missed ticks: by the simulator (exo_sim sim_node, its diagnostics "sim_node: timing"): a tick is missed when the
  simulator steps past it before any command stamped with the previous sample has arrived, i.e. the command computed
  from sample k did not reach the simulator within one control period. Counted over a window that starts
  ``--warmup`` s after the first command (the difference of the simulator's cumulative counters between two of its
  diagnostics), and also from the first command on (start-up included). Missed deadlines: missed ticks plus answers
  that came after the scheduled time of the next tick.
- scheduling: the simulator and the hot-path nodes run with ``realtime_priority`` ``--realtime-priority`` (SCHED_FIFO,
  default 50; 0 = the normal scheduler), and so do ping/echo; the table says what the nodes reported they got.
- host steal: the share of the machine's CPU time the hypervisor gave elsewhere over the window (/proc/stat).
- latency: sample publication -> command arrival at the simulator, wall time (median, p99; the simulator keeps the
  last 20000 samples).
- answered: commands per sample, from the recorded bag (joint_states stamps against joint_torque_cmd stamps in the
  window); lost samples or commands show here, late ones do not.
- compute: the controller's per-tick compute time (its diagnostics), and the machine's load average.
- rclpy round trip: ping publishes at the control rate, echo republishes, ping measures the round trip.

Results: a table on stdout, and ``<out>/results.json`` plus per-graph launch logs and bags (``--keep-bags``).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import signal
import sys
import threading
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
RATES = {"333": 333.33, "333.33": 333.33, "500": 500.0, "1000": 1000.0}
SETUPS = ("separate", "composed")
TIMING = "sim_node: timing"


# ------------------------------------------------------------------------------------------------ ping / echo roles
def _init_rclpy(name: str, realtime_priority: int = 0):
    import rclpy
    from exo_common.node_util import apply_realtime_priority
    from rclpy.node import Node

    rclpy.init(args=[sys.argv[0]])
    node = Node(name)
    why = apply_realtime_priority(realtime_priority)   # as the graph's nodes, so the two compare
    if why:
        print(f"[{name}] realtime_priority {realtime_priority}: {why}", flush=True)
    return rclpy, node


def role_echo(realtime_priority: int = 0) -> int:
    """Republish every bench/ping JointState on bench/pong (best effort, depth 1) until SIGINT/SIGTERM."""
    from exo_common.node_util import SENSOR_QOS
    from rclpy.executors import ExternalShutdownException
    from sensor_msgs.msg import JointState

    rclpy, node = _init_rclpy("bench_echo", realtime_priority)
    pub = node.create_publisher(JointState, "bench/pong", SENSOR_QOS)
    node.create_subscription(JointState, "bench/ping", pub.publish, SENSOR_QOS)
    print("echo ready", flush=True)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


def role_ping(rate: float, duration: float, realtime_priority: int = 0) -> int:
    """Publish JointState (4 joints) on bench/ping at ``rate`` for ``duration`` s, time each bench/pong; print one
    JSON line with the figures (the stamp carries the sequence number)."""
    import numpy as np
    from exo_common.joints import JOINT_NAMES
    from exo_common.node_util import SENSOR_QOS
    from sensor_msgs.msg import JointState

    rclpy, node = _init_rclpy("bench_ping", realtime_priority)
    sent: dict[int, int] = {}
    rtt: list[int] = []

    def on_pong(msg: JointState) -> None:
        t = time.perf_counter_ns()
        k = msg.header.stamp.sec * 1_000_000 + msg.header.stamp.nanosec
        t0 = sent.pop(k, None)
        if t0 is not None:
            rtt.append(t - t0)

    pub = node.create_publisher(JointState, "bench/ping", SENSOR_QOS)
    node.create_subscription(JointState, "bench/pong", on_pong, SENSOR_QOS)
    deadline = time.monotonic() + 30.0
    while time.monotonic() < deadline and (pub.get_subscription_count() < 1 or node.count_publishers("bench/pong") < 1):
        rclpy.spin_once(node, timeout_sec=0.05)
    if pub.get_subscription_count() < 1:
        print(json.dumps({"error": "echo not discovered within 30 s"}), flush=True)
        return 1
    end = time.monotonic() + 0.5
    while time.monotonic() < end:   # let the echo's publisher match us too
        rclpy.spin_once(node, timeout_sec=0.05)
    msg = JointState(name=list(JOINT_NAMES), position=[0.1] * 4, velocity=[0.0] * 4, effort=[0.0] * 4)
    count = [0]

    def tick() -> None:
        k = count[0]
        count[0] += 1
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(k, 1_000_000)
        sent[k] = time.perf_counter_ns()
        if len(sent) > 1000:     # forget unanswered ones
            del sent[next(iter(sent))]
        pub.publish(msg)

    timer = node.create_timer(1.0 / rate, tick)
    end = time.monotonic() + duration
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.1)
    timer.cancel()
    end = time.monotonic() + 0.2
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.02)
    a = np.asarray(rtt, float) / 1e3
    out = {"sent": count[0], "received": len(rtt),
           "rtt_median_us": float(np.median(a)) if a.size else math.nan,
           "rtt_p99_us": float(np.percentile(a, 99)) if a.size else math.nan,
           "rtt_max_us": float(a.max()) if a.size else math.nan}
    print("PING_RESULT " + json.dumps(out), flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


# ------------------------------------------------------------------------------------------------- the measurement
@dataclass
class GraphResult:
    rate: float
    setup: str
    controller: str
    executor: str
    realtime_priority: int = 0
    scheduling: str = ""            # what the nodes' logs say they got: "SCHED_FIFO 50" or "normal"
    ok: bool = False
    error: str = ""
    window_s: float = 0.0
    window_ticks: int = 0
    window_missed: int = 0
    window_deadline_missed: int = -1    # missed ticks + answers after the scheduled next tick (-1: not reported)
    steal_share: float = math.nan       # CPU time the hypervisor took from this machine's cores over the window
    total_ticks: int = 0            # from the first command on (start-up included)
    total_missed: int = 0
    late_commands: int = 0
    latency_median_ms: float = math.nan
    latency_p99_ms: float = math.nan
    latency_max_ms: float = math.nan
    real_time_factor: float = math.nan
    samples_in_window: int = 0
    answered_in_window: int = 0
    controller_compute_us_median: float = math.nan
    controller_compute_us_p99: float = math.nan
    estimator_compute_us_median: float = math.nan
    estimator_compute_us_p99: float = math.nan
    load_before: float = math.nan
    load_after: float = math.nan
    cpu_ms_per_tick: dict[str, float] = field(default_factory=dict)   # per node process, over the window
    bag: str = ""
    notes: list[str] = field(default_factory=list)

    @property
    def cpu_ms_per_tick_total(self) -> float:
        return sum(self.cpu_ms_per_tick.values()) if self.cpu_ms_per_tick else math.nan

    @property
    def missed_share(self) -> float:
        return self.window_missed / self.window_ticks if self.window_ticks else math.nan

    @property
    def deadline_missed_share(self) -> float:
        return self.window_deadline_missed / self.window_ticks if self.window_ticks and \
            self.window_deadline_missed >= 0 else math.nan

    @property
    def answered_share(self) -> float:
        return self.answered_in_window / self.samples_in_window if self.samples_in_window else math.nan


class DiagnosticsWatch:
    """In-process rclpy (own Context, no signal handlers) on the graph's domain: the latest diagnostics per status
    name, with the monotonic time they arrived. Only diagnostics (a few per second), so it loads nothing."""

    def __init__(self, domain_id: int) -> None:
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import QoSProfile
        from rclpy.signals import SignalHandlerOptions

        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx, domain_id=domain_id, signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node("bench_graph_watch", context=self.ctx)
        self.ex = SingleThreadedExecutor(context=self.ctx)
        self.ex.add_node(self.node)
        self.lock = threading.Lock()
        self.latest: dict[str, tuple[float, dict[str, str]]] = {}
        self.history: list[tuple[float, dict[str, str]]] = []   # sim timing only
        self.node.create_subscription(DiagnosticArray, "diagnostics", self._on_diag, QoSProfile(depth=50))
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._spin, name="diag-watch", daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        while not self._stop.is_set():
            try:
                self.ex.spin_once(timeout_sec=0.1)
            except Exception:   # context shut down at close()
                break

    def _on_diag(self, msg) -> None:
        now = time.monotonic()
        with self.lock:
            for st in msg.status:
                values = {kv.key: kv.value for kv in st.values}
                self.latest[st.name] = (now, values)
                if st.name == TIMING:
                    self.history.append((now, values))

    def timing(self) -> tuple[float, dict[str, str]] | None:
        with self.lock:
            return self.latest.get(TIMING)

    def timing_at(self, t: float) -> tuple[float, dict[str, str]] | None:
        """The first sim timing report received at or after monotonic time t."""
        with self.lock:
            for when, values in self.history:
                if when >= t:
                    return when, values
        return None

    def find(self, prefix: str) -> dict[str, str] | None:
        with self.lock:
            for name, (_, values) in self.latest.items():
                if name.startswith(prefix):
                    return values
        return None

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)
        self.ex.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
        self.ctx.try_shutdown()


def _num(values: dict[str, str] | None, key: str) -> float:
    try:
        return float(values[key]) if values is not None else math.nan
    except (KeyError, ValueError):
        return math.nan


def _summary(lines: list[str]) -> dict[str, str]:
    """The simulator's exit summary line ``sim_node summary: key=value ...`` (printed when it stops cleanly)."""
    for line in reversed(lines):
        if "sim_node summary:" in line:
            return dict(kv.split("=", 1) for kv in line.split("sim_node summary:", 1)[1].split() if "=" in kv)
    return {}


def _cpu_times() -> tuple[int, int]:
    """(steal, total) jiffies of all cores, from /proc/stat (steal: time a virtual machine's cores waited for the
    host; it shows how much a shared host takes, which no setting inside the machine changes)."""
    try:
        with open("/proc/stat", encoding="ascii") as fh:
            v = [int(x) for x in fh.readline().split()[1:]]
    except (OSError, ValueError):
        return 0, 0
    return (v[7] if len(v) > 7 else 0), sum(v[:8])


def _children_cpu(pid: int) -> dict[str, float]:
    """CPU seconds (user + system) of each child process of ``pid`` (the launch runner's nodes), by executable."""
    tck = os.sysconf("SC_CLK_TCK")
    out: dict[str, float] = {}
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            rest = (d / "stat").read_text().rsplit(")", 1)[1].split()
            if int(rest[1]) != pid:
                continue
            argv = [a.decode(errors="replace") for a in (d / "cmdline").read_bytes().split(b"\0") if a]
        except (OSError, IndexError, ValueError):
            continue
        exe = argv[1] if len(argv) > 1 and Path(argv[0]).name.startswith("python") else (argv[0] if argv else "?")
        out[Path(exe).name] = out.get(Path(exe).name, 0.0) + (int(rest[11]) + int(rest[12])) / tck
    return out


def _bag_answered(bag: Path, t_from_ns: int, t_to_ns: int) -> tuple[int, int]:
    """(joint_states samples recorded in [t_from, t_to] by log time, how many have a joint_torque_cmd with the same
    stamp). Reads the stamps straight from the CDR (4-byte encapsulation header, then header.stamp sec/nanosec)."""
    from mcap.reader import make_reader

    samples: set[bytes] = set()
    commands: set[bytes] = set()
    for path in sorted(bag.glob("*.mcap")):
        with open(path, "rb") as fh:
            reader = make_reader(fh)
            for _schema, channel, message in reader.iter_messages(topics=["/joint_states", "/joint_torque_cmd"]):
                stamp = bytes(message.data[4:12])
                if channel.topic == "/joint_torque_cmd":
                    commands.add(stamp)
                elif t_from_ns <= message.log_time <= t_to_ns:
                    samples.add(stamp)
    return len(samples), len(samples & commands)


def _launch_exe() -> Path:
    from exo_tools.core.procs import installed_executable

    return installed_executable("exo_tools", "launch")


def run_graph(rate: float, setup: str, args, out: Path, progress) -> GraphResult:
    from exo_tools.core.procs import ProcessGroup, ros_env, unique_domain_id

    res = GraphResult(rate, setup, args.controller, args.executor if setup != "separate" else "per process",
                      args.realtime_priority)
    tag = f"{int(round(rate))}hz_{setup}"
    gdir = out / tag
    gdir.mkdir(parents=True, exist_ok=True)
    bag = gdir / "bag"
    res.bag = str(bag)
    launch_file = "sim_graph_1khz.launch.yaml" if rate > 999 else "sim_graph.launch.yaml"
    cmd = [_launch_exe(), "exo_config", launch_file, f"bag:={bag}", f"composed:={str(setup != 'separate').lower()}",
           f"controller:={args.controller}", f"executor:={args.executor}", f"sim_executor:={args.sim_executor}",
           f"realtime_priority:={args.realtime_priority}"]
    if rate <= 999:
        cmd += [f"rate:={rate}", f"dt:={1.0 / rate if abs(rate - 333.33) > 0.5 else 0.003}"]
    domain = unique_domain_id()
    env = ros_env(domain)
    res.load_before = os.getloadavg()[0]
    group = ProcessGroup(out=None)
    watch = None
    try:
        watch = DiagnosticsWatch(domain)
        runner = group.start("launch", cmd, env=env, out=None)
        progress(f"{tag}: graph starting (ROS_DOMAIN_ID {domain}, {launch_file})")
        # 1. wait for the first command at the simulator (its counted ticks start then)
        deadline = time.monotonic() + args.start_timeout
        first = None
        while time.monotonic() < deadline and runner.alive():
            tm = watch.timing()
            if tm is not None and _num(tm[1], "counted_ticks") > 0:
                first = tm[0]
                break
            time.sleep(0.2)
        if first is None:
            res.error = ("graph exited during start-up" if not runner.alive() else
                         f"no command reached the simulator within {args.start_timeout:.0f} s")
            return res
        progress(f"{tag}: first command after start-up; warm-up {args.warmup:.0f} s, then {args.duration:.0f} s")
        # 2. warm-up, then the measuring window
        t_a = time.monotonic() + args.warmup
        t_b = t_a + args.duration
        wall_a_ns = time.time_ns() + int(args.warmup * 1e9)
        next_report = time.monotonic() + args.progress
        cpu_a = cpu_b = None
        while time.monotonic() < t_b + 1.0 and runner.alive():
            time.sleep(0.1)
            if cpu_a is None and time.monotonic() >= t_a:
                cpu_a = (watch.timing(), _children_cpu(runner.pid), _cpu_times())
            if cpu_b is None and time.monotonic() >= t_b:
                cpu_b = (watch.timing(), _children_cpu(runner.pid), _cpu_times())
            if time.monotonic() >= next_report:
                next_report += args.progress
                tm = watch.timing()
                if tm is not None:
                    v = tm[1]
                    el = min(max(0.0, time.monotonic() - t_a), args.duration)
                    phase = "warm-up" if time.monotonic() < t_a else f"{el:.0f}/{args.duration:.0f} s"
                    progress(f"{tag}: {phase}, sim missed {v.get('missed_ticks', '?')}/{v.get('counted_ticks', '?')}"
                             f" since the first command, latency median {v.get('latency_median_ms', '?')} ms p99 "
                             f"{v.get('latency_p99_ms', '?')} ms, real-time factor {v.get('real_time_factor', '?')}, "
                             f"load {os.getloadavg()[0]:.1f}")
        wall_b_ns = wall_a_ns + int(args.duration * 1e9)
        if not runner.alive():
            res.notes.append("the graph stopped before the end of the window")
        a = watch.timing_at(t_a)
        b = watch.timing_at(t_b)
        if a is None or b is None:
            res.error = "no simulator timing diagnostics around the window"
            return res
        res.window_s = b[0] - a[0]
        res.window_ticks = int(_num(b[1], "counted_ticks") - _num(a[1], "counted_ticks"))
        res.window_missed = int(_num(b[1], "missed_ticks") - _num(a[1], "missed_ticks"))
        if "deadline_missed" in b[1] and "deadline_missed" in a[1]:
            res.window_deadline_missed = int(_num(b[1], "deadline_missed") - _num(a[1], "deadline_missed"))
        if cpu_a is not None and cpu_b is not None and cpu_b[2][1] > cpu_a[2][1]:
            res.steal_share = (cpu_b[2][0] - cpu_a[2][0]) / (cpu_b[2][1] - cpu_a[2][1])
        if cpu_a is not None and cpu_b is not None and cpu_a[0] is not None and cpu_b[0] is not None:
            ticks = _num(cpu_b[0][1], "ticks") - _num(cpu_a[0][1], "ticks")
            if ticks > 0:
                res.cpu_ms_per_tick = {name: 1e3 * (cpu_b[1][name] - cpu_a[1].get(name, 0.0)) / ticks
                                       for name in cpu_b[1]}
        ctrl = watch.find(f"{args.controller}_node")
        est = watch.find("estimator_node")
        res.controller_compute_us_median = _num(ctrl, "compute_us_median")
        res.controller_compute_us_p99 = _num(ctrl, "compute_us_p99")
        res.estimator_compute_us_median = _num(est, "compute_us_median")
        res.estimator_compute_us_p99 = _num(est, "compute_us_p99")
        res.load_after = os.getloadavg()[0]
        last = b[1]
        for key in ("latency_median_ms", "latency_p99_ms", "latency_max_ms", "real_time_factor"):
            setattr(res, key, _num(last, key))
        res.total_ticks = int(_num(last, "counted_ticks"))
        res.total_missed = int(_num(last, "missed_ticks"))
        res.late_commands = int(_num(last, "late_commands"))
        res.ok = True
        return res
    except Exception as exc:  # report and go on with the next graph; the graph is stopped below
        res.error = f"{type(exc).__name__}: {exc}"
        return res
    finally:
        progress(f"{tag}: stopping the graph")
        group.stop_all(grace=15.0, term_grace=5.0)
        if watch is not None:
            watch.close()
        lines = group.procs[0].lines if group.procs else []
        (gdir / "launch.log").write_text("\n".join(lines) + "\n", encoding="utf-8")
        res.scheduling = _scheduling(lines, args.realtime_priority)
        if res.realtime_priority and res.scheduling != f"SCHED_FIFO {res.realtime_priority}":
            res.notes.append(f"realtime_priority {res.realtime_priority} asked, the nodes got: {res.scheduling}")
        summary = _summary(lines)
        if summary:   # the exit summary covers the whole run from the first command: prefer its totals
            res.total_ticks = int(_num(summary, "counted_ticks")) if "counted_ticks" in summary else res.total_ticks
            res.total_missed = int(_num(summary, "missed_ticks")) if "missed_ticks" in summary else res.total_missed
        elif res.ok:
            res.notes.append("no simulator exit summary (stopped by a signal it did not handle): totals from its "
                             "last diagnostics")
        if res.ok and bag.exists():
            try:
                res.samples_in_window, res.answered_in_window = _bag_answered(bag, wall_a_ns, wall_b_ns)
            except Exception as exc:
                res.notes.append(f"bag not readable: {exc}")
        if bag.exists() and not args.keep_bags:
            for p in bag.iterdir():
                p.unlink()
            bag.rmdir()
            res.bag = ""


def _scheduling(lines: list[str], priority: int) -> str:
    """What the real-time nodes of the graph report about their scheduling (exo_common.node_util)."""
    if priority <= 0:
        return "normal"
    got = sum("runs under SCHED_FIFO" in line for line in lines)
    refused = sum("running on the normal scheduler" in line for line in lines)
    if got and not refused:
        return f"SCHED_FIFO {priority}"
    return f"normal ({refused} node(s) not permitted)" if refused else "unknown (no scheduling line in the log)"


def run_rtt(rate: float, duration: float, progress, realtime_priority: int = 0) -> dict:
    from exo_tools.core.procs import ProcessGroup, ros_env, unique_domain_id

    domain = unique_domain_id()
    env = ros_env(domain)
    me = [sys.executable, str(Path(__file__).resolve())]
    progress(f"rclpy round trip at {rate:g} Hz for {duration:.0f} s (ROS_DOMAIN_ID {domain})")
    with ProcessGroup(out=None) as group:
        rt = ["--realtime-priority", str(realtime_priority)]
        echo = group.start("echo", me + ["--role", "echo"] + rt, env=env, out=None)
        if not echo.wait_for_line("echo ready", timeout=60.0):
            return {"error": "echo did not start", "rate": rate}
        ping = group.start("ping", me + ["--role", "ping", "--rate", str(rate), "--ping-duration", str(duration)]
                           + rt, env=env, out=None)
        deadline = time.monotonic() + duration + 60.0
        while ping.alive() and time.monotonic() < deadline:
            time.sleep(0.2)
        ping.stop()
        for line in reversed(ping.lines):
            if line.startswith("PING_RESULT "):
                out = json.loads(line.split(" ", 1)[1])
                out["rate"] = rate
                out["realtime_priority"] = realtime_priority
                return out
        return {"error": "ping gave no result: " + " | ".join(ping.lines[-3:]), "rate": rate}


# ------------------------------------------------------------------------------------------------------- reporting
def _f(v: float, fmt: str = ".2f") -> str:
    return "n/a" if v is None or (isinstance(v, float) and math.isnan(v)) else format(v, fmt)


def table(results: list[GraphResult], rtts: list[dict]) -> str:
    head = ("| rate | set-up | window | ticks | missed | missed % | missed deadlines % | latency median / p99 / max "
            "(ms) | answered % | controller compute median / p99 (us) | CPU per tick, all nodes (ms) | sim real-time "
            "factor | load | host steal % |")
    rows = [head, "|" + "---|" * 14]
    for r in results:
        setup = "separate processes" if r.setup == "separate" else f"composed hot_path ({r.executor})"
        setup += f", {r.scheduling or 'normal'}"
        if not r.ok:
            rows.append(f"| {r.rate:g} Hz | {setup} | failed: {r.error} |" + " |" * 11)
            continue
        rows.append(
            f"| {r.rate:g} Hz | {setup} | {r.window_s:.0f} s | {r.window_ticks} | {r.window_missed} | "
            f"{_f(100 * r.missed_share, '.3f')} | {_f(100 * r.deadline_missed_share, '.3f')} | "
            f"{_f(r.latency_median_ms)} / {_f(r.latency_p99_ms)} / "
            f"{_f(r.latency_max_ms)} | {_f(100 * r.answered_share, '.2f')} | "
            f"{_f(r.controller_compute_us_median, '.0f')} / {_f(r.controller_compute_us_p99, '.0f')} | "
            f"{_f(r.cpu_ms_per_tick_total, '.2f')} | {_f(r.real_time_factor, '.3f')} | "
            f"{_f(r.load_before, '.1f')}-{_f(r.load_after, '.1f')} | {_f(100 * r.steal_share, '.1f')} |")
    rows.append("")
    rows.append("| rate | raw rclpy round trip (ping/echo processes) | sent | answered % | median / p99 / max (us) |")
    rows.append("|---|---|---|---|---|")
    for t in rtts:
        if "error" in t:
            rows.append(f"| {t['rate']:g} Hz | failed: {t['error']} | | | |")
            continue
        share = 100.0 * t["received"] / t["sent"] if t["sent"] else math.nan
        sched = f"SCHED_FIFO {t['realtime_priority']}" if t.get("realtime_priority") else "normal"
        rows.append(f"| {t['rate']:g} Hz | JointState, best effort, depth 1, {sched} | {t['sent']} | {_f(share)} | "
                    f"{_f(t['rtt_median_us'], '.0f')} / {_f(t['rtt_p99_us'], '.0f')} / {_f(t['rtt_max_us'], '.0f')} |")
    return "\n".join(rows)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--duration", type=float, default=60.0, help="measuring window per graph [s] (default 60)")
    ap.add_argument("--warmup", type=float, default=5.0, help="s after the first command before the window")
    ap.add_argument("--rates", default="333.33,1000", help="comma list of control rates [Hz]: 333.33, 500, 1000")
    ap.add_argument("--setups", default="separate,composed",
                    help="comma list: separate (every node its own process), composed (hot_path)")
    ap.add_argument("--controller", default="wecc", choices=("wecc", "simplified", "no_drive"))
    ap.add_argument("--executor", default="events", choices=("events", "single_threaded"),
                    help="executor of the hot-path nodes (composed or separate)")
    ap.add_argument("--sim-executor", default="events", choices=("events", "single_threaded"),
                    help="executor of sim_node (its executor parameter)")
    ap.add_argument("--rtt-duration", type=float, default=None, help="ping/echo time per rate [s] (default: "
                    "min(duration, 20))")
    ap.add_argument("--no-rtt", action="store_true", help="skip the ping/echo round trip")
    ap.add_argument("--realtime-priority", type=int, default=50,
                    help="SCHED_FIFO priority of the simulator and the hot-path nodes, and of ping/echo (launch arg "
                         "realtime_priority; 0: the normal scheduler; default 50)")
    ap.add_argument("--start-timeout", type=float, default=120.0, help="s to wait for the first command")
    ap.add_argument("--progress", type=float, default=5.0, help="s between progress lines")
    ap.add_argument("--out", type=Path, default=None, help="result folder (default results/bench_graph/<time>)")
    ap.add_argument("--keep-bags", action="store_true", help="keep the recorded bags")
    ap.add_argument("--role", choices=("echo", "ping"), help=argparse.SUPPRESS)
    ap.add_argument("--rate", type=float, default=333.33, help=argparse.SUPPRESS)
    ap.add_argument("--ping-duration", type=float, default=10.0, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.role == "echo":
        return role_echo(args.realtime_priority)
    if args.role == "ping":
        return role_ping(args.rate, args.ping_duration, args.realtime_priority)

    try:
        rates = [RATES.get(r.strip(), None) or float(r) for r in args.rates.split(",") if r.strip()]
    except ValueError:
        ap.error(f"--rates: not numbers: {args.rates}")
    setups = [s.strip() for s in args.setups.split(",") if s.strip()]
    bad = [s for s in setups if s not in SETUPS]
    if bad or not setups:
        ap.error(f"--setups: unknown {bad}; use separate and/or composed")
    if any(not any(abs(r - c) < 0.5 for c in (333.33, 500.0, 1000.0)) for r in rates):
        ap.error(f"--rates: the simulator runs at 333.33, 500 or 1000 Hz, got {rates}")
    if not 0 <= args.realtime_priority <= 99:
        ap.error("--realtime-priority must be 0-99")
    if args.duration <= 0 or args.warmup < 0:
        ap.error("--duration must be > 0 and --warmup >= 0")
    rtt_duration = args.rtt_duration if args.rtt_duration is not None else min(args.duration, 20.0)
    out = args.out or ROOT / "results" / "bench_graph" / time.strftime("%Y%m%d_%H%M%S")
    out.mkdir(parents=True, exist_ok=True)
    try:
        _launch_exe()
    except FileNotFoundError as exc:
        print(f"[bench_graph] error: {exc}: run ros_ws/setup.sh and . ros_ws/env.sh", file=sys.stderr)
        return 2

    t_start = time.monotonic()
    n_steps = len(rates) * (len(setups) + (0 if args.no_rtt else 1))
    step = [0]

    def progress(text: str) -> None:
        print(f"[bench_graph {time.monotonic() - t_start:6.0f} s, step {step[0]}/{n_steps}] {text}", flush=True)

    # Ctrl-C here: stop the current graph (run_graph's finally), write what is done
    interrupted = []

    def on_sigint(signum, frame):
        interrupted.append(True)
        raise KeyboardInterrupt

    signal.signal(signal.SIGINT, on_sigint)
    results: list[GraphResult] = []
    rtts: list[dict] = []
    cores = os.cpu_count()
    print(f"[bench_graph] {len(rates)} rate(s) x {len(setups)} set-up(s), {args.duration:.0f} s each (+ start-up and "
          f"{args.warmup:.0f} s warm-up), controller {args.controller}; {cores} cores, load average "
          f"{os.getloadavg()[0]:.1f}; results in {out}", flush=True)
    try:
        for rate in rates:
            if not args.no_rtt:
                step[0] += 1
                rtts.append(run_rtt(rate, rtt_duration, progress, args.realtime_priority))
            for setup in setups:
                step[0] += 1
                r = run_graph(rate, setup, args, out, progress)
                results.append(r)
                progress(f"{int(round(rate))} Hz {setup}: " + (
                    f"missed {r.window_missed}/{r.window_ticks} ({_f(100 * r.missed_share, '.3f')} %), latency "
                    f"median {_f(r.latency_median_ms)} ms p99 {_f(r.latency_p99_ms)} ms" if r.ok else
                    f"FAILED: {r.error}"))
    except KeyboardInterrupt:
        print("[bench_graph] interrupted: reporting what is done", flush=True)
    doc = {"args": {k: (str(v) if isinstance(v, Path) else v) for k, v in vars(args).items()},
           "cores": cores, "uname": " ".join(os.uname()),
           "graphs": [dict(asdict(r), missed_share=r.missed_share, deadline_missed_share=r.deadline_missed_share,
                           answered_share=r.answered_share) for r in results],
           "rtt": rtts}
    (out / "results.json").write_text(json.dumps(doc, indent=2, default=str), encoding="utf-8")
    text = table(results, rtts)
    cpu_rows = [f"- {r.rate:g} Hz {r.setup}: " + ", ".join(f"{k} {v:.2f}" for k, v in sorted(r.cpu_ms_per_tick.items()))
                for r in results if r.cpu_ms_per_tick]
    if cpu_rows:
        text += "\n\nCPU ms per simulator tick, per process (user + system, over the window):\n" + "\n".join(cpu_rows)
    (out / "table.md").write_text(text + "\n", encoding="utf-8")
    print("\n" + text + "\n")
    for r in results:
        for note in r.notes:
            print(f"note ({r.rate:g} Hz {r.setup}): {note}")
    print(f"[bench_graph] done in {time.monotonic() - t_start:.0f} s; results {out / 'results.json'}", flush=True)
    return 130 if interrupted else 0


if __name__ == "__main__":
    raise SystemExit(main())
