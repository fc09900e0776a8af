"""System test of the CAN bridge as on hardware: drive_emulator and can_bridge_node as separate processes talking
CANopen over the loopback TCP relay; the test process is a ROS peer (own Context) that sees the simulator's topics,
commands torque, injects a drive fault, resets, and latches the e-stop."""

from __future__ import annotations

import math
import threading
import time

import pytest
from exo_common.node_util import COMMAND_QOS, SENSOR_QOS
from exo_tools.core.procs import installed_executable

pytestmark = pytest.mark.system
RATE = 200.0


@pytest.fixture
def can_graph(graph, graph_env, domain_id):
    try:
        emu_exe = installed_executable("exo_hw_can", "drive_emulator")
        bridge_exe = installed_executable("exo_hw_can", "can_bridge_node")
    except FileNotFoundError as exc:
        pytest.skip(f"{exc}: run ros_ws/setup.sh")
    port = 30000 + 37 * domain_id % 20000
    emu = graph.start("drive_emulator", [emu_exe, "--ros-args", "-p", f"port:={port}", "-p", f"rate:={RATE}",
                                         "-p", "plant:=simple"], graph_env)
    assert emu.wait_for_line("relay listening", 20.0), "\n".join(emu.lines)
    bridge = graph.start("can_bridge", [bridge_exe, "--ros-args", "-p", "interface:=serial_fast",
                                        "-p", f"channel:=socket://127.0.0.1:{port}", "-p", f"rate:={RATE}",
                                        "-p", "hub_node_id:=10", "-p", "hub_every:=1",
                                        # can_sim.launch.yaml's supervision: the default max_missed_cycles
                                        # (2); stalls of the whole emulator process are tolerated longer
                                        "-p", "max_missed_cycles:=2", "-p", "max_stalled_cycles:=100",
                                        "-p", "heartbeat_timeout:=0.5",
                                        "-p", "command_timeout:=0.2",
                                        "-p", "quick_stop_delay:=5.0"], graph_env)
    assert bridge.wait_for_line("can_bridge up", 20.0), "\n".join(bridge.lines)
    return emu, bridge


class Probe:
    def __init__(self, side):
        from diagnostic_msgs.msg import DiagnosticArray
        from geometry_msgs.msg import WrenchStamped
        from sensor_msgs.msg import Imu, JointState
        from std_msgs.msg import Bool, String
        from std_srvs.srv import Trigger

        from exo_msgs.msg import DriveStatus, JointTorqueCommand, SafetyState

        self.lock = threading.Lock()
        self.js, self.imu, self.feet, self.status, self.safety, self.diag = [], [], [], [], [], []
        n = side.node("can_probe")
        n.create_subscription(JointState, "joint_states", lambda m: self._add(self.js, m), SENSOR_QOS)
        n.create_subscription(Imu, "imu", lambda m: self._add(self.imu, m), SENSOR_QOS)
        n.create_subscription(WrenchStamped, "foot_force/left", lambda m: self._add(self.feet, m), SENSOR_QOS)
        n.create_subscription(DriveStatus, "drive_status", lambda m: self._add(self.status, m), COMMAND_QOS)
        n.create_subscription(SafetyState, "safety_state", lambda m: self._add(self.safety, m), COMMAND_QOS)
        n.create_subscription(DiagnosticArray, "diagnostics", lambda m: self._add(self.diag, m), COMMAND_QOS)
        self.cmd = n.create_publisher(JointTorqueCommand, "joint_torque_cmd", COMMAND_QOS)
        self.estop = n.create_publisher(Bool, "estop", COMMAND_QOS)
        self.inject = n.create_publisher(String, "drive_emulator/inject", COMMAND_QOS)
        self.reset = n.create_client(Trigger, "safety/reset")
        self.Bool, self.String, self.Cmd, self.Trigger = Bool, String, JointTorqueCommand, Trigger

    def _add(self, buf, m):
        with self.lock:
            buf.append((time.monotonic(), m))

    def last(self, buf):
        with self.lock:
            return buf[-1][1] if buf else None

    def after(self, buf, t):
        with self.lock:
            return [m for tt, m in buf if tt >= t]

    def wait(self, pred, timeout):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if pred():
                return True
            time.sleep(0.02)
        return pred()

    def send_inject(self, text):
        assert self.wait(lambda: self.inject.get_subscription_count() > 0, 5.0), "emulator not subscribed"
        self.inject.publish(self.String(data=text))

    def command(self, torques):
        m = self.Cmd()
        m.name = ["left_hip", "left_knee", "right_hip", "right_knee"]
        m.torque = [float(t) for t in torques]
        m.source = "test"
        self.cmd.publish(m)

    def call_reset(self):
        assert self.reset.wait_for_service(timeout_sec=5.0)
        fut = self.reset.call_async(self.Trigger.Request())
        assert self.wait(fut.done, 5.0)
        return fut.result()


