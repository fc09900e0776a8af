"""Safety rules S1-S11 of the hybrid FES spec §8, as small pure functions and tiny state holders (no rclpy).

The stimulator allocator (output layer) and the FES controller both use them; each rule has its own unit test.
Angles in this project's convention (knee flexion NEGATIVE): the spec's knee range [−5°, 90°] of flexion is the
project range q_knee ∈ [−90°, +5°].
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields
from typing import Any, Mapping

import numpy as np
from exo_common.joints import JOINT_NAMES, STIM_CHANNELS

PW_HARDWARE_MAX = 500.0   # [us] RehaStim / ScienceMode limit (spec §1)
PW_HARDWARE_MIN = 20.0    # [us] shortest non-zero pulse the stimulator produces
STIM_CURRENT_HARDWARE_MAX = 126.0  # [mA]


@dataclass(frozen=True, slots=True)
class SafetyLimits:
    """Every §8 value as a parameter, validated at start-up (``validate``)."""

    watchdog: float = 0.010            # S2 T_wd [s] stale sensor data / controller output
    current_max_hip: float = 10.0      # S3 I_max [A] (§10: 5 A cannot deliver the hip's swing torque)
    current_max_knee: float = 5.0      # S3 I_max [A]
    current_slew: float = 1000.0       # S3 [A/s] (§10: 100 A/s makes the sign-switching terms oscillate)
    current_stop_factor: float = 4.0   # S3 I_stop = factor · I_max (1.5 trips in normal swing with 0.4 A/unit)
    current_stop_hold: float = 0.050   # S3 t_hold [s]
    stim_current: float = 80.0         # S4 [mA] fixed amplitude
    stim_frequency: float = 60.0       # S4 [Hz] fixed frequency
    pw_max_left_quadriceps: float = 300.0   # S5 PW_max per muscle [us], <= 500
    pw_max_left_hamstrings: float = 300.0
    pw_max_right_quadriceps: float = 300.0
    pw_max_right_hamstrings: float = 300.0
    pw_min: float = 20.0               # S5 [us] 0 < pw < pw_min is sent as 0
    knee_flexion_min_deg: float = -5.0   # S7 spec knee range in FLEXION degrees (project: q_knee = −flexion)
    knee_flexion_max_deg: float = 90.0
    hip_min_deg: float = -30.0           # S7 hip range (flexion +)
    hip_max_deg: float = 50.0
    angle_margin_deg: float = 5.0
    error_max_deg: float = 30.0        # S8 E_max
    error_hold: float = 0.200          # S8 [s]
    tension_max: float = 300.0         # S10 F_max [N]
    tension_min_valid: float = -20.0   # S10 a load cell below this reads out of range [N]
    knee_torque_sensor_max: float = 400.0  # S10 (joint drives) |knee gauge torque| beyond the sensor range [N m]

    def validate(self) -> None:
        for f in fields(self):
            if not math.isfinite(getattr(self, f.name)):
                raise ValueError(f"safety: {f.name} must be finite")
        if self.watchdog <= 0 or self.error_hold <= 0 or self.current_stop_hold <= 0:
            raise ValueError("safety: watchdog, error_hold and current_stop_hold must be > 0")
        if min(self.current_max_hip, self.current_max_knee, self.current_slew) <= 0:
            raise ValueError("safety: current limits and slew must be > 0")
        if self.current_stop_factor < 1.0:
            raise ValueError("safety: current_stop_factor must be >= 1")
        if not 0 < self.stim_current <= STIM_CURRENT_HARDWARE_MAX:
            raise ValueError(f"safety: stim_current must be in (0, {STIM_CURRENT_HARDWARE_MAX}] mA")
        if not 0 < self.stim_frequency <= 100.0:
            raise ValueError("safety: stim_frequency must be in (0, 100] Hz")
        for pw in self.pw_max:
            if not self.pw_min <= pw <= PW_HARDWARE_MAX:
                raise ValueError(f"safety: PW_max must be in [{self.pw_min}, {PW_HARDWARE_MAX}] us, got {pw}")
        if not PW_HARDWARE_MIN <= self.pw_min <= PW_HARDWARE_MAX:
            raise ValueError("safety: pw_min must be within the stimulator's 20..500 us")
        if self.knee_flexion_min_deg >= self.knee_flexion_max_deg or self.hip_min_deg >= self.hip_max_deg:
            raise ValueError("safety: joint-angle limits must have min < max")
        if self.angle_margin_deg < 0 or self.error_max_deg <= 0 or self.tension_max <= 0:
            raise ValueError("safety: angle margin >= 0, error_max and tension_max > 0 needed")

    @property
    def pw_max(self) -> np.ndarray:
        return np.array([self.pw_max_left_quadriceps, self.pw_max_left_hamstrings, self.pw_max_right_quadriceps,
                         self.pw_max_right_hamstrings])

    @property
    def current_max(self) -> np.ndarray:
        """I_max per joint [LH, LK, RH, RK]."""
        return np.array([self.current_max_hip, self.current_max_knee, self.current_max_hip, self.current_max_knee])

    def joint_range(self) -> tuple[np.ndarray, np.ndarray]:
        """S7 (q_min − margin, q_max + margin) per joint in the project convention [rad]."""
        m = self.angle_margin_deg
        lo = np.radians([self.hip_min_deg - m, -self.knee_flexion_max_deg - m] * 2)
        hi = np.radians([self.hip_max_deg + m, -self.knee_flexion_min_deg + m] * 2)
        return lo, hi

    @staticmethod
    def from_dict(d: Mapping[str, Any] | None) -> "SafetyLimits":
        d = dict(d or {})
        names = {f.name for f in fields(SafetyLimits)}
        bad = set(d) - names
        if bad:
            raise ValueError(f"safety: unknown parameters {sorted(bad)}")
        lim = SafetyLimits(**{k: float(v) for k, v in d.items()})
        lim.validate()
        return lim

    def to_dict(self) -> dict[str, float]:
        return asdict(self)


class SafetyLatch:
    """S1: a latched stop. Once tripped it stays tripped until an explicit ``reset()``; never auto-resumes."""

    def __init__(self) -> None:
        self.tripped = False
        self.reasons: list[str] = []
        self.trip_time: float | None = None

    def trip(self, reason: str, t: float | None = None) -> None:
        if not self.tripped:
            self.trip_time = t
        self.tripped = True
        if reason not in self.reasons:
            self.reasons.append(reason)

    def reset(self) -> None:
        self.tripped = False
        self.reasons = []
        self.trip_time = None


def stale(now: float, last: float | None, timeout: float) -> bool:
    """S2: no fresh data for more than ``timeout`` (or never any)."""
    return last is None or not math.isfinite(now - last) or (now - last) > timeout


def non_finite(**arrays: Any) -> list[str]:
    """S11: one reason per named input that holds NaN/Inf."""
    out = []
    for name, a in arrays.items():
        v = np.asarray(a, dtype=float)
        if not np.all(np.isfinite(v)):
            out.append(f"non-finite value in {name}")
    return out


def joint_angle_violations(q: np.ndarray, limits: SafetyLimits) -> list[str]:
    """S7: joints outside the mechanical stops ± margin."""
    lo, hi = limits.joint_range()
    out = []
    for i, name in enumerate(JOINT_NAMES):
        if not lo[i] <= q[i] <= hi[i]:
            out.append(f"joint-angle limit on {name} ({math.degrees(q[i]):+.1f} deg)")
    return out


class HoldTimer:
    """A condition that must persist for ``hold`` seconds before it counts (S3 over-current, S8 runaway)."""

    def __init__(self, hold: float) -> None:
        self.hold = float(hold)
        self.since: float | None = None

    def update(self, t: float, condition: bool) -> bool:
        if not condition:
            self.since = None
            return False
        if self.since is None:
            self.since = t
        return (t - self.since) > self.hold - 1e-12


class TrackingErrorMonitor:
    """S8: |e_κ| > E_max for longer than the hold time (runaway)."""

    def __init__(self, limits: SafetyLimits) -> None:
        self.e_max = math.radians(limits.error_max_deg)
        self.timers = [HoldTimer(limits.error_hold) for _ in JOINT_NAMES]

    def update(self, t: float, e: np.ndarray) -> list[str]:
        out = []
        for i, name in enumerate(JOINT_NAMES):
            if self.timers[i].update(t, abs(e[i]) > self.e_max):
                out.append(f"tracking-error limit on {name} ({math.degrees(e[i]):+.1f} deg)")
        return out


class OverCurrentMonitor:
    """S3: a raw (pre-saturation) current command beyond I_stop for longer than t_hold."""

    def __init__(self, i_stop: np.ndarray, hold: float, names: tuple[str, ...]) -> None:
        self.i_stop = np.asarray(i_stop, float)
        self.names = names
        self.timers = [HoldTimer(hold) for _ in names]

    def update(self, t: float, raw: np.ndarray) -> list[str]:
        out = []
        for i, name in enumerate(self.names):
            if self.timers[i].update(t, abs(raw[i]) > self.i_stop[i]):
                out.append(f"over-current on {name} ({raw[i]:+.1f} A raw command)")
        return out


def tension_violations(tension: np.ndarray, limits: SafetyLimits, names: tuple[str, ...]) -> list[str]:
    """S10: a cable tension above F_max, or a load cell out of range."""
    out = []
    for i, name in enumerate(names):
        if tension[i] > limits.tension_max:
            out.append(f"cable tension on {name} ({tension[i]:.0f} N > {limits.tension_max:.0f} N)")
        elif tension[i] < limits.tension_min_valid:
            out.append(f"load cell {name} out of range ({tension[i]:.0f} N)")
    return out


def knee_torque_sensor_violations(tau_knee: np.ndarray, limits: SafetyLimits) -> list[str]:
    """S10 for joint drives: a knee torque reading beyond the sensor's plausible range."""
    return [f"knee torque sensor {leg} out of range ({tau_knee[i]:+.0f} N m)"
            for i, leg in enumerate(("left", "right")) if abs(tau_knee[i]) > limits.knee_torque_sensor_max]


