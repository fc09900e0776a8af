"""Interaction-torque estimator (WECC spec §3.4): the torque the user applies to the exoskeleton, as generalized
forces [theta0, LH, LK, RH, RK] of the stance model, from q, q-dot, the link-side strain-gauge torques and the gait
state. No accelerations are used: the inertial term M q-ddot is neglected, as in the paper (spec §3.4).

- single stance (15): tau_int = -S' tau_joint + b_i + g_i, i = ls | rs;
- double stance (19): both pinned models (16), (17) stacked with the vertical load ratio row (corrected, spec §10
  item 2: alpha F_r,y - (1 - alpha) F_l,y = 0) and the left GRF direction row (18) F_l,x - gamma F_l,y = 0, solved
  by least squares for xi = [F_r, F_l, tau_int]; gamma = 0 when ``gamma_zero`` (no horizontal GRF sensing);
- simplified per leg (20), sign corrected (spec §10 item 4): tau_leg = -tau_joint_leg + b + g of the leg's 2R chain
  (stance: ankle pinned, swing: hip fixed), backpack component 0;
- FLIGHT is a fault (spec §10 item 10): no estimate, ``valid`` False.

An optional first-order low-pass on the estimate (``lowpass_hz``, default 10 Hz; 0 = off) is not in the paper: a
prototype of this plant needed it for the WECC loop to be stable with the Table IV virtual masses and a one-cycle
delay at 333 Hz (DESIGN.md). It is applied here, once, so every controller sees the same filtered estimate; ``raw``
keeps the unfiltered value.
No rclpy here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Iterable, Sequence

import numpy as np
from exo_common.samples import SensorSample

from .gait import DOUBLE_STANCE, FLIGHT, LEFT_STANCE, RIGHT_STANCE, GaitEstimate, GaitParams, GaitStateMachine
from .model import LEG_COORDS, ExoModel

_ZERO5 = np.zeros(5)
_ZERO4 = np.zeros(4)


@dataclass(frozen=True, slots=True)
class EstimatorParams:
    """Estimator settings. ``use_simplified`` selects (20) instead of the whole-body (15)/(19)."""

    use_simplified: bool = False
    gamma_zero: bool = False    # (19) with gamma = 0 (insoles/FSRs: no horizontal force), spec §3.4
    lowpass_hz: float = 10.0    # first-order low-pass cutoff on the estimate [Hz]; 0 = off (DESIGN.md)
    max_gap: float = 0.1        # [s] a longer gap between samples restarts the low-pass from the new value

    def __post_init__(self):
        if not (math.isfinite(self.lowpass_hz) and 0.0 <= self.lowpass_hz <= 1000.0):
            raise ValueError(f"lowpass_hz = {self.lowpass_hz}: must be in [0, 1000] Hz (0 = off)")
        if not (math.isfinite(self.max_gap) and self.max_gap > 0.0):
            raise ValueError(f"max_gap = {self.max_gap}: must be > 0 s")


@dataclass(frozen=True, slots=True)
class TorqueEstimate:
    """One estimate. When ``valid`` is False, ``torque`` and ``raw`` are zeros and must not be used."""

    t: float
    torque: np.ndarray      # (5,) [Nm] filtered estimate [theta0, LH, LK, RH, RK]
    valid: bool
    gait_state: int         # the gait state it was computed in
    raw: np.ndarray         # (5,) [Nm] before the low-pass
    reason: str = ""        # why it is invalid (empty when valid)
    forces: np.ndarray = field(default_factory=lambda: np.zeros(4))  # DS only: solved [F_r,x, F_r,y, F_l,x, F_l,y]


def single_stance_estimate(model: ExoModel, q5, v5, tau_joint, stance: str) -> np.ndarray:
    """(15) tau_int = -S' tau_joint + b_i + g_i with the ``stance`` ankle pinned."""
    out = model.stance_bias(q5, v5, stance)
    out[1:] -= tau_joint
    return out


def double_stance_system(model: ExoModel, q5, v5, tau_joint, alpha: float, gamma: float
                         ) -> tuple[np.ndarray, np.ndarray]:
    """(19) K (12x9) and m (12) for xi = [F_r,x, F_r,y, F_l,x, F_l,y, tau_int], ratio row corrected (§10 item 2).
    The reference form; double_stance_estimate solves the same least-squares problem in closed form."""
    J_r = model.other_ankle_jacobian(q5, "left")    # J_r^(ls)
    J_l = model.other_ankle_jacobian(q5, "right")   # J_l^(rs) = -J_r^(ls)
    K = np.zeros((12, 9))
    K[0:5, 0:2] = J_r.T          # (16): tau_int + J_r' F_r = -S' tau_joint + b_ls + g_ls
    K[0:5, 4:9] = np.eye(5)
    K[5:10, 2:4] = J_l.T         # (17): tau_int + J_l' F_l = -S' tau_joint + b_rs + g_rs
    K[5:10, 4:9] = np.eye(5)
    K[10, 1] = alpha             # (8), corrected: alpha F_r,y - (1 - alpha) F_l,y = 0
    K[10, 3] = -(1.0 - alpha)
    K[11, 2] = 1.0               # (18): F_l,x - gamma F_l,y = 0
    K[11, 3] = -gamma
    m = np.zeros(12)
    m[0:5] = single_stance_estimate(model, q5, v5, tau_joint, "left")
    m[5:10] = single_stance_estimate(model, q5, v5, tau_joint, "right")
    return K, m


