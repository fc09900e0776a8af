"""Sensor messages <-> arrays, the one shared place for the standard sensor topics (no core imports rclpy;
this module only needs the message classes).

Parsers return the value, or a string saying why the message cannot be used (bad data never raises here).
Builders make the messages the simulator and the CAN bridge publish, so both speak exactly the same topics.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np
from geometry_msgs.msg import WrenchStamped
from sensor_msgs.msg import Imu, JointState

from exo_common.joints import JOINT_NAMES


def stamp_seconds(stamp) -> float:
    return float(stamp.sec) + 1e-9 * float(stamp.nanosec)


def ns_seconds(ns: int) -> float:
    """What ``stamp_seconds`` gives for a stamp of ``ns`` nanoseconds (a batch trial feeds its controllers the
    sample times the graph's nodes read from the headers)."""
    return float(ns // 1_000_000_000) + 1e-9 * float(ns % 1_000_000_000)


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


def pitch_quaternion(pitch: float) -> tuple[float, float]:
    """(z, w) of the unit quaternion of a rotation by ``pitch`` about z (x = y = 0), as the imu topic carries it."""
    return math.sin(0.5 * pitch), math.cos(0.5 * pitch)


def pitch_from_quaternion(w: float, x: float, y: float, z: float) -> float:
    """The rotation about z of a unit quaternion (the yaw formula in the sagittal frame)."""
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def pitch_round_trip(pitch: float) -> float:
    """The pitch a subscriber of the imu topic reads for ``pitch``: a batch trial feeds its controllers this value,
    so that it computes bit for bit what the node graph computes (the closed loop amplifies a 1e-16 difference)."""
    z, w = pitch_quaternion(pitch)
    return pitch_from_quaternion(w, 0.0, 0.0, z)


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
    return pitch_from_quaternion(w, x, y, z), rate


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
    msg.orientation.z, msg.orientation.w = pitch_quaternion(pitch)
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
    is reported by :meth:`get`, never returned as a value). The last ``depth`` messages are kept too, so that a
    node in ``input_sync: exact`` (lockstep) takes the one with the stamp it needs (see :class:`LockstepGate`)."""

    __slots__ = ("stamp", "value", "error", "_history")

    def __init__(self, depth: int = 16) -> None:
        self.stamp: float | None = None
        self.value = None
        self.error = ""
        self._history: deque = deque(maxlen=depth)

    def set(self, stamp: float, parsed) -> None:
        """Store a parser's result: the value, or the string saying why the message is unusable."""
        self.stamp = stamp
        if isinstance(parsed, str):
            self.value, self.error = None, parsed
        else:
            self.value, self.error = parsed, ""
        self._history.append((stamp, self.value, self.error))

    def has(self, stamp: float) -> bool:
        """True when a message stamped ``stamp`` (to 1 µs) is among the kept ones."""
        return any(abs(s - stamp) < _SAME_STAMP for s, _, _ in self._history)

    def get(self, what: str, t: float, timeout: float, at: float | None = None) -> tuple[object, str]:
        """(value, "") when fresh relative to ``t`` within ``timeout`` s, else (None, why). With ``at``: the message
        stamped ``at`` (exact input sync), or the latest one when it never arrived."""
        if at is not None:
            for s, value, error in reversed(self._history):
                if abs(s - at) < _SAME_STAMP:
                    return (None, error) if error else (value, "")
        if self.stamp is None:
            return None, f"no {what} received"
        if self.error:
            return None, self.error
        age = t - self.stamp
        if not math.isfinite(age) or abs(age) > timeout:
            return None, f"{what} stale ({age * 1e3:.0f} ms vs joint_states)"
        return self.value, ""


_SAME_STAMP = 1e-6   # [s] stamps are sample times of the same clock: equal when within 1 µs


class LockstepGate:
    """Input synchronisation of a node that ticks on joint_states, for ``input_sync: exact``.

    In simulated-time lockstep the simulator waits for the command of sample k before it steps, so a node can
    afford to wait for its other inputs instead of taking whatever arrived last: the sensor topics of the same
    sample (stamp t_k) and what the upstream nodes computed from the previous sample (stamp t_{k-1}, one hop of
    latency, as the batch pipeline ``exo_control.core.pipeline`` models it). Then the node graph computes the same
    numbers as the batch mode, whatever order DDS delivers the topics in. A tick waits at most ``max_wait`` s of
    wall time (an input that never comes, e.g. a lost sample), the first one ``first_wait`` s (discovery); then it
    runs on the latest inputs (``late``).

    ``push(item, t, now)`` queues a joint_states sample; ``pop(now, missing)`` returns, in order, the queued
    ``(item, t, t_prev, late)`` whose inputs are complete (``missing(t, t_prev)`` names the first input not yet
    there, or returns "") or whose wait has expired; ``t_prev`` is the stamp of the sample ticked before (None
    for the first). ``late`` counts the expired waits per missing input."""

    def __init__(self, max_wait: float, first_wait: float = 30.0) -> None:
        self.max_wait = float(max_wait)
        self.first_wait = float(first_wait)   # the first sample also waits for the upstream nodes to connect
        self._queue: deque = deque()
        self.prev_stamp: float | None = None
        self.late: dict[str, int] = {}
        self._last_pushed: float | None = None
        self.last_late: tuple[str, float, float | None, float] | None = None

    def push(self, item, t: float, now: float) -> bool:
        """Queue a sample; False (not queued) for a repeat of the last pushed stamp (the simulator re-sends its
        first sample until a command answers it: the node must not tick twice on one sample)."""
        if self._last_pushed is not None and abs(t - self._last_pushed) < _SAME_STAMP:
            return False
        self._last_pushed = t
        self._queue.append((item, t, now))
        return True

    def pop(self, now: float, missing) -> list[tuple]:
        out = []
        while self._queue:
            item, t, since = self._queue[0]
            what = missing(t, self.prev_stamp)
            if what and now - since < (self.max_wait if self.prev_stamp is not None else self.first_wait):
                break
            self._queue.popleft()
            if what:
                self.late[what] = self.late.get(what, 0) + 1
                self.last_late = (what, t, self.prev_stamp, now - since)
            out.append((item, t, self.prev_stamp, bool(what)))
            self.prev_stamp = t
        return out

    def summary(self) -> str:
        """'0', or the late ticks per missing input, e.g. 'gait_state 3, imu 1'."""
        if not self.late:
            return "0"
        what, t, t_prev, waited = self.last_late
        return ", ".join(f"{k} {v}" for k, v in sorted(self.late.items())) + \
            f" (last: {what} for the sample at {t:.3f} s, previous {t_prev if t_prev is None else round(t_prev, 3)}" \
            f", after {waited:.2f} s)"


def offer_sample(gate: LockstepGate | None, item, t: float, now: float, tick, release, resend) -> None:
    """A node's joint_states sample: without a gate (``input_sync: latest``) ``tick(item, t, None)`` at once; with
    one, queue it and ``release()`` what is complete, or, for a re-sent sample (the stamp last ticked), ``resend()``
    the answer already given, so that the node never ticks twice on one sample."""
    if gate is None:
        tick(item, t, None)
    elif gate.push(item, t, now):
        release()
    elif gate.prev_stamp == t:
        resend()
