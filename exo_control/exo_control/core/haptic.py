"""Haptic rendering: the desired interaction torque of a spring-damper per leg phase (spec/wecc.md §6, Table V).

    (28)  τ*_int = K (q − q*) + C q̇,   K, C diagonal, K₀ = C₀ = 0 (no backpack component)

The gains switch by each leg's phase (stance when its foot is in contact), then a first-order low-pass at 5 Hz
removes the jumps at the switches (§10 item 17: y ← y + a (x − y), a = 2π·dt·f_c / (2π·dt·f_c + 1), the form CORC
uses; the error metric uses this filtered τ*). The filter starts from zero, so rendering fades in. Transparency
mode: τ*_int = 0 for all 5 coordinates.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from exo_control.core.torque_cmd import gait_is_valid

MODES = ("transparency", "rendering")


@dataclass(frozen=True, slots=True)
class HapticParams:
    """Table V gains [Nm/rad, Nm s/rad], set points [deg] and the 5 Hz filter."""

    mode: str = "transparency"            # 'transparency' (τ* = 0) | 'rendering' (Table V)
    hip_stance_k: float = 50.0
    hip_stance_c: float = 10.0
    hip_swing_k: float = 30.0
    hip_swing_c: float = 6.0
    knee_stance_k: float = 30.0
    knee_stance_c: float = 6.0
    knee_swing_k: float = 25.0
    knee_swing_c: float = 5.0
    hip_q_star_deg: float = 25.0
    knee_q_star_deg: float = -45.0
    cutoff_hz: float = 5.0                # first-order low-pass; 0 = off
    dt: float = 0.003                     # [s] nominal period (first sample, or when no time is given)
    max_dt: float = 0.1                   # [s] longest time step the filter integrates at once (after a gap)

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise ValueError(f"haptic mode must be one of {MODES}, got {self.mode!r}")
        for f in fields(self):
            if f.name == "mode":
                continue
            v = float(getattr(self, f.name))
            if not math.isfinite(v):
                raise ValueError(f"haptic parameter {f.name} must be finite")
            if (f.name.endswith("_k") or f.name.endswith("_c") or f.name == "cutoff_hz") and v < 0:
                raise ValueError(f"haptic parameter {f.name} must be >= 0, got {v}")
        if self.dt <= 0 or self.max_dt <= 0:
            raise ValueError("haptic dt and max_dt must be > 0")

    @classmethod
    def from_dict(cls, d: dict[str, Any] | None) -> "HapticParams":
        names = {f.name for f in fields(cls)}
        return cls(**{k: v for k, v in (d or {}).items() if k in names})

    def gains(self, left_stance: bool, right_stance: bool) -> tuple[np.ndarray, np.ndarray]:
        """Table V diagonal K, C (5-vectors, backpack 0) for the legs' phases."""
        k = np.zeros(5)
        c = np.zeros(5)
        for (hip, knee), stance in (((1, 2), left_stance), ((3, 4), right_stance)):
            if stance:
                k[hip], c[hip], k[knee], c[knee] = (self.hip_stance_k, self.hip_stance_c, self.knee_stance_k,
                                                    self.knee_stance_c)
            else:
                k[hip], c[hip], k[knee], c[knee] = (self.hip_swing_k, self.hip_swing_c, self.knee_swing_k,
                                                    self.knee_swing_c)
        return k, c

    def q_star(self) -> np.ndarray:
        h, n = math.radians(self.hip_q_star_deg), math.radians(self.knee_q_star_deg)
        return np.array([0.0, h, n, h, n])


def lowpass_coefficient(dt: float, cutoff_hz: float) -> float:
    """a of the first-order IIR y ← y + a (x − y) (§10 item 17); 1 when the filter is off."""
    if cutoff_hz <= 0:
        return 1.0
    w = 2.0 * math.pi * dt * cutoff_hz
    return w / (w + 1.0)


class HapticRenderer:
    """``update(t, sample, gait) -> τ*_int (5)``. After a bad input (non-finite sample, missing gait) ``valid`` is
    False and the returned value is the held filter state (no new value derived from the bad data)."""

    def __init__(self, params: HapticParams | None = None) -> None:
        self.params = params or HapticParams()
        p = self.params
        self._q_star = p.q_star()
        self._transparency = p.mode == "transparency"
        # Table V gains for the four (left, right) phase combinations, built once, as plain floats
        self._gains = {(ls, rs): tuple(g.tolist() for g in p.gains(ls, rs)) for ls in (False, True)
                       for rs in (False, True)}
        self._q_star_list = self._q_star.tolist()
        self._a_nominal = lowpass_coefficient(p.dt, p.cutoff_hz)
        self._q5 = np.zeros(5)
        self._v5 = np.zeros(5)
        self.reset()

    def reset(self) -> None:
        self._y = np.zeros(5)
        self._t: float | None = None
        self.raw = np.zeros(5)          # (28) before the filter, for logs
        self.valid = True
        self.reason = ""

    @property
    def output(self) -> np.ndarray:
        return self._y.copy()

    def _vectors(self, sample: Any) -> tuple[list, list] | None:
        """(q5, v5) of the sample as plain floats, or None when malformed or not finite."""
        try:
            q, qd = sample.q, sample.qd
            q5, v5 = self._q5, self._v5
            q5[0] = sample.pitch
            q5[1:] = q
            v5[0] = sample.pitch_rate
            v5[1:] = qd
            if len(q) != 4 or len(qd) != 4:   # (one entry would broadcast)
                return None
        except (AttributeError, TypeError, ValueError):
            return None
        ql, vl = q5.tolist(), v5.tolist()
        if not math.isfinite(sum(ql) + sum(vl)):   # NaN/inf propagate through the sum
            return None
        return ql, vl

    def update(self, t: float | None, sample: Any, gait: Any) -> np.ndarray:
        p = self.params
        vectors = self._vectors(sample)
        ok = vectors is not None
        if t is not None and not math.isfinite(float(t)):
            ok = False
        if not ok or not gait_is_valid(gait):
            self.valid = False
            self.reason = "sensor sample has NaN/inf or is malformed" if not ok else "gait state missing or invalid"
            return self._y.copy()
        self.valid = True
        self.reason = ""
        if self._transparency:
            self.raw = np.zeros(5)
            self._y = np.zeros(5)
            self._t = t
            return np.zeros(5)
        q5, v5 = vectors
        k, c = self._gains[(bool(gait.left_stance), bool(gait.right_stance))]
        # per entry in plain floats (the same operations as the array form, for 5 entries a fraction of its cost)
        raw = [ki * (qi - si) + ci * vi for ki, qi, si, ci, vi in zip(k, q5, self._q_star_list, c, v5)]   # (28)
        raw[0] = 0.0                                     # K0 = C0 = 0
        self.raw = np.array(raw)
        if self._t is None or t is None:
            a = self._a_nominal
        else:
            a = lowpass_coefficient(min(max(float(t) - self._t, 0.0), p.max_dt), p.cutoff_hz)
        self._t = t
        self._y = np.array([y + a * (r - y) for y, r in zip(self._y.tolist(), raw)])   # 5 Hz LPF (§10 item 17)
        return self._y.copy()