def double_stance_estimate(model: ExoModel, q5, v5, tau_joint, alpha: float, gamma: float
                           ) -> tuple[np.ndarray, np.ndarray]:
    """(19) by least squares, in closed form: returns (tau_int (5), [F_r,x, F_r,y, F_l,x, F_l,y]).

    The 12x9 least-squares problem of double_stance_system splits exactly (J_l^(rs) = -J_r^(ls) = -J):
    for fixed forces the best tau_int is the mean of the two model rows, tau = (m_ls + m_rs - J'(F_r - F_l)) / 2,
    leaving 1/2 |J' S - (m_ls - m_rs)|^2 + |C F|^2 with S = F_r + F_l. The ratio rows C F = 0 can always be met
    exactly for a given S (F_l,y = alpha S_y, F_l,x = gamma F_l,y), so S is the 2-unknown least-squares solution
    of J' S = m_ls - m_rs. Same minimizer as lstsq(K, m) (K has rank 9), a fraction of the cost.
    """
    m_ls = single_stance_estimate(model, q5, v5, tau_joint, "left")   # (16) right side
    m_rs = single_stance_estimate(model, q5, v5, tau_joint, "right")  # (17) right side
    J = model.other_ankle_jacobian(q5, "left")                          # J_r^(ls)
    dm = m_ls - m_rs
    # 2x2 normal equations N S = J dm, solved explicitly (N = J J' is SPD: the legs are never parallel here);
    # N and J dm from one Gram matrix of [J; dm] (the same dot products, one call)
    A = np.empty((3, 5))
    A[:2] = J
    A[2] = dm
    (n00, n01, r0), (_, n11, r1) = np.dot(A, A.T).tolist()[:2]
    det = n00 * n11 - n01 * n01
    if not det > 1e-12 * max(n00 * n11, 1e-300):
        raise np.linalg.LinAlgError("double stance with coincident ankles: (19) is singular")
    s_x = (n11 * r0 - n01 * r1) / det
    s_y = (n00 * r1 - n01 * r0) / det
    f_ly = alpha * s_y             # (8) corrected ratio row
    f_lx = gamma * f_ly            # (18)
    f_rx, f_ry = s_x - f_lx, s_y - f_ly
    tau = 0.5 * (m_ls + m_rs - np.dot(J.T, np.array([f_rx - f_lx, f_ry - f_ly])))
    return tau, np.array([f_rx, f_ry, f_lx, f_ly])


def simplified_estimate_terms(model: ExoModel, q5, v5, tau_joint, left_stance: bool, right_stance: bool
                              ) -> np.ndarray:
    """(20), sign corrected (§10 item 4): per leg tau = -tau_joint + b + g of its 2R chain; backpack 0."""
    out = np.zeros(5)
    for leg, in_stance in (("left", left_stance), ("right", right_stance)):
        bg = model.simplified_leg_bias(q5, v5, leg, in_stance)
        i, k = LEG_COORDS[leg]
        out[i] = bg[0] - tau_joint[i - 1]
        out[k] = bg[1] - tau_joint[k - 1]
    return out


