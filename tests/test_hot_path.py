"""System test of the composed hot path (exo_control ``hot_path``, installed executable, own ROS_DOMAIN_ID): it starts,
its four nodes appear in the graph under their usual names, it answers every sensor sample with a command stamped
with that sample (also through a command-line remap), it rejects a bad composition parameter with a clear error, and
it stops cleanly on SIGINT. An in-process case checks the single-threaded executor variant with the no-drive node."""

from __future__ import annotations

import math
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.system

JOINTS = ["left_hip", "left_knee", "right_hip", "right_knee"]
COMPOSED = {"gait_state_node", "estimator_node", "haptic_renderer_node", "wecc_node", "hot_path"}
PERIOD = 0.003   # [s] sample spacing of the stamps (333 Hz), the test runs in lockstep


def _exe():
    from exo_tools.core.procs import installed_executable
    try:
        return installed_executable("exo_control", "hot_path")
    except FileNotFoundError as exc:
        pytest.skip(f"{exc}: run ros_ws/setup.sh")


def _params(*names):
    from ament_index_python.packages import get_package_share_directory
    share = Path(get_package_share_directory("exo_config")) / "params"
    out = []
    for name in names:
        if not (share / name).is_file():
            pytest.skip(f"{share / name} not installed: run ros_ws/setup.sh")
        out += ["--params-file", str(share / name)]
    return out


def _params_all(controller="wecc"):
    return _params("hot_path.yaml", "gait_state.yaml", "estimator.yaml", "haptic_renderer.yaml", f"{controller}.yaml")


class _Feeder:
    """Test side: publishes one sensor sample (feet, imu, joint_states, same stamp) and waits for its command."""

    def __init__(self, domain_id: int, *cmd_topics: str) -> None:
        import rclpy
        from exo_common.node_util import COMMAND_QOS, SENSOR_QOS
        from geometry_msgs.msg import WrenchStamped
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node
        from rclpy.signals import SignalHandlerOptions
        from sensor_msgs.msg import Imu, JointState

        from exo_msgs.msg import JointTorqueCommand

        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx, domain_id=domain_id, signal_handler_options=SignalHandlerOptions.NO)
        self.node = Node("hot_path_test_feeder", context=self.ctx)
        self.ex = SingleThreadedExecutor(context=self.ctx)
        self.ex.add_node(self.node)
        self.cmds: dict[tuple[int, int], JointTorqueCommand] = {}
        self.by_topic: dict[str, dict[tuple[int, int], JointTorqueCommand]] = {}
        for topic in cmd_topics:
            got = self.by_topic.setdefault(topic, {})
            self.node.create_subscription(JointTorqueCommand, topic, lambda m, got=got: self._on_cmd(m, got),
                                          COMMAND_QOS)
        self.pub_js = self.node.create_publisher(JointState, "joint_states", SENSOR_QOS)
        self.pub_imu = self.node.create_publisher(Imu, "imu", SENSOR_QOS)
        self.pub_l = self.node.create_publisher(WrenchStamped, "foot_force/left", SENSOR_QOS)
        self.pub_r = self.node.create_publisher(WrenchStamped, "foot_force/right", SENSOR_QOS)
        self._types = (JointState, Imu, WrenchStamped)
        self.t = 100.0

    def _on_cmd(self, msg, got) -> None:
        key = (msg.header.stamp.sec, msg.header.stamp.nanosec)
        got[key] = msg
        if all(key in g for g in self.by_topic.values()):
            self.cmds[key] = msg        # every hot path under test has answered this sample

    def spin_for(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.ex.spin_once(timeout_sec=0.005)

    def connected(self, processes: int = 1) -> bool:
        """Each hot path subscribes to the sensor topics once (intra-process delivery) or once per node."""
        return (self.pub_js.get_subscription_count() >= processes and self.pub_l.get_subscription_count() >= processes
                and self.pub_imu.get_subscription_count() >= processes
                and self.pub_r.get_subscription_count() >= processes)

    def send(self, k: int) -> tuple[int, int]:
        from builtin_interfaces.msg import Time

        JointState, Imu, WrenchStamped = self._types
        self.t += PERIOD
        ns = int(round(self.t * 1e9))
        stamp = Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)
        # standing in double stance, left foot a little more loaded, slow sway of the hips
        for pub, fy in ((self.pub_l, 420.0), (self.pub_r, 360.0)):
            w = WrenchStamped()
            w.header.stamp = stamp
            w.wrench.force.x, w.wrench.force.y = 5.0, fy
            pub.publish(w)
        imu = Imu()
        imu.header.stamp = stamp
        imu.orientation.w = 1.0
        self.pub_imu.publish(imu)
        s = 0.05 * math.sin(0.02 * k)
        js = JointState(name=JOINTS, position=[0.1 + s, -0.2, 0.1 - s, -0.2], velocity=[0.0] * 4,
                        effort=[2.0, -1.0, 1.5, -0.5])
        js.header.stamp = stamp
        self.pub_js.publish(js)
        return stamp.sec, stamp.nanosec

    def node_names(self) -> set[str]:
        return set(self.node.get_node_names())

    def close(self) -> None:
        self.ex.shutdown()
        self.node.destroy_node()
        self.ctx.try_shutdown()


