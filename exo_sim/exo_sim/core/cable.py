"""Antagonistic cable-pair actuation of the FES paper's rig (hybrid FES spec §7.2 "Motor/cable model").

Eight pull-only motors, one pair per joint. Per motor: a first-order current loop (T_i ≈ 2 ms), tension
``T = max(0, η K_τ (i − i_slack))`` (Bowden friction η, optional slack taken up by the first ``i_slack`` amperes),
a cable response lag (T_c ≈ 20 ms); per joint ``τ_j = r_j (T_+ − T_−)``. Pure numpy, no rclpy.

Motor order (the same as exo_fes.core.allocator.motor_names("cable")): for each joint of
(left_hip, left_knee, right_hip, right_knee), first the motor that drives the joint's POSITIVE direction (hip
flexion, knee extension: knee flexion is negative in this project), then the one for the negative direction.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any, Mapping

import numpy as np

JOINTS = ("left_hip", "left_knee", "right_hip", "right_knee")
MOTOR_NAMES: tuple[str, ...] = tuple(
    n for j in JOINTS for n in ((f"{j}_flexion", f"{j}_extension") if "hip" in j else
                                (f"{j}_extension", f"{j}_flexion")))


@dataclass(frozen=True, slots=True)
class CableParams:
    current_lag: float = 0.002      # T_i [s] current loop
    cable_lag: float = 0.020        # T_c [s] cable response
    efficiency: float = 0.8         # η (Bowden friction)
    joint_gain: float = 4.0         # B_e = r η K_τ [N m/A] (2-5 in the spec); K_τ follows from it
    moment_arm: float = 0.04        # r [m], constant (D12)
    slack_current: float = 0.0      # [A] current that only takes up slack (0: no slack)
    current_limit: float = 10.0     # [A] what the drive can deliver (the allocator limits below this)

    def validate(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if not math.isfinite(v) or v < 0:
                raise ValueError(f"cable: {f.name} must be finite and >= 0, got {v}")
        if self.efficiency <= 0 or self.efficiency > 1 or self.moment_arm <= 0 or self.joint_gain <= 0:
            raise ValueError("cable: need 0 < efficiency <= 1, moment_arm > 0, joint_gain > 0")

    @property
    def k_tau(self) -> float:
        """K_τ [N/A] such that r η K_τ = joint_gain."""
        return self.joint_gain / (self.moment_arm * self.efficiency)

    @staticmethod
    def from_dict(d: Mapping[str, Any] | None) -> "CableParams":
        d = dict(d or {})
        bad = set(d) - {f.name for f in fields(CableParams)}
        if bad:
            raise ValueError(f"cable: unknown parameters {sorted(bad)}")
        p = CableParams(**{k: float(v) for k, v in d.items()})
        p.validate()
        return p


class CableDrives:
    """The 8 motors + cables; ``step(current_cmd[8]) -> joint torque[4]`` (+ direction positive)."""

    def __init__(self, params: CableParams, dt: float) -> None:
        params.validate()
        if not 0 < dt <= 0.01:
            raise ValueError(f"cable: dt must be in (0, 0.01] s, got {dt}")
        self.params = params
        self.dt = float(dt)
        self._ki = min(1.0, dt / params.current_lag) if params.current_lag > 0 else 1.0
        self._kc = min(1.0, dt / params.cable_lag) if params.cable_lag > 0 else 1.0
        self.reset()

    def reset(self) -> None:
        self.current = np.zeros(8)   # [A] actual motor currents
        self.tension = np.zeros(8)   # [N] cable tensions
        self.torque = np.zeros(4)    # [N m] joint torques

    def step(self, current_cmd) -> np.ndarray:
        p = self.params
        cmd = np.asarray(current_cmd, float).reshape(-1)
        if cmd.size != 8:
            raise ValueError(f"cable: need 8 motor currents, got {cmd.size}")
        cmd = np.clip(np.where(np.isfinite(cmd), cmd, 0.0), 0.0, p.current_limit)  # motors only pull
        self.current += self._ki * (cmd - self.current)
        target = np.maximum(0.0, p.efficiency * p.k_tau * (self.current - p.slack_current))
        self.tension += self._kc * (target - self.tension)
        self.torque = p.moment_arm * (self.tension[0::2] - self.tension[1::2])
        return self.torque.copy()
