"""Coupled leg-exoskeleton model of integral admittance shaping (pure Python, no rclpy).

Source: Nagarajan, Aguirre-Ollinger, Goswami, "Integral admittance shaping", RAS 2016; engineering spec
``shared/spec/admittance_shaping.md`` (cited as "spec §n"). Equation numbers (n) are the paper's.

Everything is kept in the polynomial form of spec §1.3 (coefficient arrays, highest power first, as numpy.polyval
and scipy.signal use them), so there is no s = 0 singularity and the closed-loop characteristic polynomial comes
out directly. The 1/s of the admittances (6)-(13) is cancelled symbolically:

    D_h = I_h s² + b_h s + k_h,   D_e = I_e s² + b_e s + k_e,   C = b_c s + k_c,   F = s² + √2 ω_l0 s + ω_l0²
    Q̃ = K_α ω_l0² s² + (K_ω s + K_θ) F          controller (26)-(27) times F, acting on Θ_e
    N = (D_e + C) F − Q̃,  Δ = (D_h + C) N − C² F
    X_heu = N / Δ,  L_heu = C (D_e F − Q̃) / (D_h N),  Θ_e/Θ_h = C F / N
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields, replace

import numpy as np

SQRT2 = math.sqrt(2.0)


def _padd(*polys: np.ndarray) -> np.ndarray:
    out = np.zeros(1)
    for p in polys:
        out = np.polyadd(out, p)
    return out


@dataclass(frozen=True, slots=True)
class LegExoParams:
    """Linear 1-DOF leg, exoskeleton arm and compliant coupling about the hip, (1)-(3). SI units, per hip."""

    I_h: float = 3.38      # [kg m²] leg inertia about the hip (Appendix A)
    b_h: float = 3.5       # [N m s/rad] leg damping
    k_h: float = 54.7      # [N m/rad] leg stiffness incl. linearised gravity
    I_e: float = 0.01178   # [kg m²] exoskeleton arm inertia (system identification)
    b_e: float = 0.345     # [N m s/rad]
    k_e: float = 0.339     # [N m/rad]
    b_c: float = 9.47      # [N m s/rad] cuff + soft-tissue coupling damping
    k_c: float = 1905.0    # [N m/rad] coupling stiffness

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if not (isinstance(v, (int, float)) and math.isfinite(v)):
                raise ValueError(f"model parameter {f.name} = {v!r} is not a finite number")
        if self.I_h <= 0.0 or self.I_e <= 0.0:
            raise ValueError(f"inertias must be positive (I_h = {self.I_h}, I_e = {self.I_e})")
        for name in ("b_h", "k_h", "b_e", "k_e", "b_c", "k_c"):
            if getattr(self, name) < 0.0:
                raise ValueError(f"model parameter {name} = {getattr(self, name)} must be >= 0")

    @staticmethod
    def paper() -> "LegExoParams":
        """Appendix A: 65 kg / 165 cm male, knee extended; modified Honda SMA exoskeleton."""
        return LegExoParams()

    @staticmethod
    def from_dict(d: dict) -> "LegExoParams":
        names = {f.name for f in fields(LegExoParams)}
        unknown = set(d) - names
        if unknown:
            raise ValueError(f"unknown model parameter(s): {', '.join(sorted(unknown))} "
                             f"(known: {', '.join(sorted(names))})")
        return LegExoParams(**{k: float(v) for k, v in d.items()})

    def as_dict(self) -> dict[str, float]:
        return {k: float(v) for k, v in asdict(self).items()}

    def scaled(self, **factors: float) -> "LegExoParams":
        """A copy with some parameters multiplied by factors (robustness studies, spec §5)."""
        return replace(self, **{k: getattr(self, k) * float(f) for k, f in factors.items()})

    @property
    def leg_damping_ratio(self) -> float:
        """ζ_h = b_h / (2 √(I_h k_h)) (spec §1.2)."""
        return self.b_h / (2.0 * math.sqrt(self.I_h * self.k_h))

    @property
    def leg_poles(self) -> np.ndarray:
        return np.roots([self.I_h, self.b_h, self.k_h])


@dataclass(frozen=True, slots=True)
class AdmittanceGains:
    """Controller (26)-(27): τ_e = K_θ θ_e + K_ω θ̇_e + K_α · H_l0{θ̈_e} (positive feedback)."""

    K_theta: float   # [N m/rad]
    K_omega: float   # [N m s/rad]
    K_alpha: float   # [kg m²]
    omega_l0: float  # [rad/s] cut-off of the 2nd-order Butterworth H_l0 (27)

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if not (isinstance(v, (int, float)) and math.isfinite(v)):
                raise ValueError(f"gain {f.name} = {v!r} is not a finite number")
        if self.omega_l0 <= 0.0:
            raise ValueError(f"omega_l0 = {self.omega_l0} must be > 0")

    @staticmethod
    def zero(omega_l0: float = 50.0) -> "AdmittanceGains":
        """The unpowered exoskeleton (K = 0)."""
        return AdmittanceGains(0.0, 0.0, 0.0, omega_l0)

    @staticmethod
    def from_vector(x) -> "AdmittanceGains":
        return AdmittanceGains(float(x[0]), float(x[1]), float(x[2]), float(x[3]))

    def as_vector(self) -> np.ndarray:
        return np.array([self.K_theta, self.K_omega, self.K_alpha, self.omega_l0])

    @staticmethod
    def from_dict(d: dict) -> "AdmittanceGains":
        try:
            return AdmittanceGains(float(d["K_theta"]), float(d["K_omega"]), float(d["K_alpha"]), float(d["omega_l0"]))
        except KeyError as exc:
            raise ValueError(f"gains need K_theta, K_omega, K_alpha, omega_l0; missing {exc}") from exc

    def as_dict(self) -> dict[str, float]:
        return {k: float(v) for k, v in asdict(self).items()}


def butterworth_den(omega_l0: float) -> np.ndarray:
    """F(s) = s² + √2 ω_l0 s + ω_l0², denominator of H_l0 (27)."""
    return np.array([1.0, SQRT2 * omega_l0, omega_l0 ** 2])


def controller_times_f(g: AdmittanceGains) -> np.ndarray:
    """Q̃(s) = K_α ω_l0² s² + (K_ω s + K_θ) F(s): (26)-(27) multiplied by F, acting on Θ_e (spec §1.3)."""
    F = butterworth_den(g.omega_l0)
    return _padd(np.array([g.K_alpha * g.omega_l0 ** 2, 0.0, 0.0]), np.polymul([g.K_omega, g.K_theta], F))


class CoupledModel:
    """The coupled leg + cuff + controlled exoskeleton of Fig. 3, in polynomial form (spec §1.3).

    All frequency functions take ω [rad/s] (scalar or array) and evaluate at s = jω.
    """

    __slots__ = ("params", "gains", "D_h", "D_e", "C", "F", "Q", "N", "Delta", "E_free")

    def __init__(self, params: LegExoParams, gains: AdmittanceGains) -> None:
        p = params
        self.params = p
        self.gains = gains
        self.D_h = np.array([p.I_h, p.b_h, p.k_h])
        self.D_e = np.array([p.I_e, p.b_e, p.k_e])
        self.C = np.array([p.b_c, p.k_c])
        self.F = butterworth_den(gains.omega_l0)
        self.Q = controller_times_f(gains)
        # N = (D_e + C) F − Q̃: the controlled exo with the leg clamped (poles of L_heu)
        self.N = np.polysub(np.polymul(_padd(self.D_e, self.C), self.F), self.Q)
        # Δ = (D_h + C) N − C² F: closed-loop characteristic polynomial (degree 6)
        self.Delta = np.polysub(np.polymul(_padd(self.D_h, self.C), self.N),
                                np.polymul(np.polymul(self.C, self.C), self.F))
        # D_e F − Q̃: the controlled exo with nothing attached (unstable by design, spec §9 safety)
        self.E_free = np.polysub(np.polymul(self.D_e, self.F), self.Q)

    # --- transfer functions -----------------------------------------------------------------------------------
    def X_h(self, w) -> np.ndarray:
        """(7) leg integral admittance Θ_h/τ_h = 1/D_h."""
        s = 1j * np.asarray(w, dtype=float)
        return 1.0 / np.polyval(self.D_h, s)

    def X_heu(self, w) -> np.ndarray:
        """(13) coupled integral admittance Θ_h/τ_h = N/Δ (spec §1.3)."""
        s = 1j * np.asarray(w, dtype=float)
        return np.polyval(self.N, s) / np.polyval(self.Delta, s)

    def L_heu(self, w) -> np.ndarray:
        """(14) loop transfer function Y_h Z_ceu = C (D_e F − Q̃) / (D_h N)."""
        s = 1j * np.asarray(w, dtype=float)
        return (np.polyval(self.C, s) * np.polyval(self.E_free, s)) / (np.polyval(self.D_h, s) * np.polyval(self.N, s))

    def exo_over_leg(self, w) -> np.ndarray:
        """Θ_e/Θ_h = C F / N (spec §1.3, §7: θ_e tracks θ_h closely because the cuff is stiff)."""
        s = 1j * np.asarray(w, dtype=float)
        return np.polyval(self.C, s) * np.polyval(self.F, s) / np.polyval(self.N, s)

    def tau_e_over_tau_h(self, w) -> np.ndarray:
        """Actuator torque per unit human torque: τ_e/τ_h = (Q̃/F)·(Θ_e/Θ_h)·X_heu = Q̃ C / Δ."""
        s = 1j * np.asarray(w, dtype=float)
        return np.polyval(self.Q, s) * np.polyval(self.C, s) / np.polyval(self.Delta, s)

    def loop_polys(self) -> tuple[np.ndarray, np.ndarray]:
        """Numerator and denominator of L_heu."""
        return np.polymul(self.C, self.E_free), np.polymul(self.D_h, self.N)

    # --- poles ------------------------------------------------------------------------------------------------
    def closed_loop_poles(self) -> np.ndarray:
        """Roots of Δ(s) (= eigenvalues of the 6-state A matrix of spec §1.4)."""
        return np.roots(self.Delta)

    def clamped_exo_poles(self) -> np.ndarray:
        """Roots of N: the controlled exo with the leg clamped = poles of L_heu."""
        return np.roots(self.N)

    def free_exo_poles(self) -> np.ndarray:
        """Roots of D_e F − Q̃: the controlled exo with nothing attached."""
        return np.roots(np.trim_zeros(self.E_free, "f"))

    def is_stable(self) -> bool:
        """Coupled stability, the actual hard constraint (spec §9 item 4): all roots of Δ in the open LHP."""
        return bool(np.all(self.closed_loop_poles().real < 0.0))

    def state_space(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """6-state model of spec §1.4, x = [θ_h, θ̇_h, θ_e, θ̇_e, x_f, v_f], u = τ_h, y = θ_h."""
        p, g = self.params, self.gains
        w2 = g.omega_l0 ** 2
        A = np.zeros((6, 6))
        A[0, 1] = 1.0
        A[1, :] = np.array([-(p.k_h + p.k_c), -(p.b_h + p.b_c), p.k_c, p.b_c, 0.0, 0.0]) / p.I_h
        A[2, 3] = 1.0
        A[3, :] = np.array([p.k_c, p.b_c, -(p.k_e + p.k_c - g.K_theta), -(p.b_e + p.b_c - g.K_omega),
                            0.0, g.K_alpha]) / p.I_e
        A[4, 5] = 1.0
        A[5, :] = np.array([0.0, 0.0, 0.0, w2, -w2, -SQRT2 * g.omega_l0])
        B = np.zeros((6, 1))
        B[1, 0] = 1.0 / p.I_h
        Cm = np.zeros((1, 6))
        Cm[0, 0] = 1.0
        return A, B, Cm, np.zeros((1, 1))

    # --- margins ----------------------------------------------------------------------------------------------
    def phase_crossovers(self) -> np.ndarray:
        """Frequencies ω ≥ 0 where L_heu(jω) is real and negative (crossings of the negative real axis)."""
        num, den = self.loop_polys()
        # Im{num(jω) · conj(den(jω))} = 0 is a real polynomial in ω: build it from the even/odd parts.
        im_poly = _imag_part_poly(np.polymul(_jw_poly(num), _conj_jw_poly(den)))
        crossings = []
        if im_poly.size and np.any(im_poly != 0.0):
            for r in np.roots(np.trim_zeros(im_poly, "f")):
                if abs(r.imag) <= 1e-7 * max(1.0, abs(r.real)) and r.real >= 0.0:
                    crossings.append(r.real)
        crossings.append(0.0)  # DC is always a candidate (L real there)
        ws = np.unique(np.round(np.array(crossings), 12))
        L = self.L_heu(ws)
        keep = (L.real < 0.0) & (np.abs(L.imag) <= 1e-6 * np.abs(L) + 1e-300)
        return ws[keep]

    def gain_margin(self) -> float:
        """(15) GM = 1/|L_heu(jω_c)| at the negative-real-axis crossing with the largest |L| (spec §9 item 4).

        ``inf`` when the Nyquist plot never crosses the negative real axis.
        """
        wc = self.phase_crossovers()
        if wc.size == 0:
            return math.inf
        return float(1.0 / np.max(np.abs(self.L_heu(wc))))

    def passivity_margin(self, w: np.ndarray | None = None) -> float:
        """max over ω of Im X_heu(jω) / |X_heu(jω)|  (≤ 0 ⟺ ∠X_heu ∈ [−180°, 0°], condition (17)).

        On the given grid (default spec §3.6: 4001 log points on [1e-3, 1e5] rad/s) plus the stationary points
        and zero crossings of Im X_heu from the exact polynomial test, so narrow violations between grid points
        are not missed. Normalised by |X_heu| (sin of the phase excess), so it is scale free.
        """
        if w is None:
            w = PASSIVITY_GRID
        cand = [np.asarray(w, dtype=float), self._passivity_critical_points()]
        ws = np.concatenate(cand)
        X = self.X_heu(ws)
        return float(np.max(X.imag / np.abs(X)))

    def _passivity_critical_points(self) -> np.ndarray:
        """ω > 0 between consecutive real roots of Im{N(jω) conj Δ(jω)} (the sign of Im X_heu is constant there)."""
        im_poly = _imag_part_poly(np.polymul(_jw_poly(self.N), _conj_jw_poly(self.Delta)))
        im_poly = np.trim_zeros(im_poly, "f")
        if im_poly.size < 2:
            return np.empty(0)
        roots = np.roots(im_poly)
        is_real = np.abs(roots.imag) <= 1e-6 * np.maximum(1.0, np.abs(roots.real))
        real = np.sort(roots[is_real & (roots.real > 0)].real)
        if real.size == 0:
            return np.empty(0)
        mids = np.concatenate(([real[0] * 0.5], np.sqrt(real[:-1] * real[1:]), [real[-1] * 2.0]))
        return mids

    def is_passive(self, tol: float = 1e-9) -> bool:
        """Coupled passivity (17)."""
        return self.passivity_margin() <= tol

    def dominant_pair(self) -> complex:
        """The closed-loop pole (Im > 0) nearest the leg's own pole (spec §9 item 7)."""
        poles = self.closed_loop_poles()
        upper = poles[poles.imag > 1e-9]
        ref = self.params.leg_poles
        ref = ref[np.argmax(ref.imag)]
        if upper.size == 0:
            return complex(poles[np.argmin(np.abs(poles - ref))])
        return complex(upper[np.argmin(np.abs(upper - ref))])

    def damping_ratio(self) -> float:
        """ζ_heu of the dominant pair: −Re p / |p|."""
        p = self.dominant_pair()
        return float(-p.real / abs(p))

    def natural_frequency(self) -> float:
        return float(abs(self.dominant_pair()))


PASSIVITY_GRID = np.logspace(-3, 5, 4001)


def _jw_poly(p: np.ndarray) -> np.ndarray:
    """Coefficients (highest first, complex) of p(jω) as a polynomial in ω."""
    p = np.asarray(p, dtype=float)
    n = p.size - 1
    return np.array([c * (1j) ** (n - i) for i, c in enumerate(p)], dtype=complex)


def _conj_jw_poly(p: np.ndarray) -> np.ndarray:
    """Coefficients of conj(p(jω)) = p(−jω) for real ω."""
    return np.conj(_jw_poly(p))


def _imag_part_poly(c: np.ndarray) -> np.ndarray:
    return np.asarray(c).imag.copy()
