"""Discrete-time admittance-shaping controller (26)-(27) and its sampled-data analysis (pure Python, no rclpy).

Spec ``shared/spec/admittance_shaping.md`` §7. Per hip, per sample k (period T_s):

    τ_e[k] = sat( K_θ θ_e[k] + K_ω ω_e[k] + K_α a_f[k] ),   a_f = G{ω_e},  G(s) = s H_l0(s) = ω_l0² s / F(s)

Option (a) of spec §7 (input ω_e, no second derivative). G is discretised with Tustin pre-warped at ω_l0
(``scipy.signal.cont2discrete`` bilinear with dt = 2/c, c = ω_l0 / tan(ω_l0 T_s / 2)) and run as a
direct-form-II-transposed biquad started at rest.

:class:`AdmittanceShapingController` is the law of one hip; :class:`HipAdmittanceRuntime` runs both hips
independently with the safety logic the node needs (enable flag with a torque ramp, stale / bad input → zero torque
and reset, |θ̇_e| watchdog, torque clip with a saturation flag) and an optional per-leg phase gate (``gating="swing"``:
the law's torque is passed in the leg's swing and ramped to zero in its stance, from the gait-state machine's
per-leg stance flags, :class:`LegPhase`; zero torque on a stale, missing or FLIGHT gait state).
:func:`sampled_closed_loop` builds the discrete
closed loop (ZOH plant + the same controller + an optional computation delay) for stability and frequency checks.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np
from scipy.linalg import expm
from scipy.signal import cont2discrete

from .admittance_model import SQRT2, AdmittanceGains, CoupledModel, LegExoParams

VELOCITY_SOURCES = ("measured", "difference")
GATING_MODES = ("none", "swing")


def acceleration_filter(omega_l0: float, rate: float, prewarp: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Discrete biquad (b, a), a[0] = 1, of G(s) = ω_l0² s / (s² + √2 ω_l0 s + ω_l0²) (spec §7 option (a))."""
    if not (omega_l0 > 0.0 and rate > 0.0):
        raise ValueError(f"omega_l0 = {omega_l0} and rate = {rate} must be > 0")
    Ts = 1.0 / rate
    if omega_l0 * Ts / 2.0 >= math.pi / 2.0 * 0.9:
        raise ValueError(f"omega_l0 = {omega_l0} rad/s is too close to the Nyquist frequency "
                         f"{math.pi * rate:.0f} rad/s")
    c = omega_l0 / math.tan(omega_l0 * Ts / 2.0) if prewarp else 2.0 / Ts
    num = [omega_l0 ** 2, 0.0]
    den = [1.0, SQRT2 * omega_l0, omega_l0 ** 2]
    bz, az, _ = cont2discrete((num, den), 2.0 / c, method="bilinear")  # s ← c (z−1)/(z+1)
    b = np.ravel(bz).astype(float)
    a = np.ravel(az).astype(float)
    return b / a[0], a / a[0]


