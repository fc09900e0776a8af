"""Upper layer of the hybrid FES controller (hybrid FES spec §3.1-3.2, §3.5; Chang et al. 2022).

- Robust sliding-mode kinematic law (11) for all four joints: its hip rows are the "hip sliding-mode controller"
  (motors), its knee rows drive the muscles (§3.0, §3.3).
- Integral knee-torque loop (15)-(18) with the time-varying virtual knee spring K(t) (30-harmonic series), using
  the previous tick's u_s in (11) (D17), optional anti-windup (D10).
- Optional delay-aware variant (beyond the paper, ``delay_compensation: feedforward``): (a) a feedforward of the
  reference gait's knee muscle demand, computed by inverse dynamics of the leg model on q_d and expressed as the
  pulse width the nominal muscle needs, evaluated ``ff_lead`` seconds ahead so that it arrives through the
  muscle's delay on time; (b) a predictor in the knee rows of (7): the error predicted ``ff_predictor`` seconds
  ahead, e + T_p ė (phase lead against the delay that makes the paper's high-gain loop limit-cycle).

Vectors use this project's order [left_hip, left_knee, right_hip, right_knee] and convention (hip flexion +, knee
flexion −; + torque accelerates + angle, so + knee torque extends). The laws are sign-covariant, so (6)-(19) hold
as written in this convention. Knee 2-vectors are [left, right] (the paper orders [rk, lk]).
Units (§9 D1): (6)-(11) in degrees by default (``kin_angle_unit``), (15)-(18) in SI.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields
from typing import Any, Mapping

import numpy as np

from .trajectory import GaitReference, ReferenceSample

HIP_IDX = (0, 2)
KNEE_IDX = (1, 3)
LEG_ROWS = ([0, 1], [2, 3])  # [hip, knee] rows of the left and right leg
DEG = 180.0 / math.pi


@dataclass(frozen=True, slots=True)
class FesControllerConfig:
    """Every §9 decision and gain of §3.6 as a parameter (defaults = spec §9 / §10)."""

    # (6)-(11) kinematic law, §3.6 gains
    alpha: float = 20.0
    k1: float = 0.4
    k2: float = 0.35
    k3: float = 0.002
    k4: float = 0.0001
    k5: float = 0.05
    kin_angle_unit: str = "deg"          # D1: "deg" (default) or "rad" for (6)-(11)
    switching: str = "sign"              # D16: "sign" (paper) or "sat" (boundary layer)
    sat_eps_r: float = 0.5               # [deg/s-equivalent in kin units] boundary layer width on r_κ
    # Stride fade-in over the S9 treadmill ramp: q_d = q_0 + s(t) (q_ref(t) − q_0), s = min(1, t_on / (N T_gait)),
    # q_0 = the measured posture at the first kinematic tick, t_on = time since then, N = this many reference gait
    # cycles (the belt ramps over 5); 0 = off (the paper's full stride from the first tick). Why (cable rig,
    # exo_fes/README.md "Cable topology"): a full-speed stride against the ramping belt puts the hip
    # commands of (11) at 40-50 A raw in cycles 2-4 (≤ 38 A after the ramp, ≤ 28 A with the fade-in), and through
    # the 20 ms cable lag they pass I_stop for > t_hold (S3 stop). The metrics start 6 cycles after the ramp.
    stride_fade_in_cycles: float = 0.0
    # Norm in the robust terms k3‖z_κ‖ + k4‖z_κ‖² + k5‖u_s‖ of (11): "joint" (paper: z_κ and u_s of all four joints)
    # or "leg" (each leg's rows use that leg's [e, r] of hip and knee and its own u_s). "leg" is for the hip-fixed
    # rig, whose legs are mechanically independent (§2.4: each leg's dynamics and uncertainty depend on its own
    # state only). Why (cable rig, exo_fes/README.md "Cable topology"): with the shared norm one knee's delayed-
    # muscle error (20° → ‖z_κ‖ ≈ 600) adds ~12 A to the OTHER leg's hip command while it sits at I_max, and
    # through the 20 ms cable lag its raw command passes I_stop for > t_hold (S3 stop at 95 s and 131 s, seeds 2, 5).
    robust_norm: str = "joint"
    # (15)-(18) stiffness loop (SI)
    k6: float = 0.05
    k7: float = 6.5
    k8: float = 0.05
    k7_form: str = "norm"                # D8: "norm" (‖e_κk‖, proof-consistent), "literal" (vector), "abs" (|e_κk,i|)
    k8_knee_command_unit: str = "si"     # §10: ‖u_κk‖ of (11) taken in SI (× π/180 when (11) runs in degrees)
    sat_eps_es: float = 0.05             # [N m s] boundary layer on e_s when switching == "sat"
    stiffness_k1: float = 10.0           # K1 [N m/rad]
    stiffness_k2: float = 14.0           # K2 [N m/rad] (D6: 14 = K1 + 4 default, 4 alternative)
    stiffness_harmonics: int = 30
    stiffness_clock: str = "time"        # D7: "time" (paper, period stiffness_period) or "gait" (period T_gait)
    stiffness_period: float = 2.0        # [s]
    anti_windup: bool = False            # D10: clamp |e_s| <= es_max and freeze while the knee motor saturates
    es_max: float = 50.0                 # [N m s]
    # delay-aware variant (beyond the paper)
    delay_compensation: str = "none"     # "none" (paper) or "feedforward"
    ff_lead: float = 0.08                # [s] how far ahead the reference demand is evaluated (≈ muscle delay)
    ff_gain: float = 0.7                 # scale on the feedforward command (1.0 over-drives stance: contact)
    ff_feedback_scale: float = 1.0       # scale on the knee rows' feedback of (11) while the feedforward is on
    ff_k_m: float = 10.0                 # [us/unit] k_m of (21) the feedforward is divided by (same as allocator)
    ff_pw_threshold: float = 50.0        # [us] nominal muscle model used to invert torque → pulse width
    ff_pw_saturation: float = 400.0      # [us]
    ff_tau_max_extension: float = 40.0   # [N m] nominal quadriceps torque
    ff_tau_max_flexion: float = 25.0     # [N m] nominal hamstrings torque
    ff_predictor: float = 0.06           # [s] delay-aware variant: knee rows of (7) use the error predicted this far
    #                                      ahead, e + T_p ė (phase lead against the muscle delay)
    ff_hip: bool = False                 # also feed the hip motors the reference's inverse-dynamics torque
    ff_hip_units_per_nm: float = 0.5     # [unit/N m] hip feedforward in (11) units per N m (1/(k_e·A/unit·N m/A))
    # nominal leg model for the feedforward (spec §2.4, Winter 70 kg + exo links)
    thigh_mass: float = 8.0
    thigh_length: float = 0.429
    thigh_com: float = 0.186
    thigh_inertia: float = 0.134
    shank_mass: float = 4.97
    shank_com: float = 0.255
    shank_inertia: float = 0.121
    knee_damping: float = 0.5
    hip_damping: float = 1.0

    def validate(self) -> None:
        choices = {"kin_angle_unit": ("deg", "rad"), "switching": ("sign", "sat"),
                   "k7_form": ("norm", "literal", "abs"), "k8_knee_command_unit": ("si", "native"),
                   "stiffness_clock": ("time", "gait"), "delay_compensation": ("none", "feedforward"),
                   "robust_norm": ("joint", "leg")}
        for name, allowed in choices.items():
            if getattr(self, name) not in allowed:
                raise ValueError(f"fes controller: {name} = {getattr(self, name)!r}, must be one of {allowed}")
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, float) and not math.isfinite(v):
                raise ValueError(f"fes controller: {f.name} must be finite")
        for name in ("alpha", "k1", "k6", "stiffness_period", "sat_eps_r", "sat_eps_es", "es_max", "ff_k_m"):
            if getattr(self, name) <= 0:
                raise ValueError(f"fes controller: {name} must be > 0")
        for name in ("k2", "k3", "k4", "k5", "k7", "k8", "ff_lead", "ff_gain", "ff_feedback_scale", "ff_predictor",
                     "stride_fade_in_cycles"):
            if getattr(self, name) < 0:
                raise ValueError(f"fes controller: {name} must be >= 0")
        if min(self.stiffness_k1, self.stiffness_k2) <= 0 or not 1 <= self.stiffness_harmonics <= 200:
            raise ValueError("fes controller: K1, K2 must be > 0 and stiffness_harmonics in 1..200")
        if not 0 <= self.ff_pw_threshold < self.ff_pw_saturation:
            raise ValueError("fes controller: need 0 <= ff_pw_threshold < ff_pw_saturation")

    @staticmethod
    def from_dict(d: Mapping[str, Any] | None) -> "FesControllerConfig":
        d = dict(d or {})
        names = {f.name: f for f in fields(FesControllerConfig)}
        bad = set(d) - set(names)
        if bad:
            raise ValueError(f"fes controller: unknown parameters {sorted(bad)}")
        base = FesControllerConfig()
        kw = {k: type(getattr(base, k))(v) for k, v in d.items()}
        cfg = FesControllerConfig(**kw)
        cfg.validate()
        return cfg

    def to_dict(self) -> dict[str, Any]:
        """Every decision used, for the run's metadata (issue 6: each run records which were used)."""
        return asdict(self)


