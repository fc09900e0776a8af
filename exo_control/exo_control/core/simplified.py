"""The "simplified" baseline controller (Küçüktabak et al. 2024, App. A, Fig. 13; spec/wecc.md §5.1, §10 item 19).

Each leg is its own 2R chain, the backpack is excluded, and there is no QP and no constraint:

    (10)  M_leg q̈ + b_leg + g_leg = τ_joint + τ_int         q = [θ_hip, θ_knee], leg in stance or swing
    (21)  q̈* = M_virt⁻¹ (τ_int − τ*_int)                    same thigh/shank virtual masses (Table IV schedule)
    τ_motor = (M_leg + G I) q̈* + b_leg + g_leg − τ_int + τ_f(q̇)   (10) as the forward model, rotor inertia and
                                                                    friction compensation (§10 item 19, 25, 3)

then the actuator saturation at ±τ_max (80 Nm), as the hardware would. A leg is in stance when its foot is in
contact (both legs in double stance). ``τ_int`` is the per-leg estimate (20), sign corrected (§10 item 4); in the
node graph it comes from the estimator in simplified mode.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from exo_control.core.torque_cmd import (
    FLIGHT,
    STATUS_FALLBACK,
    STATUS_OK,
    TABLE_III_COULOMB,
    TABLE_III_VISCOUS,
    TABLE_IV_DOUBLE,
    TABLE_IV_SINGLE,
    FrictionModel,
    TorqueCommand,
    VirtualMass,
    VirtualMassSchedule,
    finite_vector,
    gait_is_valid,
    zero_command,
)
from exo_control.core.wecc import sample_vectors

#: per leg: its 4-vector joint indices [hip, knee] and its 5-vector coordinates
LEG_JOINTS = {"left": (0, 1), "right": (2, 3)}
LEG_COORDS = {"left": (1, 2), "right": (3, 4)}
# the same as slices (contiguous pairs), for the tick
_LEFT_COORDS, _RIGHT_COORDS = slice(1, 3), slice(3, 5)
_LEFT_JOINTS, _RIGHT_JOINTS = slice(0, 2), slice(2, 4)


@dataclass(frozen=True, slots=True)
class SimplifiedParams:
    """Simplified-controller parameters (defaults: the paper and spec §10 item 19)."""

    dt: float = 0.003
    m_virt_single: tuple[float, ...] = TABLE_IV_SINGLE   # only the thigh/shank entries are used
    m_virt_double: tuple[float, ...] = TABLE_IV_DOUBLE
    m_virt_blend_time: float = 0.0
    tau_max: float = 80.0                                # [Nm] actuator saturation
    qd_max: float = 3.0                                  # [rad/s] only to report (it is not enforced: App. A)
    rotor_inertia: float = 1.87                          # [kg m^2] G added to the leg's M (§10 item 25)
    friction_coulomb: tuple[float, ...] = TABLE_III_COULOMB
    friction_viscous: tuple[float, ...] = TABLE_III_VISCOUS
    friction_smoothing_velocity: float = 0.02
    friction_sign_mode: str = "tanh"
    friction_scale: float = 1.0
    fallback_decay_time: float = 0.05                    # [s] flight: hold the last torque and decay it

    def __post_init__(self) -> None:
        for name, n in (("m_virt_single", 5), ("m_virt_double", 5), ("friction_coulomb", 4),
                        ("friction_viscous", 4)):
            t = tuple(float(x) for x in getattr(self, name))
            if len(t) != n:
                raise ValueError(f"{name} must have {n} values, got {len(t)}")
            object.__setattr__(self, name, t)
        for name in ("dt", "tau_max", "qd_max", "fallback_decay_time"):
            v = float(getattr(self, name))
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"simplified parameter {name} must be a positive number, got {v}")
        if not (math.isfinite(self.rotor_inertia) and self.rotor_inertia >= 0):
            raise ValueError(f"rotor_inertia must be >= 0, got {self.rotor_inertia}")
        self.schedule()
        self.friction()

    @classmethod
    def from_dict(cls, d: dict[str, Any] | None) -> "SimplifiedParams":
        names = {f.name for f in fields(cls)}
        return cls(**{k: v for k, v in (d or {}).items() if k in names})

    def schedule(self) -> VirtualMassSchedule:
        return VirtualMassSchedule(self.m_virt_single, self.m_virt_double, self.m_virt_blend_time)

    def friction(self) -> FrictionModel:
        return FrictionModel(self.friction_coulomb, self.friction_viscous, self.friction_smoothing_velocity,
                             self.friction_sign_mode, self.friction_scale)


class SimplifiedController:
    """``update(sample, gait, τ_int[5], τ*_int[5]) -> TorqueCommand``; ``model`` provides
    ``simplified_leg_terms(q5, v5, leg, leg_in_stance) -> (M2, b2, g2)`` (exo_estimation's ExoModel)."""

    name = "simplified"

    def __init__(self, model: Any, params: SimplifiedParams | None = None) -> None:
        self.model = model
        self.params = params or SimplifiedParams()
        self.friction = self.params.friction()
        self.virtual_mass = VirtualMass(self.params.schedule(), self.params.dt)
        self._decay = math.exp(-self.params.dt / self.params.fallback_decay_time)
        self._rotor2 = self.params.rotor_inertia * np.eye(2)   # G on the leg's 2x2 diagonal (§10 item 25)
        self._q5 = np.zeros(5)
        self._v5 = np.zeros(5)
        self.reset()

    def reset(self) -> None:
        self.virtual_mass.reset()
        self._last = np.zeros(4)
        self._hold_ticks = 0
        self.saturated_ticks = 0      # ticks where the demand exceeded τ_max on some joint (claim C12)
        self.overspeed_ticks = 0      # ticks where q̇ + q̈*Δt exceeded q̇_max on some joint (claim C12)
        self.invalid_ticks = 0

    def update(self, sample: Any, gait: Any, tau_int: Any, tau_int_desired: Any) -> TorqueCommand:
        p = self.params
        vectors = sample_vectors(sample, self._q5, self._v5)
        reason = vectors if isinstance(vectors, str) else ""
        if not reason and not gait_is_valid(gait):
            reason = "gait state missing or invalid"
        if not reason and gait.state == FLIGHT:   # §10 item 10: hold the last torque and decay it to zero
            self._hold_ticks += 1
            tau = self._last * self._decay ** self._hold_ticks
            return TorqueCommand(tau, STATUS_FALLBACK, reason="flight (no foot contact): holding, decaying to zero")
        tau_int = finite_vector(tau_int, 5)
        tau_des = finite_vector(tau_int_desired, 5)
        if not reason and tau_int is None:
            reason = "interaction torque missing or not 5 finite numbers"
        if not reason and tau_des is None:
            reason = "desired interaction torque missing or not 5 finite numbers"
        if reason:
            self.invalid_ticks += 1
            self._last = np.zeros(4)
            self._hold_ticks = 0
            return zero_command(reason)
        q5, v5, _ = vectors
        qd = v5[1:]
        qdd_star = self.virtual_mass.desired_acceleration(int(gait.state), tau_int, tau_des)   # (21)
        demand = np.empty(4)
        for leg, in_stance, c, j in (("left", bool(gait.left_stance), _LEFT_COORDS, _LEFT_JOINTS),
                                     ("right", bool(gait.right_stance), _RIGHT_COORDS, _RIGHT_JOINTS)):
            M2, b2, g2 = self.model.simplified_leg_terms(q5, v5, leg, in_stance)
            # (10) as the forward model with rotor inertia, minus the estimate (20), plus friction (11)
            demand[j] = (np.dot(np.asarray(M2) + self._rotor2, qdd_star[c]) + np.asarray(b2)
                         + np.asarray(g2) - tau_int[c])
        demand += self.friction.compensation(qd, tau_int[1:])
        if not math.isfinite(float(demand.sum())):
            self._hold_ticks += 1
            return TorqueCommand(self._last * self._decay ** self._hold_ticks, STATUS_FALLBACK,
                                 reason="model terms not finite")
        tau = np.clip(demand, -p.tau_max, p.tau_max)
        notes = []
        if np.any(np.abs(demand) > p.tau_max):
            self.saturated_ticks += 1
            notes.append("saturated at tau_max")
        if np.any(np.abs(qd + qdd_star[1:] * p.dt) > p.qd_max):
            self.overspeed_ticks += 1
            notes.append("asks for speed beyond qd_max")
        self._last = tau
        self._hold_ticks = 0
        return TorqueCommand(tau, STATUS_OK, reason="; ".join(notes), qdd=qdd_star, demand=demand)
