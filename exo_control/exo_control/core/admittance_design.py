"""Synthesis of the admittance-shaping gains: assistance/resistance ratios, hard constraints, optimizer (28).

Pure Python (numpy, scipy), no rclpy. Spec: ``shared/spec/admittance_shaping.md`` §2-§3, §9.

- :func:`assistance_function` (19), :func:`resistance_function` (21, as intended: spec §9 item 3),
  :func:`ratios` (18), (20);
- :func:`evaluate` → :class:`DesignReport`: every margin of one gain set (stability (16), passivity (17),
  comfort (22), the ratios, amplification figures);
- :func:`synthesize`: Nelder-Mead on (28) with the hard constraints, stepping the target assistance from 0 as the
  paper does (continuation, spec §3.5).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
from scipy.optimize import minimize

from .admittance_model import PASSIVITY_GRID, AdmittanceGains, CoupledModel, LegExoParams

#: barrier value of (28) outside the hard constraints (Nelder-Mead "extreme barrier")
_BARRIER = 1.0e6


@dataclass(frozen=True, slots=True)
class DesignSettings:
    """Choices of (28) the paper leaves open (spec §9); defaults are the spec's suggestions."""

    omega_f: float = 10.0                 # [rad/s] top of the band where A and R are evaluated (paper)
    n_freq: int = 2001                    # uniform points on [0, ω_f] for A, R (spec §3.6; no s = 0 singularity)
    w_R: float = 1.0                      # weight of R in (28) (spec §9 item 2)
    epsilon: float | None = 0.4           # comfort bound (22) on |ζ_heu − ζ_h|/ζ_h; None disables (§9 item 1)
    passivity: bool = True                # enforce (17)
    passivity_tol: float = 1e-9           # allowed max Im X_heu / |X_heu| (numerical zero)
    omega_l0_bounds: tuple[float, float] = (1.0, 200.0)   # [rad/s] (spec §9 item 10)
    step: float = 0.01                    # continuation step of the target assistance (paper)
    tol_A: float = 1e-3                   # accepted |A − A_d| (spec §8 item 5)
    tol_R: float = 1e-3                   # accepted R
    fatol: float = 1e-10                  # Nelder-Mead tolerances (spec §3.6: tighter than the paper's 1e-5)
    xatol: float = 1e-8
    maxfev: int = 6000                    # per Nelder-Mead run
    restarts: bool = True                 # multi-start (one gain halved/doubled) when a step is not met
    x0: tuple[float, float, float, float] | None = None   # start for A_d = 0; None: [k_e, b_e, I_e, 50] (§9 item 9)

    def __post_init__(self) -> None:
        if not self.omega_f > 0.0:
            raise ValueError(f"omega_f = {self.omega_f} must be > 0")
        if self.n_freq < 11:
            raise ValueError(f"n_freq = {self.n_freq} is too coarse (>= 11)")
        if self.epsilon is not None and not self.epsilon > 0.0:
            raise ValueError(f"epsilon = {self.epsilon} must be > 0 or None")
        lo, hi = self.omega_l0_bounds
        if not 0.0 < lo < hi:
            raise ValueError(f"omega_l0_bounds = {self.omega_l0_bounds} must satisfy 0 < lo < hi")
        if not 0.0 < self.step <= 0.2:
            raise ValueError(f"step = {self.step} must be in (0, 0.2]")


