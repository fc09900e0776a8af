"""What every exo_control controller shares (pure Python, no rclpy): the command it returns, the gait view it
reads, the Table IV virtual-mass schedule (21) and the Table III friction compensation (11).

Joint order of 4-vectors: exo_common.joints.JOINT_NAMES (LH, LK, RH, RK); of 5-vectors: [backpack, LH, LK, RH, RK].
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

# Gait states, as in exo_msgs/msg/GaitState.msg (kept here so the core needs no message package).
FLIGHT = 0
LEFT_STANCE = 1
RIGHT_STANCE = 2
DOUBLE_STANCE = 3
GAIT_STATES = (FLIGHT, LEFT_STANCE, RIGHT_STANCE, DOUBLE_STANCE)

#: statuses of a TorqueCommand
STATUS_OK = "ok"                # computed from good inputs by the controller's own law
STATUS_FALLBACK = "fallback"    # the defined fallback (QP infeasible/failed, or flight): see WeccController
STATUS_INVALID = "invalid"      # inputs were bad: zero torque, nothing derived from the bad data


class GaitLike(Protocol):
    """What the controllers read from a gait estimate (exo_estimation's GaitEstimate, or GaitView below)."""

    state: int
    left_stance: bool
    right_stance: bool
    alpha: float


@dataclass(frozen=True, slots=True)
class GaitView:
    """A gait estimate as the nodes receive it (from exo_msgs/GaitState); duck-compatible with GaitEstimate."""

    state: int
    left_stance: bool
    right_stance: bool
    alpha: float
    gamma: float = 0.0
    time_in_state: float = 0.0

    def is_valid(self) -> bool:
        return self.state in GAIT_STATES and math.isfinite(self.alpha) and 0.0 <= self.alpha <= 1.0


@dataclass(frozen=True, slots=True)
class TorqueCommand:
    """One controller output: link-side joint torques in joint order, and how they were obtained."""

    torque: np.ndarray                 # [Nm] (4) LH, LK, RH, RK
    status: str                        # 'ok' | 'fallback' | 'invalid'
    qp_iterations: int = 0             # OSQP iterations (0 when no QP ran)
    solve_time: float = 0.0            # [s] OSQP solve time (0 when no QP ran)
    reason: str = ""                   # why the status is not 'ok' (or what limited an 'ok' command)
    qdd: np.ndarray | None = None      # [rad/s^2] (5) accelerations the controller planned, when it has them
    demand: np.ndarray | None = None   # [Nm] (4) the torque the law asked for before any saturation


def zero_command(reason: str, status: str = STATUS_INVALID) -> TorqueCommand:
    """Zero torque on all joints (the safe command when inputs are bad)."""
    return TorqueCommand(np.zeros(4), status, reason=reason)


def gait_is_valid(gait: Any) -> bool:
    """True when ``gait`` is a usable gait estimate (known state, finite alpha in [0, 1])."""
    if gait is None:
        return False
    try:
        state = int(gait.state)
        alpha = float(gait.alpha)
    except (AttributeError, TypeError, ValueError):
        return False
    return state in GAIT_STATES and math.isfinite(alpha) and 0.0 <= alpha <= 1.0


def finite_vector(x: Any, n: int) -> np.ndarray | None:
    """``x`` as a float array of length ``n`` if it is one and all finite, else None."""
    if x is None:
        return None
    if type(x) is np.ndarray and x.dtype == np.float64 and x.shape == (n,):   # the hot path: no conversion
        return x if math.isfinite(sum(x.tolist())) else None
    try:
        a = np.asarray(x, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        return None
    if a.size != n or not math.isfinite(float(a.sum())):  # NaN/inf propagate through the sum
        return None
    return a


# ---------------------------------------------------------------------------------------------------------------
# Table IV virtual inertia, order [backpack, thigh L, shank L, thigh R, shank R] [kg m^2]
TABLE_IV_SINGLE = (2.0, 0.7, 0.5, 0.7, 0.5)
TABLE_IV_DOUBLE = (3.5, 1.2, 0.87, 1.2, 0.87)

# Table III, paper's mapping (spec §10 item 6), rearranged from the table's row order (LH, RH, LK, RK) to the joint
# order (LH, LK, RH, RK).
TABLE_III_COULOMB = (5.01, 4.30, 3.26, 4.45)   # c0 [Nm]
TABLE_III_VISCOUS = (4.58, 3.25, 4.67, 5.16)   # c1 [Nm s/rad]


@dataclass(frozen=True, slots=True)
class VirtualMassSchedule:
    """Table IV: the diagonal M_virt for single and double stance, optionally blended over time (§10 item 9)."""

    single: tuple[float, ...] = TABLE_IV_SINGLE
    double: tuple[float, ...] = TABLE_IV_DOUBLE
    blend_time: float = 0.0  # [s] 0 = discrete switch (paper); > 0: first-order blend with this time constant

    def __post_init__(self) -> None:
        for name in ("single", "double"):
            v = np.asarray(getattr(self, name), dtype=float)
            if v.shape != (5,) or not np.all(np.isfinite(v)) or np.any(v <= 0.0):
                raise ValueError(f"virtual mass '{name}' must be 5 positive numbers, got {getattr(self, name)}")
        if not (math.isfinite(self.blend_time) and self.blend_time >= 0.0):
            raise ValueError(f"virtual mass blend_time must be >= 0, got {self.blend_time}")

    def target(self, state: int) -> np.ndarray:
        return np.asarray(self.double if state == DOUBLE_STANCE else self.single, dtype=float)


class VirtualMass:
    """State of the virtual mass controller (21): q̈* = M_virt⁻¹ (τ_int − τ*_int)."""

    def __init__(self, schedule: VirtualMassSchedule, dt: float) -> None:
        self.schedule = schedule
        self.dt = float(dt)
        self._m: np.ndarray | None = None
        self._single = schedule.target(LEFT_STANCE)
        self._double = schedule.target(DOUBLE_STANCE)

    def reset(self) -> None:
        self._m = None

    def diagonal(self, state: int) -> np.ndarray:
        """M_virt for this tick (Table IV column by gait state; blended if configured)."""
        target = self._double if state == DOUBLE_STANCE else self._single
        if self._m is None or self.schedule.blend_time <= 0.0:
            self._m = target
        else:
            a = 1.0 - math.exp(-self.dt / self.schedule.blend_time)
            self._m = self._m + a * (target - self._m)
        return self._m

    def desired_acceleration(self, state: int, tau_int: np.ndarray, tau_int_desired: np.ndarray) -> np.ndarray:
        # (21) virtual mass controller, M_virt diagonal (Table IV)
        return (tau_int - tau_int_desired) / self.diagonal(state)


@dataclass(frozen=True, slots=True)
class FrictionModel:
    """(11) τ_friction = c₀ ⊙ sign(q̇) + c₁ ⊙ q̇, Table III (paper mapping, §10 item 6), sign(·) smoothed (§10 12).

    Physical sign (§10 item 3): the link-side torque is τ_motor − τ_friction, so a controller ADDS
    ``compensation(q̇)`` to its motor command (in the direction of motion).
    """

    coulomb: tuple[float, ...] = TABLE_III_COULOMB     # c0 [Nm]
    viscous: tuple[float, ...] = TABLE_III_VISCOUS     # c1 [Nm s/rad]
    smoothing_velocity: float = 0.02                   # [rad/s] sign(q̇) ≈ tanh(q̇ / v_s) (§10 item 12)
    sign_mode: str = "tanh"                            # 'tanh' | 'intent' (CORC: below v_s use sign of τ_int)
    scale: float = 1.0                                 # fraction of the model compensated (1 = all)
    _c0: np.ndarray = field(init=False, repr=False, compare=False)
    _c1: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        c0 = np.asarray(self.coulomb, dtype=float)
        c1 = np.asarray(self.viscous, dtype=float)
        if c0.shape != (4,) or c1.shape != (4,) or not (np.all(np.isfinite(c0)) and np.all(np.isfinite(c1))):
            raise ValueError("friction coulomb/viscous must be 4 finite numbers each (joint order LH, LK, RH, RK)")
        if np.any(c0 < 0) or np.any(c1 < 0):
            raise ValueError("friction coefficients must be >= 0 (friction opposes motion)")
        if not (self.smoothing_velocity > 0.0 and math.isfinite(self.smoothing_velocity)):
            raise ValueError(f"friction smoothing_velocity must be > 0, got {self.smoothing_velocity}")
        if self.sign_mode not in ("tanh", "intent"):
            raise ValueError(f"friction sign_mode must be 'tanh' or 'intent', got {self.sign_mode!r}")
        if not (0.0 <= self.scale <= 2.0):
            raise ValueError(f"friction scale must be in [0, 2], got {self.scale}")
        object.__setattr__(self, "_c0", c0 * self.scale)
        object.__setattr__(self, "_c1", c1 * self.scale)

    def compensation(self, qd: np.ndarray, intent: np.ndarray | None = None) -> np.ndarray:
        """τ_friction(q̇) (11) that the motor must add; ``intent`` (4, e.g. τ_int joints) for sign_mode 'intent'."""
        s = np.tanh(qd / self.smoothing_velocity)
        if self.sign_mode == "intent" and intent is not None:
            slow = np.abs(qd) < self.smoothing_velocity
            s = np.where(slow, np.sign(intent), np.sign(qd))
        return self._c0 * s + self._c1 * qd


def torque_bound(qd: np.ndarray, tau_max: float, p_max: float, eps_v: float) -> np.ndarray:
    """(25)+(26): |τ| ≤ min(τ_max, P_max / max(|q̇|, ε_v)) per joint (§10 item 13)."""
    v = qd.tolist() if type(qd) is np.ndarray else list(qd)
    if not math.isfinite(sum(v)):   # NaN/inf: the array form, which propagates NaN
        return np.minimum(tau_max, p_max / np.maximum(np.abs(np.asarray(qd, dtype=float)), eps_v))
    # plain floats for the few joints (the same IEEE operations as the array form, a fraction of its overhead)
    return np.array([min(tau_max, p_max / max(abs(x), eps_v)) for x in v])