def _enabled(p):
    st = p.last(p.status)
    return st is not None and [d.cia402_state for d in st.drives[:4]] == [4, 4, 4, 4] and not any(
        d.fault for d in st.drives)


def test_bridge_process_is_a_drop_in_peer_of_the_simulator(can_graph, ros_side):
    emu, bridge = can_graph
    p = Probe(ros_side)
    assert p.wait(lambda: _enabled(p), 15.0), (p.last(p.status), "\n".join(bridge.lines[-20:]))
    # same topics, types, names and units as the simulator node
    assert p.wait(lambda: len(p.js) > 20 and len(p.imu) > 5 and len(p.feet) > 5, 5.0)
    js = p.last(p.js)
    assert list(js.name) == ["left_hip", "left_knee", "right_hip", "right_knee"]
    assert all(math.isfinite(x) for x in list(js.position) + list(js.velocity) + list(js.effort))
    assert abs(js.position[1] + 0.1) < 0.05                       # the emulated knee rests at -0.1 rad
    assert p.last(p.feet).wrench.force.y == pytest.approx(294.0, abs=0.5)
    st = p.last(p.status)
    assert 0.3 < st.bus_load < 0.8 and st.cycle_rate == RATE and st.bus_state == "active"
    # torque command -> the hips accelerate in flexion (positive)
    t0 = time.monotonic()
    while time.monotonic() - t0 < 0.6:
        p.command([20.0, 0.0, 20.0, 0.0])
        time.sleep(0.01)
    js = p.last(p.js)
    assert js.velocity[0] > 0.05 and js.velocity[2] > 0.05, js
    # drive fault with EMCY -> safe state, diagnostic naming the drive and the code, NaN for that joint
    t_fault = time.monotonic()
    p.send_inject("fault left_knee 0x2310")
    assert p.wait(lambda: (p.last(p.safety) is not None and p.last(p.safety).level == 2
                           and any("left_knee (node 2)" in r and "0x2310" in r for r in p.last(p.safety).reasons)),
                  5.0), p.last(p.safety)
    assert p.wait(lambda: any(s.level in (2, b"\x02") and "left_knee" in s.name and "0x2310" in s.message
                              for d in p.after(p.diag, t_fault) for s in d.status), 5.0)
    assert all("left_knee (node 2)" in r for r in p.last(p.safety).reasons), p.last(p.safety).reasons  # no other
    t_seen = time.monotonic()
    time.sleep(0.3)
    late = p.after(p.js, t_seen)
    assert late and all(math.isnan(m.position[1]) and math.isnan(m.effort[1]) for m in late)
    assert all(math.isfinite(m.position[0]) for m in late)         # healthy drives keep reporting
    st = p.last(p.status)
    assert st.drives[1].fault and st.drives[1].error_code == 0x2310 and st.drives[1].cia402_state == 7
    # fault reset is explicit: cleared cause + safety/reset -> enabled again
    p.send_inject("clear left_knee")
    time.sleep(0.2)
    res = p.call_reset()
    assert res.success, res.message
    assert p.wait(lambda: _enabled(p), 5.0), p.last(p.status)
    # e-stop: latched, release is not a reset
    assert p.wait(lambda: p.estop.get_subscription_count() > 0, 5.0)
    p.estop.publish(p.Bool(data=True))
    assert p.wait(lambda: p.last(p.safety).level == 3 and p.last(p.safety).estop_latched, 3.0)
    p.estop.publish(p.Bool(data=False))
    time.sleep(0.3)
    assert p.last(p.safety).level == 3
    assert p.call_reset().success
    assert p.wait(lambda: p.last(p.safety).level != 3, 3.0)