@dataclass(frozen=True, slots=True)
class DesignReport:
    """Every margin of one gain set on one model."""

    gains: AdmittanceGains
    A: float                  # (18) assistance ratio on [0, ω_f]
    R: float                  # (20) resistance ratio on [0, ω_f]
    gain_margin: float        # (15), inf when L_heu never crosses the negative real axis
    stable: bool              # all roots of Δ in the LHP (the actual hard constraint)
    clamped_stable: bool      # roots of N in the LHP (Nyquist precondition: L_heu has no unstable poles)
    max_pole_real: float      # [1/s] largest real part of the closed-loop poles
    free_exo_rhp: float       # [1/s] largest real part of the free (unstrapped) controlled exo; > 0 by design
    passivity_margin: float   # max Im X_heu / |X_heu|; ≤ 0 ⟺ (17)
    passive: bool
    zeta_h: float             # leg damping ratio
    zeta_heu: float           # dominant-pair damping ratio of the coupled system
    omega_n_heu: float        # [rad/s] dominant-pair natural frequency
    zeta_change: float        # (22) |ζ_heu − ζ_h| / ζ_h
    comfort: bool
    omega_l0_in_bounds: bool
    peak_ratio: float         # max|X_heu| / max|X_h| on [0, ω_f]
    omega_peak: float         # [rad/s] where |X_heu| peaks on [0, ω_f]
    ratio_at_4: float         # |X_heu(4j)| / |X_h(4j)|: motion amplification at 4 rad/s
    torque_per_human_torque: float   # max over [0, ω_f] of |τ_e/τ_h| (for the 6 N m saturation check)
    violations: tuple[str, ...] = field(default=())

    @property
    def feasible(self) -> bool:
        return not self.violations

    def as_dict(self) -> dict:
        def f(x: float) -> float | str:
            return ".inf" if math.isinf(x) else float(x)
        return {
            "assistance_ratio": float(self.A), "resistance_ratio": float(self.R),
            "gain_margin": f(self.gain_margin), "stable": bool(self.stable),
            "clamped_exo_stable": bool(self.clamped_stable), "max_pole_real": float(self.max_pole_real),
            "free_exo_max_pole_real": float(self.free_exo_rhp),
            "passivity_margin": float(self.passivity_margin), "passive": bool(self.passive),
            "zeta_h": float(self.zeta_h), "zeta_heu": float(self.zeta_heu), "omega_n_heu": float(self.omega_n_heu),
            "zeta_change": float(self.zeta_change), "comfort": bool(self.comfort),
            "peak_ratio": float(self.peak_ratio), "omega_peak": float(self.omega_peak),
            "ratio_at_4rad_s": float(self.ratio_at_4),
            "max_exo_torque_per_human_torque": float(self.torque_per_human_torque),
            "violations": list(self.violations),
        }


def assistance_function(X_heu: np.ndarray, X_h: np.ndarray) -> np.ndarray:
    """(19) AF(ω) = max((|X_heu| − |X_h|)/|X_h|, 0)."""
    return np.maximum((np.abs(X_heu) - np.abs(X_h)) / np.abs(X_h), 0.0)


def resistance_function(X_heu: np.ndarray, X_h: np.ndarray) -> np.ndarray:
    """(21) as intended (spec §9 item 3): RF(ω) = max((|X_h| − |X_heu|)/|X_h|, 0)."""
    return np.maximum((np.abs(X_h) - np.abs(X_heu)) / np.abs(X_h), 0.0)


def ratios(w: np.ndarray, X_heu: np.ndarray, X_h: np.ndarray, omega_f: float) -> tuple[float, float]:
    """(18), (20): A = (1/ω_f) ∫₀^ω_f AF dω,  R = (1/ω_f) ∫₀^ω_f RF dω (trapezoidal rule)."""
    A = float(np.trapezoid(assistance_function(X_heu, X_h), w) / omega_f)
    R = float(np.trapezoid(resistance_function(X_heu, X_h), w) / omega_f)
    return A, R