@dataclass(frozen=True, slots=True)
class FesInput:
    """One sensor sample for the upper layer."""

    t: float                 # [s]
    q: np.ndarray            # [rad] (4) LH, LK, RH, RK
    qd: np.ndarray           # [rad/s] (4)
    tau_knee: np.ndarray     # [N m] (2) measured motor (cable / strain-gauge) knee torque [left, right] (D9)
    phase: float | None = None       # gait phase for indexing="phase"
    phase_rate: float | None = None  # [1/s]


@dataclass(frozen=True, slots=True)
class UpperCommand:
    """Output of one tick of the upper layer (all arrays copies, safe to keep)."""

    t: float
    u_kappa: np.ndarray      # (4) (11) (+ feedforward), kin units; hip rows → motors, knee rows → muscles
    u_s: np.ndarray          # (2) (18) knee stiffness command [left, right], SI units
    u_ff: np.ndarray         # (4) feedforward part included in u_kappa (0 for the paper's controller)
    q_d: np.ndarray          # [rad] (4)
    qd_d: np.ndarray         # [rad/s] (4)
    e: np.ndarray            # [rad] (4) e_κ = q_d − q
    r: np.ndarray            # (4) r_κ in kin units
    z_norm: float            # ‖z_κ‖ in kin units
    e_s: np.ndarray          # [N m s] (2)
    tau_d: np.ndarray        # [N m] (2)
    stiffness: np.ndarray    # [N m/rad] (2) K_L, K_R
    phase: float
    kinematic_on: bool
    stiffness_on: bool


