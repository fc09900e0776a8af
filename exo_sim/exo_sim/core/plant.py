"""The simulated plant: planar floating-base exoskeleton + drives + human + FES muscles + ground (no rclpy).

Equations of motion: the 7-DOF flight model (WECC spec (9), §3.2) of the plant's own pinocchio model,
``M(q) v̇ + nle(q, v) = Sᵀ τ_drive + τ_human + Jᵀ λ``, with the full floating-base chain (no stance projection,
rotor inertia on the joint coordinates wherever the drives are rigid, no shortcut borrowed from the estimator).

Integration and contact: why this scheme
    The prototype's compliant penalty contact (k 5e4, c 2e3) needed 3 kHz and ran at 4-6x real time in Python.
    Here each control tick is split into ceil(internal_rate / control_rate) substeps (1 ms at 333 Hz), and each
    substep is a velocity-level, linearly-implicit time step with RIGID unilateral point contacts
    (Stewart-Trinkle / Anitescu style):
      1. the stiff smooth terms (human impedance K, B, friction slope, the passive knee) are made implicit by
         adding h·B + h²·K to the joint diagonal (pinocchio's armature) and -h·K·v to the right-hand side,
         so 1000-3000 Nm/rad and a 0.02 rad/s Coulomb smoothing are stable at 1 kHz;
      2. free velocity v_f = v + h M̃⁻¹ (τ − nle);
      3. contact impulses λ from J M̃⁻¹ Jᵀ λ = b − J v_f for the active contacts (both ankles in double stance:
         a closed chain, so α and γ come out of the dynamics), with b the Baumgarte position correction; a
         candidate contact is one that would penetrate within the step;
      4. active set: a contact whose normal impulse is negative is released (unilateral: a lifting foot leaves
         the ground); a sticking contact beyond the Coulomb cone |λ_t| <= μ λ_n slides with λ_t = ±μ λ_n.
    A foot arriving with downward velocity is stopped within the step: a perfectly plastic impact at heel
    strike (spec §9.2 option (ii)), with no contact stiffness to resolve, so the step can stay at 1 kHz. One
    7x7 matrix inverse (pinocchio computeMinverse) and one <= 4x4 solve per substep keep it >= 20x real time.
    The reported GRF is the tick average of λ / h (what an anti-aliased force plate reads).

Drives: ideal torque source saturated at the torque limit, optional one-cycle command delay, Coulomb (smoothed,
optional Stribeck stiction) + viscous friction between motor and link (Table III), strain gauge = link-side
torque ``τ_m − τ_f − G q̈`` (rigid, spec §9.2) or the spring torque of the optional compliant transmission.

Human (``human_mode``):
    torque_source: τ_h = K (q_ref − q) + B (q̇_ref − q̇) on the 4 joints (torque pairs) plus a pure moment on
        the backpack; as generalized forces this is [0, 0, τ_h] in the flight model and τ_h in every stance
        model (T_sᵀ [0, 0, τ_h] = τ_h), so the true interaction torque is τ_h (spec §9.2, §10 item 28).
    cuffs: the person's trunk, thighs and shanks are rotational inertias about the exo joint centres, driven by
        the same impedance on their own joint angles and coupled to the exo segments by torsional spring-dampers;
        the true interaction torque is what the cuffs transmit, as generalized forces Aᵀ c.
    passive_leg: hips and backpack as in torque_source; at the knees only the passive properties (elastic
        about a rest angle, viscous, stop springs beyond the range), the person's shank mass (gravity and
        inertia, rigidly added to the exo shank) and the FES muscle torque act.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from exo_common.samples import SensorSample
from scipy.linalg.lapack import dgesv as _dgesv

from .config import SimConfig, default_urdf_path
from .gait import ReferenceGait
from .model import build_plant_model
from .sensors import SensorModel

__all__ = ["SimConfig", "ExoSim", "GroundTruth", "StimInput", "EVENT_LEFT_HEEL_STRIKE", "EVENT_LEFT_TOE_OFF",
           "EVENT_RIGHT_HEEL_STRIKE", "EVENT_RIGHT_TOE_OFF"]

# bit mask as in exo_msgs/msg/SimGroundTruth.msg
EVENT_LEFT_HEEL_STRIKE = 1
EVENT_LEFT_TOE_OFF = 2
EVENT_RIGHT_HEEL_STRIKE = 4
EVENT_RIGHT_TOE_OFF = 8
_TOUCHDOWN_MARGIN = 1e-3   # [m] see _substeps_fast
_HS = (EVENT_LEFT_HEEL_STRIKE, EVENT_RIGHT_HEEL_STRIKE)
_TO = (EVENT_LEFT_TOE_OFF, EVENT_RIGHT_TOE_OFF)

# absolute segment angles [backpack, L thigh, L shank, R thigh, R shank] = A @ [theta0, LH, LK, RH, RK]
_A = np.array([[1, 0, 0, 0, 0],
               [1, 1, 0, 0, 0],
               [1, 1, 1, 0, 0],
               [1, 0, 0, 1, 0],
               [1, 0, 0, 1, 1]], dtype=float)
_A_INV = np.linalg.inv(_A)


def _solve(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Solve a small dense system (1-4 unknowns on the hot path): closed form up to 2x2, LAPACK beyond."""
    n = b.shape[0]
    if n == 1:
        return b / A[0, 0]
    if n == 2:
        a, c, d, e = A[0, 0], A[0, 1], A[1, 0], A[1, 1]
        det = a * e - c * d
        return np.array([(e * b[0] - c * b[1]) / det, (a * b[1] - d * b[0]) / det])
    lu, piv, x, info = _dgesv(A, b)
    if info != 0:
        raise np.linalg.LinAlgError("singular contact system")
    return x


@dataclass(frozen=True, slots=True)
class StimInput:
    """Stimulation applied to the muscles, in exo_common.joints.STIM_CHANNELS order."""

    pulse_width: np.ndarray   # [us] (4)
    current: np.ndarray       # [mA] (4)
    frequency: np.ndarray     # [Hz] (4)

    @staticmethod
    def off() -> "StimInput":
        z = np.zeros(4)
        return StimInput(z, z, z)


@dataclass(frozen=True, slots=True)
class GroundTruth:
    """What really happened during the last control tick (tick averages for forces; state at the tick end)."""

    t: float
    interaction_torque: np.ndarray  # [5] Nm, generalized forces [backpack, LH, LK, RH, RK] (spec §9.2)
    human_torque: np.ndarray        # [5] Nm, torque of the human model (= interaction for the torque source)
    motor_torque: np.ndarray        # [4] Nm, link-side drive torque actually applied (after limit and delay)
    friction_torque: np.ndarray     # [4] Nm, friction torque acting on the joints (opposes motion)
    muscle_torque: np.ndarray       # [2] Nm, FES knee torque [left, right] (+ extension)
    grf_left: np.ndarray            # [2] N, ground force on the left ankle [x, y]
    grf_right: np.ndarray           # [2] N
    left_contact: bool
    right_contact: bool
    alpha: float                    # vertical load share of the left foot (8); 1 / 0 in single stance
    q: np.ndarray                   # [7] x0, y0, theta0, LH, LK, RH, RK
    v: np.ndarray                   # [7]
    gait_phase: float               # [0, 1) of the reference gait, left heel strike = 0
    events: int                     # bit mask of gait events in this tick
    fallen: bool
    link_torque: np.ndarray         # [4] Nm, true link-side (gauge) torque before noise and quantization


