"""admittance_node: the admittance-shaping controller on both hips (Nagarajan et al. 2016; spec/admittance_shaping.md).

    ros2 run exo_control admittance_node --ros-args --params-file config/params/admittance.yaml

Subscribes ``joint_states`` (SENSOR_QOS); publishes ``joint_torque_cmd`` (exo_msgs/JointTorqueCommand naming ONLY
left_hip and right_hip: the last hop keeps the latest torque per joint, so another controller can drive the knees
at the same time) and ``diagnostics``. Each hip runs its own 1-DOF law τ_e = K_θ θ_e + K_ω θ̇_e + K_α H_l0{θ̈_e}
(the core :class:`~exo_control.core.admittance_controller.HipAdmittanceRuntime`).

Enable: parameter ``enabled`` (``ros2 param set``) or topic ``~/enable`` (std_msgs/Bool). The controlled exo is
UNSTABLE when not strapped to a leg (positive feedback; spec §7, §9): it starts disabled by default, and the torque
ramps over ``ramp_time`` on enable and disable. ``estop`` (std_msgs/Bool, true) trips it to zero at once.
Zero torque (and filters reset) on stale input (no sample for ``stale_samples`` periods), bad input (NaN, missing
joints) and on the |θ̇| watchdog (which also disables). Torque clipped to ``torque_limit`` per hip; saturation is
counted in ``diagnostics``.

Phase gating (parameter ``gating``): ``none`` runs the law over the whole gait cycle (the paper's 1-DOF setting);
``swing`` passes each hip's torque only while its leg swings, from the per-leg stance flags of ``gait_state``
(exo_msgs/GaitState of gait_state_node, SENSOR_QOS), ramping the leg's gate 0 ↔ 1 over ``gate_ramp_time`` at toe-off
and heel strike. With ``swing``, a missing, stale (stamp more than ``gait_stale_time`` from the joint sample's),
malformed or FLIGHT gait state gives zero hip torque at once. In the walking simulator the ungated law raises the
person's hip effort over the cycle (it pushes on the stance leg) and ``swing`` lowers it: docs/admittance_walk.md.

Timing: the control tick is the joint_states callback (event-driven); the discrete law assumes the samples come
at ``rate`` Hz (a sample gap resets it) and the command carries the sample's stamp.
"""

from __future__ import annotations

import time
from collections import deque
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from exo_common.joints import JOINT_NAMES
from exo_common.node_util import COMMAND_QOS, SENSOR_QOS, ParameterError, declare, run_node
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool

from exo_control.core.admittance_controller import (
    GATING_MODES,
    VELOCITY_SOURCES,
    HipAdmittanceRuntime,
    LegPhase,
    RuntimeConfig,
    RuntimeOutput,
)
from exo_control.core.admittance_io import DesignFileError, load_gains
from exo_control.core.admittance_model import AdmittanceGains
from exo_control.nodes.torque_cmd_io import (
    LEVEL_ERROR,
    LEVEL_OK,
    LEVEL_WARN,
    diagnostics_msg,
    joint_state_arrays,
    stamp_seconds,
)
from exo_msgs.msg import GaitState, JointTorqueCommand

HIP_NAMES = (JOINT_NAMES[0], JOINT_NAMES[2])   # left_hip, right_hip
SOURCE = "admittance"


def leg_phase_from_msg(msg: GaitState) -> LegPhase | str:
    """LegPhase of a GaitState message, or the reason it is unusable (unknown state, flags that contradict it)."""
    state = int(msg.state)
    if state not in (GaitState.FLIGHT, GaitState.LEFT_STANCE, GaitState.RIGHT_STANCE, GaitState.DOUBLE_STANCE):
        return f"gait_state: unknown state {state}"
    left = state in (GaitState.LEFT_STANCE, GaitState.DOUBLE_STANCE)
    right = state in (GaitState.RIGHT_STANCE, GaitState.DOUBLE_STANCE)
    if state != GaitState.FLIGHT and (bool(msg.left_stance) != left or bool(msg.right_stance) != right):
        return (f"gait_state: stance flags (left {msg.left_stance}, right {msg.right_stance}) contradict state "
                f"{state}")
    t = stamp_seconds(msg.header.stamp)
    if not (np.isfinite(t) and t > 0.0):
        return "gait_state: unstamped"
    return LegPhase(t, left, right, state == GaitState.FLIGHT)


