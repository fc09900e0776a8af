"""The one place exo_control converts ROS messages to core values and back (STYLE.md).

Every parser returns the value, or a string saying why the message cannot be used (bad data never raises here).
"""

from __future__ import annotations

import math

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from exo_common.joints import JOINT_NAMES
from sensor_msgs.msg import Imu, JointState

from exo_control.core.torque_cmd import GaitView
from exo_msgs.msg import GaitState, InteractionTorque, JointTorqueCommand


def stamp_seconds(stamp) -> float:
    return float(stamp.sec) + 1e-9 * float(stamp.nanosec)


def joint_state_arrays(msg: JointState) -> tuple[np.ndarray, np.ndarray, np.ndarray] | str:
    """(q, qd, effort) in exo_common.joints order, found by name; or why the message is unusable."""
    names = list(msg.name)
    missing = [n for n in JOINT_NAMES if n not in names]
    if missing:
        return f"joint_states lacks joint(s) {', '.join(missing)} (has: {', '.join(names) or 'none'})"
    if len(set(names)) != len(names):
        return "joint_states has duplicate joint names"
    n = len(names)
    if len(msg.position) != n or len(msg.velocity) != n or len(msg.effort) != n:
        return (f"joint_states lengths differ: {n} names, {len(msg.position)} positions, {len(msg.velocity)} "
                f"velocities, {len(msg.effort)} efforts")
    idx = [names.index(j) for j in JOINT_NAMES]
    q = np.asarray(msg.position, dtype=float)[idx]
    qd = np.asarray(msg.velocity, dtype=float)[idx]
    effort = np.asarray(msg.effort, dtype=float)[idx]
    if not math.isfinite(float(q.sum() + qd.sum() + effort.sum())):
        return "joint_states has NaN/inf"
    return q, qd, effort


def imu_pitch(msg: Imu) -> tuple[float, float] | str:
    """Backpack pitch θ0 (rotation about z, exo_common.joints convention) and its rate (angular_velocity.z)."""
    o = msg.orientation
    w, x, y, z = float(o.w), float(o.x), float(o.y), float(o.z)
    rate = float(msg.angular_velocity.z)
    if not all(math.isfinite(v) for v in (w, x, y, z, rate)):
        return "imu has NaN/inf"
    norm = math.sqrt(w * w + x * x + y * y + z * z)
    if not 0.5 < norm < 1.5:
        return f"imu orientation is not a unit quaternion (norm {norm:.3g})"
    pitch = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return pitch, rate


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


def diagnostics_msg(stamp, name: str, level: int, message: str, values: dict[str, object]) -> DiagnosticArray:
    arr = DiagnosticArray()
    arr.header.stamp = stamp
    st = DiagnosticStatus()
    st.level = bytes([level])   # diagnostic_msgs: byte
    st.name = name
    st.hardware_id = "exo"
    st.message = message
    st.values = [KeyValue(key=str(k), value=str(v)) for k, v in values.items()]
    arr.status = [st]
    return arr


def _level(v) -> int:
    return int.from_bytes(v, "little") if isinstance(v, bytes) else int(v)


LEVEL_OK = _level(DiagnosticStatus.OK)
LEVEL_WARN = _level(DiagnosticStatus.WARN)
LEVEL_ERROR = _level(DiagnosticStatus.ERROR)