def limit_pulse_widths(pw: np.ndarray, limits: SafetyLimits) -> tuple[np.ndarray, list[str]]:
    """S5 + S6: clamp to [0, PW_max], 0 < pw < pw_min → 0, never > 500 us; antagonists never both on."""
    reasons = []
    raw = np.asarray(pw, float)
    out = np.where(np.isfinite(raw), raw, 0.0)
    if not np.all(np.isfinite(raw)):
        reasons.append("non-finite pulse width")
    out = np.clip(out, 0.0, np.minimum(limits.pw_max, PW_HARDWARE_MAX))
    if np.any(out < raw - 1e-9):
        reasons.append("pulse width clamped to PW_max")
    out = np.where(out < limits.pw_min, 0.0, out)
    for a, b in ((0, 1), (2, 3)):
        if out[a] > 0.0 and out[b] > 0.0:
            reasons.append(f"antagonists {STIM_CHANNELS[a]} and {STIM_CHANNELS[b]} both commanded: both off")
            out[a] = out[b] = 0.0
    return out, reasons


class StartupSequencer:
    """S9 start-up order: stimulation off (e_s = u_s = 0) → kinematic loop → stiffness loop.

    ``update(t)`` returns (kinematic_on, stiffness_on) from the time since ``start(t0)``. Before start, both off.
    """

    OFF, KINEMATIC, STIFFNESS = "off", "kinematic", "stiffness"

    def __init__(self, kinematic_delay: float = 0.5, stiffness_delay: float = 4.0, stiffness: bool = True) -> None:
        if kinematic_delay < 0 or stiffness_delay < 0:
            raise ValueError("start-up: delays must be >= 0")
        self.kinematic_delay = float(kinematic_delay)
        self.stiffness_delay = float(stiffness_delay)
        self.stiffness = bool(stiffness)
        self.t0: float | None = None

    def start(self, t0: float) -> None:
        self.t0 = float(t0)

    def stop(self) -> None:
        self.t0 = None

    def phase(self, t: float) -> str:
        if self.t0 is None or t - self.t0 < self.kinematic_delay:
            return self.OFF
        if self.stiffness and t - self.t0 >= self.kinematic_delay + self.stiffness_delay:
            return self.STIFFNESS
        return self.KINEMATIC

    def update(self, t: float) -> tuple[bool, bool]:
        p = self.phase(t)
        return p != self.OFF, p == self.STIFFNESS