def _lockstep(feeder: _Feeder, n: int, wait: float = 0.5) -> tuple[list, int]:
    """Send n samples, each after the previous one's command arrived (or ``wait`` s passed): like the simulator in
    lockstep. Returns the sent stamps and how many got their command."""
    sent, answered = [], 0
    for k in range(n):
        key = feeder.send(k)
        sent.append(key)
        end = time.monotonic() + wait
        while key not in feeder.cmds and time.monotonic() < end:
            feeder.ex.spin_once(timeout_sec=0.002)
        answered += key in feeder.cmds
    return sent, answered


def test_hot_path_composes_answers_and_stops_on_sigint(graph, graph_env, domain_id):
    proc = graph.start("hot_path", [_exe(), "--ros-args", *_params_all(), "-r", "joint_torque_cmd:=hot/cmd"],
                       env=graph_env)
    assert proc.wait_for_line("hot path ready", timeout=60.0), f"hot_path did not start: {proc.lines[-10:]}"
    ready = next(line for line in proc.lines if "hot path ready" in line)
    assert "events executor" in ready and "wecc_node" in ready
    feeder = _Feeder(domain_id, "hot/cmd")
    try:
        deadline = time.monotonic() + 15.0
        while time.monotonic() < deadline and not (COMPOSED <= feeder.node_names() and feeder.connected()):
            feeder.spin_for(0.1)
        assert COMPOSED <= feeder.node_names(), f"graph has {sorted(feeder.node_names())}"
        assert feeder.connected(), "the composed nodes did not subscribe joint_states / imu / foot forces"
        assert feeder.pub_js.get_subscription_count() == 1, "intra-process: one joint_states subscription"
        _lockstep(feeder, 20)                 # warm-up: gait state, estimate and tau* become available
        sent, answered = _lockstep(feeder, 150)
        assert answered >= 147, f"only {answered} of {len(sent)} samples got a command"
        cmds = [feeder.cmds[k] for k in sent if k in feeder.cmds]
        assert all(c.source == "wecc" and list(c.name) == JOINTS for c in cmds)
        assert all(all(math.isfinite(v) and abs(v) <= 80.0 for v in c.torque) for c in cmds)
        moving = [c for c in cmds if any(abs(v) > 1e-6 for v in c.torque)]
        # non-zero torque = the controller saw a valid gait state, estimate and tau* (bad input gives exact zeros)
        assert len(moving) >= 0.9 * len(cmds), f"{len(moving)} of {len(cmds)} commands are non-zero"
        # Ctrl-C while samples keep arriving: the stop must come between callbacks, not inside one
        assert proc.signal_step(0), "hot_path exited before SIGINT"
        deadline = time.monotonic() + 10.0
        k = 0
        while proc.alive() and time.monotonic() < deadline:
            feeder.send(k)
            k += 1
            feeder.spin_for(PERIOD)
    finally:
        feeder.close()
    assert not proc.alive(), "hot_path did not stop within 10 s of SIGINT"
    code = proc.finish()
    assert code == 0, f"exit code {code}: {proc.lines[-10:]}"
    assert any("SIGINT: stopping the hot path" in line for line in proc.lines), proc.lines[-10:]
    assert not any("Traceback" in line or "Exception in" in line for line in proc.lines), "\n".join(proc.lines[-20:])


