"""WECC: the whole-exoskeleton virtual-mass controller with the constrained QP (Küçüktabak et al. 2024, §4).

Per tick (spec/wecc.md §4.4): pick the stance model (M_i, b_i, g_i) for the gait state, compute the desired
acceleration of the virtual mass controller (21), then solve the QP (22)-(27) in OSQP for x = [q̈ (5), τ_motor (4)]:

    minimize   ½‖q̈ − q̈*‖² + ½ε‖τ‖²                       (22)-(23), squared norm + tiny ε on τ (§10 item 15)
    subject to (M_i + G) q̈ − Sᵀτ = −b_i − g_i + τ_int − Sᵀτ_f   (24), physical friction sign (§10 item 3),
                                                               rotor inertia G where τ_motor acts (§10 item 25)
               |τ| ≤ min(τ_max, P_max / max(|q̇|, ε_v))          (25), (26) (§10 item 13)
               (−q̇_max − q̇)/Δt ≤ q̈_joint ≤ (q̇_max − q̇)/Δt     (27), q̇ clamped to ±q̇_max first (see below)

The OSQP problem is set up once with a fixed sparsity pattern (the whole 5×5 M block, even where it is zero); each
tick only values change (``update(q=, l=, u=, Ax=)``), and the solver warm-starts from the previous solution.

Velocity rows (27): when |q̇| already exceeds q̇_max the raw bound demands a deceleration back to q̇_max within one
tick, which no torque within the limits can deliver, so the problem turns infeasible (DESIGN.md). The velocity
used in (27) is therefore clamped to ±q̇_max: beyond the limit the joint may not accelerate further in the direction
of motion (bound 0), and zero acceleration always stays inside the bounds (they never invert).

Fallback (§10 item 14), defined and counted:
1. ``velocity_slack='fallback'`` (default): if the hard QP is infeasible, the same QP with the velocity rows
   slackened (heavy quadratic penalty) is solved; torque and power stay hard. ``'always'`` uses it every tick,
   ``'off'`` skips it.
2. If no QP gives a solution (solver failure, non-finite result), the last feasible torque is held, clamped to the
   current torque/power bound and decayed to zero with time constant ``fallback_decay_time``.
Flight (§10 item 10) is treated as a fault with the same hold-and-decay.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import Any, NamedTuple

import numpy as np
import osqp
import scipy.sparse as sp

from exo_control.core.torque_cmd import (
    DOUBLE_STANCE,
    FLIGHT,
    LEFT_STANCE,
    RIGHT_STANCE,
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
    torque_bound,
    zero_command,
)

N_Q = 5          # stance-model coordinates [θ0, LH, LK, RH, RK]
N_TAU = 4        # actuated joints
SLACK_MODES = ("off", "fallback", "always")
_INF = 1e30  # OSQP_INFTY
_MINUS_PLUS = np.array([[-1.0], [1.0]])   # [−x; +x] rows of a bound pair
_SOLVED = (int(osqp.SolverStatus.OSQP_SOLVED), int(osqp.SolverStatus.OSQP_SOLVED_INACCURATE))
_INFEASIBLE = (int(osqp.SolverStatus.OSQP_PRIMAL_INFEASIBLE), int(osqp.SolverStatus.OSQP_PRIMAL_INFEASIBLE_INACCURATE))


def _tuple(v: Any, n: int, name: str) -> tuple[float, ...]:
    t = tuple(float(x) for x in (v if np.ndim(v) else [v] * n))
    if len(t) != n:
        raise ValueError(f"{name} must have {n} values, got {len(t)}")
    return t


@dataclass(frozen=True, slots=True)
class WeccParams:
    """WECC parameters (defaults: the paper, and spec/wecc.md §10 where the paper is silent)."""

    dt: float = 0.003                                  # [s] control period Δt (§10 item 16)
    m_virt_single: tuple[float, ...] = TABLE_IV_SINGLE  # Table IV, single stance [kg m^2]
    m_virt_double: tuple[float, ...] = TABLE_IV_DOUBLE  # Table IV, double stance [kg m^2]
    m_virt_blend_time: float = 0.0                     # [s] §10 item 9 option; 0 = discrete switch (paper)
    tau_max: float = 80.0                              # [Nm] (25)
    p_max: float = 100.0                               # [W] (26)
    qd_max: float = 3.0                                # [rad/s] (27): the paper's QP value (hardware peak 3.2)
    eps_v: float = 1e-3                                # [rad/s] P_max/max(|q̇|, ε_v) (§10 item 13)
    eps_tau: float = 1e-6                              # ε on τ in the cost (§10 item 15)
    friction_coulomb: tuple[float, ...] = TABLE_III_COULOMB  # c0 [Nm], joint order (§10 item 6)
    friction_viscous: tuple[float, ...] = TABLE_III_VISCOUS  # c1 [Nm s/rad]
    friction_smoothing_velocity: float = 0.02          # [rad/s] tanh(q̇/v_s) for sign(q̇) (§10 item 12)
    friction_sign_mode: str = "tanh"                   # 'tanh' | 'intent'
    friction_scale: float = 1.0                        # fraction of the friction model compensated
    use_rotor_inertia: bool = True                     # add G to the joint diagonal of M in (24) (§10 item 25)
    velocity_slack: str = "fallback"                   # §10 item 14: 'off' | 'fallback' | 'always'
    slack_weight: float = 1e6                          # penalty on the velocity-row slack
    fallback_decay_time: float = 0.05                  # [s] hold-and-decay time constant of the last-τ fallback
    osqp_eps_abs: float = 1e-5
    osqp_eps_rel: float = 1e-5
    osqp_max_iter: int = 4000
    osqp_polish: bool = False  # osqp 1.1.3 prints "Polishing not needed" on stdout despite verbose=False
    osqp_time_limit: float = 0.0                       # [s] 0 = none

    def __post_init__(self) -> None:
        for name in ("m_virt_single", "m_virt_double", "friction_coulomb", "friction_viscous"):
            n = 5 if name.startswith("m_virt") else 4
            object.__setattr__(self, name, _tuple(getattr(self, name), n, name))
        positive = ("dt", "tau_max", "p_max", "qd_max", "eps_v", "eps_tau", "slack_weight", "fallback_decay_time",
                    "osqp_eps_abs", "osqp_eps_rel")
        for name in positive:
            v = float(getattr(self, name))
            if not (math.isfinite(v) and v > 0.0):
                raise ValueError(f"WECC parameter {name} must be a positive number, got {getattr(self, name)}")
        if self.velocity_slack not in SLACK_MODES:
            raise ValueError(f"velocity_slack must be one of {SLACK_MODES}, got {self.velocity_slack!r}")
        if int(self.osqp_max_iter) < 1:
            raise ValueError("osqp_max_iter must be >= 1")
        # the schedule and friction model validate the rest
        self.schedule()
        self.friction()

    @classmethod
    def from_dict(cls, d: dict[str, Any] | None) -> "WeccParams":
        """Build from a flat dict (e.g. the ros__parameters of config/params/wecc.yaml); unknown keys ignored."""
        names = {f.name for f in fields(cls)}
        return cls(**{k: v for k, v in (d or {}).items() if k in names})

    def schedule(self) -> VirtualMassSchedule:
        return VirtualMassSchedule(self.m_virt_single, self.m_virt_double, self.m_virt_blend_time)

    def friction(self) -> FrictionModel:
        return FrictionModel(self.friction_coulomb, self.friction_viscous, self.friction_smoothing_velocity,
                             self.friction_sign_mode, self.friction_scale)


@dataclass
class WeccCounters:
    """Counts since reset (reported on diagnostics)."""

    ticks: int = 0
    ok: int = 0
    slack: int = 0          # hard QP infeasible, slackened QP used
    hold: int = 0           # no QP solution: last feasible torque held and decayed
    flight: int = 0
    invalid: int = 0
    last_failure: str = ""
    by_status: dict[str, int] = field(default_factory=dict)


class _VirtualMassQP:
    """The OSQP problem (22)-(27) with a fixed sparsity pattern; ``slack`` adds 4 velocity-row slack variables.

    Variables x = [q̈ (5), τ (4)] (+ s (4)). Rows: EOM (5, equality), q̈₀ (free), q̈_joint (27) (− s), τ (25)-(26).
    """

    def __init__(self, params: WeccParams, slack: bool) -> None:
        self.slack = slack
        n = N_Q + N_TAU + (N_TAU if slack else 0)
        m = N_Q + N_Q + N_TAU
        self.n, self.m = n, m
        # P = blkdiag(I5, ε I4 [, w I4]) (upper triangular CSC, constant)
        pdiag = np.concatenate((np.ones(N_Q), np.full(N_TAU, params.eps_tau),
                                np.full(N_TAU, params.slack_weight) if slack else np.empty(0)))
        P = sp.csc_matrix(sp.diags(pdiag))
        # A, built column by column so explicit zeros of the M block stay in the pattern
        data: list[float] = []
        rows: list[int] = []
        indptr = [0]
        m_index: list[int] = []
        for j in range(N_Q):                                   # q̈_j: M[:, j] then its bound row
            for i in range(N_Q):
                m_index.append(len(data))
                rows.append(i)
                data.append(1.0)
            rows.append(N_Q + j)
            data.append(1.0)
            indptr.append(len(data))
        for k in range(N_TAU):                                 # τ_k: −Sᵀ (row 1+k) then its bound row
            rows += [1 + k, 2 * N_Q + k]
            data += [-1.0, 1.0]
            indptr.append(len(data))
        if slack:
            for k in range(N_TAU):                             # s_k: −1 in the velocity row of joint k
                rows.append(N_Q + 1 + k)
                data.append(-1.0)
                indptr.append(len(data))
        self._ax = np.array(data)
        self._m_index = np.array(m_index)
        # the M block as a strided view of the values: column j of M is A.x[6j : 6j + 5] (then its bound row)
        self._ax_m = self._ax[:N_Q * (N_Q + 1)].reshape(N_Q, N_Q + 1)[:, :N_Q]
        if not np.array_equal(np.flatnonzero(np.isin(np.arange(self._ax.size), self._m_index)),
                              np.arange(N_Q * (N_Q + 1)).reshape(N_Q, N_Q + 1)[:, :N_Q].ravel()):
            raise AssertionError("A pattern: the M block is not the first 5 entries of the first 5 columns")
        A = sp.csc_matrix((self._ax.copy(), np.array(rows), np.array(indptr)), shape=(m, n))
        # l and u as the two rows of one array, so a pair of bounds is written in one assignment per tick
        self._lu = np.zeros((2, m))
        self.l, self.u = self._lu[0], self._lu[1]
        self.l[N_Q] = -_INF   # q̈₀ free
        self.u[N_Q] = _INF
        self.l[N_Q + 1:] = -1.0
        self.u[N_Q + 1:] = 1.0
        self.q = np.zeros(n)
        self.solver = osqp.OSQP()
        settings = dict(verbose=False, warm_starting=True, polishing=bool(params.osqp_polish),
                        eps_abs=params.osqp_eps_abs, eps_rel=params.osqp_eps_rel, max_iter=int(params.osqp_max_iter))
        if params.osqp_time_limit > 0:
            settings["time_limit"] = float(params.osqp_time_limit)
        self.solver.setup(P, self.q, A, self.l, self.u, **settings)
        core = getattr(self.solver, "_solver", None)
        ok = all(hasattr(core, a) for a in ("update_data_vec", "update_data_mat", "solve", "info", "solution"))
        self._core = core if ok else None

    def solve(self, M: np.ndarray, b_eom: np.ndarray, qdd_star: np.ndarray, qdd_bounds: np.ndarray,
              tau_bounds: np.ndarray) -> "QPResult":
        """Value-only update of the fixed pattern, then a warm-started solve. ``qdd_bounds`` (2x4): rows lower and
        upper (27); ``tau_bounds`` (2x4): rows −bound and +bound (25)-(26)."""
        self._ax_m[:] = M.T                                    # column-major values of the M block
        q, lo, up, lu = self.q, self.l, self.u, self._lu
        np.negative(qdd_star, out=q[:N_Q])
        lu[:, :N_Q] = b_eom                                    # (24) equality: l = u
        lu[:, N_Q + 1:2 * N_Q] = qdd_bounds
        lu[:, 2 * N_Q:] = tau_bounds
        core = self._core
        if core is not None:
            # the compiled solver directly: osqp's Python wrapper adds ~60 µs per tick (derivative cache, info
            # namespace), more than the solve itself; semantics are the same as OSQP.update()/solve().
            core.update_data_vec(q, lo, up)                    # (q, l, u), positional: no keyword parsing
            core.update_data_mat(None, None, self._ax, None)   # (P_x, P_i, A_x, A_i): values only, same pattern
            core.solve()
            info = core.info
            return QPResult(info.status_val, info.status, info.iter, info.solve_time, np.array(core.solution.x))
        self.solver.update(q=q, l=lo, u=up, Ax=self._ax)
        res = self.solver.solve(raise_error=False)
        return QPResult(int(res.info.status_val), res.info.status, int(res.info.iter), float(res.info.solve_time),
                        np.array(res.x))


class QPResult(NamedTuple):
    """One OSQP solve (a named tuple: built every tick, so no dataclass machinery)."""

    status_val: int
    status: str
    iterations: int
    solve_time: float   # [s]
    x: np.ndarray


class WeccController:
    """The WECC controller: ``update(sample, gait, τ_int, τ*_int) -> TorqueCommand`` once per control tick.

    ``model`` provides ``stance_terms(q5, v5, 'left'|'right')``, ``double_stance_terms(q5, v5, alpha)`` and
    ``rotor_matrix()`` (exo_estimation.core.model.ExoModel).
    """

    name = "wecc"

    def __init__(self, model: Any, params: WeccParams | None = None) -> None:
        self.model = model
        self.params = params or WeccParams()
        p = self.params
        self.friction = p.friction()
        self.virtual_mass = VirtualMass(p.schedule(), p.dt)
        rotor = np.asarray(model.rotor_matrix(), dtype=float) if p.use_rotor_inertia else np.zeros((N_Q, N_Q))
        if rotor.shape != (N_Q, N_Q):
            raise ValueError(f"model.rotor_matrix() must be 5x5, got {rotor.shape}")
        self._rotor = rotor
        self._mass_bias = getattr(model, "stance_mass_bias", None)
        self._ds_mass_bias = getattr(model, "double_stance_mass_bias", None)
        if self._ds_mass_bias is None:
            self._mass_bias = None
        self._qd_max_pm = self.params.qd_max * _MINUS_PLUS
        self._q5 = np.zeros(N_Q)     # the tick's sensor vectors (sample_vectors fills them)
        self._v5 = np.zeros(N_Q)
        self._decay = math.exp(-p.dt / p.fallback_decay_time)
        self.reset()

    def reset(self) -> None:
        """Forget the history: fallback torque, blended virtual mass, counters, and the solver's warm start (the
        problems are set up afresh, ~0.5 ms, so a trial after reset() repeats bit for bit)."""
        p = self.params
        self._hard = _VirtualMassQP(p, slack=False) if p.velocity_slack != "always" else None
        self._soft = _VirtualMassQP(p, slack=True) if p.velocity_slack != "off" else None
        self.virtual_mass.reset()
        self.counters = WeccCounters()
        self._last_ok = np.zeros(N_TAU)
        self._hold_ticks = 0

    # -- model -----------------------------------------------------------------------------------------------
    def model_terms(self, q5: np.ndarray, v5: np.ndarray, gait: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(M_i, b_i, g_i) of the model the gait state selects: ls, rs, or ds by α (4)-(8)."""
        if gait.state == LEFT_STANCE:
            return self.model.stance_terms(q5, v5, "left")
        if gait.state == RIGHT_STANCE:
            return self.model.stance_terms(q5, v5, "right")
        return self.model.double_stance_terms(q5, v5, float(gait.alpha))

    def model_mass_bias(self, q5: np.ndarray, v5: np.ndarray, gait: Any) -> tuple[np.ndarray, np.ndarray]:
        """(M_i, b_i + g_i), all the QP (24) needs: from the model's combined terms when it has them (ExoModel:
        b_i + g_i is the estimator's pass of the same configuration), else from model_terms."""
        if self._mass_bias is None:
            M, b, g = self.model_terms(q5, v5, gait)
            return np.asarray(M, dtype=float), np.asarray(b, dtype=float) + np.asarray(g, dtype=float)
        state = gait.state
        if state == LEFT_STANCE:
            return self._mass_bias(q5, v5, "left")
        if state == RIGHT_STANCE:
            return self._mass_bias(q5, v5, "right")
        return self._ds_mass_bias(q5, v5, float(gait.alpha))

    def velocity_bounds(self, qd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(27) bounds on the joint accelerations, with q̇ clamped to ±q̇_max so they never invert."""
        b = self._velocity_bounds(np.asarray(qd, dtype=float))
        return b[0], b[1]

    def _velocity_bounds(self, qd: np.ndarray) -> np.ndarray:
        # (27) as rows [lower, upper]: ([−q̇_max, q̇_max] − clamp(q̇)) / Δt
        p = self.params
        return (self._qd_max_pm - np.minimum(np.maximum(qd, -p.qd_max), p.qd_max)) / p.dt

    # -- the tick --------------------------------------------------------------------------------------------
    def update(self, sample: Any, gait: Any, tau_int: Any, tau_int_desired: Any) -> TorqueCommand:
        c = self.counters
        c.ticks += 1
        cmd = self._update(sample, gait, tau_int, tau_int_desired)
        c.by_status[cmd.status] = c.by_status.get(cmd.status, 0) + 1
        return cmd

    def _update(self, sample: Any, gait: Any, tau_int: Any, tau_int_desired: Any) -> TorqueCommand:
        p = self.params
        c = self.counters
        vectors = sample_vectors(sample, self._q5, self._v5)
        reason = vectors if isinstance(vectors, str) else ""
        if not reason and not gait_is_valid(gait):
            reason = "gait state missing or invalid"
        if not reason and gait.state == FLIGHT:
            # §10 item 10: a fault; the estimator gives no estimate in flight, the last torque decays to zero
            c.flight += 1
            bound = torque_bound(vectors[1][1:], p.tau_max, p.p_max, p.eps_v)
            return self._hold("flight (no foot contact): holding the last torque, decaying to zero", bound)
        tau_int = finite_vector(tau_int, N_Q)
        tau_des = finite_vector(tau_int_desired, N_Q)
        if not reason and tau_int is None:
            reason = "interaction torque missing or not 5 finite numbers"
        if not reason and tau_des is None:
            reason = "desired interaction torque missing or not 5 finite numbers"
        if reason:
            c.invalid += 1
            c.last_failure = reason
            self._last_ok = np.zeros(N_TAU)   # nothing from before bad data is reused after it
            self._hold_ticks = 0
            return zero_command(reason)
        q5, v5, _ = vectors
        qd = v5[1:]
        state = int(gait.state)
        bound = torque_bound(qd, p.tau_max, p.p_max, p.eps_v)
        M, bg = self.model_mass_bias(q5, v5, gait)
        M = M + self._rotor
        qdd_star = self.virtual_mass.desired_acceleration(state, tau_int, tau_des)             # (21)
        tau_f = self.friction.compensation(qd, tau_int[1:])                                       # (11)
        b_eom = tau_int - bg                                                                    # (24), §10 item 3
        b_eom[1:] -= tau_f
        qdd_bounds = self._velocity_bounds(qd)                                                  # (27)
        tau_bounds = bound * _MINUS_PLUS                                                        # (25)-(26)
        if not math.isfinite(M.sum() + sum(b_eom.tolist())):
            c.hold += 1
            return self._hold("model terms not finite", bound)
        iters = 0
        solve_time = 0.0
        note = ""
        if self._hard is not None:
            res = self._hard.solve(M, b_eom, qdd_star, qdd_bounds, tau_bounds)
            iters, solve_time = res.iterations, res.solve_time
            x = _solution(res)
            if x is not None:
                return self._accept(x, tau_bounds, iters, solve_time, STATUS_OK, "")
            note = f"hard QP: {res.status}"
            if res.status_val not in _INFEASIBLE or self._soft is None:
                c.hold += 1
                return self._hold(note, bound, iters, solve_time)
        res = self._soft.solve(M, b_eom, qdd_star, qdd_bounds, tau_bounds)
        iters += res.iterations
        solve_time += res.solve_time
        x = _solution(res)
        if x is None:
            c.hold += 1
            return self._hold(f"{note + '; ' if note else ''}slack QP: {res.status}", bound, iters, solve_time)
        if self._hard is None:  # 'always' mode: the slack QP is the controller itself
            return self._accept(x, tau_bounds, iters, solve_time, STATUS_OK, "")
        c.slack += 1
        c.last_failure = f"{note}: velocity rows slackened"
        return self._accept(x, tau_bounds, iters, solve_time, STATUS_FALLBACK, c.last_failure)

    def _accept(self, x: np.ndarray, tau_bounds: np.ndarray, iters: int, solve_time: float, status: str,
                reason: str) -> TorqueCommand:
        # x is the solver's solution copied for this tick: its slices are this command's own arrays
        tau_qp = x[N_Q:N_Q + N_TAU]
        # ADMM meets the bounds to eps_abs; make them exact (the final saturation of §4.4 step 8)
        tau = np.minimum(np.maximum(tau_qp, tau_bounds[0]), tau_bounds[1])
        self._last_ok = tau
        self._hold_ticks = 0
        if status == STATUS_OK:
            self.counters.ok += 1
        return TorqueCommand(tau, status, iters, solve_time, reason, x[:N_Q], tau_qp)

    def _hold(self, reason: str, bound: np.ndarray, iters: int = 0, solve_time: float = 0.0) -> TorqueCommand:
        """Fallback: last feasible torque, clamped to the current bound, decayed to zero (§10 items 10, 14)."""
        self._hold_ticks += 1
        self.counters.last_failure = reason
        tau = np.clip(self._last_ok * self._decay ** self._hold_ticks, -bound, bound)
        return TorqueCommand(tau, STATUS_FALLBACK, iters, solve_time, reason)


def _solution(res: QPResult) -> np.ndarray | None:
    if res.status_val not in _SOLVED:
        return None
    x = res.x
    if x.size < N_Q + N_TAU or not math.isfinite(sum(x.tolist())):   # NaN/inf propagate through the sum
        return None
    return x


def sample_vectors(sample: Any, q5: np.ndarray | None = None, v5: np.ndarray | None = None
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray] | str:
    """(q5, v5, τ_joint) of a sensor sample, or why it cannot be used (a cheap all-finite test: NaN/inf
    propagate through a sum). ``q5``/``v5``: buffers (5) to fill and return instead of new arrays."""
    if sample is None:
        return "no sensor sample"
    try:
        q, qd = sample.q, sample.qd
        if len(q) != 4 or len(qd) != 4:
            return "sensor sample must have 4 joints"
        q5 = np.empty(5) if q5 is None else q5
        v5 = np.empty(5) if v5 is None else v5
        q5[0] = sample.pitch
        q5[1:] = q
        v5[0] = sample.pitch_rate
        v5[1:] = qd
        tau_joint = sample.tau_joint
        if type(tau_joint) is not np.ndarray or tau_joint.dtype != np.float64:
            tau_joint = np.asarray(tau_joint, dtype=float)
    except (AttributeError, TypeError, ValueError):
        return "sensor sample malformed"
    if tau_joint.shape != (4,):
        return "sensor sample must have 4 joints"
    if not math.isfinite(sum(q5.tolist()) + sum(v5.tolist()) + sum(tau_joint.tolist())):
        return "sensor sample has NaN/inf"
    return q5, v5, tau_joint


__all__ = ["WeccParams", "WeccController", "WeccCounters", "DOUBLE_STANCE", "SLACK_MODES"]