def sgn(x: np.ndarray) -> np.ndarray:
    """Elementwise sign with sgn(0) = 0 (spec §0)."""
    return np.sign(x)


def stiffness_coefficients(k1: float, k2: float, harmonics: int) -> tuple[float, np.ndarray]:
    """(15): a0/2 and b_n of K_R(t) = a0/2 + Σ b_n sin(nπt) (a 30-harmonic square wave between K2 and K1)."""
    n = np.arange(1, harmonics + 1)
    b = (k2 - k1 + k1 * (-1.0) ** n - k2 * (-1.0) ** n) / (n * np.pi)
    return 0.5 * (k1 + k2), b


class VirtualKneeSpring:
    """K(t) = diag(K_L(t), K_R(t)) of (15), K_L(t) = K_R(t − P/2)."""

    def __init__(self, k1: float, k2: float, harmonics: int = 30, period: float = 2.0) -> None:
        self.half, self.b = stiffness_coefficients(k1, k2, harmonics)
        self.period = float(period)
        self._w = 2.0 * np.pi * np.arange(1, harmonics + 1) / self.period  # nπ for period 2 s

    def right(self, t: float) -> float:
        return float(self.half + self.b @ np.sin(self._w * t))

    def __call__(self, t: float) -> np.ndarray:
        """[K_L, K_R] at time t."""
        return np.array([self.right(t - 0.5 * self.period), self.right(t)])

    def range(self, n: int = 4000) -> tuple[float, float]:
        """(K_lo, K_hi) of the truncated series (Gibbs overshoot included)."""
        v = [self.right(self.period * i / n) for i in range(n)]
        return min(v), max(v)