class AdmittanceShapingController:
    """The law (26)-(27) of one hip at a fixed rate: ``update(theta, omega) -> torque``.

    ``theta`` [rad] is measured from the hanging-leg equilibrium (``theta_offset`` is subtracted), ``omega``
    [rad/s]. With ``velocity_source="difference"`` the velocity is the backward difference of θ and ``omega`` is
    ignored. The returned torque is clipped to ±``torque_limit``; ``saturated`` tells whether the last one was.
    Bad (non-finite) input returns 0 and resets the filter.
    """

    __slots__ = ("gains", "rate", "torque_limit", "velocity_source", "theta_offset", "b", "a", "_z1", "_z2",
                 "_theta_prev", "saturated", "raw_torque", "accel_filtered")

    def __init__(self, gains: AdmittanceGains, rate: float, torque_limit: float = 6.0,
                 velocity_source: str = "measured", prewarp: bool = True, theta_offset: float = 0.0) -> None:
        if velocity_source not in VELOCITY_SOURCES:
            raise ValueError(f"velocity_source {velocity_source!r}: must be one of {', '.join(VELOCITY_SOURCES)}")
        if not torque_limit > 0.0:
            raise ValueError(f"torque_limit = {torque_limit} must be > 0")
        self.gains = gains
        self.rate = float(rate)
        self.torque_limit = float(torque_limit)
        self.velocity_source = velocity_source
        self.theta_offset = float(theta_offset)
        self.b, self.a = acceleration_filter(gains.omega_l0, rate, prewarp)
        self.reset()

    def reset(self) -> None:
        """Filter at rest (spec §7), no previous angle."""
        self._z1 = 0.0
        self._z2 = 0.0
        self._theta_prev = math.nan
        self.saturated = False
        self.raw_torque = 0.0
        self.accel_filtered = 0.0

    def update(self, theta: float, omega: float = math.nan) -> float:
        th = float(theta) - self.theta_offset
        if self.velocity_source == "difference":
            w = 0.0 if math.isnan(self._theta_prev) else (th - self._theta_prev) * self.rate
            self._theta_prev = th
        else:
            w = float(omega)
        if not (math.isfinite(th) and math.isfinite(w)):
            self.reset()
            return 0.0
        b, a = self.b, self.a
        # direct-form-II-transposed biquad: a_f = G{ω_e}
        y = b[0] * w + self._z1
        self._z1 = b[1] * w - a[1] * y + self._z2
        self._z2 = b[2] * w - a[2] * y
        self.accel_filtered = y
        g = self.gains
        tau = g.K_theta * th + g.K_omega * w + g.K_alpha * y   # (26): U_e = K_α H_l0 s + K_ω + K_θ/s on Ω_e
        self.raw_torque = tau
        lim = self.torque_limit
        self.saturated = abs(tau) > lim
        return max(-lim, min(lim, tau))


@dataclass(frozen=True, slots=True)
class RuntimeConfig:
    """Safety settings of :class:`HipAdmittanceRuntime` (spec §7 "Safety")."""

    rate: float = 1000.0                 # [Hz] controller rate = expected sample rate
    torque_limit: float = 6.0            # [N m] per hip (paper's motor); the X2's drives allow more
    ramp_time: float = 1.0               # [s] torque ramp 0 ↔ 1 on enable / disable
    stale_samples: float = 2.0           # input older than this many periods → zero torque, reset (spec §7)
    velocity_limit: float = 8.0          # [rad/s] |θ̇_e| watchdog: trip to zero torque and disable
    velocity_source: str = "measured"
    prewarp: bool = True
    theta_offset: tuple[float, float] = (0.0, 0.0)   # [rad] hip angle at the hanging-leg equilibrium (L, R)
    gating: str = "none"                 # "none": the law on the whole cycle; "swing": only in the leg's swing
    gate_ramp_time: float = 0.1          # [s] per-leg gate ramp 0 ↔ 1 at toe-off / heel strike (gating "swing")
    gait_stale_time: float = 0.05        # [s] gait state older than this (vs the joint sample): zero torque

    def __post_init__(self) -> None:
        if self.rate <= 0.0 or self.ramp_time < 0.0 or self.stale_samples < 1.0 or self.velocity_limit <= 0.0:
            raise ValueError(f"invalid runtime config {self}")
        if self.gating not in GATING_MODES:
            raise ValueError(f"gating {self.gating!r}: must be one of {', '.join(GATING_MODES)}")
        if not (self.gate_ramp_time >= 0.0 and self.gait_stale_time > 0.0):
            raise ValueError(f"gate_ramp_time = {self.gate_ramp_time} must be >= 0 and gait_stale_time = "
                             f"{self.gait_stale_time} > 0")


@dataclass(frozen=True, slots=True)
class LegPhase:
    """Per-leg stance/swing of the gait-state machine (exo_msgs/GaitState) at time ``t`` [s]."""

    t: float
    left_stance: bool
    right_stance: bool
    flight: bool = False          # GaitState.FLIGHT: no foot on the ground, a fault for the controllers

    def swing(self) -> tuple[bool, bool]:
        return (not self.left_stance, not self.right_stance)


@dataclass(frozen=True, slots=True)
class RuntimeOutput:
    """One tick of both hips (order: left hip, right hip)."""

    torque: np.ndarray          # [N m] commanded (ramped, clipped)
    raw_torque: np.ndarray      # [N m] law output before ramp and clip
    saturated: tuple[bool, bool]
    ramp: float                 # 0..1
    state: str                  # "disabled" | "ramping_up" | "active" | "ramping_down" | "tripped"
    reasons: tuple[str, ...] = field(default=())
    gate: tuple[float, float] = (1.0, 1.0)   # per-leg phase gate 0..1 (1 without gating)


