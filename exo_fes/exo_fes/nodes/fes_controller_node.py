"""fes_controller_node: the upper layer of the hybrid FES controller (laws (11) and (15)-(18)) as a thin node.

Answers every joint_states sample (lockstep on simulated time, D23) with one fes/joint_command
(exo_msgs/JointTorqueCommand, source "fes": u_κ per joint in (11)'s units, then u_s per knee in SI, names
``left_hip, left_knee, right_hip, right_knee, left_knee/stiffness, right_knee/stiffness``; the knee effort of
joint_states is the measured motor knee torque τ_k, D9). Safety: S7 joint angles, S8 runaway, S11 non-finite,
S2 stale joint_states, S1 estop, S9 start-up order; a stop is latched, published on fes/controller_state
(exo_msgs/SafetyState, level ESTOP) and ends the command stream; only the ~/reset service (std_srvs/Trigger)
clears it.
"""

from __future__ import annotations

import json

import numpy as np
from exo_common.node_util import COMMAND_QOS, SENSOR_QOS, declare, run_node
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool
from std_srvs.srv import Trigger

from exo_fes.core.controller import FesControllerConfig, FesInput, HybridFesController
from exo_fes.core.safety import (
    SafetyLatch,
    SafetyLimits,
    StartupSequencer,
    TrackingErrorMonitor,
    joint_angle_violations,
    non_finite,
    stale,
)
from exo_fes.core.trajectory import GaitReference
from exo_fes.nodes.common import declare_dataclass, joint_state_arrays, safety_msg, stamp_to_sec, upper_command_msg
from exo_msgs.msg import JointTorqueCommand, SafetyState