class KneeMuscleFeedforward:
    """Delay-aware variant: the reference gait's knee torque demand, as a muscle command evaluated ahead.

    τ_ff(t) = inverse dynamics of the §2.4 leg (hip fixed) on q_d(t + lead) with passive damping; converted to
    the pulse width the nominal muscle needs (inverse of the linear recruitment between threshold and
    saturation), signed like u_m (+ quadriceps), and divided by k_m so that (21) turns it back into µs.
    """

    def __init__(self, cfg: FesControllerConfig, reference: GaitReference) -> None:
        self.cfg = cfg
        self.reference = reference
        c = cfg
        self._a = c.thigh_inertia + c.thigh_mass * c.thigh_com ** 2 + c.shank_mass * c.thigh_length ** 2
        self._b = c.shank_inertia + c.shank_mass * c.shank_com ** 2
        self._ml = c.shank_mass * c.thigh_length * c.shank_com
        self._g1 = (c.thigh_mass * c.thigh_com + c.shank_mass * c.thigh_length) * 9.81
        self._g2 = c.shank_mass * c.shank_com * 9.81

    def leg_torques(self, ref: ReferenceSample) -> np.ndarray:
        """Inverse dynamics per leg in the project's convention: [τ_LH, τ_LK, τ_RH, τ_RK] (N m)."""
        out = np.zeros(4)
        for h, k in (HIP_IDX[0], KNEE_IDX[0]), (HIP_IDX[1], KNEE_IDX[1]):
            # §2.4 model in the paper's flexion-positive coordinates: knee flexion = −q_knee here
            qh, qk = ref.q[h], -ref.q[k]
            vh, vk = ref.qd[h], -ref.qd[k]
            ah, ak = ref.qdd[h], -ref.qdd[k]
            c = self._ml * math.cos(qk)
            s = self._ml * math.sin(qk)
            m11, m12, m22 = self._a + self._b + 2 * c, -(self._b + c), self._b
            c1 = s * (vk * vk - 2 * vh * vk)
            c2 = s * vh * vh
            g1 = self._g1 * math.sin(qh) + self._g2 * math.sin(qh - qk)
            g2 = -self._g2 * math.sin(qh - qk)
            tau_h = m11 * ah + m12 * ak + c1 + g1 + self.cfg.hip_damping * vh
            tau_k = m12 * ah + m22 * ak + c2 + g2 + self.cfg.knee_damping * vk
            out[h] = tau_h
            out[k] = -tau_k  # back to knee flexion negative
        return out

    def pulse_width_for(self, tau_knee: float) -> float:
        """Signed pulse width (+ quadriceps) the nominal muscle needs for a knee torque (+ extension)."""
        c = self.cfg
        if tau_knee == 0.0:
            return 0.0
        tau_max = c.ff_tau_max_extension if tau_knee > 0 else c.ff_tau_max_flexion
        frac = min(1.0, abs(tau_knee) / tau_max)
        return math.copysign(c.ff_pw_threshold + frac * (c.ff_pw_saturation - c.ff_pw_threshold), tau_knee)

    def __call__(self, t: float, phase: float | None = None, phase_rate: float | None = None) -> np.ndarray:
        c = self.cfg
        if phase is not None and phase_rate is not None:
            phase = (phase + c.ff_lead * phase_rate) % 1.0
        ref = self.reference.sample(t + c.ff_lead, phase, phase_rate)
        tau = self.leg_torques(ref)
        u = np.zeros(4)
        for k in KNEE_IDX:
            u[k] = c.ff_gain * self.pulse_width_for(tau[k]) / c.ff_k_m
        if c.ff_hip:
            for h in HIP_IDX:
                u[h] = c.ff_gain * tau[h] * c.ff_hip_units_per_nm
        return u


