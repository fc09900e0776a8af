"""stim_allocator_node: the lower layer and output safety stage of the hybrid FES graph (spec §3.3-3.4, §8).

In:  fes/joint_command (JointTorqueCommand from fes_controller_node: u_κ per joint, u_s per knee),
     joint_states (S7 joint angles, S10 knee torque sensor range, S11; with ``torque_feedback_gain`` > 0 its
     effort is the load-cell joint torque r (T_+ − T_−) the cable motor layer feeds back), estop (S1),
     fes/controller_state (SafetyState: a controller stop is latched here too).
Out: stim_cmd (exo_msgs/StimulationCommand: THE seam to a stimulator driver, see exo_fes/README.md),
     joint_torque_cmd (JointTorqueCommand, source "fes_allocator": the motor share per joint),
     fes/motor_current (sensor_msgs/JointState, effort = motor current [A] per motor, cable topology naming),
     fes/allocator_state (SafetyState).
Every command is answered at once (lockstep, D23). E-stop, a stale command or stale joint_states (S2), a
controller stop, an over-current (S3), a non-finite value (S11), a joint-angle limit (S7) or a sensor out of range
(S10) latch the safe state: all pulse widths 0 with ``stop`` set, all currents 0, published immediately. Only the
~/reset service (std_srvs/Trigger) clears it.
"""

from __future__ import annotations

import json

from exo_common.node_util import COMMAND_QOS, SENSOR_QOS, run_node
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool
from std_srvs.srv import Trigger

from exo_fes.core.allocator import AllocatorConfig, AllocatorOutput, StimAllocator
from exo_fes.core.safety import SafetyLimits, joint_angle_violations, knee_torque_sensor_violations, non_finite, stale
from exo_fes.nodes.common import (
    declare_dataclass,
    joint_state_arrays,
    parse_upper_command,
    safety_msg,
    stamp_to_sec,
    stim_msg,
    torque_msg,
)
from exo_msgs.msg import JointTorqueCommand, SafetyState, StimulationCommand