def test_intra_process_delivery_computes_what_dds_delivery_computes(graph, graph_env, domain_id):
    """The same samples into two hot paths, one with the intra-process hub (the default) and one where every node
    subscribes on DDS: the same commands, bit for bit, and the hub process has one subscription per sensor topic
    where the other has one per node. Both run with ``input_sync: exact`` (each node computes sample k from the
    inputs stamped k and k-1, as in lockstep), so that the result does not depend on DDS delivery order."""
    procs = {}
    for name, ip in (("ip", "true"), ("dds", "false")):
        # the topics the nodes exchange are moved apart per process; the sensor topics are shared
        moved = [a for t in ("gait_state", "interaction_torque", "interaction_torque_desired", "joint_torque_cmd",
                             "diagnostics") for a in ("-r", f"{t}:=/{name}/{t}")]
        args = ["--ros-args", *_params_all(), "-p", f"hot_path:intra_process:={ip}", "-p", "input_sync:=exact"]
        procs[name] = graph.start(f"hot_path_{name}", [_exe(), *args, *moved], env=graph_env)
    for name, proc in procs.items():
        assert proc.wait_for_line("hot path ready", timeout=60.0), f"{name} did not start: {proc.lines[-10:]}"
    ready = {name: next(line for line in proc.lines if "hot path ready" in line) for name, proc in procs.items()}
    assert "intra-process delivery" in ready["ip"] and "every node subscribes on DDS" in ready["dds"]
    feeder = _Feeder(domain_id, "/ip/joint_torque_cmd", "/dds/joint_torque_cmd")
    try:
        deadline = time.monotonic() + 15.0
        while time.monotonic() < deadline and feeder.pub_js.get_subscription_count() < 4:
            feeder.spin_for(0.1)
        assert feeder.pub_js.get_subscription_count() == 4, "1 (hub) + 3 (controller, renderer, estimator)"
        assert feeder.pub_l.get_subscription_count() == 3, "1 (hub) + 2 (estimator, gait-state machine)"
        _lockstep(feeder, 20)
        sent, answered = _lockstep(feeder, 150)
        assert answered >= 147, f"only {answered} of {len(sent)} samples got a command from both"
        ip, dds = feeder.by_topic["/ip/joint_torque_cmd"], feeder.by_topic["/dds/joint_torque_cmd"]
        both = [k for k in sent if k in ip and k in dds]
        assert sum(any(abs(v) > 1e-6 for v in ip[k].torque) for k in both) >= 0.9 * len(both)   # it drives
        diff = [k for k in both if list(ip[k].torque) != list(dds[k].torque)]
        assert not diff, f"{len(diff)} of {len(both)} commands differ, first {ip[diff[0]].torque} vs " \
                         f"{dds[diff[0]].torque}"
    finally:
        feeder.close()


def test_hot_path_single_threaded_stops_on_sigterm(graph, graph_env):
    proc = graph.start("hot_path", [_exe(), "--ros-args", *_params_all("no_drive"), "-p", "controller:=no_drive",
                                    "-p", "executor:=single_threaded"], env=graph_env)
    assert proc.wait_for_line("hot path ready", timeout=60.0), f"hot_path did not start: {proc.lines[-10:]}"
    assert any("no_drive_node" in line and "single_threaded executor" in line for line in proc.lines)
    time.sleep(0.5)
    assert proc.signal_step(1), "hot_path exited before SIGTERM"
    deadline = time.monotonic() + 10.0
    while proc.alive() and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not proc.alive(), "hot_path did not stop within 10 s of SIGTERM"
    assert proc.finish() == 0, proc.lines[-10:]
    assert any("SIGTERM: stopping the hot path" in line for line in proc.lines)
    assert not any("Traceback" in line for line in proc.lines), "\n".join(proc.lines[-20:])


