"""System tests of the installed sim_node (own ROS_DOMAIN_ID each): topics and types as the CAN bridge, rate and
equal stamps, subset commands, bad commands rejected with a diagnostic, the per-joint watchdog, the e-stop latch
and its reset, simulated time with /clock, lockstep, and the clean exit after ``duration``."""

import math
import re
import threading
import time
from pathlib import Path

import numpy as np
import pytest

pytestmark = pytest.mark.system

ROOT = Path(__file__).resolve().parent.parent
PARAMS = ROOT / "config" / "params" / "sim.yaml"
EXPECTED_TYPES = {
    "/joint_states": "sensor_msgs/msg/JointState",
    "/imu": "sensor_msgs/msg/Imu",
    "/foot_force/left": "geometry_msgs/msg/WrenchStamped",
    "/foot_force/right": "geometry_msgs/msg/WrenchStamped",
    "/drive_status": "exo_msgs/msg/DriveStatus",
    "/safety_state": "exo_msgs/msg/SafetyState",
    "/diagnostics": "diagnostic_msgs/msg/DiagnosticArray",
    "/sim/ground_truth": "exo_msgs/msg/SimGroundTruth",
}


def _exe():
    from exo_tools.core.procs import installed_executable
    try:
        return installed_executable("exo_sim", "sim_node")
    except FileNotFoundError as exc:
        pytest.skip(f"{exc}: run ros_ws/setup.sh")


def _start(graph, graph_env, *params):
    args = [_exe(), "--ros-args", "--params-file", PARAMS]
    for p in params:
        args += ["-p", p]
    proc = graph.start("sim_node", args, env=graph_env)
    assert proc.wait_for_line("sim_node ready", timeout=60.0), f"sim_node did not start: {proc.lines[-15:]}"
    return proc


class Side:
    """Test-side rclpy node in its own context, spun in a thread; every callback appends under a lock."""

    def __init__(self, domain_id):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node
        from rclpy.signals import SignalHandlerOptions

        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx, domain_id=domain_id, signal_handler_options=SignalHandlerOptions.NO)
        self.node = Node("sim_node_test", context=self.ctx)
        self.ex = SingleThreadedExecutor(context=self.ctx)
        self.ex.add_node(self.node)
        self.lock = threading.Lock()
        self.got: dict[str, list] = {}
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self):
        while not self._stop.is_set():
            try:
                self.ex.spin_once(timeout_sec=0.02)
            except Exception:  # context shut down at teardown
                break

    def listen(self, msg_type, topic, qos, callback=None):
        buf = self.got.setdefault(topic, [])

        def cb(msg):
            with self.lock:
                buf.append(msg)
            if callback is not None:
                callback(msg)

        self.node.create_subscription(msg_type, topic, cb, qos)
        return buf

    def snapshot(self, topic):
        with self.lock:
            return list(self.got.get(topic, []))

    def clear(self, topic):
        with self.lock:
            self.got.get(topic, []).clear()

    def close(self):
        self._stop.set()
        self._thread.join(timeout=3.0)
        self.ex.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
        self.ctx.try_shutdown()


@pytest.fixture
def side(domain_id):
    s = Side(domain_id)
    try:
        yield s
    finally:
        s.close()


def _ns(stamp):
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def _cmd(names, torques, stamp=None):
    from exo_msgs.msg import JointTorqueCommand

    m = JointTorqueCommand(name=list(names), torque=[float(x) for x in torques], source="test")
    if stamp is not None:
        m.header.stamp = stamp
    return m


def _wait(pred, timeout, step=0.02):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if pred():
            return True
        time.sleep(step)
    return pred()


def _summary(proc):
    lines = [ln for ln in proc.lines if "sim_node summary:" in ln]
    assert lines, f"no summary line: {proc.lines[-10:]}"
    return {k: v for k, v in re.findall(r"(\w+)=(\S+)", lines[-1].split("summary:", 1)[1])}


