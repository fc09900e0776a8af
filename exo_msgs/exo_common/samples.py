"""The sensor sample every core consumes (pure Python, no rclpy).

The simulator core produces it directly; the nodes build it from joint_states + imu + foot forces; the CAN bridge
fills the same fields. Arrays are in exo_common.joints order; units SI; signs as in exo_common.joints.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True, slots=True)
class SensorSample:
    """One synchronized set of the exoskeleton's sensor readings at time ``t``."""

    t: float                    # [s] sample time (sim time or wall time of the hardware sample)
    q: np.ndarray               # [rad] joint angles (4): LH, LK, RH, RK
    qd: np.ndarray              # [rad/s] joint velocities (4)
    tau_joint: np.ndarray       # [Nm] link-side strain-gauge torques (4)
    pitch: float                # [rad] backpack pitch theta0 (0 upright, + leaning back)
    pitch_rate: float           # [rad/s]
    grf_left: np.ndarray = field(default_factory=lambda: np.zeros(2))   # [N] left foot force [x forward, y up]
    grf_right: np.ndarray = field(default_factory=lambda: np.zeros(2))  # [N] right foot force

    @property
    def q5(self) -> np.ndarray:
        """Stance-model coordinates [theta0, LH, LK, RH, RK] (WECC spec §1.4)."""
        return np.concatenate(([self.pitch], self.q))

    @property
    def qd5(self) -> np.ndarray:
        return np.concatenate(([self.pitch_rate], self.qd))

    def is_finite(self) -> bool:
        """True when every reading is a finite number (bad data must never reach a command)."""
        return bool(np.all(np.isfinite(self.q)) and np.all(np.isfinite(self.qd))
                    and np.all(np.isfinite(self.tau_joint)) and np.isfinite(self.pitch)
                    and np.isfinite(self.pitch_rate) and np.all(np.isfinite(self.grf_left))
                    and np.all(np.isfinite(self.grf_right)))
