"""The thin rclpy shell shared by the controller nodes (wecc_node, simplified_node, no_drive_node).

Topics (defaults; remap freely): subscribes ``joint_states``, ``imu``, ``gait_state``, ``interaction_torque``,
``interaction_torque_desired`` (SENSOR_QOS); publishes ``joint_torque_cmd`` (JointTorqueCommand, COMMAND_QOS) and
``diagnostics``. Every controller publishes on the same topic, so one ``-r joint_torque_cmd:=...`` remap (or the
launch argument) picks the one that drives the exoskeleton.

Timing: the control tick is the joint_states callback (event-driven, no timer hop); the command carries the
sample's stamp. With ``input_sync: latest`` (default, wall-clock graphs and the hardware) the other inputs are the
latest received; their stamps must be within ``stale_timeout`` of the joint_states stamp (the estimate of the same
sample arrives one hop later, so it is normally one tick old). With ``input_sync: exact`` (simulated-time lockstep)
the tick waits for the imu of the same sample and the gait state, estimate and desired torque of the previous one
(exo_common.sensor_io.LockstepGate), so the graph computes what the batch pipeline computes.

Bad input (NaN/inf, wrong joint names, missing/invalid gait state or estimate, stale inputs): the node publishes
an explicit ZERO torque command for that sample, stamped like any other, and reports why on ``diagnostics``
(immediately on a change, then every ``diagnostics_period``). Why zero and not silence: zero torque is the safe
state of this device (the passive exoskeleton), and sending it at once removes the last hop's watchdog delay, during
which the last command (derived from data that was still good) would otherwise keep acting. If joint_states itself
stops, there is no tick: then the last hop's command watchdog zeroes the drives. Good data resumes the control law
on the next sample.
"""

from __future__ import annotations

import time
from collections import deque
from dataclasses import MISSING, fields
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from exo_common.node_util import COMMAND_QOS, ParameterError, declare, declare_input_sync
from exo_common.samples import SensorSample
from exo_common.sensor_io import LatestInput, offer_sample
from rclpy.node import Node
from sensor_msgs.msg import Imu, JointState

from exo_control.core.torque_cmd import STATUS_INVALID, TorqueCommand
from exo_control.nodes.torque_cmd_io import (
    LEVEL_ERROR,
    LEVEL_OK,
    LEVEL_WARN,
    command_msg,
    diagnostics_msg,
    gait_view,
    imu_pitch,
    interaction_array,
    joint_state_arrays,
    stamp_seconds,
)
from exo_msgs.msg import GaitState, InteractionTorque, JointTorqueCommand

#: ranges of numeric parameters: name -> (lo, hi)
RANGES: dict[str, tuple[float, float]] = {
    "dt": (1e-4, 0.1), "tau_max": (0.0, 200.0), "p_max": (0.0, 2000.0), "qd_max": (0.1, 20.0),
    "eps_v": (1e-6, 1.0), "eps_tau": (0.0, 1e-2), "friction_smoothing_velocity": (1e-4, 1.0),
    "friction_scale": (0.0, 2.0), "slack_weight": (1.0, 1e12), "fallback_decay_time": (1e-3, 10.0),
    "osqp_eps_abs": (1e-10, 1e-2), "osqp_eps_rel": (1e-10, 1e-2), "osqp_max_iter": (1, 100000),
    "osqp_time_limit": (0.0, 1.0), "m_virt_blend_time": (0.0, 1.0), "rotor_inertia": (0.0, 10.0),
    "stale_timeout": (1e-3, 10.0), "diagnostics_period": (0.05, 60.0),
}
CHOICES: dict[str, tuple[str, ...]] = {
    "velocity_slack": ("off", "fallback", "always"), "friction_sign_mode": ("tanh", "intent"),
}