def test_wall_clock_topics_commands_watchdog_and_estop(graph, graph_env, domain_id, side):
    from diagnostic_msgs.msg import DiagnosticArray
    from exo_common.node_util import COMMAND_QOS, SENSOR_QOS
    from geometry_msgs.msg import WrenchStamped
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import Imu, JointState
    from std_msgs.msg import Bool
    from std_srvs.srv import Trigger

    from exo_msgs.msg import DriveStatus, JointTorqueCommand, SafetyState, SimGroundTruth

    proc = _start(graph, graph_env, "gait:=stand", "command_timeout:=0.15", "diagnostics_rate:=5.0")
    n = side.node
    side.listen(SimGroundTruth, "sim/ground_truth", QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))
    for topic, t in (("joint_states", JointState), ("imu", Imu), ("foot_force/left", WrenchStamped),
                     ("foot_force/right", WrenchStamped)):
        side.listen(t, topic, SENSOR_QOS)
    for topic, t in (("drive_status", DriveStatus), ("safety_state", SafetyState), ("diagnostics", DiagnosticArray)):
        side.listen(t, topic, COMMAND_QOS)
    pub = n.create_publisher(JointTorqueCommand, "joint_torque_cmd", COMMAND_QOS)
    estop = n.create_publisher(Bool, "estop", COMMAND_QOS)
    reset = n.create_client(Trigger, "safety/reset")

    assert _wait(lambda: len(side.snapshot("sim/ground_truth")) > 300 and all(
        side.snapshot(t) for t in ("joint_states", "imu", "foot_force/left", "foot_force/right", "drive_status",
                                   "safety_state", "diagnostics")), 30.0), \
        {k: len(v) for k, v in side.got.items()}

    # --- topics and types exactly as the CAN bridge's ---------------------------------------------------------
    types = dict((name, ts[0]) for name, ts in n.get_topic_names_and_types())
    for topic, t in EXPECTED_TYPES.items():
        assert types.get(topic) == t, (topic, types.get(topic))
    js = side.snapshot("joint_states")[-1]
    assert list(js.name) == ["left_hip", "left_knee", "right_hip", "right_knee"]
    assert len(js.position) == len(js.velocity) == len(js.effort) == 4
    imu = side.snapshot("imu")[-1]
    assert imu.header.frame_id == "backpack"
    pitch = 2.0 * math.atan2(imu.orientation.z, imu.orientation.w)
    assert abs(pitch) < 0.2 and imu.orientation.x == 0.0 and imu.orientation.y == 0.0
    feet = side.snapshot("foot_force/left")[-1], side.snapshot("foot_force/right")[-1]
    assert 100.0 < feet[0].wrench.force.y + feet[1].wrench.force.y < 1500.0   # standing: weight on the feet (up +)
    ds = side.snapshot("drive_status")[-1]
    assert [d.joint for d in ds.drives] == list(js.name) and all(d.cia402_state == 4 for d in ds.drives)

    # --- rate and equal stamps ---------------------------------------------------------------------------------
    tr = side.snapshot("sim/ground_truth")
    stamps = np.array([_ns(m.header.stamp) for m in tr])
    period = (stamps[-1] - stamps[0]) * 1e-9 / (len(stamps) - 1)
    # wall-clock mode on a shared 2-core machine: the timer is late at times (catch-up ticks follow)
    assert 0.0025 < period < 0.006, period
    truth_stamps = set(stamps.tolist())
    for topic in ("joint_states", "imu", "foot_force/left", "foot_force/right"):
        got = [_ns(m.header.stamp) for m in side.snapshot(topic)]
        inside = [s for s in got if stamps[0] <= s <= stamps[-1]]
        assert inside and all(s in truth_stamps for s in inside), topic

    # --- subset command: left hip only; the others stay at zero -------------------------------------------------
    def keep_sending(names, torques, seconds, extra=()):
        """The good command every 10 ms; bad ones in between (the command QoS is depth 1: one at a time)."""
        end = time.monotonic() + seconds
        i = 0
        while time.monotonic() < end:
            pub.publish(_cmd(names, torques))
            time.sleep(0.005)
            if extra:
                pub.publish(extra[i % len(extra)])
                i += 1
            time.sleep(0.005)

    # the simulator may match our command publisher a little later than we matched its topics (discovery on a
    # loaded machine): send until the command shows in the ground truth, then hold it for 0.6 s
    assert _wait(lambda: pub.get_subscription_count() >= 1, 10.0), "sim_node did not subscribe joint_torque_cmd"
    end = time.monotonic() + 10.0
    while time.monotonic() < end and not np.allclose(side.snapshot("sim/ground_truth")[-1].motor_torque,
                                                       [5.0, 0.0, 0.0, 0.0]):
        keep_sending(["left_hip"], [5.0], 0.1)
    keep_sending(["left_hip"], [5.0], 0.6)
    last = side.snapshot("sim/ground_truth")[-1]
    assert np.allclose(last.motor_torque, [5.0, 0.0, 0.0, 0.0]), last.motor_torque

    # --- bad commands: rejected as a whole, with a diagnostic; the previous good value stays -----------------------
    side.clear("sim/ground_truth")
    side.clear("diagnostics")
    bad = [_cmd(["left_hip", "right_knee"], [20.0, float("nan")]), _cmd(["left_hip", "left_ankle"], [20.0, 1.0]),
           _cmd(["left_hip", "right_hip"], [20.0]), _cmd(["left_hip"], [float("inf")])]
    keep_sending(["left_hip"], [5.0], 1.0, extra=bad)
    applied = np.array([m.motor_torque for m in side.snapshot("sim/ground_truth")])
    assert applied.size and np.all(np.isfinite(applied))
    assert np.all(applied[:, 0] < 6.0) and np.allclose(applied[-50:, 0], 5.0), "a bad command was applied"
    assert np.allclose(applied[:, 1:], 0.0)
    diag_text = " | ".join(s.message for a in side.snapshot("diagnostics") for s in a.status)
    assert "non-finite" in diag_text and "unknown joint 'left_ankle'" in diag_text and "2 names but 1" in diag_text

    # --- watchdog: no more commands -> zero torque within the timeout (+ the one-tick delay) ---------------------
    side.clear("sim/ground_truth")
    t_stop = time.monotonic()
    assert _wait(lambda: any(np.allclose(m.motor_torque, 0.0) for m in side.snapshot("sim/ground_truth")[-5:]), 3.0)
    assert time.monotonic() - t_stop < 1.5
    time.sleep(0.2)
    st = side.snapshot("safety_state")[-1]
    assert st.level == SafetyState.SAFE_STATE and any("stale command left_hip" in r for r in st.reasons), st
    assert proc.alive()

    # --- e-stop: latched (zero torque under good commands), released input alone does not clear it -------------
    estop.publish(Bool(data=True))
    keep_sending(["left_hip"], [5.0], 0.3)
    estop.publish(Bool(data=False))
    side.clear("sim/ground_truth")
    keep_sending(["left_hip"], [5.0], 0.5)
    tr = side.snapshot("sim/ground_truth")
    assert tr and all(np.allclose(m.motor_torque, 0.0) for m in tr)
    assert side.snapshot("safety_state")[-1].estop_latched
    assert reset.wait_for_service(timeout_sec=10.0)
    fut = reset.call_async(Trigger.Request())
    assert _wait(fut.done, 10.0) and fut.result().success, fut.result()
    keep_sending(["left_hip"], [5.0], 0.6)
    assert np.allclose(side.snapshot("sim/ground_truth")[-1].motor_torque, [5.0, 0.0, 0.0, 0.0])
    assert not side.snapshot("safety_state")[-1].estop_latched

    graph.stop_all()
    assert proc.poll() == 0, proc.lines[-10:]
    s = _summary(proc)
    assert int(s["ticks"]) > 500


