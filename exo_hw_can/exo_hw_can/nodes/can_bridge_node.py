"""can_bridge_node: the CANopen bridge as a drop-in peer of the simulator node (same topics, types, units).

Publishes joint_states, imu, foot_force/left|right (when the sensor hub is on CAN), drive_status, safety_state,
diagnostics; subscribes joint_torque_cmd and estop; serves safety/reset. All CANopen work is in
exo_hw_can.core.bridge.CanBridge; this node converts messages, declares parameters and times the SYNC loop.
"""

from __future__ import annotations

import math
import sys

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from exo_common.joints import JOINT_NAMES
from exo_common.limits import JointLimits
from exo_common.node_util import COMMAND_QOS, SENSOR_QOS, ParameterError, declare, run_node
from exo_common.sensor_io import pitch_quaternion
from geometry_msgs.msg import WrenchStamped
from rclpy.node import Node
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Bool
from std_srvs.srv import Trigger

from exo_hw_can.core.bridge import HUB_SCALES, BridgeConfig, CanBridge, DriveConfig, StartupError
from exo_hw_can.core.budget import BusLoadError
from exo_hw_can.core.pdo import PdoConfigError
from exo_hw_can.core.relay import make_bus
from exo_hw_can.core.safety import LastHopSafety, SafetyConfig
from exo_hw_can.core.units import JointUnits
from exo_msgs.msg import DriveState, DriveStatus, JointTorqueCommand, SafetyState

INTERFACES = ("socketcan", "virtual", "serial", "serial_fast", "pcan", "kvaser", "slcan", "ixxat", "vector")


def _eds_default(name: str) -> str:
    try:
        from ament_index_python.packages import get_package_share_directory  # noqa: PLC0415

        return f"{get_package_share_directory('exo_config')}/eds/{name}"
    except Exception:  # exo_config not installed: the parameter must be given
        return ""


def _per_joint(node: Node, name: str, default: list, description: str, n: int, lo=None, hi=None) -> list:
    v = list(declare(node, name, default, description))
    if len(v) != n:
        raise ParameterError(f"parameter '{name}' needs {n} values (one per drive), got {len(v)}")
    for x in v:
        if (lo is not None and x < lo) or (hi is not None and x > hi) or not math.isfinite(float(x)):
            raise ParameterError(f"parameter '{name}' = {v}: values must be within [{lo}, {hi}]")
    return v