def declare_dataclass(node: Node, cls: type, descriptions: dict[str, str]) -> dict[str, Any]:
    """Declare one read-only parameter per field of the params dataclass ``cls`` (default: the field's default)
    and return the values. The core does not support changes at run time, hence read-only."""
    values: dict[str, Any] = {}
    for f in fields(cls):
        if f.name.startswith("_") or not f.init or f.default is MISSING:
            continue
        default = list(f.default) if isinstance(f.default, tuple) else f.default
        if isinstance(default, int) and not isinstance(default, bool) and f.type in ("float", float):
            default = float(default)
        lo, hi = RANGES.get(f.name, (None, None))
        values[f.name] = declare(node, f.name, default, descriptions.get(f.name, f.name), lo=lo, hi=hi,
                                 read_only=True, choices=CHOICES.get(f.name))
    return values


def build_model(node: Node) -> Any:
    """The exo model from the node's urdf_path / link-length / rotor-inertia parameters."""
    from exo_estimation.core.model import ExoModel, ModelError

    path = declare(node, "urdf_path", "", "URDF of the exo model; empty = exo_config's urdf/exo.urdf", read_only=True)
    thigh = declare(node, "thigh_length", [0.39, 0.39], "thigh lengths hip->knee [m] (left, right)", read_only=True)
    shank = declare(node, "shank_length", [0.40, 0.40], "shank lengths knee->ankle [m] (left, right)",
                    read_only=True)
    rotor = declare(node, "rotor_inertia", 1.87, "apparent rotor inertia per joint [kg m^2] (Table II)",
                    lo=0.0, hi=10.0, read_only=True) if not node.has_parameter("rotor_inertia") else \
        node.get_parameter("rotor_inertia").value
    try:
        return ExoModel.from_urdf(path or None, thigh_length=tuple(thigh), shank_length=tuple(shank),
                                  rotor_inertia=float(rotor))
    except (ModelError, OSError) as exc:
        raise ParameterError(f"exo model: {exc}") from exc


