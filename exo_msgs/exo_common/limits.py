"""The last-hop safety limiter (DESIGN.md, "Safety chain"), shared by the simulator and the CAN bridge.

A pure function, explicit and boring: ``limit(command, velocity, limits) -> (safe_command, reasons)``.
It never raises on bad numbers: a non-finite entry gives zero torque on that joint and a reason.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, slots=True)
class JointLimits:
    """Per-joint limits at the last hop (link side). Arrays in joint order."""

    torque: np.ndarray            # [Nm] |tau| <= torque
    power: np.ndarray             # [W] |tau * qdot| <= power (inf to disable)
    velocity: np.ndarray          # [rad/s] beyond this, torque that accelerates further is removed
    velocity_damping: float = 5.0  # [Nm s/rad] damping applied while a joint exceeds its velocity limit

    @staticmethod
    def uniform(n: int, torque: float, power: float = math.inf, velocity: float = math.inf,
                velocity_damping: float = 5.0) -> "JointLimits":
        return JointLimits(np.full(n, float(torque)), np.full(n, float(power)), np.full(n, float(velocity)),
                           float(velocity_damping))


def limit(command: np.ndarray, velocity: np.ndarray, limits: JointLimits,
          names: tuple[str, ...] | None = None) -> tuple[np.ndarray, list[str]]:
    """Return the command made safe and the reasons for every change.

    - non-finite command entries → 0 Nm ("non-finite");
    - a joint over its velocity limit gets no torque in the direction of motion, only damping against it;
    - |tau| clamped to the torque limit, then to power / max(|qdot|, 1e-3) (WECC spec §10 item 13).
    """
    tau = np.array(command, dtype=float, copy=True)
    qd = np.asarray(velocity, dtype=float)
    names = names or tuple(str(i) for i in range(tau.size))
    reasons: list[str] = []
    bad = ~np.isfinite(tau)
    if bad.any():
        for i in np.flatnonzero(bad):
            reasons.append(f"non-finite command on {names[i]}")
        tau[bad] = 0.0
    qd_ok = np.where(np.isfinite(qd), qd, 0.0)
    over = np.abs(qd_ok) > limits.velocity
    if over.any():
        for i in np.flatnonzero(over):
            reasons.append(f"velocity limit on {names[i]} ({qd_ok[i]:+.2f} rad/s)")
            # drop any torque pushing further, add damping against the motion
            if tau[i] * qd_ok[i] > 0.0:
                tau[i] = 0.0
            tau[i] -= limits.velocity_damping * (qd_ok[i] - math.copysign(limits.velocity[i], qd_ok[i]))
    tau_max = np.minimum(limits.torque, limits.power / np.maximum(np.abs(qd_ok), 1e-3))
    clipped = np.abs(tau) > tau_max
    if clipped.any():
        for i in np.flatnonzero(clipped):
            what = "torque" if tau_max[i] >= limits.torque[i] else "power"
            reasons.append(f"{what} limit on {names[i]} ({tau[i]:+.1f} -> {math.copysign(tau_max[i], tau[i]):+.1f} Nm)")
        tau = np.clip(tau, -tau_max, tau_max)
    return tau, reasons