class _Evaluator:
    """(28) for one model: caches the frequency grid and X_h, evaluates reports and the objective."""

    def __init__(self, params: LegExoParams, settings: DesignSettings) -> None:
        self.params = params
        self.s = settings
        self.w = np.linspace(0.0, settings.omega_f, settings.n_freq)
        self.Xh = 1.0 / np.polyval([params.I_h, params.b_h, params.k_h], 1j * self.w)
        self.zeta_h = params.leg_damping_ratio

    def report(self, gains: AdmittanceGains) -> DesignReport:
        s = self.s
        m = CoupledModel(self.params, gains)
        Xheu = m.X_heu(self.w)
        A, R = ratios(self.w, Xheu, self.Xh, s.omega_f)
        poles = m.closed_loop_poles()
        stable = bool(np.all(poles.real < 0.0))
        clamped = bool(np.all(m.clamped_exo_poles().real < 0.0))
        free = m.free_exo_poles()
        gm = m.gain_margin()
        pm = m.passivity_margin(PASSIVITY_GRID)
        passive = pm <= s.passivity_tol
        zeta = m.damping_ratio()
        dz = abs(zeta - self.zeta_h) / self.zeta_h
        comfort = True if s.epsilon is None else dz < s.epsilon
        lo, hi = s.omega_l0_bounds
        in_b = lo <= gains.omega_l0 <= hi
        mag = np.abs(Xheu)
        i_pk = int(np.argmax(mag))
        r4 = float(abs(m.X_heu(4.0)) / abs(m.X_h(4.0)))
        tau_ratio = float(np.max(np.abs(m.tau_e_over_tau_h(self.w))))
        v: list[str] = []
        if not in_b:
            v.append(f"omega_l0 = {gains.omega_l0:.3g} outside [{lo:g}, {hi:g}] rad/s")
        if not stable:
            v.append(f"coupled system unstable (max Re pole {poles.real.max():+.3g} 1/s)")
        if not clamped:
            v.append("leg-clamped controlled exo unstable (L_heu has RHP poles)")
        if not gm > 1.0:
            v.append(f"gain margin {gm:.3f} <= 1 (16)")
        if s.passivity and not passive:
            v.append(f"not passive (17): max Im X_heu/|X_heu| = {pm:.2e}")
        if not comfort:
            v.append(f"comfort (22): |zeta_heu - zeta_h|/zeta_h = {dz:.3f} >= {s.epsilon}")
        return DesignReport(gains, A, R, gm, stable, clamped, float(poles.real.max()),
                            float(free.real.max()) if free.size else -math.inf, pm, passive, self.zeta_h, zeta,
                            m.natural_frequency(), dz, comfort, in_b, float(mag[i_pk] / np.max(np.abs(self.Xh))),
                            float(self.w[i_pk]), r4, tau_ratio, tuple(v))

    def objective(self, x: np.ndarray, target: float) -> float:
        """(28): (A − A_d)² + w R inside the hard constraints, a barrier outside. Cheap tests first."""
        s = self.s
        try:
            g = AdmittanceGains.from_vector(x)
        except ValueError:
            return _BARRIER
        lo, hi = s.omega_l0_bounds
        if not lo <= g.omega_l0 <= hi:
            return _BARRIER
        m = CoupledModel(self.params, g)
        poles = m.closed_loop_poles()
        if np.any(poles.real >= 0.0) or np.any(m.clamped_exo_poles().real >= 0.0):
            return _BARRIER
        if s.epsilon is not None:
            upper = poles[poles.imag > 1e-9]
            ref = self.params.leg_poles
            ref = ref[np.argmax(ref.imag)]
            p = upper[np.argmin(np.abs(upper - ref))] if upper.size else poles[np.argmin(np.abs(poles - ref))]
            if not abs(-p.real / abs(p) - self.zeta_h) / self.zeta_h < s.epsilon:
                return _BARRIER
        if not m.gain_margin() > 1.0:
            return _BARRIER
        if s.passivity and m.passivity_margin(PASSIVITY_GRID) > s.passivity_tol:
            return _BARRIER
        A, R = ratios(self.w, m.X_heu(self.w), self.Xh, s.omega_f)
        return (A - target) ** 2 + s.w_R * R


def evaluate(params: LegExoParams, gains: AdmittanceGains, settings: DesignSettings | None = None) -> DesignReport:
    """All margins of ``gains`` on ``params`` (A, R, GM, passivity, ζ change, ...)."""
    return _Evaluator(params, settings or DesignSettings()).report(gains)


@dataclass(frozen=True, slots=True)
class SynthesisStep:
    target: float
    report: DesignReport
    nfev: int
    accepted: bool


@dataclass(frozen=True, slots=True)
class SynthesisResult:
    """Outcome of :func:`synthesize`. ``report`` is the design for the target when ``feasible``; otherwise the
    design with the largest assistance that meets every hard constraint with R ≤ tol_R found on the continuation
    path (``best_feasible_A``), or, when there is none (not even A_d = 0 is reachable), the last step's optimum,
    which still meets the hard constraints (``best_feasible_A`` is then None)."""

    target: float
    feasible: bool
    report: DesignReport
    best_feasible_A: float | None
    steps: tuple[SynthesisStep, ...]
    message: str

    @property
    def gains(self) -> AdmittanceGains:
        return self.report.gains


def _continuation_targets(target: float, step: float) -> list[float]:
    n = int(math.floor(target / step + 1e-9))
    ts = [round(k * step, 10) for k in range(0, n + 1)]
    if target - ts[-1] > 1e-9:
        ts.append(float(target))
    return ts


def start_point(params: LegExoParams, settings: DesignSettings, ev: "_Evaluator | None" = None) -> np.ndarray:
    """Start of the continuation: the paper's impedance cancellation [k_e, b_e, I_e, 50 rad/s] (spec §9 item 9),
    or, when that violates a hard constraint (a heavy exo arm: cancelling its inertia through the 50 rad/s filter
    is unstable), the same with less inertia cancellation and a faster filter, down to the unpowered exo."""
    ev = ev or _Evaluator(params, settings)
    if settings.x0 is not None:
        cands = [np.array(settings.x0, dtype=float)]
    else:
        lo, hi = settings.omega_l0_bounds
        cands = [np.array((params.k_e, params.b_e, f * params.I_e, min(max(w, lo), hi)), dtype=float)
                 for f in (1.0, 0.5, 0.25, 0.1, 0.0) for w in (50.0, hi)]
        cands.append(np.array((0.0, 0.0, 0.0, min(max(50.0, lo), hi))))   # the unpowered exo
    for x in cands:
        if ev.objective(x, 0.0) < _BARRIER:
            return x
    rep = ev.report(AdmittanceGains.from_vector(cands[0]))
    raise ValueError("no start point satisfies the hard constraints: " + "; ".join(rep.violations))