class FesControllerNode(Node):
    def __init__(self) -> None:
        super().__init__("fes_controller_node")
        ctrl = declare_dataclass(self, FesControllerConfig)
        self.cfg = FesControllerConfig.from_dict(ctrl)
        lim = declare_dataclass(self, SafetyLimits, prefix="safety.")
        self.limits = SafetyLimits.from_dict(lim)
        speed = declare(self, "speed_mph", 0.8, "treadmill speed the reference is made for [mph]", lo=0.1, hi=3.0,
                        read_only=True)
        period = declare(self, "stride_period", 0.0, "stride period [s]; 0 = spec default for the speed", lo=0.0,
                         hi=10.0, read_only=True)
        indexing = declare(self, "trajectory_indexing", "time", "reference indexing (paper: time)",
                           choices=("time", "phase"), read_only=True)
        harmonics = declare(self, "trajectory_harmonics", 8, "Fourier harmonics of the reference fit", lo=1, hi=9,
                            read_only=True)
        kin_delay = declare(self, "kinematic_delay", 0.5, "S9: time after the first sample before the kinematic "
                            "loop (hip motors + FES) starts [s]", lo=0.0, hi=60.0, read_only=True)
        stiff_delay = declare(self, "stiffness_delay", 2.0, "S9: time after the kinematic loop before the "
                              "stiffness loop starts [s]", lo=0.0, hi=600.0, read_only=True)
        stiffness = declare(self, "stiffness_enabled", True, "run the knee stiffness loop (18) (False: tuning "
                            "step 1, kinematic only)", read_only=True)
        source = declare(self, "reference", "normative", "desired trajectories: normative (spec §4 table, "
                         "speed_mph) or sim_gait (the simulator's reference gait, as a recorded passive-mode cycle)",
                         choices=("normative", "sim_gait"), read_only=True)
        sim_params = declare(self, "sim_params_file", "", "reference=sim_gait: the simulator's params file "
                             "('' = its defaults)", read_only=True)
        kw = {"indexing": indexing, "harmonics": int(harmonics)}
        if period > 0:
            kw["period"] = float(period)
        if source == "sim_gait":
            from exo_fes.core.exosim_plant import sim_gait_reference

            self.reference = sim_gait_reference(sim_params or None, int(harmonics))
        else:
            self.reference = GaitReference.for_speed(float(speed), **kw)
        self.ctrl = HybridFesController(self.cfg, self.reference)
        self.sequencer = StartupSequencer(kin_delay, stiff_delay, stiffness)
        self.runaway = TrackingErrorMonitor(self.limits)
        self.latch = SafetyLatch()
        self.pub_cmd = self.create_publisher(JointTorqueCommand, "fes/joint_command", COMMAND_QOS)
        self.pub_state = self.create_publisher(SafetyState, "fes/controller_state", COMMAND_QOS)
        self.create_subscription(JointState, "joint_states", self.on_joint_states, SENSOR_QOS)
        self.create_subscription(Bool, "estop", self.on_estop, COMMAND_QOS)
        self.create_service(Trigger, "~/reset", self.on_reset)
        self._last_rx: float | None = None
        self._started = False
        self._ticks = 0
        self.create_timer(self.limits.watchdog / 2.0, self.on_watchdog)
        self.create_timer(0.1, self.publish_state)
        meta = {"controller": self.cfg.to_dict(), "safety": self.limits.to_dict(), "speed_mph": speed,
                "reference": source,
                "stride_period": self.reference.period, "indexing": indexing}
        self.get_logger().info("fes_controller_node ready; decisions used: " + json.dumps(meta, sort_keys=True))

    def now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def trip(self, reasons: list[str]) -> None:
        first = not self.latch.tripped
        for r in reasons:
            self.latch.trip(r, self.now())
        self.ctrl.enable(False, False)
        if first:
            self.get_logger().error("safety stop (latched): " + "; ".join(reasons))
        self.publish_state()

    def on_estop(self, msg: Bool) -> None:
        if msg.data:
            self.trip(["e-stop"])

    def on_reset(self, request, response):
        self.latch.reset()
        self.ctrl.reset()
        self.sequencer.stop()
        self._started = False
        self._last_rx = None
        for tm in self.runaway.timers:
            tm.since = None
        response.success = True
        response.message = "fes controller reset: start-up order runs again from the next sample"
        self.get_logger().warn(response.message)
        self.publish_state()
        return response

    def on_watchdog(self) -> None:
        if self._started and not self.latch.tripped and stale(self.now(), self._last_rx, self.limits.watchdog):
            self.trip([f"stale joint_states (> {self.limits.watchdog * 1e3:.0f} ms)"])

    def publish_state(self) -> None:
        self.pub_state.publish(safety_msg(self.get_clock().now().to_msg(), self.latch.tripped, False,
                                          self.latch.reasons))

    def on_joint_states(self, msg: JointState) -> None:
        self._last_rx = self.now()
        if self.latch.tripped:
            return
        arrays = joint_state_arrays(msg)
        if arrays is None:
            self.trip(["joint_states without all four joints"])
            return
        q, qd, eff = arrays
        t = stamp_to_sec(msg.header.stamp)
        bad = non_finite(q=q, qd=qd, knee_torque=eff[[1, 3]], stamp=[t])
        if bad:
            self.trip(bad)
            return
        if not self._started:
            self._started = True
            self.sequencer.start(t)
        kin, stiff = self.sequencer.update(t)
        if (kin, stiff) != (self.ctrl.kinematic_on, self.ctrl.stiffness_on):
            self.ctrl.enable(kin, stiff)
            self.get_logger().info(f"start-up order (S9): {self.sequencer.phase(t)}")
        out = self.ctrl.update(FesInput(t, q, qd, eff[[1, 3]]))
        reasons = joint_angle_violations(q, self.limits)
        reasons += self.runaway.update(t, out.e if kin else np.zeros(4))
        reasons += non_finite(u_kappa=out.u_kappa, u_s=out.u_s)
        if reasons:
            self.trip(reasons)
            return
        self.pub_cmd.publish(upper_command_msg(msg.header.stamp, out.u_kappa, out.u_s))
        self._ticks += 1


def main(args=None) -> int:
    return run_node(FesControllerNode, args, executor="events")


if __name__ == "__main__":
    raise SystemExit(main())