def test_lockstep_simulated_time_clock_and_duration_exit(graph, graph_env, domain_id, side):
    """Lockstep: a controller answering every sample (stamped with it) makes every tick wait for it, so no tick
    is missed; /clock follows the samples; after `duration` the node exits 0 by itself."""
    from exo_common.node_util import COMMAND_QOS, SENSOR_QOS
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState

    from exo_msgs.msg import JointTorqueCommand, SimGroundTruth

    pub = side.node.create_publisher(JointTorqueCommand, "joint_torque_cmd", COMMAND_QOS)

    def answer(msg):
        pub.publish(_cmd(["left_knee", "right_knee"], [0.0, 0.0], msg.header.stamp))

    truth = side.listen(SimGroundTruth, "sim/ground_truth",
                        QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))
    side.listen(JointState, "joint_states", SENSOR_QOS, callback=answer)
    side.listen(Clock, "/clock", 10)
    duration = 1.5
    proc = _start(graph, graph_env, "sim_time_mode:=true", "lockstep:=true", f"duration:={duration}",
                  "lockstep_timeout:=0.5", "gait:=stand")
    assert _wait(lambda: proc.poll() is not None, 90.0), "sim_node did not exit after its duration"
    assert proc.finish() == 0, proc.lines[-10:]
    s = _summary(proc)
    ticks = int(s["ticks"])
    assert ticks == round(duration / 0.003)
    assert int(s["counted_ticks"]) >= ticks - 2
    # a lost best-effort sample costs one timeout: allow a few on a loaded machine, not a systematic miss
    assert int(s["missed_ticks"]) <= max(3, ticks // 50), s
    assert float(s["latency_median_ms"]) > 0.0
    _wait(lambda: len(side.snapshot("sim/ground_truth")) >= ticks, 5.0)
    tr = side.snapshot("sim/ground_truth")
    stamps = [_ns(m.header.stamp) for m in tr]
    assert stamps == sorted(stamps) and stamps[-1] == ticks * 3_000_000   # simulated time, 3 ms per tick
    assert len(tr) >= ticks - 1                                           # reliable: nothing lost
    clock = side.snapshot("/clock")
    assert clock and max(_ns(c.clock) for c in clock) == stamps[-1]
    assert truth is side.got["sim/ground_truth"]


def test_bad_parameter_is_one_clear_error(graph, graph_env):
    proc = graph.start("sim_node", [_exe(), "--ros-args", "--params-file", PARAMS, "-p", "human_mode:=robot"],
                       env=graph_env)
    assert _wait(lambda: proc.poll() is not None, 60.0)
    assert proc.finish() == 2
    assert any("human_mode" in ln and "[error]" in ln for ln in proc.lines), proc.lines[-5:]


def test_free_running_simulator_refuses_realtime_priority(graph, graph_env):
    proc = graph.start("sim_node", [_exe(), "--ros-args", "--params-file", PARAMS, "-p", "sim_time_mode:=true",
                                    "-p", "realtime_priority:=10"], env=graph_env)
    assert _wait(lambda: proc.poll() is not None, 60.0)
    assert proc.finish() == 2
    assert any("realtime_priority" in ln and "[error]" in ln and "free-running" in ln for ln in proc.lines), \
        proc.lines[-5:]


def test_wall_clock_answer_drives_the_next_step_and_counts_deadlines(graph, graph_env, domain_id, side):
    """Wall-clock mode steps the plant as soon as the answer to a sample arrives and publishes the new sample at the
    next tick: the torque applied in the step after sample k is the answer to sample k whenever it came in time,
    else an older answer, never a newer one; the summary's missed deadlines are the missed ticks plus the late
    answers."""
    from exo_common.node_util import COMMAND_QOS, SENSOR_QOS
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState

    from exo_msgs.msg import JointTorqueCommand, SimGroundTruth

    pub = side.node.create_publisher(JointTorqueCommand, "joint_torque_cmd", COMMAND_QOS)
    sent: dict[int, float] = {}

    def torque_for(ns: int) -> float:
        return round(((ns // 1000) % 997) / 997.0 * 2.0, 6)    # 0..2 Nm, a different value per sample

    def answer(msg):
        ns = _ns(msg.header.stamp)
        sent[ns] = torque_for(ns)
        pub.publish(_cmd(["left_hip"], [sent[ns]], msg.header.stamp))

    side.listen(SimGroundTruth, "sim/ground_truth", QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
    side.listen(JointState, "joint_states", SENSOR_QOS, callback=answer)
    proc = _start(graph, graph_env, "gait:=stand", "one_cycle_delay:=false", "command_timeout:=0.5",
                  "diagnostics_rate:=5.0")
    assert _wait(lambda: len(side.snapshot("sim/ground_truth")) > 700, 60.0), len(side.snapshot("sim/ground_truth"))
    graph.stop_all()
    assert proc.poll() == 0, proc.lines[-10:]
    truths = side.snapshot("sim/ground_truth")
    stamps = [_ns(m.header.stamp) for m in truths]
    assert stamps == sorted(stamps)
    answered_in_time = older = 0
    for prev, m in zip(stamps[200:], truths[201:]):      # after start-up
        applied = round(float(m.motor_torque[0]), 6)
        if prev in sent and applied == sent[prev]:
            answered_in_time += 1
            continue
        # not the answer to the sample it follows: an answer to an earlier sample (or none yet), never a later one
        earlier = [v for k, v in sent.items() if k < prev]
        assert applied in earlier or applied == 0.0, (prev, applied, sent.get(prev))
        older += 1
    assert answered_in_time >= 0.5 * (answered_in_time + older), (answered_in_time, older)
    s = _summary(proc)
    assert int(s["deadline_missed"]) == int(s["missed_ticks"]) + int(s["late_answers"]), s
    assert int(s["counted_ticks"]) > 500
