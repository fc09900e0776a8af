"""haptic_renderer_node: the desired interaction torque τ*_int of Table V (exo_control.core.haptic), spec §6.

    ros2 run exo_control haptic_renderer_node --ros-args -p mode:=rendering

Subscribes ``joint_states`` and ``gait_state`` (SENSOR_QOS); publishes ``interaction_torque_desired``
(InteractionTorque, stamped with the joint_states sample) on every joint_states sample, and ``diagnostics``.
Bad input (NaN/inf, wrong joint names, missing/stale/invalid gait state): it publishes ``valid=false`` with zero
torque (the message's contract), so the controllers command zero torque; the filter state is held and resumes when
good data returns.
"""

from __future__ import annotations

import time
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from exo_common.node_util import (
    COMMAND_QOS,
    ParameterError,
    declare,
    declare_input_sync,
    run_node,
)
from exo_common.samples import SensorSample
from exo_common.sensor_io import LatestInput, offer_sample
from rclpy.node import Node
from sensor_msgs.msg import JointState

from exo_control.core.haptic import MODES, HapticParams, HapticRenderer
from exo_control.nodes.torque_cmd_io import (
    LEVEL_ERROR,
    LEVEL_OK,
    diagnostics_msg,
    gait_view,
    interaction_msg,
    joint_state_arrays,
    stamp_seconds,
)
from exo_msgs.msg import GaitState, InteractionTorque

DESCRIPTIONS = {
    "mode": "transparency (tau* = 0) or rendering (Table V spring-damper)",
    "hip_stance_k": "Table V hip stiffness in stance [Nm/rad]",
    "hip_stance_c": "Table V hip damping, stance [Nm s/rad]",
    "hip_swing_k": "Table V hip stiffness in swing [Nm/rad]", "hip_swing_c": "Table V hip damping, swing [Nm s/rad]",
    "knee_stance_k": "Table V knee stiffness in stance [Nm/rad]",
    "knee_stance_c": "Table V knee damping, stance [Nm s/rad]",
    "knee_swing_k": "Table V knee stiffness in swing [Nm/rad]",
    "knee_swing_c": "Table V knee damping, swing [Nm s/rad]",
    "hip_q_star_deg": "Table V hip set point q* [deg]", "knee_q_star_deg": "Table V knee set point q* [deg]",
    "cutoff_hz": "first-order low-pass cutoff on tau* [Hz] (§10 item 17), 0 = off",
    "dt": "[s] nominal period (first sample)", "max_dt": "[s] longest step the filter integrates at once",
}