class InteractionTorqueEstimator:
    """(15) / (19) / (20) per sensor sample, plus the optional low-pass. ``update`` never raises on bad data:
    it returns an invalid estimate with the reason."""

    def __init__(self, model: ExoModel, params: EstimatorParams | None = None):
        self.model = model
        self.params = params or EstimatorParams()
        self._use_simplified = bool(self.params.use_simplified)
        self._q5 = np.zeros(5)
        self._v5 = np.zeros(5)
        self.reset()

    def reset(self) -> None:
        self._y: np.ndarray | None = None
        self._t_prev = -math.inf

    def _invalid(self, t: float, state: int, reason: str) -> TorqueEstimate:
        self.reset()  # restart the filter from fresh data after any fault
        return TorqueEstimate(t=t, torque=_ZERO5.copy(), valid=False, gait_state=state, raw=_ZERO5.copy(),
                              reason=reason)

    @staticmethod
    def check_sample(sample: SensorSample) -> str:
        """Empty string when the sample is usable, else the reason."""
        q, qd, tau = sample.q, sample.qd, sample.tau_joint
        try:
            shapes_ok = q.shape == qd.shape == tau.shape == (4,)
        except AttributeError:
            shapes_ok = np.shape(q) == np.shape(qd) == np.shape(tau) == (4,)
        if not shapes_ok:
            return f"q, qd, tau_joint must have 4 entries (got {np.shape(q)}, {np.shape(qd)}, {np.shape(tau)})"
        # one sum: finite iff every entry is (NaN and inf propagate); the exact check only on suspicion
        try:
            total = (sum(q.tolist()) + sum(qd.tolist()) + sum(tau.tolist()) + sum(sample.grf_left.tolist())
                     + sum(sample.grf_right.tolist()))
        except (AttributeError, TypeError):   # not 1-D arrays: the general form
            v = np.concatenate((q, qd, tau, sample.grf_left, sample.grf_right))
            total = float(v @ v)
        if not math.isfinite(total + sample.pitch + sample.pitch_rate) and not sample.is_finite():
            return "non-finite sensor value"
        return ""

    def _vectors(self, sample: SensorSample) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q5, v5, tau_joint) of a checked sample, in buffers owned by the estimator (no per-tick allocation)."""
        q5, v5 = self._q5, self._v5
        q5[0] = sample.pitch
        q5[1:] = sample.q
        v5[0] = sample.pitch_rate
        v5[1:] = sample.qd
        tau = sample.tau_joint
        if type(tau) is not np.ndarray or tau.dtype != np.float64:
            tau = np.asarray(tau, dtype=float)
        return q5, v5, tau

    def simplified_estimate(self, sample: SensorSample, gait: GaitEstimate) -> np.ndarray:
        """(20) per leg, sign corrected; leg phase from the gait state (stance when its foot is in contact)."""
        q5, v5, tau = self._vectors(sample)
        return simplified_estimate_terms(self.model, q5, v5, tau, gait.left_stance, gait.right_stance)

    def whole_body_estimate(self, sample: SensorSample, gait: GaitEstimate) -> tuple[np.ndarray, np.ndarray]:
        """(15) in single stance, (19) in double stance; returns (tau_int, DS forces or zeros)."""
        q5, v5, tau = self._vectors(sample)
        state = gait.state
        if state == LEFT_STANCE:
            return single_stance_estimate(self.model, q5, v5, tau, "left"), _ZERO4
        if state == RIGHT_STANCE:
            return single_stance_estimate(self.model, q5, v5, tau, "right"), _ZERO4
        gamma = 0.0 if self.params.gamma_zero else gait.gamma
        return double_stance_estimate(self.model, q5, v5, tau, gait.alpha, gamma)

    def update(self, sample: SensorSample, gait: GaitEstimate | None) -> TorqueEstimate:
        t = float(sample.t)
        if not math.isfinite(t):
            t = self._t_prev
        if gait is None:
            return self._invalid(t, FLIGHT, "no gait state")
        state = gait.state
        reason = self.check_sample(sample)
        if reason:
            return self._invalid(t, state, reason)
        if state == FLIGHT:
            return self._invalid(t, state, "flight: no estimate (spec §10 item 10)")
        if state != LEFT_STANCE and state != RIGHT_STANCE and state != DOUBLE_STANCE:
            return self._invalid(t, state, f"unknown gait state {state}")
        if not (math.isfinite(gait.alpha) and math.isfinite(gait.gamma)):
            return self._invalid(t, state, "non-finite alpha/gamma")
        forces = _ZERO4
        try:
            if self._use_simplified:
                raw = self.simplified_estimate(sample, gait)
            else:
                raw, forces = self.whole_body_estimate(sample, gait)
        except np.linalg.LinAlgError as exc:
            return self._invalid(t, state, f"estimate failed: {exc}")
        if not math.isfinite(sum(raw.tolist())):   # NaN/inf propagate through the sum
            return self._invalid(t, state, "estimate not finite (ill-conditioned configuration)")
        y = self._filter(t, raw)
        return TorqueEstimate(t, y, True, state, raw, "", forces.copy())

    def _filter(self, t: float, raw: np.ndarray) -> np.ndarray:
        dt = t - self._t_prev
        fc = self.params.lowpass_hz
        if self._y is None or fc <= 0.0 or not (0.0 < dt <= self.params.max_gap):
            self._y = raw.copy()
        else:
            w = 2.0 * math.pi * dt * fc
            a = w / (w + 1.0)  # first-order IIR, the CORC form (spec §6), per entry in plain floats
            self._y = np.array([y + a * (r - y) for y, r in zip(self._y.tolist(), raw.tolist())])
        self._t_prev = t
        return self._y.copy()


def estimate_log(model: ExoModel, params: EstimatorParams, samples: Iterable[SensorSample],
                 gait_params: GaitParams | None = None, gaits: Sequence[GaitEstimate] | None = None) -> np.ndarray:
    """Apply the estimator offline to logged samples ("the paper's method", spec §9 (b)): returns (N, 5) with NaN
    rows where no valid estimate exists. The gait state comes from ``gaits`` (one per sample) if given, else from a
    fresh GaitStateMachine(gait_params) run on the samples' foot forces."""
    est = InteractionTorqueEstimator(model, params)
    machine = GaitStateMachine(gait_params) if gaits is None else None
    rows = []
    for n, s in enumerate(samples):
        if gaits is not None:
            gait = gaits[n]
        else:
            try:
                gait = machine.update(s.t, s.grf_left, s.grf_right)
            except ValueError:
                gait = None
        e = est.update(s, gait)
        rows.append(e.torque if e.valid else np.full(5, np.nan))
    return np.array(rows).reshape(-1, 5)
