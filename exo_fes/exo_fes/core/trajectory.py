"""Desired hip/knee trajectories for treadmill walking (hybrid FES spec §4, D13).

The paper records each participant's passive-mode walk and smooths it; without recordings we use the spec's
normative slow-walking table (degrees, flexion positive, % of the right gait cycle), fitted by least squares with
a Fourier series (8 harmonics), time-scaled by the stride period T (2.0 s at 0.8 mph, 3.1 s at 0.5 mph). The left
leg is the same profile shifted by T/2.

Indexing:
- ``time`` (the paper): φ = ((t − t0) mod T)/T, a pure function of time;
- ``phase`` (option): φ from a gait-phase estimate given by the caller (e.g. time since the last right heel strike
  over the measured stride period), clipped to [0, 1).

Output in this project's convention and order: [left_hip, left_knee, right_hip, right_knee], radians, hip flexion
positive, knee flexion NEGATIVE.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

MPH = 0.44704  # [m/s]
#: spec §4 normative table, φ = 0, 5, ..., 95 % of the right gait cycle; degrees, flexion positive
NORMATIVE_PHASE = np.arange(0.0, 1.0, 0.05)
NORMATIVE_HIP_DEG = np.array([28, 27, 25, 22, 17, 13, 8, 3, -2, -6, -9, -8, -2, 7, 15, 22, 27, 30, 30, 29], float)
NORMATIVE_KNEE_DEG = np.array([3, 10, 16, 18, 17, 14, 10, 7, 5, 6, 9, 16, 27, 41, 54, 60, 57, 46, 30, 13], float)
#: default stride period per speed (spec §4)
STRIDE_PERIOD = {0.5: 3.1, 0.8: 2.0}


@dataclass(frozen=True, slots=True)
class FourierSeries:
    """x(φ) = a0 + Σ_n a_n cos(2πnφ) + b_n sin(2πnφ), φ in cycles."""

    a0: float
    a: np.ndarray
    b: np.ndarray

    @staticmethod
    def fit(phase: np.ndarray, values: np.ndarray, harmonics: int = 8) -> "FourierSeries":
        """Least-squares fit of samples at ``phase`` (cycles); needs at least 2·harmonics + 1 samples."""
        phase = np.asarray(phase, float)
        values = np.asarray(values, float)
        if phase.shape != values.shape or phase.size < 2 * harmonics + 1:
            raise ValueError(f"Fourier fit: need >= {2 * harmonics + 1} matching samples, got {phase.size}")
        n = np.arange(1, harmonics + 1)
        w = 2.0 * np.pi * np.outer(phase, n)
        basis = np.hstack([np.ones((phase.size, 1)), np.cos(w), np.sin(w)])
        coef, *_ = np.linalg.lstsq(basis, values, rcond=None)
        return FourierSeries(float(coef[0]), coef[1:harmonics + 1], coef[harmonics + 1:])

    def eval(self, phase: float) -> tuple[float, float, float]:
        """Value and its first and second derivatives with respect to phase (per cycle, per cycle²)."""
        x, dx, ddx = self.a0, 0.0, 0.0
        for i in range(self.a.size):
            n = i + 1
            w = 2.0 * math.pi * n
            c, s = math.cos(w * phase), math.sin(w * phase)
            a, b = self.a[i], self.b[i]
            x += a * c + b * s
            dx += w * (-a * s + b * c)
            ddx -= w * w * (a * c + b * s)
        return x, dx, ddx


@dataclass(frozen=True, slots=True)
class ReferenceSample:
    """Desired joint state at one instant, [LH, LK, RH, RK] in rad, rad/s, rad/s²."""

    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    phase: float  # [0, 1) phase of the right gait cycle (0 = right heel strike)


class GaitReference:
    """q_d(t), q̇_d(t), q̈_d(t) for both legs from one Fourier-fitted normative (or recorded) cycle."""

    def __init__(self, period: float, hip_deg: np.ndarray = NORMATIVE_HIP_DEG,
                 knee_deg: np.ndarray = NORMATIVE_KNEE_DEG, phase: np.ndarray = NORMATIVE_PHASE,
                 harmonics: int = 8, indexing: str = "time", knee_scale: float = 1.0, t0: float = 0.0,
                 joints: list[FourierSeries] | None = None) -> None:
        if not (math.isfinite(period) and period > 0.2):
            raise ValueError(f"GaitReference: stride period must be > 0.2 s, got {period}")
        if indexing not in ("time", "phase"):
            raise ValueError(f"GaitReference: indexing must be 'time' or 'phase', got {indexing!r}")
        self.period = float(period)
        self.indexing = indexing
        self.t0 = float(t0)
        if joints is not None:  # one series per joint, project convention, phase 0 = this reference's t0
            if len(joints) != 4:
                raise ValueError("GaitReference: need 4 joint series")
            self._joints = [(joints[j], 0.0, 1.0) for j in range(4)]
        else:
            hip = FourierSeries.fit(phase, np.radians(hip_deg), harmonics)
            knee = FourierSeries.fit(phase, np.radians(knee_deg) * knee_scale, harmonics)  # flexion positive
            # left leg half a cycle behind the right one; knee flexion is NEGATIVE in this project
            self._joints = [(hip, 0.5, 1.0), (knee, 0.5, -1.0), (hip, 0.0, 1.0), (knee, 0.0, -1.0)]
        nh = max(js[0].a.size for js in self._joints)
        self._w = 2.0 * np.pi * np.arange(1, nh + 1)
        pad = [np.pad(js[0].a, (0, nh - js[0].a.size)) for js in self._joints]
        padb = [np.pad(js[0].b, (0, nh - js[0].b.size)) for js in self._joints]
        self._A, self._B = np.array(pad), np.array(padb)
        self._Aw, self._Bw = self._A * self._w, self._B * self._w
        self._Aww, self._Bww = self._Aw * self._w, self._Bw * self._w
        self._a0 = np.array([js[0].a0 for js in self._joints])
        self._off = np.array([js[1] for js in self._joints])
        self._sign = np.array([js[2] for js in self._joints])

    @staticmethod
    def from_cycle(period: float, q_cycle: np.ndarray, harmonics: int = 8, indexing: str = "time",
                   t0: float = 0.0) -> "GaitReference":
        """Reference from a recorded cycle (D13): ``q_cycle`` [N, 4] rad in this project's convention, sampled
        at N equal phase steps from t0 (e.g. a passive-mode pre-trial, or a simulator's reference gait)."""
        q_cycle = np.asarray(q_cycle, float)
        if q_cycle.ndim != 2 or q_cycle.shape[1] != 4:
            raise ValueError("GaitReference.from_cycle: q_cycle must be [N, 4]")
        ph = np.arange(q_cycle.shape[0]) / q_cycle.shape[0]
        series = [FourierSeries.fit(ph, q_cycle[:, j], harmonics) for j in range(4)]
        return GaitReference(period, harmonics=harmonics, indexing=indexing, t0=t0, joints=series)

    @staticmethod
    def for_speed(speed_mph: float, **kw) -> "GaitReference":
        """Reference for 0.5 or 0.8 mph with the spec's default stride period (other speeds interpolated)."""
        if speed_mph in STRIDE_PERIOD:
            period = STRIDE_PERIOD[speed_mph]
        else:
            period = float(np.interp(speed_mph, [0.5, 0.8], [3.1, 2.0]))
        return GaitReference(kw.pop("period", period), **kw)

    def phase_at(self, t: float) -> float:
        """Time indexing (the paper): phase of the right leg's cycle at time t."""
        return ((t - self.t0) / self.period) % 1.0

    def sample(self, t: float, phase: float | None = None, phase_rate: float | None = None) -> ReferenceSample:
        """Desired state at time t; with indexing='phase' the caller's ``phase`` (and its rate [1/s]) is used."""
        if self.indexing == "phase" and phase is not None and math.isfinite(phase):
            ph = min(max(phase, 0.0), 1.0 - 1e-9)
            rate = phase_rate if phase_rate is not None and math.isfinite(phase_rate) else 1.0 / self.period
        else:
            ph = self.phase_at(t)
            rate = 1.0 / self.period
        # all four joints at once: x = a0 + Σ a_n cos(2πnφ) + b_n sin(2πnφ) and its phase derivatives
        arg = np.outer((ph - self._off) % 1.0, self._w)
        c, s_ = np.cos(arg), np.sin(arg)
        x = self._a0 + (self._A * c).sum(axis=1) + (self._B * s_).sum(axis=1)
        dx = (self._Bw * c).sum(axis=1) - (self._Aw * s_).sum(axis=1)
        ddx = -((self._Aww * c).sum(axis=1) + (self._Bww * s_).sum(axis=1))
        q = self._sign * x
        qd = self._sign * dx * rate
        qdd = self._sign * ddx * (rate * rate)
        return ReferenceSample(q, qd, qdd, ph)

    def bounds(self, n: int = 400) -> dict[str, float]:
        """max |q̇_d| and |q̈_d| over a cycle (spec §5 assumption 3)."""
        s = [self.sample(self.period * i / n) for i in range(n)]
        return {"qd_max": float(max(np.abs(x.qd).max() for x in s)),
                "qdd_max": float(max(np.abs(x.qdd).max() for x in s))}
