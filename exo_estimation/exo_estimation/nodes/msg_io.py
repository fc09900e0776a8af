"""The one place exo_estimation converts ROS messages to core values and back (STYLE.md).

Every parser returns the value, or a string saying why the message cannot be used (bad data never raises here).
"""

from __future__ import annotations

import math

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from exo_common.joints import JOINT_NAMES
from geometry_msgs.msg import WrenchStamped
from sensor_msgs.msg import Imu, JointState

from exo_estimation.core.estimator import TorqueEstimate
from exo_estimation.core.gait import DOUBLE_STANCE, FLIGHT, LEFT_STANCE, RIGHT_STANCE, GaitEstimate, gamma_from_grf
from exo_msgs.msg import GaitState, InteractionTorque

_STATES = (FLIGHT, LEFT_STANCE, RIGHT_STANCE, DOUBLE_STANCE)


def check_message_constants() -> None:
    """The core's gait-state numbers must equal exo_msgs/GaitState's (fail at start-up, not at run time)."""
    msg = (GaitState.FLIGHT, GaitState.LEFT_STANCE, GaitState.RIGHT_STANCE, GaitState.DOUBLE_STANCE)
    if msg != _STATES:
        raise RuntimeError(f"exo_msgs/GaitState constants {msg} differ from exo_estimation.core.gait {_STATES}")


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
    if not math.isfinite(float(q @ q + qd @ qd + effort @ effort)):
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(qd)) and np.all(np.isfinite(effort))):
            return "joint_states has NaN/inf"
    return q, qd, effort


def imu_pitch(msg: Imu) -> tuple[float, float] | str:
    """Backpack pitch theta0 (rotation about z, exo_common.joints convention) and its rate (angular_velocity.z)."""
    o = msg.orientation
    w, x, y, z = float(o.w), float(o.x), float(o.y), float(o.z)
    rate = float(msg.angular_velocity.z)
    if not all(math.isfinite(v) for v in (w, x, y, z, rate)):
        return "imu has NaN/inf"
    norm = math.sqrt(w * w + x * x + y * y + z * z)
    if not 0.5 < norm < 1.5:
        return f"imu orientation is not a unit quaternion (norm {norm:.3g})"
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z)), rate


def foot_force(msg: WrenchStamped, side: str) -> np.ndarray | str:
    """[F_x forward, F_y up] in N of one foot, or why it is unusable."""
    fx, fy = float(msg.wrench.force.x), float(msg.wrench.force.y)
    if not (math.isfinite(fx) and math.isfinite(fy)):
        return f"foot_force/{side} has NaN/inf"
    return np.array([fx, fy])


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


def _level(v) -> int:
    return int.from_bytes(v, "little") if isinstance(v, bytes) else int(v)


LEVEL_OK = _level(DiagnosticStatus.OK)
LEVEL_WARN = _level(DiagnosticStatus.WARN)
LEVEL_ERROR = _level(DiagnosticStatus.ERROR)


def diagnostics_msg(stamp, name: str, level: int, message: str, values: dict[str, object]) -> DiagnosticArray:
    arr = DiagnosticArray()
    arr.header.stamp = stamp
    st = DiagnosticStatus()
    st.level = bytes([level])  # diagnostic_msgs: byte
    st.name = name
    st.hardware_id = "exo"
    st.message = message
    st.values = [KeyValue(key=str(k), value=str(v)) for k, v in values.items()]
    arr.status = [st]
    return arr