def test_hot_path_rejects_unknown_controller(graph, graph_env):
    proc = graph.start("hot_path", [_exe(), "--ros-args", *_params_all(), "-p", "hot_path:controller:=pid"],
                       env=graph_env)
    deadline = time.monotonic() + 60.0
    while proc.alive() and time.monotonic() < deadline:
        time.sleep(0.05)
    assert proc.finish() == 2
    assert any("controller" in line and "wecc, simplified, no_drive" in line for line in proc.lines), proc.lines


def test_hot_path_in_process_single_threaded_no_drive(domain_id):
    """The same composition in-process (own Context, no signal handlers): single-threaded executor, no-drive node;
    each composed node reads its own section of its params file."""
    import rclpy
    from exo_control.nodes.hot_path import HotPath
    from rclpy.signals import SignalHandlerOptions

    ctx = rclpy.Context()
    args = ["--ros-args", *_params_all("no_drive"), "-p", "hot_path:controller:=no_drive",
            "-p", "hot_path:executor:=single_threaded", "-p", "estimator_node:lowpass_hz:=7.5"]
    rclpy.init(args=args, context=ctx, domain_id=domain_id, signal_handler_options=SignalHandlerOptions.NO)
    try:
        hot = HotPath(context=ctx)
        try:
            names = [n.get_name() for n in hot.nodes]
            assert names == ["hot_path", "no_drive_node", "haptic_renderer_node", "estimator_node",
                             "gait_state_node"]
            assert type(hot.executor).__name__ == "SingleThreadedExecutor"
            est = hot.nodes[3]
            assert est.params.lowpass_hz == 7.5                       # node-specific -p reaches its node only
            assert est.get_parameter("stale_timeout").value == 0.05   # from estimator.yaml
            assert hot.nodes[1].get_parameter("use_desired").value is False   # from no_drive.yaml
        finally:
            hot.close()
        assert hot.nodes == [] and hot.executor is None
    finally:
        ctx.try_shutdown()


def _fifo_permitted() -> bool:
    import subprocess
    import sys
    probe = "import os; os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(1))"
    return subprocess.run([sys.executable, "-c", probe], capture_output=True).returncode == 0


def _policies(pid: int) -> dict[int, tuple[int, int]]:
    """{thread id: (rt_priority, policy)} of a process, from /proc/<pid>/task/<tid>/stat (fields 40 and 41)."""
    out = {}
    for task in Path(f"/proc/{pid}/task").iterdir():
        try:
            fields = (task / "stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue        # a thread that ended meanwhile
        out[int(task.name)] = (int(fields[37]), int(fields[38]))
    return out


def test_hot_path_realtime_priority_puts_every_thread_under_fifo_or_warns(graph, graph_env):
    """realtime_priority (as ros2_control's controller_manager): every thread of the process under SCHED_FIFO at
    that priority where the machine permits it; elsewhere one warning, and the node runs on."""
    import os
    proc = graph.start("hot_path", [_exe(), "--ros-args", *_params_all("no_drive"), "-p", "controller:=no_drive",
                                    "-p", "hot_path:realtime_priority:=10"], env=graph_env)
    assert proc.wait_for_line("hot path ready", timeout=60.0), f"hot_path did not start: {proc.lines[-10:]}"
    if _fifo_permitted():
        assert any("realtime_priority 10: every thread of the process runs under SCHED_FIFO" in line
                   for line in proc.lines), proc.lines[-10:]
        pol = _policies(proc.pid)
        assert len(pol) > 3 and all(p == (10, os.SCHED_FIFO) for p in pol.values()), pol
    else:
        assert any("realtime_priority 10: not permitted" in line for line in proc.lines), proc.lines[-10:]
        time.sleep(0.5)
        assert proc.alive()
    assert proc.signal_step(0), "hot_path exited before SIGINT"
    deadline = time.monotonic() + 10.0
    while proc.alive() and time.monotonic() < deadline:
        time.sleep(0.05)
    assert proc.finish() == 0, proc.lines[-10:]