class StimAllocatorNode(Node):
    def __init__(self) -> None:
        super().__init__("stim_allocator_node")
        self.cfg = AllocatorConfig.from_dict(declare_dataclass(self, AllocatorConfig))
        self.limits = SafetyLimits.from_dict(declare_dataclass(self, SafetyLimits, prefix="safety."))
        self.alloc = StimAllocator(self.cfg, self.limits)
        self.pub_stim = self.create_publisher(StimulationCommand, "stim_cmd", COMMAND_QOS)
        self.pub_torque = self.create_publisher(JointTorqueCommand, "joint_torque_cmd", COMMAND_QOS)
        self.pub_current = self.create_publisher(JointState, "fes/motor_current", SENSOR_QOS)
        self.pub_state = self.create_publisher(SafetyState, "fes/allocator_state", COMMAND_QOS)
        self.create_subscription(JointTorqueCommand, "fes/joint_command", self.on_command, COMMAND_QOS)
        self.create_subscription(JointState, "joint_states", self.on_joint_states, SENSOR_QOS)
        self.create_subscription(Bool, "estop", self.on_estop, COMMAND_QOS)
        self.create_subscription(SafetyState, "fes/controller_state", self.on_controller_state, COMMAND_QOS)
        self.create_service(Trigger, "~/reset", self.on_reset)
        self._last_cmd: float | None = None
        self._last_js: float | None = None
        self._effort = None  # latest joint_states effort (4): the motors' measured joint torque (cable load cells)
        self._active = False
        self._limiting = False
        self.create_timer(self.limits.watchdog / 2.0, self.on_watchdog)
        self.create_timer(0.1, self.publish_state)
        meta = {"allocator": self.cfg.to_dict(), "safety": self.limits.to_dict(), "motors": list(self.alloc.names)}
        self.get_logger().info("stim_allocator_node ready; decisions used: " + json.dumps(meta, sort_keys=True))

    def now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    # ---- outputs ---------------------------------------------------------------------------------------------
    def publish(self, out: AllocatorOutput, stamp=None) -> None:
        stamp = stamp if stamp is not None else self.get_clock().now().to_msg()
        s = out.stim
        self.pub_stim.publish(stim_msg(stamp, s.pulse_width, s.current, s.frequency, s.stop))
        self.pub_torque.publish(torque_msg(stamp, out.joint_torque, "fes_allocator"))
        js = JointState()
        js.header.stamp = stamp
        js.name = list(self.alloc.names)
        js.effort = [float(x) for x in out.motor_current]
        self.pub_current.publish(js)

    def stop(self, reasons: list[str]) -> None:
        """S1 action: latch, then publish the safe output at once (within one control period)."""
        first = not self.alloc.stopped
        for r in reasons:
            self.alloc.trip(r, self.now())
        self.publish(self.alloc.safe_output(self.now()))
        if first:
            self.get_logger().error("safety stop (latched): " + "; ".join(reasons))
        self.publish_state()

    def publish_state(self) -> None:
        self.pub_state.publish(safety_msg(self.get_clock().now().to_msg(), self.alloc.stopped, self._limiting,
                                          self.alloc.latch.reasons))

    # ---- inputs ----------------------------------------------------------------------------------------------
    def on_estop(self, msg: Bool) -> None:
        if msg.data:
            self.stop(["e-stop"])

    def on_controller_state(self, msg: SafetyState) -> None:
        if msg.level >= SafetyState.SAFE_STATE and not self.alloc.stopped:
            self.stop(["controller stop: " + ("; ".join(msg.reasons) or "unspecified")])

    def on_reset(self, request, response):
        self.alloc.reset()
        self._active = False
        self._last_cmd = self._last_js = None
        response.success = True
        response.message = "stim allocator reset: outputs follow the next command"
        self.get_logger().warn(response.message)
        self.publish_state()
        return response

    def on_joint_states(self, msg: JointState) -> None:
        self._last_js = self.now()
        arrays = joint_state_arrays(msg)
        if arrays is None:
            self.stop(["joint_states without all four joints"])
            return
        q, qd, eff = arrays
        self._effort = eff
        reasons = non_finite(q=q, qd=qd, knee_torque=eff[[1, 3]])
        if not reasons:
            reasons = joint_angle_violations(q, self.limits) + knee_torque_sensor_violations(eff[[1, 3]], self.limits)
        if reasons and not self.alloc.stopped:
            self.stop(reasons)

    def on_command(self, msg: JointTorqueCommand) -> None:
        self._last_cmd = self.now()
        self._active = True
        parsed = parse_upper_command(msg)
        if isinstance(parsed, str):
            self.stop([parsed])
            return
        u_kappa, u_s = parsed
        # cable topology: the motor layer's torque feedback uses the load-cell joint torque carried as effort
        measured = self._effort if self.cfg.torque_feedback_gain > 0.0 else None
        out = self.alloc.update(stamp_to_sec(msg.header.stamp), u_kappa, u_s, measured)
        self._limiting = bool(out.reasons) and not out.safe_state
        self.publish(out, msg.header.stamp)
        if out.safe_state:
            self.publish_state()

    def on_watchdog(self) -> None:
        """S2: once commands flow, a stale command or stale joint_states stops everything."""
        if not self._active or self.alloc.stopped:
            return
        now = self.now()
        wd = self.limits.watchdog
        if stale(now, self._last_cmd, wd):
            self.stop([f"stale fes/joint_command (> {wd * 1e3:.0f} ms)"])
        elif stale(now, self._last_js, wd):
            self.stop([f"stale joint_states (> {wd * 1e3:.0f} ms)"])


def main(args=None) -> int:
    return run_node(StimAllocatorNode, args, executor="events")


if __name__ == "__main__":
    raise SystemExit(main())