class HybridFesController:
    """The upper layer: (6)-(11) for the four joints, (15)-(18) for the knees, per-tick order of §3.5."""

    def __init__(self, cfg: FesControllerConfig, reference: GaitReference, dt: float = 1e-3) -> None:
        cfg.validate()
        if not (math.isfinite(dt) and 0 < dt <= 0.05):
            raise ValueError(f"fes controller: dt must be in (0, 0.05] s, got {dt}")
        self.cfg = cfg
        self.reference = reference
        self.dt = float(dt)
        period = cfg.stiffness_period if cfg.stiffness_clock == "time" else reference.period
        self.spring = VirtualKneeSpring(cfg.stiffness_k1, cfg.stiffness_k2, cfg.stiffness_harmonics, period)
        self.feedforward = KneeMuscleFeedforward(cfg, reference) if cfg.delay_compensation == "feedforward" else None
        self._scale = DEG if cfg.kin_angle_unit == "deg" else 1.0
        self.reset()

    def reset(self) -> None:
        """Remark 1 / S9: u_s = 0 and e_s = 0; both loops off until enabled."""
        self.u_s = np.zeros(2)
        self.e_s = np.zeros(2)
        self.kinematic_on = False
        self.stiffness_on = False
        self._t_last: float | None = None
        self._fade_from: tuple[float, np.ndarray] | None = None  # (t, q) of the first kinematic tick (fade-in)

    def enable(self, kinematic: bool, stiffness: bool) -> None:
        """Start-up order S9: stiffness only after kinematic; switching stiffness on starts from e_s = u_s = 0."""
        if stiffness and not kinematic:
            raise ValueError("fes controller: the stiffness loop needs the kinematic loop on (S9 start-up order)")
        if stiffness and not self.stiffness_on:
            self.e_s[:] = 0.0
            self.u_s[:] = 0.0
        if not stiffness:
            self.u_s[:] = 0.0
            self.e_s[:] = 0.0
        if not kinematic:
            self._fade_from = None
        self.kinematic_on, self.stiffness_on = bool(kinematic), bool(stiffness)

    def stiffness_at(self, t: float, phase: float) -> np.ndarray:
        if self.cfg.stiffness_clock == "gait":
            return self.spring(phase * self.reference.period)
        return self.spring(t)

    def _fade_in(self, ref: ReferenceSample, x: FesInput) -> ReferenceSample:
        """Stride fade-in (``stride_fade_in_cycles``): q_0 + s (q_ref − q_0) and its derivatives (s linear in t)."""
        if self._fade_from is None:
            self._fade_from = (x.t, np.asarray(x.q, float).copy())
        t0, q0 = self._fade_from
        span = self.cfg.stride_fade_in_cycles * self.reference.period
        s = (x.t - t0) / span
        if s >= 1.0:
            return ref
        s, ds = max(s, 0.0), 1.0 / span
        dq = ref.q - q0
        return ReferenceSample(q0 + s * dq, s * ref.qd + ds * dq, s * ref.qdd + 2.0 * ds * ref.qd, ref.phase)

    def update(self, x: FesInput, freeze: np.ndarray | None = None) -> UpperCommand:
        """One control tick. ``freeze`` (2 bools) pauses the e_s integration of a saturated knee (D10)."""
        c = self.cfg
        ref = self.reference.sample(x.t, x.phase, x.phase_rate)
        if c.stride_fade_in_cycles > 0.0 and self.kinematic_on:
            ref = self._fade_in(ref, x)
        dt = self.dt if self._t_last is None else min(max(x.t - self._t_last, 0.0), 0.05)
        if self._t_last is None:
            dt = self.dt
        self._t_last = x.t
        q = np.asarray(x.q, float)
        qd = np.asarray(x.qd, float)
        # (6), (7) in kin units
        e_si = ref.q - q
        e = self._scale * e_si
        edot = self._scale * (ref.qd - qd)
        if self.feedforward is not None and c.ff_predictor > 0.0:
            # delay-aware variant: predicted knee error e(t + T_p) ≈ e + T_p ė in the knee rows of (7)
            e_pred = e.copy()
            e_pred[list(KNEE_IDX)] += c.ff_predictor * edot[list(KNEE_IDX)]
            r = edot + c.alpha * e_pred
        else:
            r = edot + c.alpha * e  # (7)
        z_norm = math.sqrt(float(e @ e + r @ r))
        u_kappa = np.zeros(4)
        u_ff = np.zeros(4)
        if self.kinematic_on:
            # (11) with ‖u_s‖ of the previous tick (D17)
            if c.robust_norm == "leg":
                robust = np.zeros(4)
                for leg, rows in enumerate(LEG_ROWS):
                    z_leg = math.sqrt(float(e[rows] @ e[rows] + r[rows] @ r[rows]))
                    robust[rows] = c.k2 + c.k3 * z_leg + c.k4 * z_leg * z_leg + c.k5 * abs(float(self.u_s[leg]))
            else:
                robust = c.k2 + c.k3 * z_norm + c.k4 * z_norm * z_norm + c.k5 * math.sqrt(float(self.u_s @ self.u_s))
            switch = sgn(r) if c.switching == "sign" else np.clip(r / c.sat_eps_r, -1.0, 1.0)
            u_kappa = c.k1 * r + robust * switch
            if self.feedforward is not None:
                u_ff = self.feedforward(x.t, x.phase, x.phase_rate)
                u_kappa[list(KNEE_IDX)] *= c.ff_feedback_scale
                u_kappa = u_kappa + u_ff
        stiffness = self.stiffness_at(x.t, ref.phase)
        e_k = e_si[list(KNEE_IDX)]
        tau_d = stiffness * e_k  # (15)
        if self.stiffness_on:
            # (16)-(17) forward Euler, optional anti-windup (D10)
            step = (tau_d - np.asarray(x.tau_knee, float)) * dt
            if c.anti_windup and freeze is not None:
                step = np.where(np.asarray(freeze, bool), 0.0, step)
            self.e_s = self.e_s + step
            if c.anti_windup:
                self.e_s = np.clip(self.e_s, -c.es_max, c.es_max)
            # (18) with the current u_κk (knee rows of (11) before k_m scaling; SI by default, §10)
            u_kk = (u_kappa - u_ff)[list(KNEE_IDX)]
            if c.k8_knee_command_unit == "si":
                u_kk = u_kk / self._scale
            if c.k7_form == "norm":
                k7_term = c.k7 * math.sqrt(float(e_k @ e_k))
            elif c.k7_form == "literal":
                k7_term = c.k7 * e_k
            else:
                k7_term = c.k7 * np.abs(e_k)
            switch_s = sgn(self.e_s) if c.switching == "sign" else np.clip(self.e_s / c.sat_eps_es, -1.0, 1.0)
            self.u_s = c.k6 * self.e_s + (k7_term + c.k8 * math.sqrt(float(u_kk @ u_kk))) * switch_s
        return UpperCommand(x.t, u_kappa, self.u_s.copy(), u_ff, ref.q, ref.qd, e_si, r, z_norm, self.e_s.copy(),
                            tau_d, stiffness, ref.phase, self.kinematic_on, self.stiffness_on)