class HipAdmittanceRuntime:
    """Both hips, independent controllers, with enable ramp, stale/bad-input handling and a velocity watchdog.

    Call :meth:`step` with every new sample (time ``t`` in seconds, hip angles and velocities, order LH, RH) and
    :meth:`check_stale` from a watchdog timer. The controllers run (filters warm) whenever input is good, also
    while disabled, so enabling does not start from a transient; the output torque is the law's times the ramp.

    With ``config.gating == "swing"`` pass the latest gait state as ``phase`` (:class:`LegPhase`): each leg's torque
    is further scaled by its gate, which ramps to 1 over ``gate_ramp_time`` while the leg swings and to 0 while it
    stands. The filters keep running through stance, so the swing starts without a filter transient. A missing,
    stale (older than ``gait_stale_time``) or FLIGHT gait state sets both gates to 0 at once (zero torque).
    """

    def __init__(self, gains: AdmittanceGains | tuple[AdmittanceGains, AdmittanceGains],
                 config: RuntimeConfig | None = None) -> None:
        self.config = cfg = config or RuntimeConfig()
        g = gains if isinstance(gains, tuple) else (gains, gains)
        self.hips = tuple(AdmittanceShapingController(g[i], cfg.rate, cfg.torque_limit, cfg.velocity_source,
                                                      cfg.prewarp, cfg.theta_offset[i]) for i in range(2))
        self.enabled = False
        self.ramp = 0.0
        self.tripped_reason = ""
        self._t_last: float | None = None
        self._stale = True
        self.gate = [0.0, 0.0] if cfg.gating != "none" else [1.0, 1.0]

    def set_enabled(self, enabled: bool) -> str:
        """Request enable/disable; the torque ramps. Enabling clears a trip. Returns a short status text."""
        enabled = bool(enabled)
        if enabled and self.tripped_reason:
            self.tripped_reason = ""
        self.enabled = enabled
        return "enable requested" if enabled else "disable requested"

    def set_ramp_time(self, ramp_time: float) -> None:
        """Change the enable/disable ramp duration at run time."""
        self.config = replace(self.config, ramp_time=float(ramp_time))

    def trip(self, reason: str) -> None:
        """Immediate zero torque and disable (needs a new enable)."""
        self.enabled = False
        self.ramp = 0.0
        self.tripped_reason = reason
        for h in self.hips:
            h.reset()

    def _zero(self, reasons: tuple[str, ...], state: str) -> RuntimeOutput:
        return RuntimeOutput(np.zeros(2), np.zeros(2), (False, False), self.ramp, state, reasons,
                             (self.gate[0], self.gate[1]))

    def check_stale(self, t: float) -> RuntimeOutput | None:
        """From a watchdog: returns a zero output (and resets) when no sample came for stale_samples periods."""
        if self._stale:
            return None
        if self._t_last is None or t - self._t_last > self.config.stale_samples / self.config.rate:
            self._go_stale()
            return self._zero(("stale input",), self._state_name())
        return None

    def _go_stale(self) -> None:
        self._stale = True
        self.ramp = 0.0          # restart the ramp from zero when input returns
        if self.config.gating != "none":
            self.gate = [0.0, 0.0]
        for h in self.hips:
            h.reset()

    def _state_name(self) -> str:
        if self.tripped_reason:
            return "tripped"
        if self.enabled:
            return "active" if self.ramp >= 1.0 else "ramping_up"
        return "disabled" if self.ramp <= 0.0 else "ramping_down"

    def _update_gate(self, t: float, dt: float, phase: LegPhase | None) -> str:
        """Per-leg gate for gating "swing"; returns a reason when the gait state forces zero torque."""
        why = ""
        if phase is None:
            why = "no gait state"
        elif not (math.isfinite(phase.t) and abs(t - phase.t) <= self.config.gait_stale_time):
            why = f"gait state stale ({(t - phase.t) * 1e3:.0f} ms old)"
        elif phase.flight:
            why = "gait state FLIGHT"
        if why:
            self.gate = [0.0, 0.0]
            return why + ": zero hip torque"
        rt = self.config.gate_ramp_time
        step = 1.0 if rt <= 0.0 else min(dt, 2.0 / self.config.rate) / rt
        for i, swing in enumerate(phase.swing()):
            self.gate[i] = min(1.0, self.gate[i] + step) if swing else max(0.0, self.gate[i] - step)
        return ""

    def step(self, t: float, theta, omega, phase: LegPhase | None = None) -> RuntimeOutput:
        """One sample (time ``t`` [s], hip angles and velocities L, R); ``phase`` = the latest gait state (used
        with gating "swing" only)."""
        cfg = self.config
        th = np.asarray(theta, dtype=float).reshape(-1)
        om = np.asarray(omega, dtype=float).reshape(-1)
        if th.size != 2 or om.size != 2:
            self._go_stale()
            return self._zero((f"expected 2 hip angles and velocities, got {th.size} and {om.size}",), "fault")
        reasons: list[str] = []
        if self._t_last is not None and not self._stale:
            dt = t - self._t_last
            if dt <= 0.0:
                return self._zero(("non-increasing sample time",), self._state_name())
            if dt > cfg.stale_samples / cfg.rate:
                self._go_stale()
                reasons.append(f"sample gap {dt * 1e3:.1f} ms: filters reset, ramp restarted")
        else:
            dt = 1.0 / cfg.rate
        self._t_last = t
        if not (np.all(np.isfinite(th)) and (cfg.velocity_source == "difference" or np.all(np.isfinite(om)))):
            self._go_stale()
            self._t_last = None
            return self._zero(tuple(reasons) + ("non-finite hip angle or velocity",), self._state_name())
        if np.any(np.abs(om[np.isfinite(om)]) > cfg.velocity_limit):
            self.trip(f"hip velocity {np.max(np.abs(om)):.2f} rad/s over the watchdog limit {cfg.velocity_limit}")
        self._stale = False
        raw = np.array([self.hips[i].update(th[i], om[i]) for i in range(2)])
        unclipped = np.array([h.raw_torque for h in self.hips])
        # ramp on enable / disable (torque scaled 0..1 over ramp_time)
        step = 1.0 if cfg.ramp_time <= 0.0 else min(dt, 2.0 / cfg.rate) / cfg.ramp_time
        self.ramp = min(1.0, self.ramp + step) if self.enabled else max(0.0, self.ramp - step)
        if self.tripped_reason:
            reasons.append(self.tripped_reason)
        if cfg.gating != "none":
            why = self._update_gate(t, dt, phase)
            if why:
                reasons.append(why)
        gate = np.array(self.gate)
        tau = raw * self.ramp * gate
        sat = tuple(bool(self.hips[i].saturated and self.ramp * gate[i] > 0.0) for i in range(2))
        return RuntimeOutput(tau, unclipped, sat, self.ramp, self._state_name(), tuple(reasons),
                             (float(gate[0]), float(gate[1])))