def synthesize(target: float, params: LegExoParams | None = None, settings: DesignSettings | None = None,
               progress: Callable[[str], None] | None = None) -> SynthesisResult:
    """Solve (28) for the desired assistance ratio ``target``, stepping A_d = 0, step, 2·step, ..., target.

    Each step starts Nelder-Mead from the previous step's gains (the first from [k_e, b_e, I_e, 50 rad/s]). A step
    is accepted when its optimum satisfies every hard constraint, |A − A_d| ≤ tol_A and R ≤ tol_R. When a step
    cannot be met, the search stops and the result is infeasible, carrying the best feasible design found.
    """
    params = params or LegExoParams.paper()
    s = settings or DesignSettings()
    if not (math.isfinite(target) and 0.0 <= target <= 1.0):
        raise ValueError(f"target assistance ratio {target!r} must be in [0, 1]")
    ev = _Evaluator(params, s)
    x = start_point(params, s, ev)
    steps: list[SynthesisStep] = []
    best: DesignReport | None = None

    def met(r: DesignReport, t: float, tight: float = 1.0) -> bool:
        return r.feasible and abs(r.A - t) <= s.tol_A * tight and r.R <= s.tol_R

    def nm(start: np.ndarray, t: float):
        return minimize(ev.objective, start, args=(t,), method="Nelder-Mead",
                        options={"fatol": s.fatol, "xatol": s.xatol, "maxfev": s.maxfev})

    for t in _continuation_targets(target, s.step):
        res = nm(x, t)
        nfev = int(res.nfev)
        rep = ev.report(AdmittanceGains.from_vector(res.x))
        if not met(rep, t, 0.1) and s.restarts:
            # The simplex stalls where two hard constraints meet (passivity and comfort at high A_d): restart from
            # the previous optimum with one gain halved or doubled at a time and keep the best feasible optimum.
            cands = [res]
            for i in range(4):
                for fac in (0.5, 2.0):
                    start = x.copy()
                    start[i] *= fac
                    if ev.objective(start, t) >= _BARRIER:
                        continue
                    r2 = nm(start, t)
                    nfev += int(r2.nfev)
                    cands.append(r2)
            res = min(cands, key=lambda r: float(r.fun))
            rep = ev.report(AdmittanceGains.from_vector(res.x))
        xs = np.asarray(res.x, dtype=float)
        ok = met(rep, t)
        steps.append(SynthesisStep(t, rep, nfev, ok))
        if progress is not None:
            progress(f"A_d = {t:.4f}: A = {rep.A:.4f}, R = {rep.R:.2e}, GM = {rep.gain_margin:.3g}, "
                     f"zeta = {rep.zeta_heu:.4f}, {'ok' if ok else 'NOT met'} ({nfev} evaluations)")
        if rep.feasible and rep.R <= s.tol_R and (best is None or rep.A > best.A):
            best = rep
        if not ok:
            head = (f"target assistance ratio {target:.4f} is not feasible under the constraints (passivity "
                    f"{'on' if s.passivity else 'off'}, epsilon {s.epsilon}): the continuation stopped at "
                    f"A_d = {t:.4f} (reached A = {rep.A:.4f}, R = {rep.R:.3g})")
            if best is None:
                msg = head + "; no design meets R <= {:g} even for A_d = 0 (the exo cannot be made transparent)".format(
                    s.tol_R)
                return SynthesisResult(target, False, rep, None, tuple(steps), msg)
            msg = head + f"; best feasible assistance ratio found: {best.A:.4f}"
            return SynthesisResult(target, False, best, best.A, tuple(steps), msg)
        x = xs
    final = steps[-1].report
    return SynthesisResult(target, True, final, final.A, tuple(steps),
                           f"target {target:.4f} met: A = {final.A:.4f}, R = {final.R:.2e}")


def max_feasible_assistance(params: LegExoParams | None = None, settings: DesignSettings | None = None,
                            limit: float = 1.0, progress: Callable[[str], None] | None = None) -> SynthesisResult:
    """Step the target up to ``limit`` until a step fails: the largest assistance the constraints allow
    (the paper's 0.1422 with passivity; this continuation reaches 0.12-0.24 depending on ε, spec §3.5)."""
    return synthesize(limit, params, settings, progress)