def hip_command_msg(torque: np.ndarray, stamp) -> JointTorqueCommand:
    """JointTorqueCommand naming only the two hips."""
    msg = JointTorqueCommand()
    msg.header.stamp = stamp
    msg.name = list(HIP_NAMES)
    msg.torque = [float(torque[0]), float(torque[1])]
    msg.source = SOURCE
    return msg


class AdmittanceNode(Node):
    def __init__(self, **kwargs: Any) -> None:
        super().__init__("admittance_node", **kwargs)
        rate = declare(self, "rate", 1000.0, "[Hz] controller rate = joint_states rate (333 or 1000 in the spec)",
                       lo=50.0, hi=5000.0, read_only=True)
        gains_file = declare(self, "gains_file", "",
                             "gains YAML written by admittance_synthesize; empty = use K_theta..omega_l0 below",
                             read_only=True)
        k = {name: declare(self, name, default, desc, lo=lo, hi=hi, read_only=True) for name, default, desc, lo, hi in (
            ("K_theta", 0.350, "[N m/rad] angle feedback gain (26)", -100.0, 100.0),
            ("K_omega", 1.377, "[N m s/rad] velocity feedback gain (26)", -100.0, 100.0),
            ("K_alpha", 0.0115, "[kg m^2] filtered acceleration feedback gain (26)", -10.0, 10.0),
            ("omega_l0", 19.0, "[rad/s] cut-off of the 2nd-order Butterworth H_l0 (27)", 1.0, 1000.0))}
        torque_limit = declare(self, "torque_limit", 6.0, "[N m] per-hip torque clip (paper's motor: 6)",
                               lo=0.1, hi=200.0, read_only=True)
        ramp_time = declare(self, "ramp_time", 1.0, "[s] torque ramp on enable/disable", lo=0.0, hi=30.0)
        stale = declare(self, "stale_samples", 2.0, "input older than this many periods: zero torque, reset",
                        lo=1.0, hi=1000.0, read_only=True)
        vlim = declare(self, "velocity_limit", 8.0, "[rad/s] |hip velocity| watchdog: trip and disable",
                       lo=0.1, hi=50.0, read_only=True)
        vsrc = declare(self, "velocity_source", "measured",
                       "measured: joint_states velocity; difference: backward difference of the angle",
                       read_only=True, choices=VELOCITY_SOURCES)
        prewarp = declare(self, "prewarp", True, "Tustin pre-warped at omega_l0 (spec §7)", read_only=True)
        offset = declare(self, "theta_offset", [0.0, 0.0],
                         "[rad] hip angle (left, right) at the hanging-leg equilibrium of the model", read_only=True)
        gating = declare(self, "gating", "none",
                         "none: the law over the whole cycle; swing: only in each leg's swing (from gait_state), "
                         "ramped to zero in stance", read_only=True, choices=GATING_MODES)
        gate_ramp = declare(self, "gate_ramp_time", 0.1, "[s] gating swing: gate ramp 0 <-> 1 at toe-off / heel strike",
                            lo=0.0, hi=2.0, read_only=True)
        gait_stale = declare(self, "gait_stale_time", 0.05,
                             "[s] gating swing: gait_state older than this vs the joint sample -> zero torque",
                             lo=0.001, hi=1.0, read_only=True)
        enabled = declare(self, "enabled", False, "assistance on (torque ramps); ONLY when strapped to a leg")
        period = declare(self, "diagnostics_period", 1.0, "[s] period of the diagnostics summary", lo=0.05, hi=60.0)
        wd = declare(self, "watchdog_period", 0.01, "[s] period of the stale-input check", lo=1e-3, hi=1.0,
                     read_only=True)
        if gains_file:
            try:
                gains = load_gains(gains_file)
            except DesignFileError as exc:
                raise ParameterError(f"gains_file: {exc}") from exc
        else:
            try:
                gains = AdmittanceGains(k["K_theta"], k["K_omega"], k["K_alpha"], k["omega_l0"])
            except ValueError as exc:
                raise ParameterError(str(exc)) from exc
        if len(offset) != 2:
            raise ParameterError(f"theta_offset must have 2 values (left, right), got {len(offset)}")
        try:
            self.cfg = RuntimeConfig(rate=float(rate), torque_limit=float(torque_limit), ramp_time=float(ramp_time),
                                     stale_samples=float(stale), velocity_limit=float(vlim), velocity_source=vsrc,
                                     prewarp=bool(prewarp), theta_offset=(float(offset[0]), float(offset[1])),
                                     gating=str(gating), gate_ramp_time=float(gate_ramp),
                                     gait_stale_time=float(gait_stale))
            self.runtime = HipAdmittanceRuntime(gains, self.cfg)
        except ValueError as exc:
            raise ParameterError(str(exc)) from exc
        self.gains = gains
        self.runtime.set_enabled(bool(enabled))
        self.ticks = 0
        self.sat_ticks = [0, 0]
        self.stale_events = 0
        self.bad_ticks = 0
        self.last_reason = ""
        self.last_out: RuntimeOutput | None = None
        self._last_arrival: float | None = None   # node clock [s] of the last joint_states
        self._last_stamp: float | None = None
        self._phase: LegPhase | None = None     # latest usable gait state (gating swing)
        self.gait_msgs = 0
        self.bad_gait_msgs = 0
        self._compute = deque(maxlen=2000)
        self.pub = self.create_publisher(JointTorqueCommand, "joint_torque_cmd", COMMAND_QOS)
        self.diag_pub = self.create_publisher(DiagnosticArray, "diagnostics", 10)
        self.create_subscription(JointState, "joint_states", self._on_joint_states, SENSOR_QOS)
        if self.cfg.gating != "none":
            self.create_subscription(GaitState, "gait_state", self._on_gait_state, SENSOR_QOS)
        self.create_subscription(Bool, "~/enable", self._on_enable, 10)
        self.create_subscription(Bool, "estop", self._on_estop, 10)
        self.add_on_set_parameters_callback(self._on_params)
        self.create_timer(float(wd), self._watchdog)
        self.create_timer(float(period), self._publish_diagnostics)
        gate_text = f" (gate ramp {gate_ramp:g} s, gait_state stale after {gait_stale:g} s)" if gating != "none" else ""
        self.get_logger().info(
            f"admittance controller ready at {rate:g} Hz: K_theta {gains.K_theta:.4g}, K_omega {gains.K_omega:.4g}, "
            f"K_alpha {gains.K_alpha:.4g}, omega_l0 {gains.omega_l0:.4g}; torque limit {torque_limit:g} N m; gating "
            f"{gating}{gate_text}; "
            f"{'ENABLED' if enabled else 'disabled'} (enable only when strapped to a leg)")

    # -- enable / e-stop ---------------------------------------------------------------------------------------
    def _set_enabled(self, on: bool, why: str) -> None:
        if on != self.runtime.enabled:
            self.get_logger().warn(f"admittance {'ENABLE' if on else 'disable'} ({why}); torque ramps over "
                                   f"{self.runtime.config.ramp_time:g} s")
        self.runtime.set_enabled(on)

    def _on_enable(self, msg: Bool) -> None:
        self._set_enabled(bool(msg.data), "topic")

    def _on_estop(self, msg: Bool) -> None:
        if msg.data:
            self.runtime.trip("e-stop")
            self.get_logger().error("e-stop: admittance torque zero, disabled")
            self._publish_zero()

    def _on_params(self, params) -> SetParametersResult:
        for p in params:
            if p.name == "enabled":
                self._set_enabled(bool(p.value), "parameter")
            elif p.name == "ramp_time":
                if not 0.0 <= float(p.value) <= 30.0:
                    return SetParametersResult(successful=False, reason="ramp_time must be in [0, 30] s")
                self.runtime.set_ramp_time(float(p.value))
        return SetParametersResult(successful=True)

    def _on_gait_state(self, msg: GaitState) -> None:
        self.gait_msgs += 1
        phase = leg_phase_from_msg(msg)
        if isinstance(phase, str):
            self.bad_gait_msgs += 1
            self._phase = None        # bad gait state: zero torque until a good one arrives
            self._note(phase)
        else:
            self._phase = phase

    # -- the tick ----------------------------------------------------------------------------------------------
    def _publish_zero(self) -> None:
        self.pub.publish(hip_command_msg(np.zeros(2), self.get_clock().now().to_msg()))

    def _on_joint_states(self, msg: JointState) -> None:
        t0 = time.perf_counter()
        self._last_arrival = self.get_clock().now().nanoseconds * 1e-9
        js = joint_state_arrays(msg)
        t = stamp_seconds(msg.header.stamp)
        if isinstance(js, str):
            out = self.runtime.step(t, [np.nan, np.nan], [np.nan, np.nan])
            self.bad_ticks += 1
            self._note(js)
        else:
            q, qd, _ = js
            if t <= 0.0:   # unstamped publisher: fall back to the arrival time
                t = self._last_arrival
            out = self.runtime.step(t, [q[0], q[2]], [qd[0], qd[2]], self._phase)
            if out.reasons:
                self._note("; ".join(out.reasons))
        self._last_stamp = t
        self.pub.publish(hip_command_msg(out.torque, msg.header.stamp))
        self._compute.append(time.perf_counter() - t0)
        self.ticks += 1
        for i in range(2):
            self.sat_ticks[i] += int(out.saturated[i])
        self.last_out = out

    def _note(self, reason: str) -> None:
        if reason != self.last_reason:
            self.get_logger().warn(f"admittance: {reason}")
            self.last_reason = reason

    def _watchdog(self) -> None:
        if self._last_arrival is None or self._last_stamp is None:
            return
        now = self.get_clock().now().nanoseconds * 1e-9
        out = self.runtime.check_stale(self._last_stamp + (now - self._last_arrival))
        if out is not None:
            self.stale_events += 1
            self._note("joint_states stale: zero hip torque, filters reset")
            self._publish_zero()

    def _publish_diagnostics(self) -> None:
        out = self.last_out
        state = out.state if out is not None else "no input"
        level = LEVEL_OK
        if self.runtime.tripped_reason or state == "fault":
            level = LEVEL_ERROR
        elif out is None or any(self.sat_ticks) or self.bad_ticks or self.stale_events:
            level = LEVEL_WARN
        comp = np.array(self._compute) * 1e6 if self._compute else np.zeros(1)
        g = self.gains
        values = {
            "state": state, "enabled": self.runtime.enabled, "ramp": f"{self.runtime.ramp:.3f}",
            "torque_left_hip": f"{out.torque[0]:+.3f}" if out else "0", "torque_right_hip":
                f"{out.torque[1]:+.3f}" if out else "0",
            "ticks": self.ticks, "saturated_ticks_left": self.sat_ticks[0], "saturated_ticks_right": self.sat_ticks[1],
            "bad_input_ticks": self.bad_ticks, "stale_events": self.stale_events,
            "tripped": self.runtime.tripped_reason or "no", "last_reason": self.last_reason or "none",
            "K_theta": g.K_theta, "K_omega": g.K_omega, "K_alpha": g.K_alpha, "omega_l0": g.omega_l0,
            "rate_hz": self.cfg.rate, "torque_limit": self.cfg.torque_limit, "gating": self.cfg.gating,
            "gate_left_hip": f"{out.gate[0]:.3f}" if out else "0", "gate_right_hip":
                f"{out.gate[1]:.3f}" if out else "0",
            "gait_state_msgs": self.gait_msgs, "bad_gait_state_msgs": self.bad_gait_msgs,
            "compute_us_median": f"{np.median(comp):.0f}", "compute_us_p99": f"{np.percentile(comp, 99):.0f}",
        }
        self.diag_pub.publish(diagnostics_msg(self.get_clock().now().to_msg(), "admittance_node", level,
                                              f"admittance {state}", values))


def main(args: list[str] | None = None) -> int:
    return run_node(AdmittanceNode, args, executor="events")


if __name__ == "__main__":
    raise SystemExit(main())
