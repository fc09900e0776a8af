"""Sensor messages <-> arrays, the one shared place for the standard sensor topics (no core imports rclpy;
this module only needs the message classes).

Parsers return the value, or a string saying why the message cannot be used (bad data never raises here).
Builders make the messages the simulator and the CAN bridge publish, so both speak exactly the same topics.
"""

from __future__ import annotations

import math

import numpy as np
from geometry_msgs.msg import WrenchStamped
from sensor_msgs.msg import Imu, JointState

from exo_common.joints import JOINT_NAMES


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


def joint_state_msg(stamp, q, qd, effort, frame_id: str = "") -> JointState:
    msg = JointState()
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.name = list(JOINT_NAMES)
    msg.position = [float(v) for v in q]
    msg.velocity = [float(v) for v in qd]
    msg.effort = [float(v) for v in effort]
    return msg


def imu_msg(stamp, pitch: float, pitch_rate: float, frame_id: str = "backpack") -> Imu:
    """Backpack IMU: orientation = rotation about z by the pitch, angular_velocity.z = pitch rate."""
    msg = Imu()
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.orientation.w = math.cos(0.5 * pitch)
    msg.orientation.z = math.sin(0.5 * pitch)
    msg.angular_velocity.z = float(pitch_rate)
    return msg


def wrench_msg(stamp, force_xy, frame_id: str) -> WrenchStamped:
    """Foot force [F_x forward, F_y up] in N."""
    msg = WrenchStamped()
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.wrench.force.x = float(force_xy[0])
    msg.wrench.force.y = float(force_xy[1])
    return msg


class LatestInput:
    """The latest message of one input of a node: its stamp and value, or why it is unusable (stale or bad data
    is reported by :meth:`get`, never returned as a value)."""

    __slots__ = ("stamp", "value", "error")

    def __init__(self) -> None:
        self.stamp: float | None = None
        self.value = None
        self.error = ""

    def set(self, stamp: float, parsed) -> None:
        """Store a parser's result: the value, or the string saying why the message is unusable."""
        self.stamp = stamp
        if isinstance(parsed, str):
            self.value, self.error = None, parsed
        else:
            self.value, self.error = parsed, ""

    def get(self, what: str, t: float, timeout: float) -> tuple[object, str]:
        """(value, "") when fresh relative to ``t`` within ``timeout`` s, else (None, why)."""
        if self.stamp is None:
            return None, f"no {what} received"
        if self.error:
            return None, self.error
        age = t - self.stamp
        if not math.isfinite(age) or abs(age) > timeout:
            return None, f"{what} stale ({age * 1e3:.0f} ms vs joint_states)"
        return self.value, ""
