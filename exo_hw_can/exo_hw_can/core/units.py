"""Unit conversion between CiA 402 drive units and the link-side SI units of the graph (no rclpy).

Drive side (Copley Accelnet, CiA 402): position 0x6064 in motor encoder counts, velocity 0x606C in
``velocity_unit`` counts/s (Copley: 0.1 counts/s), torques 0x6071/0x6077/0x6072 in per-mille of the motor rated
torque 0x6076 (mNm on the wire). The joints sit behind a 1:122.5 reduction (WECC spec §1.1), so

    q_link    = direction * counts / counts_per_rev * 2 pi / gear_ratio + offset
    qd_link   = direction * units * velocity_unit / counts_per_rev * 2 pi / gear_ratio
    tau_link  = direction * permille / 1000 * rated_torque * gear_ratio

The link-side strain gauge (manufacturer object 0x2100) is already link side: tau = direction * raw * gauge_scale.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

INT16_MIN, INT16_MAX = -32768, 32767


@dataclass(frozen=True, slots=True)
class JointUnits:
    """Per-joint conversion constants (from config; ``rated_torque`` is read back from the drive at start-up)."""

    counts_per_rev: float = 8192.0   # motor encoder counts per motor revolution
    gear_ratio: float = 122.5        # motor revolutions per link revolution (WECC spec §1.1)
    velocity_unit: float = 0.1       # [counts/s] per unit of 0x606C
    rated_torque: float = 0.289      # [Nm] motor side, 0x6076
    gauge_scale: float = 0.01        # [Nm] link side per unit of 0x2100
    direction: int = 1               # +1 or -1: joint sign convention vs drive sign
    offset: float = 0.0              # [rad] link angle at drive position 0

    def __post_init__(self) -> None:
        for name in ("counts_per_rev", "gear_ratio", "velocity_unit", "rated_torque", "gauge_scale"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0.0):
                raise ValueError(f"JointUnits.{name} must be a positive finite number, got {v!r}")
        if self.direction not in (1, -1):
            raise ValueError(f"JointUnits.direction must be +1 or -1, got {self.direction!r}")
        if not math.isfinite(self.offset):
            raise ValueError(f"JointUnits.offset must be finite, got {self.offset!r}")

    @property
    def rad_per_count(self) -> float:
        return 2.0 * math.pi / (self.counts_per_rev * self.gear_ratio)

    @property
    def nm_per_permille(self) -> float:
        """Link-side Nm of one per-mille of the motor rated torque."""
        return self.rated_torque * self.gear_ratio / 1000.0

    # drive -> link (the bridge)
    def position(self, counts: int) -> float:
        return self.direction * counts * self.rad_per_count + self.offset

    def velocity(self, units: int) -> float:
        return self.direction * units * self.velocity_unit * self.rad_per_count

    def torque(self, permille: int) -> float:
        return self.direction * permille * self.nm_per_permille

    def gauge(self, raw: int) -> float:
        return self.direction * raw * self.gauge_scale

    # link -> drive (the bridge's command, and the emulator's sensors)
    def permille(self, torque: float) -> int:
        """Target torque 0x6071 for a link-side torque, rounded and saturated to int16 (non-finite -> 0)."""
        if not math.isfinite(torque):
            return 0
        return _sat16(round(self.direction * torque / self.nm_per_permille))

    def counts(self, position: float) -> int:
        return int(round(self.direction * (position - self.offset) / self.rad_per_count))

    def velocity_units(self, velocity: float) -> int:
        return int(round(self.direction * velocity / (self.velocity_unit * self.rad_per_count)))

    def gauge_raw(self, torque: float) -> int:
        return _sat16(round(self.direction * torque / self.gauge_scale))


def _sat16(v: int) -> int:
    return INT16_MIN if v < INT16_MIN else INT16_MAX if v > INT16_MAX else int(v)