class ExoSim:
    """The plant. ``reset()`` then ``step(torque_cmd, stim)`` once per control tick."""

    def __init__(self, config: SimConfig | None = None) -> None:
        cfg = config if config is not None else SimConfig()
        cfg.validate()
        self.config = cfg
        self.dt = cfg.dt
        self.substeps = cfg.substeps
        self.h = self.dt / self.substeps
        urdf = cfg.urdf_path or str(default_urdf_path())
        passive = cfg.human_mode == "passive_leg"
        extra = (cfg.human_shank_mass, cfg.human_shank_com, cfg.human_shank_inertia) if passive else None
        self.plant = build_plant_model(urdf, tuple(cfg.thigh_length), tuple(cfg.shank_length), cfg.gravity,
                                       cfg.mass_factor, cfg.com_factor, extra)
        self.model = self.plant.model
        self.data = self.model.createData()
        weight = self.plant.total_mass * cfg.gravity if cfg.contact_enabled and not cfg.suspended else 0.0
        self.gait = ReferenceGait(cfg, body_weight=weight)
        self.sensors = SensorModel(cfg)
        self._setup_parameters()
        self._setup_muscles()
        self._setup_model_feedforward()
        # the reference (q_r, v_r) and the model feedforward of the current tick, views of one interpolated row
        self._ref_row = np.zeros(19)
        self._qr, self._vr, self._ff_ref = self._ref_row[0:7], self._ref_row[7:14], self._ref_row[14:19]
        self.reset()

    # ------------------------------------------------------------------------------------------------------
    def _setup_parameters(self) -> None:
        c = self.config
        h = self.h
        drives = c.drives_enabled
        self.compliant = drives and c.transmission == "compliant"
        self.cuffs = c.human_mode == "cuffs"
        self.passive = c.human_mode == "passive_leg"
        self.G = c.rotor_inertia if drives else 0.0
        ff = c.friction_factor if drives else 0.0
        self.c0 = np.asarray(c.friction_coulomb, float) * ff
        self.c1 = np.asarray(c.friction_viscous, float) * ff
        self.vs = c.friction_smoothing
        self.stiction = c.stiction_factor
        self.v_stribeck = c.stiction_velocity
        self.tau_max = c.torque_limit if drives else 0.0
        self._tau_lo, self._tau_hi = np.full(4, -self.tau_max), np.full(4, self.tau_max)
        # fallen: the hip below fall_hip_height (not when hung by the backpack) or the backpack pitched too far
        self._fall_y = -math.inf if c.suspended else c.fall_hip_height
        self._fall_pitch = c.fall_pitch
        # human impedance on the 5 stance coordinates [theta0, LH, LK, RH, RK]
        self.Kh = np.concatenate(([c.human_backpack_stiffness], c.human_joint_stiffness)).astype(float)
        self.Bh = np.concatenate(([c.human_backpack_damping], c.human_joint_damping)).astype(float)
        if self.passive:
            self.Kh[[2, 4]] = 0.0
            self.Bh[[2, 4]] = 0.0
        # implicit diagonal on the 7 flight coordinates: K_impl (stiffness) and B_impl (damping)
        self.K_impl = np.zeros(7)
        self.B_impl = np.zeros(7)
        if not self.cuffs:
            self.K_impl[2:] = self.Kh
            self.B_impl[2:] = self.Bh
        if self.passive:
            self.K_impl[[4, 6]] = c.passive_knee_stiffness
            self.B_impl[[4, 6]] = c.passive_knee_damping
        self.arm_phys = np.zeros(7)
        if not self.compliant:
            self.arm_phys[3:] = self.G
        self.arm_base = self.arm_phys + h * self.B_impl + h * h * self.K_impl
        self._arm = self.arm_base.copy()
        self._zero2 = np.zeros(2)
        self._Jall = np.zeros((4, 7))
        self._P = np.zeros((2, 2))
        self._lam = np.zeros((2, 2))
        self._weld_rows = np.eye(7)[:3]
        self._b4 = np.zeros(4)
        self._stick_rows = {(True, False): np.array([0, 1]), (False, True): np.array([2, 3]),
                            (True, True): np.array([0, 1, 2, 3])}
        # folded per-coordinate vectors of the fast path (7 flight coordinates)
        self.Kh7 = np.concatenate((np.zeros(2), self.Kh))
        self.Bh7 = np.concatenate((np.zeros(2), self.Bh))
        self.hK7 = h * self.K_impl
        self.c07 = np.concatenate((np.zeros(3), self.c0))
        self.c17 = np.concatenate((np.zeros(3), self.c1))
        self.has_friction = bool(np.any(self.c0 > 0.0))
        self.h_c0_vs = h * self.c0 / self.vs
        self.inv_vs = 1.0 / self.vs
        self.hc07 = np.concatenate((np.zeros(3), self.h_c0_vs))
        # viscous friction is linear: its implicit part is constant
        self.arm_base = self.arm_base.copy()
        if not self.compliant:
            self.arm_base[3:] += h * self.c1
        self._arm = self.arm_base.copy()
        self.model.armature = self._arm
        self.arm_c = self.arm_base + self.hc07           # armature at zero speed (friction slope h c0 / v_s)
        self.D7 = self.Bh7 + self.hK7 + self.c17
        self.learn_mask = np.ones(5)
        if self.passive:
            self.learn_mask[[2, 4]] = 0.0
        self.fast = (not self.compliant and not self.cuffs and c.contact_enabled and not c.suspended
                     and c.contact_stiffness > 0.0)
        self.learn_rate = c.human_learning_rate if c.gait == "walk" else 0.0
        self.learn_bins = int(c.human_learning_bins)
        on_belt = c.gait == "walk" and c.contact_enabled and not c.suspended
        self.landing_load = c.human_landing_load if on_belt else 0.0
        self.beta = float(c.stance_fraction)
        self.weight = self.plant.total_mass * c.gravity
        self._zero5 = np.zeros(5)
        self.mu = c.friction_coefficient
        self.kappa = c.contact_correction
        # compliant contact F = -k p - c p', implicit: J v+ = -k p / (k h + c) - lambda / (h (k h + c))
        self.k_contact = c.contact_stiffness
        self.c_gain = 1.0 / (c.contact_stiffness * h + c.contact_damping) if c.contact_stiffness > 0 else 0.0
        self.c_compliance = self.c_gain / h
        # fast path (``_substeps_fast``): its per-tick constants in one tuple, the ankle Jacobian rows [x, y] of
        # both ankles in one 4x7 buffer (the double-stance KKT rows as they are), and the ankle positions as views
        # into data.oMf (pinocchio returns references into Data, which lives as long as the plant)
        fl, fr = self.plant.ankle_frames
        self._J4 = np.zeros((4, 7))
        self._J4l, self._J4r = self._J4[0:2], self._J4[2:4]
        self._ankle_p = (self.data.oMf[fl].translation, self.data.oMf[fr].translation)
        # Scalar factors are held as vectors: numpy's array * array costs about half of array * Python float,
        # and the products are the same numbers.
        n = self.substeps
        self._fast_consts = (self.model, self.data, h, n, self.Kh7, self.Bh7, h * self.Kh7, self.D7, self.c07,
                             self.c17, self.hc07, self.arm_c, np.full(7, self.inv_vs), self.has_friction, fl, fr,
                             *self._ankle_p, -self.k_contact * self.c_gain, 1.0 / h, self.c_compliance, self.mu,
                             np.full(7, h), np.full(7, float(n)), np.full(7, 0.5 * n * (n - 1)),
                             np.full(4, float(n)), np.full(5, float(n)), np.full(4, self.G / h))
        # the tick averages in ``step``: sums times 1 / n (and impulse sums times 1 / (n h))
        self._inv4, self._inv5, self._n5 = np.full(4, 1.0 / n), np.full(5, 1.0 / n), np.full(5, float(n))
        self._neg_inv4 = -self._inv4
        self._grf_scale = np.full((2, 2), 1.0 / n / h)
        if self.cuffs:
            self.Kc = np.asarray(c.cuff_stiffness, float)
            self.Dc = np.asarray(c.cuff_damping, float)
            self.Ih = np.asarray(c.human_segment_inertia, float)
            self._check_cuff_step()
        if self.compliant:
            k = c.transmission_stiffness
            if math.sqrt(k / max(self.G, 1e-6)) * h > 0.5:
                raise ValueError("compliant transmission too stiff for the internal step: raise internal_rate")
            # the spring is explicit (symplectic Euler, no numerical damping of the drive resonance): the links'
            # fastest mode against it, at the reference's start pose with the base free, must stay below w h = 2
            data = self.model.createData()
            saved = self.model.armature.copy()
            self.model.armature = self.arm_phys.copy()
            try:
                M = pin.crba(self.model, data, self.gait.sample(0.0).q)
            finally:
                self.model.armature = saved
            M = np.triu(M) + np.triu(M, 1).T
            Me = M[3:, 3:] - M[3:, :3] @ np.linalg.solve(M[:3, :3], M[:3, 3:])
            w = math.sqrt(k * float(np.linalg.eigvalsh(np.linalg.inv(Me)).max()))
            if w * h > 2.0:
                raise ValueError(f"compliant transmission too stiff for the internal step (link mode w h = "
                                 f"{w * h:.2f} > 2): raise internal_rate or lower transmission_stiffness")

    def _check_cuff_step(self, margin: float = 1.2) -> None:
        """The cuffs are explicit on both sides (symplectic Euler): the person's impedance K_h, B_h (through the
        joint-to-segment map A), the cuff springs K_c and dampers D_c, and the exo's rotational inertia (flight
        model at the reference's start pose, base translation free, physical armature). Their linear step
        [x; v] -> [x⁺; v⁺], v⁺ = v − h M⁻¹ (K x + D v), x⁺ = x + h v⁺, must be stable (spectral radius <= 1) at
        ``margin`` times the internal step, or the configuration is refused: a stiffness-only bound let damping
        or light segments that are inside their ranges blow up within tens of ticks."""
        model = self.model
        data = model.createData()
        saved = model.armature.copy()
        model.armature = self.arm_phys.copy()
        try:
            M = pin.crba(model, data, self.gait.sample(0.0).q)
        finally:
            model.armature = saved
        M = np.triu(M) + np.triu(M, 1).T
        Me = M[2:, 2:] - M[2:, :2] @ np.linalg.solve(M[:2, :2], M[:2, 2:])   # base translation free
        Kc, Dc = np.diag(self.Kc), np.diag(self.Dc)
        Kp = _A_INV.T @ np.diag(self.Kh) @ _A_INV + Kc        # on the person's segment angles
        Dp = _A_INV.T @ np.diag(self.Bh) @ _A_INV + Dc
        Z = np.zeros((5, 5))
        Mt = np.block([[Me, Z], [Z, np.diag(self.Ih)]])
        K = np.block([[_A.T @ Kc @ _A, -_A.T @ Kc], [-Kc @ _A, Kp]])
        D = np.block([[_A.T @ Dc @ _A, -_A.T @ Dc], [-Dc @ _A, Dp]])
        hm = margin * self.h
        MK, MD, eye = np.linalg.solve(Mt, K), np.linalg.solve(Mt, D), np.eye(10)
        step = np.block([[eye - hm * hm * MK, hm * (eye - hm * MD)], [-hm * MK, eye - hm * MD]])
        rho = float(np.abs(np.linalg.eigvals(step)).max())
        if rho > 1.0 + 1e-9:
            raise ValueError(f"cuffs: the explicit cuff/human step is unstable at the internal step (spectral radius "
                             f"{rho:.3f} > 1 at {margin} h): raise internal_rate or human_segment_inertia, or lower "
                             f"cuff_damping, cuff_stiffness or the human impedance")

    def _setup_model_feedforward(self) -> None:
        """The human's model-based feedforward over one reference cycle (``human_feedforward``), tabulated on the
        reference's phase grid.

        inverse_dynamics: the person's internal model of the body they move (their legs with the exo on them).
        Along the reference (q_ref, q̇_ref, q̈_ref) the flight-model inverse dynamics (pinocchio RNEA, the plant's own
        model with the physical rotor inertia) must be produced by the human torque on [θ0, LH, LK, RH, RK] and the
        ground forces on the planned stance ankles, M q̈ + C q̇ + g = Sᵀ τ_h + J_cᵀ λ (WECC spec (9), §9.2). The base
        translation rows fix the total ground force F = RNEA[x0, y0] (∂p_ankle/∂x0,y0 = I); in single stance it all
        goes through the stance ankle, in double stance it moves from the trailing to the leading foot with a
        smoothstep of the double-stance time (the reference α); then τ_h = RNEA[θ0..] − J_cᵀ[θ0..] λ. Without it the
        1000 Nm/rad impedance let the body sway ±4 cm over the passive stance ankle after every heel strike, the
        swinging foot landed early while still moving forward, and the trailing foot lifted and landed again
        (contact chatter). swing_dynamics: only the swinging legs' hip and knee entries (in a tree they depend
        on the swinging subtree alone). The learnt feedforward (``_learn``) takes the residual (friction, model
        error, the plant's contact compliance)."""
        self._ff_model = None
        self._ref_stack = None
        c = self.config
        if c.human_feedforward == "none" or not self.gait.walking or not c.contact_enabled or c.suspended:
            return      # the model feedforward plans with the stance feet on the belt
        q, v, a = self.gait.flight_trajectory()
        swing = self.gait.swing_table()
        alpha = self.gait.load_share()
        model = self.model
        data = model.createData()
        saved = model.armature.copy()
        model.armature = self.arm_phys.copy()
        full = c.human_feedforward == "inverse_dynamics"
        frames = self.plant.ankle_frames
        tab = np.zeros((q.shape[0], 5))
        try:
            for i in range(q.shape[0]):
                tau = pin.rnea(model, data, q[i], v[i], a[i])
                if full:
                    pin.computeJointJacobians(model, data, q[i])
                    pin.updateFramePlacements(model, data)
                    out = tau[2:].copy()
                    for leg, share in ((0, alpha[i]), (1, 1.0 - alpha[i])):
                        if share > 0.0:
                            J = pin.getFrameJacobian(model, data, frames[leg], pin.LOCAL_WORLD_ALIGNED)[:2]
                            out -= J[:, 2:].T @ (share * tau[:2])
                    tab[i] = out
                else:
                    for leg in (0, 1):
                        if swing[i, leg]:
                            tab[i, 1 + 2 * leg:3 + 2 * leg] = tau[3 + 2 * leg:5 + 2 * leg]
        finally:
            model.armature = saved
        tab *= self.learn_mask      # passive_leg: no human torque at the knees
        self._ff_model = tab
        self._ref_stack = self.gait.stack(tab)     # reference and model feedforward in one interpolation per tick

    def _setup_muscles(self) -> None:
        self.muscles = None
        self.muscle_status = "no muscle model: zero muscle torque"
        try:
            from . import muscle as muscle_mod  # written by the FES engineer; imported lazily
        except ImportError as exc:
            self.muscle_status = f"no muscle model ({exc}): zero muscle torque"
            return
        params = muscle_mod.MuscleParams.from_dict(self.config.muscle or {})
        self.muscles = muscle_mod.KneeMuscles(params, self.dt)
        delays = [params.stimulator_latency + ch.emd for ch in params.channels]
        self._muscle_delay_ticks = int(math.ceil(max(delays) / self.dt)) + 2
        self.muscle_status = "muscle model exo_sim.core.muscle.KneeMuscles"

    # ------------------------------------------------------------------------------------------------------
    def reset(self, seed: int | None = None) -> SensorSample:
        """Start at the reference gait's left heel strike (or the standing pose), both feet on the belt."""
        c = self.config
        self.seed = c.seed if seed is None else int(seed)
        self.rng = np.random.default_rng(self.seed)
        self.sensors.reset(self.rng)
        self.t = 0.0
        self.ticks = 0
        ref = self.gait.sample(0.0)
        self.q = ref.q.copy()
        self.v = ref.v.copy()
        if c.suspended:
            self.q[1] = 1.0  # hung by the backpack, ankles well above the belt
            self.v[:] = 0.0
        self.q_weld = self.q[:3].copy()
        self.qm = self.q[3:].copy()      # rotor angles (compliant transmission)
        self.vm = self.v[3:].copy()
        self.phi = _A @ self.q[2:]       # human segment angles (cuffs)
        self.phid = _A @ self.v[2:]
        self.ff_table = np.zeros((self.learn_bins, 5))
        self._ff_step = np.zeros((self.learn_bins, 5))     # ff_table's periodic forward differences
        self._ff_acc = np.zeros((self.learn_bins, 5))
        self._ff_seen = np.zeros(self.learn_bins, dtype=bool)
        self._bin, self._bin_sum, self._bin_n = -1, np.zeros(5), 0
        self.cmd_prev = np.zeros(4)
        self.stim_prev = StimInput.off()
        if self.muscles is not None:
            self.muscles.reset()
        self._idle_ticks = 0
        self._stim_seen = None
        self._stimulating = False
        self._muscles_resting = False
        self.active = [False, False]
        self.slip = [0, 0]
        self.anchor = np.zeros(2)
        pin.framesForwardKinematics(self.model, self.data, self.q)
        if c.contact_enabled and not c.suspended:
            for i, fid in enumerate(self.plant.ankle_frames):
                p = self.data.oMf[fid].translation
                if p[1] <= 1e-6:
                    self.active[i] = True
                    self.anchor[i] = p[0]
        self.contact_prev = tuple(self.active)
        self.fallen = False
        self.heel_strikes = [0, 0]
        self.events_total = 0
        self._truth = None
        self._last_sample = None
        tau_link = np.zeros(4)
        z = np.zeros(2)
        self._last_sample = self.sensors.measure(0.0, self.q, self.v, tau_link, z, z)
        self._make_truth(np.zeros(5), np.zeros(5), np.zeros(4), np.zeros(4), np.zeros(2), z, z, tau_link, 0)
        return self._last_sample

    # ------------------------------------------------------------------------------------------------------
    @property
    def truth(self) -> GroundTruth:
        """What really happened during the last control tick (built on first read)."""
        if self._truth is None:
            t, tau_int, tau_h, tau_m, friction, muscle, gl, gr, lc, rc, q, v, events, fallen, tau_link = self._raw
            self._truth = GroundTruth(
                t=t, interaction_torque=np.array(tau_int, float), human_torque=np.array(tau_h, float),
                motor_torque=np.array(tau_m, float), friction_torque=np.array(friction, float),
                muscle_torque=np.array(muscle, float), grf_left=np.array(gl, float), grf_right=np.array(gr, float),
                left_contact=lc, right_contact=rc, alpha=self._alpha(float(gl[1]), float(gr[1]), lc, rc), q=q.copy(),
                v=v.copy(), gait_phase=self.gait.phase(t), events=events, fallen=fallen,
                link_torque=np.array(tau_link, float))
        return self._truth

    @property
    def last_sample(self) -> SensorSample:
        return self._last_sample

    def step(self, torque_cmd: np.ndarray, stim: StimInput | None = None) -> SensorSample:
        """Advance one control tick with the command held (zero-order hold); return the sensors at its end."""
        cmd = np.asarray(torque_cmd, dtype=float)
        if cmd.ndim != 1:
            cmd = cmd.reshape(-1)
        if cmd.size != 4:
            raise ValueError(f"ExoSim.step: torque_cmd needs 4 entries (LH, LK, RH, RK), got {cmd.size}")
        x0, x1, x2, x3 = cmd.tolist()
        if not math.isfinite(x0 * x0 + x1 * x1 + x2 * x2 + x3 * x3):
            raise ValueError(f"ExoSim.step: non-finite torque command {cmd.tolist()}")
        if stim is not None and not isinstance(stim, StimInput):
            raise TypeError("ExoSim.step: stim must be None or a StimInput")
        if self.config.one_cycle_delay:
            applied, self.cmd_prev = self.cmd_prev, cmd.copy()
        else:
            applied = cmd
        tau_m = np.minimum(np.maximum(applied, self._tau_lo), self._tau_hi)   # np.clip costs 3x more
        if stim is not None:
            self.stim_prev = stim
        muscle = self._muscle_step(self.stim_prev)
        # reference and learnt feedforward once per tick (the reference is extrapolated linearly in the substeps)
        ff = self._feedforward()
        if self.landing_load > 0.0 and (self.active[0] or self.active[1]):
            load = self._loading_response()
            if load is not None:
                ff = ff + load
        n = self.substeps
        h = self.h
        acc_h = np.zeros(5)
        acc_grf = np.zeros((2, 2))
        q_prev, v_prev = self.q, self.v
        if self.fast:
            acc_fb, acc_f, acc_link = self._substeps_fast(tau_m, muscle, ff, acc_grf, acc_h)
            acc_int = acc_h
        else:
            acc_int = np.zeros(5)
            acc_f = np.zeros(4)
            acc_link = np.zeros(4)
            acc_fb = np.zeros(5)
            for k in range(n):
                tau_h, tau_int, tau_f, tau_link, fb = self._substep(tau_m, muscle, ff, k * h, acc_grf)
                acc_h += tau_h
                acc_int += tau_int
                acc_f += tau_f
                acc_link += tau_link
                acc_fb += fb
        if self.learn_rate > 0.0:
            self._learn(np.multiply(np.divide(acc_fb, self._n5), self.learn_mask))   # mean feedback, masked
        self.ticks += 1
        self.t = self.ticks * self.dt
        grf = np.multiply(acc_grf, self._grf_scale)          # tick averages of λ / h
        if not math.isfinite(float(self.q.dot(self.q)) + float(self.v.dot(self.v))):
            # numerical failure: freeze at the last finite state and flag the trial as failed
            self.q, self.v = q_prev, v_prev
            self.fallen = True
            grf[:] = 0.0
        events = 0
        contact = (self.active[0], self.active[1])
        if contact != self.contact_prev:
            for i in (0, 1):
                if contact[i] and not self.contact_prev[i]:
                    events |= _HS[i]
                    self.heel_strikes[i] += 1
                elif self.contact_prev[i] and not contact[i]:
                    events |= _TO[i]
            self.contact_prev = contact
        _, y0, theta0 = self.q.tolist()[:3]
        if y0 < self._fall_y or abs(theta0) > self._fall_pitch:
            self.fallen = True
        mul, inv4, inv5 = np.multiply, self._inv4, self._inv5    # tick averages: sums / n
        tau_link = mul(acc_link, inv4)
        tau_h = mul(acc_h, inv5)
        tau_int = tau_h if acc_int is acc_h else mul(acc_int, inv5)   # the same for the torque source (spec §9.2)
        friction = mul(acc_f, self._neg_inv4)      # −τ_f: the friction torque acting on the joints
        self._make_truth(tau_int, tau_h, tau_m, friction, muscle, grf[0], grf[1], tau_link, events)
        self._last_sample = self.sensors.measure(self.t, self.q, self.v, tau_link, grf[0], grf[1])
        return self._last_sample

    # ------------------------------------------------------------------------------------------------------
    def _muscle_step(self, s: StimInput) -> np.ndarray:
        """One muscle step per control tick at the knee state of the tick start. While no channel has been
        stimulated for longer than the muscles' delay line and they are at rest, the step is skipped (the model
        is then exactly at its rest state: zero torque, fatigue recovered)."""
        if self.muscles is None:
            return self._zero2
        if s is not self._stim_seen:     # the same StimInput is held between commands: test it once
            self._stim_seen = s
            self._stimulating = bool(np.any(s.pulse_width > 0.0) and np.any(s.current > 0.0))
        if self._stimulating:
            self._idle_ticks = 0
            self._muscles_resting = False
        else:
            if self._muscles_resting:    # not stepped since it was found at rest: still exactly at rest
                return self._zero2
            self._idle_ticks += 1
            at_rest = max(self.muscles.activation) < 1e-12 and float(self.muscles.fatigue.min()) >= 1.0 - 1e-12
            if at_rest and self._idle_ticks > self._muscle_delay_ticks:
                self._muscles_resting = True
                return self._zero2
        tau = np.asarray(self.muscles.step(s.pulse_width, s.current, s.frequency, self.q[[4, 6]], self.v[[4, 6]]),
                         dtype=float)
        return tau if math.isfinite(float(tau.sum())) else self._zero2

    def _friction(self, vel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(11) with smoothed sign and optional Stribeck stiction; returns (torque, d torque / d velocity)."""
        th = np.tanh(vel / self.vs)
        c0 = self.c0
        if self.stiction > 1.0:
            c0 = c0 * (1.0 + (self.stiction - 1.0) * np.exp(-(vel / self.v_stribeck) ** 2))
        return c0 * th + self.c1 * vel, c0 * (1.0 - th * th) / self.vs + self.c1

    def _feedforward(self) -> np.ndarray:
        """The reference (q_r, v_r, written to ``_qr``/``_vr``) and the human's feedforward τ_ff at the current
        phase: the model-based part (``_setup_model_feedforward``) plus the learnt phase-indexed part (``_learn``)."""
        if self._ref_stack is not None:
            self.gait.sample_stacked(self.t, self._ref_stack, self._ref_row)
            ff = self._ff_ref
        else:
            self.gait.sample_into(self.t, self._qr, self._vr)
            ff = self._zero5
        if self.learn_rate <= 0.0:
            return ff
        u = self.gait.phase(self.t) * self.learn_bins
        b = int(u) % self.learn_bins
        w = u - int(u)
        return np.add(np.add(ff, self.ff_table[b]), np.multiply(w, self._ff_step[b]))   # ff + tab_b + w Δtab_b

    def _loading_response(self) -> np.ndarray | None:
        """The person's loading response (``human_landing_load``): a leading foot that has touched down, in its late
        swing or first double stance, is stance for the person, who presses it onto the belt with a downward force
        P = max(0, P_landing − share W) (share: the planned load share (8) it already carries through the
        feedforward), as the human torque −J_yᵀ P on [θ0, hip, knee] (J_y: the ankle's vertical Jacobian row at
        the last substep). Without it a foot that meets the compliant belt a few ms before the planned heel strike
        carries no load, rebounds by < 0.5 mm and lands again ~0.1 s later (contact chatter). None: no load now."""
        ph = self.gait.phase(self.t)
        beta = self.beta
        width = beta - 0.5
        out = None
        for leg, offset in ((0, 0.0), (1, 0.5)):
            if not self.active[leg]:
                continue
            p = (ph - offset) % 1.0
            if p < width:                       # first double stance: the planned share grows by a smoothstep
                s = p / width
                share = s * s * (3.0 - 2.0 * s)
            elif p >= 0.5 * (1.0 + beta):       # second half of the swing: touched down early
                share = 0.0
            else:
                continue
            load = self.landing_load - share * self.weight
            if load > 0.0:
                push = load * self._Jall[2 * leg + 1, 2:]
                out = -push if out is None else out - push
        return out

    def _learn(self, fb: np.ndarray) -> None:
        """Feedback-error learning (Kawato): per gait cycle, the phase-indexed feedforward takes over
        ``human_learning_rate`` of the feedback torque averaged in each phase bin (circularly smoothed over 3
        bins), so the person adapts to the exo they wear and the feedback part shrinks."""
        if self.learn_rate <= 0.0:
            return
        nb = self.learn_bins
        b = int(self.gait.phase(self.t) * nb) % nb
        if b != self._bin:
            if self._bin >= 0 and self._bin_n > 0:
                self._ff_acc[self._bin] = self._bin_sum / self._bin_n
                self._ff_seen[self._bin] = True
            if b == 0 and self._ff_seen.all():   # one full cycle seen: learn
                avg = self._ff_acc
                self.ff_table += self.learn_rate * (np.roll(avg, 1, axis=0) + avg + np.roll(avg, -1, axis=0)) / 3.0
                self._ff_step = np.roll(self.ff_table, -1, axis=0) - self.ff_table
                self._ff_seen[:] = False
            self._bin = b
            self._bin_sum = np.zeros(5)
            self._bin_n = 0
        self._bin_sum += fb
        self._bin_n += 1

    def _passive_knees(self, q: np.ndarray, v: np.ndarray, muscle: np.ndarray, tau: np.ndarray) -> None:
        """passive_leg: knee torque = passive elastic + viscous + stop springs + FES muscle (written into tau)."""
        c = self.config
        lo, hi = c.passive_knee_limits
        for k, leg in ((2, 0), (4, 1)):
            qk, vk = q[k + 2], v[k + 2]
            t = -c.passive_knee_stiffness * (qk - c.passive_knee_rest_angle) - c.passive_knee_damping * vk
            if qk < lo:
                t += c.passive_knee_stop_stiffness * (lo - qk)
            elif qk > hi:
                t -= c.passive_knee_stop_stiffness * (qk - hi)
            tau[k] = t + muscle[leg]

    def _substeps_fast(self, tau_m: np.ndarray, muscle: np.ndarray, ff: np.ndarray, acc_grf: np.ndarray,
                       acc_h: np.ndarray):
        """All substeps of one tick for the default plant (rigid transmission, no cuffs, compliant ground).

        Same equations as ``_substep`` + ``_contacts``, arranged for few numpy operations: the human PD terms
        are folded into per-tick vectors, and while every active contact sticks, the implicit contact step is
        one pinocchio KKT solve (forwardDynamics: M̃ a + nle = f + Jᵀ λ, J a = −γ − R λ, with a = (v⁺ − v)/h,
        γ = (J v − b)/h and R the contact compliance). Any slip, release or touch-down is resolved by the
        general active-set solver (``_contacts``). One computeAllTerms per substep gives M̃ (with this substep's
        armature, so the friction slope is set first), nle, the joint Jacobians and placements; getFrameJacobian
        then writes each ankle's placement into data.oMf (read through the views ``_ankle_p``) and the KKT solve
        reuses M̃ and nle. Scalars are plain Python floats here (numpy scalar indexing costs more than the
        arithmetic), and the 7-vector arithmetic of the substeps calls the ufuncs directly (``mul(a, b)`` is
        ``a * b`` without the operator dispatch, about a quarter cheaper on 7 entries; the expression is in the
        comment). Returns the tick sums of (human feedback torque, friction, link torque)."""
        (model, data, h, n, Kh7, Bh7, hKh7, D7, c0, c17, hc0, armc, inv_vs, friction, fl, fr, pl, pr, cg, inv_h,
         compliance, mu, h7, n7, tri7, n4, n5, G_h) = self._fast_consts
        mul, add, sub, tanh = np.multiply, np.add, np.subtract, np.tanh
        hum0 = add(mul(Kh7, self._qr), mul(Bh7, self._vr))   # human PD at the tick start (K q_r + B v_r), + ff
        hum0[2:] += ff
        Fk = hum0.copy()
        Fk[3:] += tau_m
        hF1 = mul(hKh7, self._vr)                      # reference advance per substep h K v_r
        active, slip, anchor = self.active, self.slip, self.anchor
        J4, Jl, Jr = self._J4, self._J4l, self._J4r   # ankle Jacobian rows [x, y] left, right (views of J4)
        cat, jac, lwa, kkt, aba = pin.computeAllTerms, pin.getFrameJacobian, pin.LOCAL_WORLD_ALIGNED, \
            pin.forwardDynamics, pin.aba
        grf = [0.0, 0.0, 0.0, 0.0]                     # impulse sums [lx, ly, rx, ry] of the KKT steps
        th_sum = None
        pk_sum = np.zeros(7) if self.passive else None
        v0 = q_sum = v_sum = None
        q, v = self.q, self.v
        for k in range(n):
            if friction:
                th = tanh(mul(v, inv_vs))                       # tanh(v / v_s): the smoothed Coulomb sign
                model.armature = sub(armc, mul(hc0, mul(th, th)))   # implicit friction slope h c0 (1 − th²) / v_s
            cat(model, data, q, v)
            Jl[:] = jac(model, data, fl, lwa)[:2]
            Jr[:] = jac(model, data, fr, lwa)[:2]
            # f = human PD + ff − friction − h K v (implicit part) + motor, as generalized forces (7)
            if k:
                add(Fk, hF1, Fk)                                # Fk += hF1
            f = sub(sub(Fk, mul(Kh7, q)), mul(D7, v))           # f = Fk − K q − D v
            if pk_sum is not None:
                pk = np.zeros(7)
                self._passive_knees(q, v, muscle, pk[2:])
                f += pk
                pk_sum += pk
            if friction:
                sub(f, mul(c0, th), f)                          # f −= c0 th
                th_sum = th if th_sum is None else add(th_sum, th)
            # --- contact: the KKT step while every active contact sticks --------------------------------------
            a = None
            if not (slip[0] or slip[1]):
                px0, py0, _ = pl.tolist()
                px1, py1, _ = pr.tolist()
                la, ra = active[0], active[1]
                # touch-down: the general solver's test p_y + h J_y v_free <= 0, with v_free = v + h a_free, made
                # only for a swing ankle near the belt (h² J_y a_free is far below the margin)
                near = [(py0, Jl)] if not la and py0 + h * float(Jl[1].dot(v)) <= _TOUCHDOWN_MARGIN else []
                if not ra and py1 + h * float(Jr[1].dot(v)) <= _TOUCHDOWN_MARGIN:
                    near.append((py1, Jr))
                touchdown = False
                if near:
                    v_free = v + h7 * aba(model, data, q, v, f)
                    touchdown = any(py + h * float(Jc[1].dot(v_free)) <= 0.0 for py, Jc in near)
                if not touchdown:
                    if la and ra:
                        a0, a1 = anchor.tolist()
                        j0, j1, j2, j3 = J4.dot(v).tolist()
                        gamma = ((j0 - cg * (px0 - a0)) * inv_h, (j1 - cg * py0) * inv_h,
                                 (j2 - cg * (px1 - a1)) * inv_h, (j3 - cg * py1) * inv_h)
                        a = kkt(model, data, f, J4, np.array(gamma), compliance)
                        lt0, ln0, lt1, ln1 = data.lambda_c.tolist()
                        if ln0 < 0.0 or abs(lt0) > mu * ln0 or ln1 < 0.0 or abs(lt1) > mu * ln1:
                            a = None        # slip or release: the general solver decides
                        else:
                            grf[0] += lt0 * h
                            grf[1] += ln0 * h
                            grf[2] += lt1 * h
                            grf[3] += ln1 * h
                    elif la or ra:
                        J, px, py, i = (Jl, px0, py0, 0) if la else (Jr, px1, py1, 1)
                        j0, j1 = J.dot(v).tolist()
                        gamma = ((j0 - cg * (px - float(anchor[i]))) * inv_h, (j1 - cg * py) * inv_h)
                        a = kkt(model, data, f, J, np.array(gamma), compliance)
                        lt, ln = data.lambda_c.tolist()
                        if ln < 0.0 or abs(lt) > mu * ln:
                            a = None
                        else:
                            grf[2 * i] += lt * h
                            grf[2 * i + 1] += ln * h
                    else:               # flight, no touch-down in this substep
                        a = aba(model, data, q, v, f)
            if a is None:   # touch-down, slip or release: the general path for this substep
                self._Jall[:] = J4
                v_free = v + h7 * aba(model, data, q, v, f)
                a = (self._contacts(q, v_free, pin.computeMinverse(model, data, q), acc_grf) - v) * inv_h
            if k:
                add(q_sum, q, q_sum)                            # q_sum += q
                add(v_sum, v, v_sum)
            else:
                v0 = v
                q_sum = q.copy()
                v_sum = v.copy()
            v = add(v, mul(h7, a))                              # v⁺ = v + h a
            q = add(q, mul(h7, v))                              # q⁺ = q + h v⁺
        self.q, self.v = q, v
        self._Jall[:] = J4          # the last substep's ankle Jacobians (``_loading_response`` reads them)
        acc_grf += np.array(grf).reshape(2, 2)
        # tick sums from the substep sums: the human torque, friction (11), and the gauge τ_m − τ_f − G q̈
        # n hum0 + n (n − 1) / 2 hF1 − K Σq − B Σv
        hum_sum = sub(sub(add(mul(n7, hum0), mul(tri7, hF1)), mul(Kh7, q_sum)), mul(Bh7, v_sum))
        if pk_sum is not None:
            hum_sum += pk_sum
        acc_h += hum_sum[2:]
        tau_f_sum = (mul(c17, v_sum) if th_sum is None else add(mul(c0, th_sum), mul(c17, v_sum)))[3:]
        link_acc = sub(sub(mul(n4, tau_m), tau_f_sum), mul(G_h, sub(v[3:], v0[3:])))   # n τ_m − Σ τ_f − G Δv / h
        fb_sum = mul(sub(acc_h, mul(n5, ff)), self.learn_mask)                   # (Σ τ_h − n τ_ff) mask
        return fb_sum, tau_f_sum, link_acc

    def _substep(self, tau_m: np.ndarray, muscle: np.ndarray, ff: np.ndarray, tk: float, acc_grf: np.ndarray):
        model, data, h = self.model, self.data, self.h
        q, v = self.q, self.v
        qr = self._qr[2:] + tk * self._vr[2:]
        vr = self._vr[2:]
        f = np.zeros(7)
        # --- human --------------------------------------------------------------------------------------
        if self.cuffs:
            a = _A @ q[2:]
            ad = _A @ v[2:]
            cuff = self.Kc * (self.phi - a) + self.Dc * (self.phid - ad)   # torque of the cuffs on the exo segments
            tau_int = _A.T @ cuff                                           # as generalized forces (5)
            fb = self.Kh * (qr - _A_INV @ self.phi) + self.Bh * (vr - _A_INV @ self.phid)
            tau_h = fb + ff                                                 # human joint torques
            self.phid = self.phid + h * (_A_INV.T @ tau_h - cuff) / self.Ih  # symplectic Euler
            self.phi = self.phi + h * self.phid
        else:
            fb = self.Kh * (qr - q[2:]) + self.Bh * (vr - v[2:])
            tau_h = fb + ff
            if self.passive:
                self._passive_knees(q, v, muscle, tau_h)
            tau_int = tau_h
        f[2:] = tau_int
        # --- drives -------------------------------------------------------------------------------------
        if self.compliant:
            c = self.config
            k_t, d_t = c.transmission_stiffness, c.transmission_damping
            tau_s = k_t * (self.qm - q[3:]) + d_t * (self.vm - v[3:])
            tau_f, slope = self._friction(self.vm)
            # rotor: G v̇m = τ_m − τ_f − τ_s; friction slope implicit in its own motion, spring explicit (symplectic)
            self.vm = self.vm + h * (tau_m - tau_f - tau_s) / (self.G + h * slope)
            self.qm = self.qm + h * self.vm
            f[3:] += tau_s
            tau_link = tau_s
        else:
            tau_f, slope = self._friction(v[3:])
            f[3:] += tau_m - tau_f
            self._arm[3:] = self.arm_base[3:] + h * (slope - self.c1)   # arm_base holds h c1 already
        model.armature = self._arm
        # --- dynamics -----------------------------------------------------------------------------------
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        nle = pin.nonLinearEffects(model, data, q, v)
        minv = pin.computeMinverse(model, data, q)
        rhs = f - nle - h * self.K_impl * v
        v_free = v + h * (minv @ rhs)
        v_new = self._contacts(q, v_free, minv, acc_grf)
        if not self.compliant:
            tau_link = tau_m - tau_f - self.G * (v_new[3:] - v[3:]) / h   # gauge: link side (spec §9.2)
        self.v = v_new
        self.q = q + h * v_new
        return tau_h, tau_int, tau_f, tau_link, fb

    # ------------------------------------------------------------------------------------------------------
    def _contacts(self, q: np.ndarray, v_free: np.ndarray, minv: np.ndarray, acc_grf: np.ndarray) -> np.ndarray:
        """Velocity-level unilateral contact with Coulomb friction (active set); adds the impulses to acc_grf.

        Rows are [tangential x, normal y] per active sticking contact, only the normal row for a sliding one
        (its impulse column is then n ± μ t). Compliant contact adds the compliance 1 / (h (k h + c)) to the
        diagonal and the spring target -k p / (k h + c); rigid contact uses a Baumgarte target."""
        cfg = self.config
        h = self.h
        if cfg.suspended:
            R = self._weld_rows
            X = minv @ R.T
            bias = -self.kappa * (q[:3] - self.q_weld) / h
            return v_free + X @ _solve(R @ X, bias - R @ v_free)
        if not cfg.contact_enabled:
            return v_free
        data = self.data
        Jall = self._Jall
        P = self._P
        for i in (0, 1):
            fid = self.plant.ankle_frames[i]
            Jall[2 * i:2 * i + 2] = pin.getFrameJacobian(self.model, data, fid, pin.LOCAL_WORLD_ALIGNED)[:2]
            p = data.oMf[fid].translation
            P[i, 0] = p[0]
            P[i, 1] = p[1]
            if not self.active[i] and p[1] + h * float(Jall[2 * i + 1] @ v_free) <= 0.0:
                self.active[i] = True
                self.slip[i] = 0
                self.anchor[i] = p[0] + h * float(Jall[2 * i] @ v_free)
        mu = self.mu
        # fast path: only sticking contacts (the common case) with the compliant model
        if self.k_contact > 0.0 and not (self.slip[0] or self.slip[1]):
            key = (self.active[0], self.active[1])
            if key == (False, False):
                return v_free
            idx = self._stick_rows[key]
            anchor = self.anchor
            cg = -self.k_contact * self.c_gain
            b4 = self._b4
            b4[0] = cg * (P[0, 0] - anchor[0])
            b4[1] = cg * P[0, 1]
            b4[2] = cg * (P[1, 0] - anchor[1])
            b4[3] = cg * P[1, 1]
            R = Jall[idx]
            X = minv @ R.T
            A = R @ X
            A.flat[::idx.size + 1] += self.c_compliance
            lam = _solve(A, b4[idx] - R @ v_free)
            ok = True
            r = 0
            for i in (0, 1):
                if key[i]:
                    lt, ln = lam[r], lam[r + 1]
                    if ln < 0.0 or abs(lt) > mu * ln:
                        ok = False
                    r += 2
            if ok:
                v_new = v_free + X @ lam
                r = 0
                for i in (0, 1):
                    if key[i]:
                        acc_grf[i, 0] += lam[r]
                        acc_grf[i, 1] += lam[r + 1]
                        r += 2
                return v_new
        for _ in range(8):
            idx: list[int] = []
            bias: list[float] = []
            sliding = False
            for i in (0, 1):
                if not self.active[i]:
                    continue
                px, py = P[i, 0], P[i, 1]
                if self.k_contact > 0.0:   # implicit spring-damper: spring target (compliance on the diagonal)
                    bias_n = -self.k_contact * py * self.c_gain
                    bias_t = -self.k_contact * (px - self.anchor[i]) * self.c_gain
                else:                      # rigid: Baumgarte correction of the position error
                    bias_n = -(self.kappa if py < 0.0 else 1.0) * py / h
                    bias_t = -self.kappa * (px - self.anchor[i]) / h
                if self.slip[i] == 0:
                    idx += [2 * i, 2 * i + 1]
                    bias += [bias_t, bias_n]
                else:
                    idx.append(2 * i + 1)
                    bias.append(bias_n)
                    sliding = True
            if not idx:
                return v_free
            R = Jall[idx]
            if sliding:
                W = R.copy()
                r = 0
                for i in (0, 1):
                    if self.active[i]:
                        if self.slip[i] != 0:
                            W[r] += self.slip[i] * mu * Jall[2 * i]
                            r += 1
                        else:
                            r += 2
            else:
                W = R
            X = minv @ W.T
            A = R @ X
            if self.k_contact > 0.0:
                A.flat[::len(idx) + 1] += self.c_compliance
            lam = _solve(A, np.array(bias) - R @ v_free)
            v_new = v_free + X @ lam
            # active-set checks: unilateral normal impulse, Coulomb cone, sliding direction
            r = 0
            worst, worst_i, change = 0.0, -1, False
            out = self._lam
            for i in (0, 1):
                if not self.active[i]:
                    continue
                if self.slip[i] == 0:
                    lt, ln = lam[r], lam[r + 1]
                    r += 2
                    if ln < worst:
                        worst, worst_i = ln, i
                    elif abs(lt) > mu * ln:
                        self.slip[i] = 1 if lt > 0 else -1
                        change = True
                else:
                    ln = lam[r]
                    lt = self.slip[i] * mu * ln
                    r += 1
                    if ln < worst:
                        worst, worst_i = ln, i
                    elif float(Jall[2 * i] @ v_new) * self.slip[i] > 1e-9:  # friction along the sliding: stick
                        self.slip[i] = 0
                        self.anchor[i] = P[i, 0]
                        change = True
                out[i, 0], out[i, 1] = lt, ln
            if worst_i >= 0:
                self.active[worst_i] = False
                self.slip[worst_i] = 0
                continue
            if change:
                continue
            for i in (0, 1):
                if self.active[i]:
                    acc_grf[i] += out[i]
                    if self.slip[i] != 0:
                        self.anchor[i] = P[i, 0] + h * float(Jall[2 * i] @ v_new)
            return v_new
        raise RuntimeError("contact active set did not converge in 8 iterations")

    # ------------------------------------------------------------------------------------------------------
    def _make_truth(self, tau_int, tau_h, tau_m, friction, muscle, grf_l, grf_r, tau_link, events) -> None:
        """Keep the tick's raw truth; the GroundTruth is built only when ``truth`` is read (the batch mode takes
        ``truth_record()``). The arrays passed in are fresh per tick and never modified afterwards."""
        self.events_total |= events
        self._truth = None
        self._raw = (self.t, tau_int, tau_h, tau_m, friction, muscle, grf_l, grf_r, bool(self.active[0]),
                     bool(self.active[1]), self.q.copy(), self.v.copy(), int(events), bool(self.fallen), tau_link)

    @staticmethod
    def _alpha(fl: float, fr: float, lc: bool, rc: bool) -> float:
        """Vertical load share of the left foot (8): 1 / 0 in single stance, 0.5 with no load."""
        if lc and not rc:
            return 1.0
        if rc and not lc:
            return 0.0
        if fl + fr > 1e-6:
            return min(1.0, max(0.0, fl / (fl + fr)))
        return 0.5

    def truth_record(self) -> tuple:
        """The last tick's ground truth as a tuple in ``batch._TRUTH_FIELDS`` order, without building a
        GroundTruth (the arrays are the plant's own per-tick ones: read, do not modify)."""
        t, tau_int, tau_h, tau_m, friction, muscle, gl, gr, lc, rc, q, v, events, fallen, tau_link = self._raw
        return (tau_int, tau_h, tau_m, friction, muscle, gl, gr, lc, rc, self._alpha(gl[1], gr[1], lc, rc), q, v,
                self.gait.phase(t), events, fallen, tau_link)

    # ------------------------------------------------------------------------------------------------------
    def energy(self) -> float:
        """Mechanical energy [J] of the exo: link kinetic + rotor kinetic + gravitational potential."""
        model, data = self.model, self.data
        model.armature = self.arm_phys
        M = pin.crba(model, data, self.q)
        M = np.triu(M) + np.triu(M, 1).T
        ke = 0.5 * float(self.v @ M @ self.v)
        if self.compliant:
            ke += 0.5 * self.G * float(self.vm @ self.vm)
            dq = self.qm - self.q[3:]
            ke += 0.5 * self.config.transmission_stiffness * float(dq @ dq)
        pe = float(pin.computePotentialEnergy(model, data, self.q))
        model.armature = self._arm
        return ke + pe

    def ankle_positions(self) -> np.ndarray:
        """[2, 2] world positions [x, y] of the left and right ankle at the current state."""
        pin.framesForwardKinematics(self.model, self.data, self.q)
        return np.array([self.data.oMf[f].translation[:2] for f in self.plant.ankle_frames])

    def com(self) -> np.ndarray:
        return np.array(pin.centerOfMass(self.model, self.data, self.q)[:2])