# --- sampled-data analysis -------------------------------------------------------------------------------------

@dataclass(frozen=True, slots=True)
class SampledLoop:
    """Discrete closed loop x[k+1] = A x + B τ_h[k], θ_h[k] = C x (τ_h held by ZOH)."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    Ts: float

    def spectral_radius(self) -> float:
        return float(np.max(np.abs(np.linalg.eigvals(self.A))))

    def is_stable(self) -> bool:
        return self.spectral_radius() < 1.0

    def freq_response(self, w) -> np.ndarray:
        """θ_h/τ_h at z = e^{jωT_s}."""
        w = np.atleast_1d(np.asarray(w, dtype=float))
        n = self.A.shape[0]
        out = np.empty(w.size, dtype=complex)
        for i, wi in enumerate(w):
            z = np.exp(1j * wi * self.Ts)
            out[i] = (self.C @ np.linalg.solve(z * np.eye(n) - self.A, self.B))[0, 0]
        return out


def plant_matrices(params: LegExoParams) -> tuple[np.ndarray, np.ndarray]:
    """(1)-(3) without controller: x = [θ_h, θ̇_h, θ_e, θ̇_e], inputs [τ_h, τ_e]."""
    p = params
    A = np.array([[0.0, 1.0, 0.0, 0.0],
                  [-(p.k_h + p.k_c) / p.I_h, -(p.b_h + p.b_c) / p.I_h, p.k_c / p.I_h, p.b_c / p.I_h],
                  [0.0, 0.0, 0.0, 1.0],
                  [p.k_c / p.I_e, p.b_c / p.I_e, -(p.k_e + p.k_c) / p.I_e, -(p.b_e + p.b_c) / p.I_e]])
    B = np.array([[0.0, 0.0], [1.0 / p.I_h, 0.0], [0.0, 0.0], [0.0, 1.0 / p.I_e]])
    return A, B


def zoh_plant(params: LegExoParams, Ts: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact ZOH discretisation (matrix exponential) of the stiff plant at period Ts (spec §7)."""
    A, B = plant_matrices(params)
    n, m = B.shape
    M = np.zeros((n + m, n + m))
    M[:n, :n] = A
    M[:n, n:] = B
    E = expm(M * Ts)
    return E[:n, :n], E[:n, n:]


