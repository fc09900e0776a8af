"""The one place exo_estimation converts ROS messages to core values and back (STYLE.md).

Every parser returns the value, or a string saying why the message cannot be used (bad data never raises here).
"""

from __future__ import annotations

import math

import numpy as np
from exo_common.diagnostics import LEVEL_ERROR, LEVEL_OK, LEVEL_WARN, diagnostics_msg  # noqa: F401 (re-exported)
from exo_common.sensor_io import foot_force, imu_pitch, joint_state_arrays, stamp_seconds  # noqa: F401 (re-exported)

from exo_estimation.core.estimator import TorqueEstimate
from exo_estimation.core.gait import DOUBLE_STANCE, FLIGHT, LEFT_STANCE, RIGHT_STANCE, GaitEstimate, gamma_from_grf
from exo_msgs.msg import GaitState, InteractionTorque

_STATES = (FLIGHT, LEFT_STANCE, RIGHT_STANCE, DOUBLE_STANCE)


def check_message_constants() -> None:
    """The core's gait-state numbers must equal exo_msgs/GaitState's (fail at start-up, not at run time)."""
    msg = (GaitState.FLIGHT, GaitState.LEFT_STANCE, GaitState.RIGHT_STANCE, GaitState.DOUBLE_STANCE)
    if msg != _STATES:
        raise RuntimeError(f"exo_msgs/GaitState constants {msg} differ from exo_estimation.core.gait {_STATES}")


def gait_msg(g: GaitEstimate, stamp) -> GaitState:
    msg = GaitState()
    msg.header.stamp = stamp
    msg.state = int(g.state)
    msg.left_stance = bool(g.left_stance)
    msg.right_stance = bool(g.right_stance)
    msg.alpha = float(g.alpha)
    msg.gamma = float(g.gamma)
    msg.left_force = float(g.left_force)
    msg.right_force = float(g.right_force)
    msg.time_in_state = float(g.time_in_state)
    return msg


def gait_from_msg(msg: GaitState, t: float, grf_left: np.ndarray | None, gamma_max: float) -> GaitEstimate | str:
    """The GaitEstimate of a gait_state message; gamma (18) recomputed from ``grf_left`` when given (the foot force
    of the joint_states sample itself: the gait_state message is normally one hop older)."""
    state = int(msg.state)
    alpha, gamma = float(msg.alpha), float(msg.gamma)
    if state not in _STATES:
        return f"gait_state has unknown state {state}"
    if not (math.isfinite(alpha) and 0.0 <= alpha <= 1.0 and math.isfinite(gamma)):
        return f"gait_state has alpha {alpha} / gamma {gamma} out of range"
    if grf_left is not None:
        gamma = gamma_from_grf(grf_left, gamma_max) if state == DOUBLE_STANCE else 0.0
    return GaitEstimate(t=t, state=state, left_stance=bool(msg.left_stance), right_stance=bool(msg.right_stance),
                        alpha=alpha, gamma=gamma, left_force=float(msg.left_force), right_force=float(msg.right_force),
                        time_in_state=float(msg.time_in_state), changed=False)


def interaction_msg(e: TorqueEstimate | None, gait_state: int, stamp) -> InteractionTorque:
    """InteractionTorque; an invalid (or missing) estimate is published as valid=false with zero torque."""
    msg = InteractionTorque()
    msg.header.stamp = stamp
    valid = e is not None and e.valid
    msg.torque = [float(v) for v in e.torque] if valid else [0.0] * 5
    msg.valid = bool(valid)
    msg.gait_state = int(gait_state) & 0xFF
    return msg
