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
_HS = (EVENT_LEFT_HEEL_STRIKE, EVENT_RIGHT_HEEL_STRIKE)
_TO = (EVENT_LEFT_TOE_OFF, EVENT_RIGHT_TOE_OFF)

# absolute segment angles [backpack, L thigh, L shank, R thigh, R shank] = A @ [theta0, LH, LK, RH, RK]
_A = np.array([[1, 0, 0, 0, 0],
               [1, 1, 0, 0, 0],
               [1, 1, 1, 0, 0],
               [1, 0, 0, 1, 0],
               [1, 0, 0, 1, 1]], dtype=float)
_A_INV = np.linalg.inv(_A)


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
        self.gait = ReferenceGait(cfg)
        self.sensors = SensorModel(cfg)
        self._setup_parameters()
        self._setup_muscles()
        self._qr = np.zeros(7)
        self._vr = np.zeros(7)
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
        if self.compliant:
            # the link side treats the transmission spring implicitly with respect to its own motion
            self.K_impl[3:] += c.transmission_stiffness
            self.B_impl[3:] += c.transmission_damping
        self.arm_phys = np.zeros(7)
        if not self.compliant:
            self.arm_phys[3:] = self.G
        self.arm_base = self.arm_phys + h * self.B_impl + h * h * self.K_impl
        self._arm = self.arm_base.copy()
        self.learn_rate = c.human_learning_rate if c.gait == "walk" else 0.0
        self.learn_bins = int(c.human_learning_bins)
        self._zero5 = np.zeros(5)
        self.mu = c.friction_coefficient
        self.kappa = c.contact_correction
        # compliant contact F = -k p - c p', implicit: J v+ = -k p / (k h + c) - lambda / (h (k h + c))
        self.k_contact = c.contact_stiffness
        self.c_gain = 1.0 / (c.contact_stiffness * h + c.contact_damping) if c.contact_stiffness > 0 else 0.0
        self.c_compliance = self.c_gain / h
        if self.cuffs:
            self.Kc = np.asarray(c.cuff_stiffness, float)
            self.Dc = np.asarray(c.cuff_damping, float)
            self.Ih = np.asarray(c.human_segment_inertia, float)
            # explicit coupling: check the stiffest cuff mode is well resolved (symplectic Euler needs w h < 2)
            w = math.sqrt(float(np.max((self.Kc + np.abs(_A_INV.T @ self.Kh)) / self.Ih)))
            if w * h > 0.5:
                raise ValueError(f"cuffs: stiffness/inertia too stiff for the internal step (w h = {w * h:.2f} > "
                                 f"0.5): raise internal_rate or human_segment_inertia")
        if self.compliant:
            k = c.transmission_stiffness
            if math.sqrt(k / max(self.G, 1e-6)) * h > 0.5:
                raise ValueError("compliant transmission too stiff for the internal step: raise internal_rate")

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
        self._ff_acc = np.zeros((self.learn_bins, 5))
        self._ff_seen = np.zeros(self.learn_bins, dtype=bool)
        self._bin, self._bin_sum, self._bin_n = -1, np.zeros(5), 0
        self.cmd_prev = np.zeros(4)
        self.stim_prev = StimInput.off()
        if self.muscles is not None:
            self.muscles.reset()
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
        self._truth = self._make_truth(np.zeros(5), np.zeros(5), np.zeros(4), np.zeros(4), np.zeros(2), z, z,
                                       tau_link, 0)
        return self._last_sample

    # ------------------------------------------------------------------------------------------------------
    @property
    def truth(self) -> GroundTruth:
        return self._truth

    @property
    def last_sample(self) -> SensorSample:
        return self._last_sample

    def step(self, torque_cmd: np.ndarray, stim: StimInput | None = None) -> SensorSample:
        """Advance one control tick with the command held (zero-order hold); return the sensors at its end."""
        cmd = np.asarray(torque_cmd, dtype=float).reshape(-1)
        if cmd.size != 4:
            raise ValueError(f"ExoSim.step: torque_cmd needs 4 entries (LH, LK, RH, RK), got {cmd.size}")
        if not np.all(np.isfinite(cmd)):
            raise ValueError(f"ExoSim.step: non-finite torque command {cmd.tolist()}")
        if stim is not None and not isinstance(stim, StimInput):
            raise TypeError("ExoSim.step: stim must be None or a StimInput")
        if self.config.one_cycle_delay:
            applied, self.cmd_prev = self.cmd_prev, cmd.copy()
        else:
            applied = cmd
        tau_m = np.clip(applied, -self.tau_max, self.tau_max)
        if self.fallen and not np.all(np.isfinite(self.q)):
            return self._last_sample
        # muscles: one step per control tick at the knee state of the tick start
        muscle = np.zeros(2)
        if self.muscles is not None:
            s = stim if stim is not None else self.stim_prev
            muscle = np.asarray(self.muscles.step(s.pulse_width, s.current, s.frequency, self.q[[4, 6]],
                                                  self.v[[4, 6]]), dtype=float)
            if not np.all(np.isfinite(muscle)):
                muscle = np.zeros(2)
        if stim is not None:
            self.stim_prev = stim
        n = self.substeps
        acc_h = np.zeros(5)
        acc_int = np.zeros(5)
        acc_f = np.zeros(4)
        acc_link = np.zeros(4)
        acc_grf = np.zeros((2, 2))
        q_prev, v_prev = self.q.copy(), self.v.copy()
        for _ in range(n):
            tau_h, tau_int, tau_f, tau_link, lam = self._substep(tau_m, muscle)
            acc_h += tau_h
            acc_int += tau_int
            acc_f += tau_f
            acc_link += tau_link
            acc_grf += lam
        self.ticks += 1
        self.t = self.ticks * self.dt
        inv = 1.0 / n
        grf = acc_grf * (inv / self.h)
        if not (np.all(np.isfinite(self.q)) and np.all(np.isfinite(self.v))):
            # numerical failure: freeze at the last finite state and flag the trial as failed
            self.q, self.v = q_prev, v_prev
            self.fallen = True
            grf[:] = 0.0
        events = 0
        contact = tuple(self.active)
        for i in (0, 1):
            if contact[i] and not self.contact_prev[i]:
                events |= _HS[i]
                self.heel_strikes[i] += 1
            elif self.contact_prev[i] and not contact[i]:
                events |= _TO[i]
        self.contact_prev = contact
        if (self.q[1] < self.config.fall_hip_height and not self.config.suspended) or \
                abs(self.q[2]) > self.config.fall_pitch:
            self.fallen = True
        tau_link = acc_link * inv
        self._truth = self._make_truth(acc_int * inv, acc_h * inv, tau_m, acc_f * inv, muscle, grf[0], grf[1],
                                       tau_link, events)
        self._last_sample = self.sensors.measure(self.t, self.q, self.v, tau_link, grf[0], grf[1])
        return self._last_sample

    # ------------------------------------------------------------------------------------------------------
    def _friction(self, vel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(11) with smoothed sign and optional Stribeck stiction; returns (torque, d torque / d velocity)."""
        x = vel / self.vs
        th = np.tanh(x)
        c0 = self.c0
        if self.stiction > 1.0:
            c0 = c0 * (1.0 + (self.stiction - 1.0) * np.exp(-(vel / self.v_stribeck) ** 2))
        tau = c0 * th + self.c1 * vel
        slope = c0 * (1.0 - th * th) / self.vs + self.c1
        return tau, slope

    def _feedforward(self, fb: np.ndarray) -> np.ndarray:
        """Feedback-error learning (Kawato): the human's phase-indexed feedforward τ_ff(phase) takes over, per
        cycle, ``human_learning_rate`` of the feedback torque averaged in each phase bin (circularly smoothed over
        3 bins). Returns τ_ff at the current phase; ``fb`` is the current feedback torque (5)."""
        if self.learn_rate <= 0.0:
            return self._zero5
        nb = self.learn_bins
        u = self.gait.phase(self.t) * nb
        b = int(u) % nb
        if b != self._bin:
            if self._bin >= 0 and self._bin_n > 0:
                self._ff_acc[self._bin] = self._bin_sum / self._bin_n
                self._ff_seen[self._bin] = True
            if b == 0 and self._ff_seen.all():   # one full cycle seen: learn
                avg = self._ff_acc
                smooth = (np.roll(avg, 1, axis=0) + avg + np.roll(avg, -1, axis=0)) / 3.0
                self.ff_table += self.learn_rate * smooth
                self._ff_seen[:] = False
            self._bin = b
            self._bin_sum = np.zeros(5)
            self._bin_n = 0
        self._bin_sum += fb
        self._bin_n += 1
        w = u - int(u)
        return self.ff_table[b] + w * (self.ff_table[(b + 1) % nb] - self.ff_table[b])

    def _human(self, q: np.ndarray, v: np.ndarray, muscle: np.ndarray) -> np.ndarray:
        """Human torque on the 5 stance coordinates (torque_source / passive_leg)."""
        tau = self.Kh * (self._qr[2:] - q[2:]) + self.Bh * (self._vr[2:] - v[2:])
        tau = tau + self._feedforward(tau)
        if self.passive:
            c = self.config
            lo, hi = c.passive_knee_limits
            for k in (2, 4):
                qk, vk = q[k + 2], v[k + 2]
                t = -c.passive_knee_stiffness * (qk - c.passive_knee_rest_angle) - c.passive_knee_damping * vk
                if qk < lo:
                    t += c.passive_knee_stop_stiffness * (lo - qk)
                elif qk > hi:
                    t -= c.passive_knee_stop_stiffness * (qk - hi)
                tau[k] = t + muscle[k // 2 - 1]
        return tau

    def _substep(self, tau_m: np.ndarray, muscle: np.ndarray):
        model, data, h = self.model, self.data, self.h
        q, v = self.q, self.v
        self.gait.sample_into(self.t, self._qr, self._vr)
        f = np.zeros(7)
        # --- human --------------------------------------------------------------------------------------
        if self.cuffs:
            a = _A @ q[2:]
            ad = _A @ v[2:]
            cuff = self.Kc * (self.phi - a) + self.Dc * (self.phid - ad)   # torque of the cuffs on the exo segments
            tau_int = _A.T @ cuff                                           # as generalized forces (5)
            hq = _A_INV @ self.phi
            hv = _A_INV @ self.phid
            tau_h = self.Kh * (self._qr[2:] - hq) + self.Bh * (self._vr[2:] - hv)  # human joint torques
            tau_h = tau_h + self._feedforward(tau_h)
            seg = _A_INV.T @ tau_h - cuff
            self.phid = self.phid + h * seg / self.Ih                       # symplectic Euler
            self.phi = self.phi + h * self.phid
        else:
            tau_h = self._human(q, v, muscle)
            tau_int = tau_h
        f[2:] += tau_int
        # --- drives -------------------------------------------------------------------------------------
        if self.compliant:
            c = self.config
            tau_s = c.transmission_stiffness * (self.qm - q[3:]) + c.transmission_damping * (self.vm - v[3:])
            tau_f, slope = self._friction(self.vm)
            # rotor: G v̇m = τ_m − τ_f − τ_s, spring and friction slope implicit in the rotor's own motion
            den = self.G + h * (slope + c.transmission_damping) + h * h * c.transmission_stiffness
            self.vm = self.vm + h * (tau_m - tau_f - tau_s - h * c.transmission_stiffness * self.vm
                                     + h * c.transmission_stiffness * v[3:]) / den
            self.qm = self.qm + h * self.vm
            f[3:] += tau_s
            arm = self.arm_base
            tau_drive = tau_s
        else:
            tau_f, slope = self._friction(v[3:])
            f[3:] += tau_m - tau_f
            arm = self._arm
            arm[3:] = self.arm_base[3:] + h * slope
            tau_drive = None
        model.armature = arm
        # --- dynamics -----------------------------------------------------------------------------------
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        nle = pin.nonLinearEffects(model, data, q, v)
        minv = pin.computeMinverse(model, data, q)
        rhs = f - nle - h * self.K_impl * v
        if self.compliant:
            # spring torque at the end of the step: k (qm + h vm - q - h v+); the -h k v+ part is implicit (K_impl),
            # the rotor's own advance h k vm is added here
            rhs[3:] += h * self.config.transmission_stiffness * self.vm
        v_free = v + h * (minv @ rhs)
        lam = np.zeros((2, 2))
        v_new = self._contacts(q, v_free, minv, lam)
        if tau_drive is None:
            tau_link = tau_m - tau_f - self.G * (v_new[3:] - v[3:]) / h   # gauge: link side (spec §9.2)
        else:
            tau_link = tau_drive
        self.v = v_new
        self.q = q + h * v_new
        self.t += h
        return tau_h, tau_int, tau_f, tau_link, lam

    # ------------------------------------------------------------------------------------------------------
    def _contacts(self, q: np.ndarray, v_free: np.ndarray, minv: np.ndarray, lam_out: np.ndarray) -> np.ndarray:
        """Velocity-level rigid unilateral contact with Coulomb friction (active set); fills lam_out (impulses)."""
        cfg = self.config
        h = self.h
        rows: list[np.ndarray] = []
        cols: list[np.ndarray] = []
        bias: list[float] = []
        if cfg.suspended:
            for k in range(3):
                e = np.zeros(7)
                e[k] = 1.0
                rows.append(e)
                cols.append(e)
                bias.append(-self.kappa * (q[k] - self.q_weld[k]) / h)
        n_weld = len(rows)
        if not cfg.contact_enabled or cfg.suspended:
            if not rows:
                return v_free
            R = np.array(rows)
            X = minv @ R.T
            lam = np.linalg.solve(R @ X, np.array(bias) - R @ v_free)
            return v_free + X @ lam
        data = self.data
        J = []
        P = []
        for i, fid in enumerate(self.plant.ankle_frames):
            Ji = pin.getFrameJacobian(self.model, data, fid, pin.LOCAL_WORLD_ALIGNED)[:2]
            pi = data.oMf[fid].translation
            J.append(Ji)
            P.append((pi[0], pi[1]))
            if not self.active[i] and pi[1] + h * float(Ji[1] @ v_free) <= 0.0:
                self.active[i] = True
                self.slip[i] = 0
                self.anchor[i] = pi[0] + h * float(Ji[0] @ v_free)
        for _ in range(8):
            rows_c = list(rows)
            cols_c = list(cols)
            bias_c = list(bias)
            layout = []
            for i in (0, 1):
                if not self.active[i]:
                    continue
                Jt, Jn = J[i][0], J[i][1]
                py = P[i][1]
                if self.k_contact > 0.0:   # implicit spring-damper: target velocity + compliance (see __doc__)
                    bias_n = -self.k_contact * py * self.c_gain
                    bias_t = -self.k_contact * (P[i][0] - self.anchor[i]) * self.c_gain
                else:                      # rigid: Baumgarte correction of the position error
                    bias_n = -(self.kappa if py < 0.0 else 1.0) * py / h
                    bias_t = -self.kappa * (P[i][0] - self.anchor[i]) / h
                if self.slip[i] == 0:
                    rows_c += [Jt, Jn]
                    cols_c += [Jt, Jn]
                    bias_c += [bias_t, bias_n]
                    layout.append((i, 2))
                else:
                    rows_c.append(Jn)
                    cols_c.append(Jn + self.slip[i] * self.mu * Jt)
                    bias_c.append(bias_n)
                    layout.append((i, 1))
            if not rows_c:
                return v_free
            R = np.array(rows_c)
            W = np.array(cols_c)
            X = minv @ W.T
            A = R @ X
            if self.k_contact > 0.0:
                A[n_weld:, n_weld:] += np.eye(A.shape[0] - n_weld) * self.c_compliance
            lam = np.linalg.solve(A, np.array(bias_c) - R @ v_free)
            v_new = v_free + X @ lam
            # active-set checks
            k = n_weld
            worst, worst_i = 0.0, -1
            change = False
            for i, nrow in layout:
                if nrow == 2:
                    lt, ln = lam[k], lam[k + 1]
                else:
                    ln = lam[k]
                    lt = self.slip[i] * self.mu * ln
                k += nrow
                if ln < worst:
                    worst, worst_i = ln, i
                    continue
                if nrow == 2 and abs(lt) > self.mu * ln:
                    self.slip[i] = 1 if lt > 0 else -1
                    change = True
                elif nrow == 1:
                    vt = float(J[i][0] @ v_new)
                    if vt * self.slip[i] > 1e-9:  # friction would push along the sliding direction: stick again
                        self.slip[i] = 0
                        self.anchor[i] = P[i][0]
                        change = True
            if worst_i >= 0:
                self.active[worst_i] = False
                self.slip[worst_i] = 0
                continue
            if change:
                continue
            k = n_weld
            for i, nrow in layout:
                if nrow == 2:
                    lam_out[i, 0], lam_out[i, 1] = lam[k], lam[k + 1]
                else:
                    lam_out[i, 1] = lam[k]
                    lam_out[i, 0] = self.slip[i] * self.mu * lam[k]
                    self.anchor[i] = P[i][0] + h * float(J[i][0] @ v_new)
                k += nrow
            return v_new
        raise RuntimeError("contact active set did not converge in 8 iterations")

    # ------------------------------------------------------------------------------------------------------
    def _make_truth(self, tau_int, tau_h, tau_m, tau_f, muscle, grf_l, grf_r, tau_link, events) -> GroundTruth:
        fl, fr = float(grf_l[1]), float(grf_r[1])
        lc, rc = bool(self.active[0]), bool(self.active[1])
        if lc and not rc:
            alpha = 1.0
        elif rc and not lc:
            alpha = 0.0
        elif fl + fr > 1e-6:
            alpha = min(1.0, max(0.0, fl / (fl + fr)))
        else:
            alpha = 0.5
        self.events_total |= events
        return GroundTruth(
            t=self.t, interaction_torque=np.array(tau_int, float), human_torque=np.array(tau_h, float),
            motor_torque=np.array(tau_m, float), friction_torque=-np.array(tau_f, float),
            muscle_torque=np.array(muscle, float), grf_left=np.array(grf_l, float), grf_right=np.array(grf_r, float),
            left_contact=lc, right_contact=rc, alpha=alpha, q=self.q.copy(), v=self.v.copy(),
            gait_phase=self.gait.phase(self.t), events=int(events), fallen=bool(self.fallen),
            link_torque=np.array(tau_link, float))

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