def sampled_closed_loop(params: LegExoParams, gains: AdmittanceGains, rate: float, delay_samples: int = 1,
                        velocity_source: str = "measured", prewarp: bool = True) -> SampledLoop:
    """ZOH plant + the discrete controller of :class:`AdmittanceShapingController` + ``delay_samples`` of
    computation delay (τ_e applied at k = τ_cmd computed at k − d). No saturation (linear analysis)."""
    if velocity_source not in VELOCITY_SOURCES:
        raise ValueError(f"velocity_source {velocity_source!r}")
    if delay_samples < 0:
        raise ValueError("delay_samples must be >= 0")
    Ts = 1.0 / rate
    Ap, Bp = zoh_plant(params, Ts)
    b, a = acceleration_filter(gains.omega_l0, rate, prewarp)
    # DF2T biquad as state space: z' = Af z + Bf u, y = Cf z + Df u
    Af = np.array([[-a[1], 1.0], [-a[2], 0.0]])
    Bf = np.array([b[1] - a[1] * b[0], b[2] - a[2] * b[0]])
    Cf = np.array([1.0, 0.0])
    Df = b[0]
    diff = velocity_source == "difference"
    d = int(delay_samples)
    n = 4 + 2 + (1 if diff else 0) + d
    iz, ip, idl = 4, 6, 6 + (1 if diff else 0)
    # u = ω_e as a row over the state
    U = np.zeros(n)
    if diff:
        U[2] = rate
        U[ip] = -rate
    else:
        U[3] = 1.0
    TH = np.zeros(n)
    TH[2] = 1.0
    AF = np.zeros(n)                      # a_f = Cf z + Df u
    AF[iz:iz + 2] = Cf
    AF += Df * U
    T_cmd = gains.K_theta * TH + gains.K_omega * U + gains.K_alpha * AF
    T_app = T_cmd if d == 0 else np.eye(n)[idl + d - 1]
    A = np.zeros((n, n))
    A[0:4, 0:4] = Ap
    A[0:4, :] += np.outer(Bp[:, 1], T_app)
    A[iz:iz + 2, iz:iz + 2] += Af
    A[iz:iz + 2, :] += np.outer(Bf, U)
    if diff:
        A[ip, :] = TH
    if d:
        A[idl, :] = T_cmd
        for i in range(1, d):
            A[idl + i, idl + i - 1] = 1.0
    B = np.zeros((n, 1))
    B[0:4, 0] = Bp[:, 0]
    C = np.zeros((1, n))
    C[0, 0] = 1.0
    return SampledLoop(A, B, C, Ts)


def discretization_error(params: LegExoParams, gains: AdmittanceGains, rate: float, delay_samples: int = 1,
                         velocity_source: str = "measured", w_max: float = 10.0, n: int = 101) -> float:
    """max over ω ∈ (0, w_max] of |X_d(e^{jωT}) − X_heu(jω)| / |X_heu(jω)| (relative complex error)."""
    loop = sampled_closed_loop(params, gains, rate, delay_samples, velocity_source)
    w = np.linspace(w_max / n, w_max, n)
    Xc = CoupledModel(params, gains).X_heu(w)
    Xd = loop.freq_response(w)
    return float(np.max(np.abs(Xd - Xc) / np.abs(Xc)))