class HapticRendererNode(Node):
    def __init__(self, **kwargs: Any) -> None:
        super().__init__("haptic_renderer_node", **kwargs)
        d = HapticParams()
        values = {"mode": declare(self, "mode", d.mode, DESCRIPTIONS["mode"], choices=MODES, read_only=True)}
        for name in DESCRIPTIONS:
            if name != "mode":
                values[name] = declare(self, name, float(getattr(d, name)), DESCRIPTIONS[name], lo=0.0 if
                                       not name.endswith("_deg") else -180.0, hi=1e4, read_only=True)
        try:
            self.renderer = HapticRenderer(HapticParams.from_dict(values))
        except ValueError as exc:
            raise ParameterError(str(exc)) from exc
        self.stale_timeout = declare(self, "stale_timeout", 0.05, "[s] gait_state older than this is stale",
                                     lo=1e-3, hi=10.0, read_only=True)
        period = declare(self, "diagnostics_period", 1.0, "[s] period of the diagnostics summary", lo=0.05, hi=60.0)
        self._gate, self._qos = declare_input_sync(self, "the gait state of the previous sample", self._release)
        self._last_msg = None
        self._gait = LatestInput()
        self.ticks = 0
        self.bad_ticks = 0
        self.last_reason = ""
        self._was_bad: bool | None = None
        self._compute_max = 0.0
        self.pub = self.create_publisher(InteractionTorque, "interaction_torque_desired", COMMAND_QOS)
        self.diag_pub = self.create_publisher(DiagnosticArray, "diagnostics", 10)
        self.create_subscription(JointState, "joint_states", self._on_joint_states, self._qos)
        self.create_subscription(GaitState, "gait_state", self._on_gait, self._qos)
        self.create_timer(float(period), self._publish_diagnostics)
        sync = "exact" if self._gate is not None else "latest"
        self.get_logger().info(f"haptic renderer ready ({self.renderer.params.mode}, input sync {sync})")

    def _on_gait(self, msg: GaitState) -> None:
        self._gait.set(stamp_seconds(msg.header.stamp), gait_view(msg))
        self._release()

    def _release(self) -> None:
        if self._gate is None:
            return
        def missing(t: float, t_prev: float | None) -> str:
            # the first sample: rendered once the gait-state machine has delivered its state of it (connected)
            return "" if self._gait.has(t if t_prev is None else t_prev) else "gait_state"

        for msg, t, t_prev, _late in self._gate.pop(time.monotonic(), missing):
            self._tick(msg, t, t_prev)

    def _on_joint_states(self, msg: JointState) -> None:
        t = stamp_seconds(msg.header.stamp)
        offer_sample(self._gate, msg, t, time.monotonic(), self._tick, self._release, self._resend)

    def _resend(self) -> None:
        if self._last_msg is not None:
            self.pub.publish(self._last_msg)   # a re-sent sample: the same output again (heals a lost first one)

    def _tick(self, msg: JointState, t: float, t_prev: float | None) -> None:
        t0 = time.perf_counter()
        js = joint_state_arrays(msg)
        at = t_prev if self._gate is not None else None
        if isinstance(js, str):
            gait, why = None, js
        elif self._gate is not None and t_prev is None:   # as the batch pipeline: no gait state before the first
            gait, why = None, "first sample: no gait state yet"
        else:
            gait, why = self._gait.get("gait_state", t, self.stale_timeout, at=at)
        state = 0 if gait is None else gait.state
        if not why:
            q, qd, _ = js
            tau = self.renderer.update(t, SensorSample(t, q, qd, _ZERO4, 0.0, 0.0), gait)
            why = "" if self.renderer.valid else self.renderer.reason
        self._last_msg = interaction_msg(tau if not why else _ZERO5, not why, state, msg.header.stamp)
        self.pub.publish(self._last_msg)
        self._compute_max = max(self._compute_max, time.perf_counter() - t0)
        self.ticks += 1
        bad = bool(why)
        if bad:
            self.bad_ticks += 1
            self.last_reason = why
            self.get_logger().warning(f"bad input, tau* invalid: {why}", throttle_duration_sec=1.0)
        if bad != self._was_bad:
            self._was_bad = bad
            self._publish_diagnostics(msg.header.stamp, why)

    def _publish_diagnostics(self, stamp=None, why: str | None = None) -> None:
        bad = self._was_bad if why is None else bool(why)
        message = f"bad input, tau* invalid: {why or self.last_reason}" if bad else "ok"
        values = {"mode": self.renderer.params.mode, "ticks": self.ticks, "bad_input_ticks": self.bad_ticks,
                  "sync_late_ticks": self._gate.summary() if self._gate is not None else "off",
                  "last_reason": self.last_reason, "compute_us_max": f"{self._compute_max * 1e6:.0f}"}
        self.diag_pub.publish(diagnostics_msg(stamp or self.get_clock().now().to_msg(),
                                              f"{self.get_name()}: haptic renderer", LEVEL_ERROR if bad else LEVEL_OK,
                                              message, values))


_ZERO4 = (0.0, 0.0, 0.0, 0.0)
_ZERO5 = (0.0, 0.0, 0.0, 0.0, 0.0)


def main(args: list[str] | None = None) -> int:
    return run_node(HapticRendererNode, args, executor="events")


if __name__ == "__main__":
    raise SystemExit(main())