class CanBridgeNode(Node):
    def __init__(self) -> None:
        super().__init__("can_bridge")
        d = lambda *a, **k: declare(self, *a, **k)  # noqa: E731
        interface = d("interface", "socketcan", "python-can interface: socketcan on the exoskeleton, virtual "
                      "(one process), serial/serial_fast (socket://127.0.0.1:PORT to the emulator's relay)",
                      read_only=True, choices=INTERFACES)
        channel = d("channel", "can0", "bus channel: can0, a virtual channel name, or socket://127.0.0.1:PORT",
                    read_only=True)
        bitrate = d("bitrate", 1_000_000, "CAN bitrate [bit/s] (for the budget; socketcan: set with ip link)",
                    lo=10_000, hi=1_000_000, read_only=True)
        rate = d("rate", 500.0, "SYNC / control rate [Hz]", lo=1.0, hi=2000.0, read_only=True)
        drive_eds = d("drive_eds", "", "EDS/DCF of the drives ('' = exo_config/eds/exo_drive.eds)", read_only=True)
        joints = list(d("joints", list(JOINT_NAMES), "joint driven by each drive, in drive order", read_only=True))
        n = len(joints)
        node_ids = _per_joint(self, "node_ids", [1, 2, 3, 4], "CANopen node id per drive (CORC: joint index + 1)",
                              n, 1, 127)
        cpr = _per_joint(self, "counts_per_rev", [8192.0] * n, "motor encoder counts per motor revolution", n, 1.0)
        gear = _per_joint(self, "gear_ratio", [122.5] * n, "reduction motor:link (WECC §1.1: 122.5)", n, 1.0)
        vel_unit = _per_joint(self, "velocity_unit", [0.1] * n, "counts/s per unit of 0x606C (Copley: 0.1)", n,
                              1e-6)
        rated = _per_joint(self, "rated_torque", [0.289] * n, "motor rated torque 0x6076 [Nm] (read back from the "
                           "drive at start-up)", n, 1e-6)
        gauge = _per_joint(self, "gauge_scale", [0.01] * n, "strain gauge 0x2100: link Nm per unit", n, 1e-9)
        direction = _per_joint(self, "direction", [1] * n, "+1/-1 joint sign vs drive sign", n, -1, 1)
        offset = _per_joint(self, "offset", [0.0] * n, "[rad] link angle at drive position 0", n, -math.pi, math.pi)
        tpdo1 = list(d("tpdo1", ["position", "statusword", "torque"], "drive TPDO1 objects", read_only=True))
        tpdo2 = list(d("tpdo2", ["velocity", "link_torque"], "drive TPDO2 objects ([] = unused)", read_only=True))
        rpdo = list(d("rpdo1", ["target_torque", "controlword"], "drive RPDO1 objects", read_only=True))
        hub_id = d("hub_node_id", 0, "sensor hub (IMU, foot forces) node id; 0 = not on CAN", lo=0, hi=127,
                   read_only=True)
        hub_eds = d("hub_eds", "", "EDS of the sensor hub ('' = exo_config/eds/exo_sensor_hub.eds)", read_only=True)
        hub1 = list(d("hub_tpdo1", ["pitch", "pitch_rate"], "sensor hub TPDO1 objects", read_only=True))
        hub2 = list(d("hub_tpdo2", ["left_fx", "left_fy", "right_fx", "right_fy"], "sensor hub TPDO2 objects",
                      read_only=True))
        hub_every = d("hub_every", 2, "sensor hub TPDOs every n-th SYNC", lo=1, hi=240, read_only=True)
        scales = {k: d(f"hub_scale_{k}", v, f"SI units per raw unit of the hub's {k}", lo=1e-9, hi=1e3,
                       read_only=True) for k, v in HUB_SCALES.items()}
        hb = d("heartbeat_period", 0.05, "[s] producer heartbeat time written to 0x1017", lo=0.001, hi=10.0,
               read_only=True)
        hb_to = d("heartbeat_timeout", 0.15, "[s] heartbeat consumer time", lo=0.002, hi=30.0, read_only=True)
        missed = d("max_missed_cycles", 2, "SYNCs in a row a node may leave unanswered (while other nodes answer "
                   "them) before it counts as lost", lo=1, hi=100, read_only=True)
        stalled = d("max_stalled_cycles", 10, "SYNCs in a row no node answers (bus or receive path stalled) before "
                    "all drives count as lost", lo=1, hi=1000, read_only=True)
        wait = d("response_wait", 0.5, "[periods] longest wait of a tick for late answers", lo=0.0, hi=0.9,
                 read_only=True)
        ceiling = d("bus_load_ceiling", 0.8, "refuse a configuration above this bus load", lo=0.05, hi=1.0,
                    read_only=True)
        tau_max = _per_joint(self, "torque_limit", [80.0] * n, "[Nm] link torque limit per joint", n, 0.0, 200.0)
        p_max = _per_joint(self, "power_limit", [100.0] * n, "[W] power limit per joint", n, 0.0, 1e4)
        qd_max = _per_joint(self, "velocity_limit", [3.0] * n, "[rad/s] velocity limit per joint", n, 0.0, 10.0)
        damping = d("velocity_damping", 5.0, "[Nm s/rad] damping beyond the velocity limit", lo=0.0, hi=100.0)
        timeout = d("command_timeout", 0.05, "[s] stale command -> zero torque", lo=0.001, hi=5.0)
        qs_delay = d("quick_stop_delay", 0.2, "[s] still stale after this -> quick stop (latched)", lo=0.0, hi=10.0)
        status_rate = d("status_rate", 50.0, "[Hz] drive_status and safety_state", lo=0.1, hi=500.0)
        diag_rate = d("diagnostics_rate", 2.0, "[Hz] diagnostics", lo=0.1, hi=50.0)
        self.frame_id = d("frame_id", "", "header frame_id of joint_states")
        self.imu_frame = d("imu_frame_id", "backpack", "header frame_id of imu")
        if len(set(joints) - set(JOINT_NAMES)) or len(set(joints)) != len(joints):
            raise ParameterError(f"parameter 'joints' = {joints}: distinct names of {JOINT_NAMES}")
        units = [JointUnits(cpr[i], gear[i], vel_unit[i], rated[i], gauge[i], int(direction[i]), offset[i])
                 for i in range(n)]
        limits_full = [JOINT_NAMES.index(j) for j in joints]
        tl, pl, vl = np.full(4, 80.0), np.full(4, 100.0), np.full(4, 3.0)
        for k, i in enumerate(limits_full):
            tl[i], pl[i], vl[i] = tau_max[k], p_max[k], qd_max[k]
        tpdos = tuple(t for t in (tuple(tpdo1), tuple(tpdo2)) if t)
        try:
            cfg = BridgeConfig(
                drives=tuple(DriveConfig(joints[i], int(node_ids[i]), units[i]) for i in range(n)),
                drive_eds=drive_eds or _eds_default("exo_drive.eds"), rate=rate, bitrate=float(bitrate),
                tpdos=tpdos, rpdo=tuple(rpdo), hub_node_id=int(hub_id),
                hub_eds=hub_eds or _eds_default("exo_sensor_hub.eds"),
                hub_tpdos=tuple(t for t in (tuple(hub1), tuple(hub2)) if t), hub_every=int(hub_every),
                hub_scales=scales, heartbeat_period=hb, heartbeat_timeout=hb_to, max_missed_cycles=int(missed),
                max_stalled_cycles=int(stalled),
                response_wait=wait, bus_load_ceiling=ceiling)
            safety = LastHopSafety(SafetyConfig(JointLimits(tl, pl, vl, damping), timeout, qs_delay))
        except ValueError as exc:
            raise ParameterError(str(exc)) from exc
        self.pub_js = self.create_publisher(JointState, "joint_states", SENSOR_QOS)
        self.pub_imu = self.create_publisher(Imu, "imu", SENSOR_QOS) if hub_id else None
        self.pub_feet = ((self.create_publisher(WrenchStamped, "foot_force/left", SENSOR_QOS),
                          self.create_publisher(WrenchStamped, "foot_force/right", SENSOR_QOS)) if hub_id else None)
        self.pub_status = self.create_publisher(DriveStatus, "drive_status", COMMAND_QOS)
        self.pub_safety = self.create_publisher(SafetyState, "safety_state", COMMAND_QOS)
        self.pub_diag = self.create_publisher(DiagnosticArray, "diagnostics", COMMAND_QOS)
        self.bus = None
        self.bridge = None
        try:
            self.bus = make_bus(interface, channel, int(bitrate))
        except Exception as exc:  # python-can raises several types; all mean "no bus"
            raise ParameterError(f"cannot open CAN bus interface={interface} channel={channel}: {exc}") from exc
        try:
            self.bridge = CanBridge(self.bus, cfg, safety, on_sample=self._on_sample, on_imu=self._on_imu,
                                    on_feet=self._on_feet, on_fault=self._on_fault, log=self._log)
            self.bridge.start()
        except (BusLoadError, StartupError, PdoConfigError, FileNotFoundError, OSError) as exc:
            raise ParameterError(f"CAN bridge start-up refused: {exc}") from exc
        self.create_subscription(JointTorqueCommand, "joint_torque_cmd", self._on_cmd, COMMAND_QOS)
        self.create_subscription(Bool, "estop", self._on_estop, COMMAND_QOS)
        self.create_service(Trigger, "safety/reset", self._on_reset)
        self.create_timer(1.0 / rate, self.bridge.tick)
        self.create_timer(1.0 / status_rate, self._publish_status)
        self.create_timer(1.0 / diag_rate, self._publish_diagnostics)
        self._last_problem = ""
        self.get_logger().info(f"can_bridge up: {n} drives on {interface}:{channel} at {rate:.0f} Hz, "
                               f"bus load {100 * self.bridge.budget.load:.1f} %")

    # --- CAN -> ROS (receive thread) -------------------------------------------------------------------------
    def _log(self, text: str) -> None:
        for line in text.splitlines():
            self.get_logger().info(line)

    def _on_fault(self, reason: str) -> None:
        self.get_logger().error(f"safe state: {reason}")

    def _safe_publish(self, pub, msg) -> None:
        """Publish from the CAN receive thread; after the context is shut down (Ctrl-C) drop the message."""
        if not self.context.ok():
            return
        try:
            pub.publish(msg)
        except Exception:  # rclpy raises RCLError variants when the context goes away under us
            if self.context.ok():
                raise

    def _on_sample(self, s) -> None:
        msg = JointState()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.header.frame_id = self.frame_id
        msg.name = list(JOINT_NAMES)
        msg.position = s.q.tolist()
        msg.velocity = s.qd.tolist()
        msg.effort = s.tau.tolist()
        self._safe_publish(self.pub_js, msg)

    def _on_imu(self, r) -> None:
        msg = Imu()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.header.frame_id = self.imu_frame
        msg.orientation.z, msg.orientation.w = pitch_quaternion(r.pitch)   # rotation about z by the pitch
        msg.angular_velocity.z = r.pitch_rate
        msg.orientation_covariance[0] = -1.0 if not math.isfinite(r.pitch) else 0.0
        self._safe_publish(self.pub_imu, msg)

    def _on_feet(self, r) -> None:
        stamp = self.get_clock().now().to_msg()
        for pub, f, frame in ((self.pub_feet[0], r.left, "left_foot"), (self.pub_feet[1], r.right, "right_foot")):
            msg = WrenchStamped()
            msg.header.stamp = stamp
            msg.header.frame_id = frame
            msg.wrench.force.x = float(f[0])
            msg.wrench.force.y = float(f[1])
            self._safe_publish(pub, msg)

    # --- ROS -> CAN --------------------------------------------------------------------------------------------
    def _on_cmd(self, msg: JointTorqueCommand) -> None:
        problems = self.bridge.command(list(msg.name), list(msg.torque))
        text = "; ".join(problems)
        if text and text != self._last_problem:
            self.get_logger().warning(f"joint_torque_cmd from '{msg.source}': {text}")
        self._last_problem = text

    def _on_estop(self, msg: Bool) -> None:
        self.bridge.estop(bool(msg.data))

    def _on_reset(self, request, response):
        response.success, response.message = self.bridge.reset()
        self.get_logger().info(f"safety/reset: {response.message}")
        return response

    # --- status ---------------------------------------------------------------------------------------------------
    def _publish_status(self) -> None:
        st = self.bridge.status()
        stamp = self.get_clock().now().to_msg()
        msg = DriveStatus()
        msg.header.stamp = stamp
        for r in st.drives + ((st.hub,) if st.hub else ()):
            ds = DriveState()
            ds.joint, ds.node_id, ds.statusword = r.joint, r.node_id, r.statusword
            ds.cia402_state = int(r.state)
            ds.nmt_state, ds.error_code, ds.fault = r.nmt_state, r.error_code, r.fault
            ds.age = float(r.age) if math.isfinite(r.age) else -1.0
            msg.drives.append(ds)
        msg.bus_load, msg.cycle_rate = st.bus_load, st.cycle_rate
        msg.bus_errors, msg.bus_state = min(st.bus_errors, 2**32 - 1), st.bus_state
        self.pub_status.publish(msg)
        s = SafetyState()
        s.header.stamp = stamp
        s.level = int(st.decision.level)
        s.estop_latched = st.decision.estop_latched
        s.reasons = list(st.decision.reasons)
        self.pub_safety.publish(s)

    def _publish_diagnostics(self) -> None:
        st = self.bridge.status()
        arr = DiagnosticArray()
        arr.header.stamp = self.get_clock().now().to_msg()
        for r in st.drives + ((st.hub,) if st.hub else ()):
            ds = DiagnosticStatus()
            ds.name = f"can_bridge: {r.joint} (node {r.node_id})"
            ds.hardware_id = f"canopen-node-{r.node_id}"
            if r.fault:
                ds.level = DiagnosticStatus.ERROR
                mine = [x for x in st.decision.reasons if f"(node {r.node_id})" in x]
                ds.message = mine[0] if mine else f"fault, error code 0x{r.error_code:04X}"
            else:
                ds.level = DiagnosticStatus.OK if r.state.name == "OPERATION_ENABLED" or r.joint == "sensor_hub" \
                    else DiagnosticStatus.WARN
                ds.message = r.state.name if r.joint != "sensor_hub" else "ok"
            ds.values = [KeyValue(key="statusword", value=f"0x{r.statusword:04X}"),
                         KeyValue(key="error_code", value=f"0x{r.error_code:04X}"),
                         KeyValue(key="nmt_state", value=str(r.nmt_state)),
                         KeyValue(key="age", value=f"{r.age:.4f}")]
            arr.status.append(ds)
        bus = DiagnosticStatus()
        bus.name = "can_bridge: bus"
        bus.hardware_id = "can"
        bus.level = DiagnosticStatus.OK if st.bus_state == "active" else (
            DiagnosticStatus.WARN if st.bus_state == "warning" else DiagnosticStatus.ERROR)
        bus.message = f"{st.bus_state}, load {100 * st.bus_load:.1f} %, {st.bus_errors} errors"
        bus.values = [KeyValue(key="cycles", value=str(st.cycles)),
                      KeyValue(key="cycle_rate", value=f"{st.cycle_rate:.1f}"),
                      KeyValue(key="unanswered_syncs", value=str(st.unanswered_syncs)),
                      KeyValue(key="stalled_syncs", value=str(st.stalled_syncs)),
                      KeyValue(key="longest_stall", value=str(st.longest_stall)),
                      KeyValue(key="max_heartbeat_gap", value=f"{st.max_heartbeat_gap:.4f}")]
        arr.status.append(bus)
        safety = DiagnosticStatus()
        safety.name = "can_bridge: safety"
        safety.hardware_id = "can"
        lvl = int(st.decision.level)
        safety.level = DiagnosticStatus.OK if lvl == 0 else DiagnosticStatus.WARN if lvl == 1 else \
            DiagnosticStatus.ERROR
        safety.message = "; ".join(st.decision.reasons) or "ok"
        arr.status.append(safety)
        self.pub_diag.publish(arr)

    def close(self) -> None:
        """Bring the drives down (zero torque, quick stop, disable, pre-operational) and release the bus."""
        if self.bridge is not None:
            st = self.bridge.status()
            self.get_logger().info(
                f"can_bridge summary: {st.cycles} SYNCs, {st.unanswered_syncs} not answered by every drive within "
                f"their cycle ({100 * st.unanswered_syncs / max(st.cycles, 1):.2f} %), {st.stalled_syncs} by no "
                f"drive (longest run {st.longest_stall}), longest heartbeat gap {1e3 * st.max_heartbeat_gap:.0f} "
                f"ms; latched: {'; '.join(st.decision.reasons) or 'nothing'}")
            self.bridge.stop()
        if self.bus is not None:
            self.bus.shutdown()


def main(args=None) -> int:
    sys.setswitchinterval(0.0005)   # the receive thread must not wait 5 ms for the GIL
    return run_node(CanBridgeNode, args)


if __name__ == "__main__":
    sys.exit(main())
