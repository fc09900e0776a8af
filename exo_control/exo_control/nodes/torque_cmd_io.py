"""The one place exo_control converts ROS messages to core values and back (STYLE.md).

Every parser returns the value, or a string saying why the message cannot be used (bad data never raises here).
"""

from __future__ import annotations

import math

import numpy as np
from exo_common.diagnostics import LEVEL_ERROR, LEVEL_OK, LEVEL_WARN, diagnostics_msg  # noqa: F401 (re-exported)
from exo_common.joints import JOINT_NAMES
from exo_common.sensor_io import imu_pitch, joint_state_arrays, stamp_seconds  # noqa: F401 (re-exported)

from exo_control.core.torque_cmd import GaitView
from exo_msgs.msg import GaitState, InteractionTorque, JointTorqueCommand


def gait_view(msg: GaitState) -> GaitView | str:
    view = GaitView(int(msg.state), bool(msg.left_stance), bool(msg.right_stance), float(msg.alpha),
                    float(msg.gamma), float(msg.time_in_state))
    if not view.is_valid():
        return f"gait_state invalid (state {msg.state}, alpha {msg.alpha})"
    return view


def interaction_array(msg: InteractionTorque, what: str) -> np.ndarray | str:
    if not msg.valid:
        return f"{what} marked invalid by its publisher"
    a = np.asarray(msg.torque, dtype=float)
    if a.shape != (5,) or not math.isfinite(float(a.sum())):
        return f"{what} has NaN/inf or is not 5 values"
    return a


def interaction_msg(torque: np.ndarray, valid: bool, gait_state: int, stamp) -> InteractionTorque:
    msg = InteractionTorque()
    msg.header.stamp = stamp
    msg.torque = [float(v) for v in (torque if valid else np.zeros(5))]
    msg.valid = bool(valid)
    msg.gait_state = int(gait_state) & 0xFF
    return msg


def command_msg(torque: np.ndarray, stamp, source: str) -> JointTorqueCommand:
    """JointTorqueCommand for all four joints, stamped with the sensor sample it was computed from."""
    msg = JointTorqueCommand()
    msg.header.stamp = stamp
    msg.name = list(JOINT_NAMES)
    msg.torque = [float(v) for v in torque]
    msg.source = source
    return msg


def zero_command_msg(stamp, source: str) -> JointTorqueCommand:
    return command_msg(np.zeros(len(JOINT_NAMES)), stamp, source)
