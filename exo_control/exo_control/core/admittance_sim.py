"""1-DOF coupled leg-exoskeleton simulation for the admittance-shaping claims (pure Python, no rclpy).

Spec ``shared/spec/admittance_shaping.md`` §7 "Simulation plant" and §8 items 7-11. The plant (1)-(3) is
discretised exactly (matrix exponential, ZOH) at the control rate; the controller is the runtime class
:class:`~exo_control.core.admittance_controller.AdmittanceShapingController` itself (saturation included), with an
optional computation delay of whole samples.

Two experiments:
- :meth:`OneDofSim.run_torque`: a prescribed human torque τ_h(t) → motion (motion amplification, §8 item 7);
- :meth:`OneDofSim.run_motion`: a prescribed hip motion θ_h(t), the human torque that produces it solved from (1)
  (torque reduction, §8 item 8).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np
from scipy.linalg import expm

from .admittance_controller import AdmittanceShapingController, HipAdmittanceRuntime, RuntimeConfig, zoh_plant
from .admittance_model import AdmittanceGains, LegExoParams


@dataclass(frozen=True, slots=True)
class Trace:
    """Time series of one run (arrays of equal length, one entry per control sample)."""

    t: np.ndarray
    theta_h: np.ndarray
    omega_h: np.ndarray
    theta_e: np.ndarray
    omega_e: np.ndarray
    tau_h: np.ndarray
    tau_e: np.ndarray          # applied actuator torque (after clip and delay)
    saturated: np.ndarray      # bool per sample


@dataclass(frozen=True, slots=True)
class Sinusoid:
    amplitude: float
    phase: float               # [rad] of x(t) = amplitude · sin(ω t + phase)
    offset: float


def fit_sinusoid(t: np.ndarray, x: np.ndarray, omega: float) -> Sinusoid:
    """Least-squares fit x ≈ a sin ωt + b cos ωt + c."""
    M = np.column_stack([np.sin(omega * t), np.cos(omega * t), np.ones_like(t)])
    (a, b, c), *_ = np.linalg.lstsq(M, x, rcond=None)
    return Sinusoid(float(math.hypot(a, b)), float(math.atan2(b, a)), float(c))


def steady_window(trace: Trace, omega: float, periods: int = 4) -> np.ndarray:
    """Boolean mask of the last ``periods`` whole periods of a run."""
    T = 2.0 * math.pi / omega
    return trace.t >= trace.t[-1] - periods * T


@dataclass(frozen=True, slots=True)
class SineSummary:
    """Steady-state figures of a sinusoidal run."""

    theta_h_amplitude: float     # [rad]
    tau_h_amplitude: float       # [N m]
    tau_e_amplitude: float       # [N m]
    tau_e_phase_vs_omega_e: float   # [deg] phase of τ_e relative to θ̇_e (0: pure negative damper)
    saturated_fraction: float


def summarize(trace: Trace, omega: float, periods: int = 4) -> SineSummary:
    m = steady_window(trace, omega, periods)
    t = trace.t[m]
    th = fit_sinusoid(t, trace.theta_h[m], omega)
    th_tau = fit_sinusoid(t, trace.tau_h[m], omega)
    te = fit_sinusoid(t, trace.tau_e[m], omega)
    we = fit_sinusoid(t, trace.omega_e[m], omega)
    ph = math.degrees(math.remainder(te.phase - we.phase, 2.0 * math.pi)) if te.amplitude > 1e-9 else math.nan
    return SineSummary(th.amplitude, th_tau.amplitude, te.amplitude, ph, float(np.mean(trace.saturated[m])))


class OneDofSim:
    """Leg + cuff + exo arm about one hip, at ``rate`` Hz; ``gains=None`` is the unpowered exo, ``exo=False``
    the bare leg (no exoskeleton at all)."""

    def __init__(self, params: LegExoParams, rate: float = 1000.0, gains: AdmittanceGains | None = None,
                 exo: bool = True, delay_samples: int = 1, velocity_source: str = "difference",
                 torque_limit: float = 6.0) -> None:
        if rate <= 0.0:
            raise ValueError(f"rate = {rate} must be > 0")
        if delay_samples < 0:
            raise ValueError("delay_samples must be >= 0")
        self.params = params
        self.rate = float(rate)
        self.Ts = 1.0 / rate
        self.exo = bool(exo)
        self.delay = int(delay_samples)
        self.controller = (AdmittanceShapingController(gains, rate, torque_limit, velocity_source)
                           if (gains is not None and exo) else None)
        self.Ad, self.Bd = zoh_plant(params, self.Ts)
        p = params
        # bare leg (1) with τ_c = 0
        self.Al, self.Bl = _zoh(np.array([[0.0, 1.0], [-p.k_h / p.I_h, -p.b_h / p.I_h]]),
                                np.array([[0.0], [1.0 / p.I_h]]), self.Ts)
        # exo subsystem (2)-(3) driven by a prescribed leg motion: inputs [θ_h, θ̇_h, τ_e]
        # (the stiff cuff makes a held θ_h far too coarse: the leg motion enters by first-order hold, τ_e by ZOH)
        self.Ae, self.Be, self.Be_ramp = _foh(
            np.array([[0.0, 1.0], [-(p.k_e + p.k_c) / p.I_e, -(p.b_e + p.b_c) / p.I_e]]),
            np.array([[0.0, 0.0, 0.0], [p.k_c / p.I_e, p.b_c / p.I_e, 1.0 / p.I_e]]), self.Ts)

    def _command(self, theta_e: float, omega_e: float, queue: list[float]) -> tuple[float, bool]:
        """Controller at sample k; returns the torque applied over [k, k+1) after the delay."""
        if self.controller is None:
            return 0.0, False
        cmd = self.controller.update(theta_e, omega_e)
        sat = self.controller.saturated
        queue.append(cmd)
        return queue.pop(0), sat

    def run_torque(self, tau_h: Callable[[float], float], duration: float) -> Trace:
        """Prescribed human torque (held over each sample, evaluated mid-sample)."""
        n = int(round(duration * self.rate))
        t = np.arange(n) * self.Ts
        out = np.zeros((n, 4))
        th_in = np.array([tau_h(ti + 0.5 * self.Ts) for ti in t])
        te = np.zeros(n)
        sat = np.zeros(n, dtype=bool)
        if self.controller is not None:
            self.controller.reset()
        queue = [0.0] * self.delay
        if not self.exo:
            x = np.zeros(2)
            for k in range(n):
                out[k, :2] = x
                x = self.Al @ x + self.Bl[:, 0] * th_in[k]
            return Trace(t, out[:, 0], out[:, 1], out[:, 0], out[:, 1], th_in, te, sat)
        x = np.zeros(4)
        for k in range(n):
            out[k] = x
            te[k], sat[k] = self._command(x[2], x[3], queue)
            x = self.Ad @ x + self.Bd @ np.array([th_in[k], te[k]])
            if not np.all(np.isfinite(x)) or abs(x[2]) > 1e3:
                out[k + 1:] = np.nan
                break
        return Trace(t, out[:, 0], out[:, 1], out[:, 2], out[:, 3], th_in, te, sat)

    def run_motion(self, theta_h: Callable[[float], float], omega_h: Callable[[float], float],
                   alpha_h: Callable[[float], float], duration: float) -> Trace:
        """Prescribed hip motion; τ_h solved from (1): τ_h = I_h θ̈_h + b_h θ̇_h + k_h θ_h + τ_c, with the
        cuff torque (3) from the simulated exo arm (2), which the prescribed motion drives."""
        p = self.params
        n = int(round(duration * self.rate))
        t = np.arange(n) * self.Ts
        th = np.array([theta_h(ti) for ti in t])
        wh = np.array([omega_h(ti) for ti in t])
        ah = np.array([alpha_h(ti) for ti in t])
        th_next = np.array([theta_h(ti + self.Ts) for ti in t])
        wh_next = np.array([omega_h(ti + self.Ts) for ti in t])
        xe = np.zeros((n, 2))
        te = np.zeros(n)
        sat = np.zeros(n, dtype=bool)
        tau_h = p.I_h * ah + p.b_h * wh + p.k_h * th
        if self.exo:
            if self.controller is not None:
                self.controller.reset()
            queue = [0.0] * self.delay
            x = np.zeros(2)
            for k in range(n):
                xe[k] = x
                te[k], sat[k] = self._command(x[0], x[1], queue)
                x = (self.Ae @ x + self.Be @ np.array([th[k], wh[k], te[k]])
                     + self.Be_ramp @ np.array([th_next[k] - th[k], wh_next[k] - wh[k], 0.0]))
            tau_c = p.b_c * (wh - xe[:, 1]) + p.k_c * (th - xe[:, 0])   # (3)
            tau_h = tau_h + tau_c
        else:
            xe[:, 0], xe[:, 1] = th, wh
        return Trace(t, th, wh, xe[:, 0], xe[:, 1], tau_h, te, sat)


def decoupled_run(params: LegExoParams, gains: AdmittanceGains, rate: float,
                  duration: float = 2.0) -> tuple[float, str]:
    """The arm alone (k_c = b_c = 0, not strapped to a leg) with the runtime enabled after a small push.

    Returns (time of the trip [s], why); the positive feedback makes it diverge (spec §7 safety, §8 item 11)."""
    free = params.scaled(k_c=0.0, b_c=0.0)
    Ad, Bd = zoh_plant(free, 1.0 / rate)
    rt = HipAdmittanceRuntime(gains, RuntimeConfig(rate=rate, ramp_time=0.0, velocity_limit=8.0,
                                                   torque_limit=6.0))
    rt.set_enabled(True)
    x = np.array([0.0, 0.0, 0.01, 0.0])
    tau = 0.0
    for k in range(int(duration * rate)):
        out = rt.step(k / rate, [x[2], x[2]], [x[3], x[3]])
        if out.state == "tripped":
            return k / rate, rt.tripped_reason
        x = Ad @ x + Bd @ np.array([0.0, tau])
        tau = float(out.torque[0])   # one-sample delay
    return math.inf, f"no trip; |theta_e| = {abs(x[2]):.3g} rad"


def _zoh(A: np.ndarray, B: np.ndarray, Ts: float) -> tuple[np.ndarray, np.ndarray]:
    n, m = B.shape
    M = np.zeros((n + m, n + m))
    M[:n, :n] = A
    M[:n, n:] = B
    E = expm(M * Ts)
    return E[:n, :n], E[:n, n:]


def _foh(A: np.ndarray, B: np.ndarray, Ts: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Exact discretisation for inputs that ramp linearly over a sample: x+ = Φ x + Γ1 u_k + Γ2 (u_k+1 − u_k)."""
    n, m = B.shape
    M = np.zeros((n + 2 * m, n + 2 * m))
    M[:n, :n] = A
    M[:n, n:n + m] = B
    M[n:n + m, n + m:] = np.eye(m) / Ts
    E = expm(M * Ts)
    return E[:n, :n], E[:n, n:n + m], E[:n, n + m:]