class ControllerNode(Node):
    """Shell around a controller core with ``reset()`` and ``update(sample, gait, tau_int, tau_int_desired)``.

    Subclasses implement ``make_core()`` (declaring their parameters) and set ``controller_name``.
    ``needs_estimate=False`` (no-drive) ticks on joint_states alone.
    """

    controller_name = "controller"
    needs_estimate = True

    def __init__(self, node_name: str, **kwargs: Any) -> None:
        super().__init__(node_name, **kwargs)
        self.stale_timeout = declare(self, "stale_timeout", 0.05,
                                     "[s] inputs whose stamp is further than this from the joint_states stamp are "
                                     "stale (bad input: zero torque)", lo=1e-3, hi=10.0, read_only=True)
        self.use_desired = declare(self, "use_desired", self.needs_estimate,
                                   "take tau*_int from interaction_torque_desired (false: tau*_int = 0, "
                                   "transparency without a haptic_renderer_node)", read_only=True)
        period = declare(self, "diagnostics_period", 1.0, "[s] period of the diagnostics summary", lo=0.05, hi=60.0)
        # no-drive uses no input, but in lockstep it still waits for the chain's outputs: it paces the simulator,
        # and a renderer or estimator left behind would drop samples (their outputs are scored and recorded)
        self._gate, self._qos = declare_input_sync(
            self, "the imu of the same sample and the gait state / estimates of the previous one", self._release)
        self._last_msg: JointTorqueCommand | None = None
        self.core = self.make_core()
        self._imu, self._gait, self._tau, self._des = LatestInput(), LatestInput(), LatestInput(), LatestInput()
        self.ticks = 0
        self.bad_ticks = 0
        self.status_counts: dict[str, int] = {}
        self.last_reason = ""
        self.last_status = ""
        self._compute = deque(maxlen=2000)   # [s] per-tick compute time (callback entry to publish)
        self._iters = deque(maxlen=2000)
        self.pub = self.create_publisher(JointTorqueCommand, "joint_torque_cmd", COMMAND_QOS)
        self.diag_pub = self.create_publisher(DiagnosticArray, "diagnostics", 10)
        self.create_subscription(JointState, "joint_states", self._on_joint_states, self._qos)
        if self.needs_estimate or self._gate is not None:
            self.create_subscription(Imu, "imu", self._on_imu, self._qos)
            self.create_subscription(GaitState, "gait_state", self._on_gait, self._qos)
            self.create_subscription(InteractionTorque, "interaction_torque", self._on_tau, self._qos)
            if self.use_desired or not self.needs_estimate:
                self.create_subscription(InteractionTorque, "interaction_torque_desired", self._on_des, self._qos)
        self.create_timer(float(period), self._publish_diagnostics)
        self.get_logger().info(f"{self.controller_name} controller ready: joint_states -> joint_torque_cmd "
                               f"(input sync {'exact' if self._gate is not None else 'latest'})")

    def make_core(self) -> Any:
        raise NotImplementedError

    # -- inputs ------------------------------------------------------------------------------------------------
    def _on_imu(self, msg: Imu) -> None:
        self._imu.set(stamp_seconds(msg.header.stamp), imu_pitch(msg))
        self._release()

    def _on_gait(self, msg: GaitState) -> None:
        self._gait.set(stamp_seconds(msg.header.stamp), gait_view(msg))
        self._release()

    def _on_tau(self, msg: InteractionTorque) -> None:
        self._tau.set(stamp_seconds(msg.header.stamp), interaction_array(msg, "interaction_torque"))
        self._release()

    def _on_des(self, msg: InteractionTorque) -> None:
        self._des.set(stamp_seconds(msg.header.stamp), interaction_array(msg, "interaction_torque_desired"))
        self._release()

    # -- exact input sync (lockstep) -----------------------------------------------------------------------------
    def _missing(self, t: float, t_prev: float | None) -> str:
        if not self._imu.has(t):
            return "imu"
        if t_prev is None:   # the first sample: answered once every upstream node has delivered its output of it
            t_prev = t
        for topic, inp, used in (("gait_state", self._gait, True), ("interaction_torque", self._tau, True),
                                 ("interaction_torque_desired", self._des, self.use_desired)):
            if not self.needs_estimate:   # no-drive only paces the chain: the upstream nodes that are running
                used = self.count_publishers(topic) > 0
            if used and not inp.has(t_prev):
                return topic
        return ""

    def _release(self) -> None:
        if self._gate is None:
            return
        for msg, t, t_prev, _late in self._gate.pop(time.monotonic(), self._missing):
            self._tick(msg, t, t_prev)

    # -- the tick ----------------------------------------------------------------------------------------------
    def _on_joint_states(self, msg: JointState) -> None:
        t = stamp_seconds(msg.header.stamp)
        offer_sample(self._gate, msg, t, time.monotonic(), self._tick, self._release, self._resend)

    def _resend(self) -> None:
        if self._last_msg is not None:
            self.pub.publish(self._last_msg)   # a re-sent sample: the same answer again, no second tick

    def _tick(self, msg: JointState, t: float, t_prev: float | None) -> None:
        t0 = time.perf_counter()
        cmd = self._compute_command(msg, t, t_prev)
        out = cmd.torque if cmd.status != STATUS_INVALID else np.zeros(4)
        self._last_msg = command_msg(out, msg.header.stamp, self.controller_name)
        self.pub.publish(self._last_msg)
        self._compute.append(time.perf_counter() - t0)
        self._account(cmd, msg.header.stamp)

    def _compute_command(self, msg: JointState, t: float, t_prev: float | None = None) -> TorqueCommand:
        """The command of one sample; in exact sync the imu stamped t and the other inputs stamped t_prev."""
        exact = self._gate is not None
        js = joint_state_arrays(msg)
        if isinstance(js, str):
            return TorqueCommand(np.zeros(4), STATUS_INVALID, reason=js)
        q, qd, effort = js
        if not self.needs_estimate:   # no-drive: zero whatever the other inputs say
            return self.core.update(None, None, None, None)
        imu, why = self._imu.get("imu", t, self.stale_timeout, at=t if exact else None)
        if why:
            return TorqueCommand(np.zeros(4), STATUS_INVALID, reason=why)
        sample = SensorSample(t, q, qd, effort, imu[0], imu[1])
        if exact and t_prev is None:   # as the batch pipeline: nothing from upstream before the first sample
            return TorqueCommand(np.zeros(4), STATUS_INVALID, reason="first sample: no gait state or estimate yet")
        at = t_prev if exact else None
        gait, why = self._gait.get("gait_state", t, self.stale_timeout, at=at)
        if not why:
            tau_int, why = self._tau.get("interaction_torque", t, self.stale_timeout, at=at)
            if why and gait.state == 0:   # FLIGHT: the estimator has no estimate; the core holds and decays
                tau_int, why = None, ""
        if not why:
            if self.use_desired:
                tau_des, why = self._des.get("interaction_torque_desired", t, self.stale_timeout, at=at)
            else:
                tau_des = np.zeros(5)
        if why:
            return TorqueCommand(np.zeros(4), STATUS_INVALID, reason=why)
        return self.core.update(sample, gait, tau_int, tau_des)

    def _account(self, cmd: TorqueCommand, stamp) -> None:
        self.ticks += 1
        self.status_counts[cmd.status] = self.status_counts.get(cmd.status, 0) + 1
        self._iters.append(cmd.qp_iterations)
        if cmd.status == STATUS_INVALID:
            self.bad_ticks += 1
        changed = (cmd.status != self.last_status) or (cmd.status != "ok" and cmd.reason != self.last_reason)
        if cmd.status != "ok":
            self.get_logger().warning(f"{cmd.status}: {cmd.reason}", throttle_duration_sec=1.0)
        self.last_status = cmd.status
        self.last_reason = cmd.reason if cmd.status != "ok" else self.last_reason
        if changed:
            self._publish_diagnostics(stamp, cmd)

    def _publish_diagnostics(self, stamp=None, cmd: TorqueCommand | None = None) -> None:
        status = cmd.status if cmd is not None else self.last_status
        if status == STATUS_INVALID:
            level, message = LEVEL_ERROR, f"bad input, zero torque: {cmd.reason if cmd else self.last_reason}"
        elif status == "fallback":
            level, message = LEVEL_WARN, f"fallback: {cmd.reason if cmd else self.last_reason}"
        elif status == "ok":
            level, message = LEVEL_OK, "ok"
        else:
            level, message = LEVEL_WARN, "waiting for joint_states"
        comp = np.array(self._compute) * 1e6 if self._compute else np.zeros(1)
        values: dict[str, object] = {
            "controller": self.controller_name, "ticks": self.ticks, "bad_input_ticks": self.bad_ticks,
            "last_reason": self.last_reason,
            "compute_us_median": f"{np.median(comp):.0f}", "compute_us_p99": f"{np.percentile(comp, 99):.0f}",
        }
        values.update({f"status_{k}": v for k, v in sorted(self.status_counts.items())})
        if self._gate is not None:
            values["sync_late_ticks"] = self._gate.summary()
        counters = getattr(self.core, "counters", None)
        if counters is not None:
            values.update({"qp_ok": counters.ok, "qp_slack_fallback": counters.slack,
                           "qp_hold_fallback": counters.hold, "flight_ticks": counters.flight,
                           "qp_last_failure": counters.last_failure,
                           "qp_iterations_median": f"{np.median(self._iters) if self._iters else 0:.0f}"})
        if stamp is None:
            stamp = self.get_clock().now().to_msg()
        self.diag_pub.publish(diagnostics_msg(stamp, f"{self.get_name()}: {self.controller_name}", level, message,
                                              values))
