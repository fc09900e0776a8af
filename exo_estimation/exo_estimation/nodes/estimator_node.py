"""estimator_node: the interaction-torque estimator (exo_estimation.core.estimator, WECC spec §3.4) as a thin node.

    ros2 run exo_estimation estimator_node --ros-args --params-file $(exo_config)/params/estimator.yaml

Subscribes ``joint_states`` (sensor_msgs/JointState, by joint name), ``imu`` (backpack pitch about z and its rate),
``foot_force/left`` / ``foot_force/right`` (gamma (18) of the same sample) and ``gait_state``, all SENSOR_QOS;
publishes ``interaction_torque`` (exo_msgs/InteractionTorque, SENSOR_QOS) once per joint_states sample, stamped
with that sample's stamp, and ``diagnostics``.

Timing: the tick is the joint_states callback. The other inputs are the latest received; their stamps must be
within ``stale_timeout`` of the joint_states stamp (gait_state comes one hop later, so it is normally one tick old;
alpha and the state come from it, gamma from the foot force of the sample itself).

Bad input (NaN/inf, wrong or missing joint names, an unusable or missing gait state, stale or missing imu / foot
forces, FLIGHT): the node publishes ``valid = false`` with zero torque for that sample (so consumers know at once,
without waiting for a timeout) and says why on ``diagnostics``. The low-pass restarts from the first good sample.
If joint_states itself stops there is no tick: the diagnostics timer reports it and consumers see the estimate go
stale.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
from exo_common.node_util import SENSOR_QOS, ParameterError, declare, declare_input_sync, run_node
from exo_common.samples import SensorSample
from exo_common.sensor_io import LatestInput, offer_sample
from geometry_msgs.msg import WrenchStamped
from rclpy.node import Node
from sensor_msgs.msg import Imu, JointState

from exo_estimation.core.estimator import EstimatorParams, InteractionTorqueEstimator
from exo_estimation.core.gait import FLIGHT
from exo_estimation.core.model import ExoModel, ModelError
from exo_estimation.nodes.health import Health
from exo_estimation.nodes.msg_io import (
    check_message_constants,
    foot_force,
    gait_from_msg,
    imu_pitch,
    interaction_msg,
    joint_state_arrays,
    stamp_seconds,
)
from exo_msgs.msg import GaitState, InteractionTorque

NODE_NAME = "estimator_node"


def declare_model(node: Node) -> ExoModel:
    path = declare(node, "urdf_path", "", "URDF of the exo model; empty = exo_config's urdf/exo.urdf", read_only=True)
    thigh = declare(node, "thigh_length", [0.39, 0.39], "thigh lengths hip->knee [m] (left, right)", read_only=True)
    shank = declare(node, "shank_length", [0.40, 0.40], "shank lengths knee->ankle [m] (left, right)",
                    read_only=True)
    try:
        return ExoModel.from_urdf(path or None, thigh_length=tuple(thigh), shank_length=tuple(shank))
    except (ModelError, OSError) as exc:
        raise ParameterError(f"exo model: {exc}") from exc


def declare_estimator_params(node: Node) -> EstimatorParams:
    d = EstimatorParams()
    mode = declare(node, "mode", "whole_body", "whole_body ((15) single stance, (19) double stance) or simplified "
                   "(per-leg (20), sign corrected)", choices=("whole_body", "simplified"), read_only=True)
    try:
        return EstimatorParams(
            use_simplified=(mode == "simplified"),
            gamma_zero=declare(node, "gamma_zero", d.gamma_zero,
                               "(19) with gamma = 0 (no horizontal GRF sensing, e.g. insoles)", read_only=True),
            lowpass_hz=declare(node, "lowpass_hz", d.lowpass_hz,
                               "[Hz] first-order low-pass on the estimate, 0 = off. Not in the paper: needed for the "
                               "WECC loop at 333 Hz with a one-cycle delay (DESIGN.md)", lo=0.0, hi=1000.0,
                               read_only=True),
            max_gap=declare(node, "max_gap", d.max_gap, "[s] a longer gap between samples restarts the low-pass",
                            lo=1e-3, hi=10.0, read_only=True),
        )
    except ValueError as exc:
        raise ParameterError(str(exc)) from exc


class EstimatorNode(Node):
    """Composable: pass ``context=`` (and any other rclpy Node keyword) to run it in a shared executor."""

    def __init__(self, node_name: str = NODE_NAME, **kwargs: Any) -> None:
        super().__init__(node_name, **kwargs)
        check_message_constants()
        self.model = declare_model(self)
        self.params = declare_estimator_params(self)
        self.stale_timeout = declare(self, "stale_timeout", 0.05, "[s] inputs whose stamp is further than this from "
                                     "the joint_states stamp are stale (estimate published invalid)", lo=1e-3,
                                     hi=10.0, read_only=True)
        self.gamma_max = declare(self, "gamma_max", 1.0, "|gamma| clip of (18) (as in gait_state_node)", lo=0.0,
                                 hi=100.0, read_only=True)
        period = declare(self, "diagnostics_period", 1.0, "[s] period of the diagnostics summary", lo=0.05, hi=60.0,
                         read_only=True)
        self._gate, self._qos = declare_input_sync(
            self, "the imu and foot forces of the same sample and the gait state of the previous one", self._release)
        self._last_msg = None
        self.core = InteractionTorqueEstimator(self.model, self.params)
        self.health = Health(self, NODE_NAME, period)
        self.health.extra["mode"] = "simplified" if self.params.use_simplified else "whole_body"
        self._imu, self._gait, self._left, self._right = LatestInput(), LatestInput(), LatestInput(), LatestInput()
        self._last_js = time.monotonic()
        self._got_js = False
        self.pub = self.create_publisher(InteractionTorque, "interaction_torque", SENSOR_QOS)
        self.create_subscription(JointState, "joint_states", self._on_joint_states, self._qos)
        self.create_subscription(Imu, "imu", self._on_imu, self._qos)
        self.create_subscription(GaitState, "gait_state", self._on_gait, self._qos)
        self.create_subscription(WrenchStamped, "foot_force/left", self._on_left, self._qos)
        self.create_subscription(WrenchStamped, "foot_force/right", self._on_right, self._qos)
        self.create_timer(max(self.stale_timeout, 0.02), self._watchdog)
        self.get_logger().info(f"estimator ready ({self.health.extra['mode']}, gamma_zero={self.params.gamma_zero}, "
                               f"lowpass {self.params.lowpass_hz} Hz): joint_states -> interaction_torque")

    # -- inputs ------------------------------------------------------------------------------------------------
    def _on_imu(self, msg: Imu) -> None:
        self._imu.set(stamp_seconds(msg.header.stamp), imu_pitch(msg))
        self._release()

    def _on_gait(self, msg: GaitState) -> None:
        self._gait.set(stamp_seconds(msg.header.stamp), msg)
        self._release()

    def _on_left(self, msg: WrenchStamped) -> None:
        self._left.set(stamp_seconds(msg.header.stamp), foot_force(msg, "left"))
        self._release()

    def _on_right(self, msg: WrenchStamped) -> None:
        self._right.set(stamp_seconds(msg.header.stamp), foot_force(msg, "right"))
        self._release()

    # -- exact input sync (lockstep) -----------------------------------------------------------------------------
    def _missing(self, t: float, t_prev: float | None) -> str:
        if not self._imu.has(t):
            return "imu"
        if not self.params.gamma_zero:
            if not self._left.has(t):
                return "foot_force/left"
            if not self._right.has(t):
                return "foot_force/right"
        # the first sample: estimated once the gait-state machine has delivered its state of it (connected)
        return "" if self._gait.has(t if t_prev is None else t_prev) else "gait_state"

    def _release(self) -> None:
        if self._gate is None:
            return
        for msg, t, t_prev, _late in self._gate.pop(time.monotonic(), self._missing):
            self._tick(msg, t, t_prev)
        self.health.extra["sync_late_samples"] = self._gate.summary()

    # -- the tick ----------------------------------------------------------------------------------------------
    def _on_joint_states(self, msg: JointState) -> None:
        self._last_js = time.monotonic()
        self._got_js = True
        t = stamp_seconds(msg.header.stamp)
        offer_sample(self._gate, msg, t, time.monotonic(), self._tick, self._release, self._resend)

    def _resend(self) -> None:
        if self._last_msg is not None:
            self.pub.publish(self._last_msg)   # a re-sent sample: the same estimate again (heals a lost first one)

    def _tick(self, msg: JointState, t: float, t_prev: float | None) -> None:
        t0 = time.perf_counter()
        est, state, why = self._estimate(msg, t, t_prev)
        self._last_msg = interaction_msg(est, state, msg.header.stamp)
        self.pub.publish(self._last_msg)
        self.health.compute.append(time.perf_counter() - t0)
        if why:
            self.health.bad(why)
        else:
            self.health.ok()

    def _estimate(self, msg: JointState, t: float, t_prev: float | None = None):
        """(estimate or None, gait state, reason it is invalid or ''); in exact sync the sensors stamped t and the
        gait state stamped t_prev."""
        now = t if self._gate is not None else None
        if now is not None and t_prev is None:   # as the batch pipeline: no gait state before the first sample
            gmsg, why = None, "first sample: no gait state yet"
        else:
            gmsg, why = self._gait.get("gait_state", t, self.stale_timeout,
                                       at=t_prev if self._gate is not None else None)
        state = int(gmsg.state) if gmsg is not None else FLIGHT
        if not why:
            js = joint_state_arrays(msg)
            why = js if isinstance(js, str) else ""
        if not why:
            imu, why = self._imu.get("imu", t, self.stale_timeout, at=now)
        grf_l = grf_r = np.zeros(2)
        if not why and not self.params.gamma_zero:
            grf_l, why = self._left.get("foot_force/left", t, self.stale_timeout, at=now)
            if not why:
                grf_r, why = self._right.get("foot_force/right", t, self.stale_timeout, at=now)
        if why:
            self.core.reset()
            return None, state, why
        gait = gait_from_msg(gmsg, t, None if self.params.gamma_zero else grf_l, self.gamma_max)
        if isinstance(gait, str):
            self.core.reset()
            return None, state, gait
        q, qd, effort = js
        sample = SensorSample(t, q, qd, effort, imu[0], imu[1], grf_l, grf_r)
        est = self.core.update(sample, gait)
        return est, state, est.reason

    def _watchdog(self) -> None:
        idle = time.monotonic() - self._last_js
        if not self._got_js:
            self.health.waiting("no joint_states received")
        elif idle > 2.0 * self.stale_timeout:
            self.health.waiting(f"joint_states stale: none for {idle:.2f} s (no estimate published)")


def main(args: list[str] | None = None) -> int:
    return run_node(EstimatorNode, args, executor="events")


if __name__ == "__main__":
    raise SystemExit(main())
