"""Stimulator allocator: upper-layer joint commands → stimulation per channel + motor share (spec §3.3-3.4, §8).

(20) u_e = k_e (D_e u_κ + D_s u_s): knee motors take u_s, hip motors the hip rows of u_κ.
(21) u_m = k_m D_m u_κ: the knee rows of u_κ go to the muscles (u_m read directly as pulse width in µs, D1).
Switching (§3.4, D2): the sign of each command picks ONE actuator that pulls that way: u_m > 0 (knee extension
in this project's convention) → quadriceps, u_m < 0 → hamstrings; hips are never stimulated. For the motors, the
lead motor pulls in the direction of the signed command; in the cable topology the follower holds pretension.

Two actuator topologies (config ``topology``):
- ``bidirectional``: one drive per joint (the X2-style exoskeleton of this project); the current is signed and
  the joint torque command is B_e · i (``torque_per_amp``);
- ``cable``: the paper's rig, an antagonistic cable pair per joint (8 motors, pull only, pretension).

The output layer enforces §8 on its own, whatever the controllers send (S3-S6, S11) and holds the safe state of a
latched stop (S1): every pulse width 0 with ``stop`` set, every motor current 0.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields
from typing import Any, Mapping

import numpy as np
from exo_common.joints import JOINT_NAMES

from .safety import OverCurrentMonitor, SafetyLatch, SafetyLimits, limit_pulse_widths, non_finite

HIP_IDX = (0, 2)
KNEE_IDX = (1, 3)


def motor_names(topology: str) -> tuple[str, ...]:
    """Motor order: bidirectional = the joints; cable = per joint (+ direction motor, − direction motor).

    + direction: hip flexion, knee extension (this project's positive knee torque).
    """
    if topology == "bidirectional":
        return JOINT_NAMES
    out = []
    for j in JOINT_NAMES:
        out += [f"{j}_flexion", f"{j}_extension"] if "hip" in j else [f"{j}_extension", f"{j}_flexion"]
    return tuple(out)


@dataclass(frozen=True, slots=True)
class AllocatorConfig:
    topology: str = "bidirectional"     # "bidirectional" | "cable"
    k_e: float = 0.8                     # (20) motor command scale (all motors)
    k_m_left_quadriceps: float = 10.0    # (21) per muscle, paper 8..12 [us per unit of u_κ]
    k_m_left_hamstrings: float = 10.0
    k_m_right_quadriceps: float = 10.0
    k_m_right_hamstrings: float = 10.0
    amps_per_unit_hip: float = 0.4       # D1, §10: 0.05 A/unit cannot deliver the hip's swing torque
    amps_per_unit_knee: float = 1.0      # D1
    torque_per_amp_hip: float = 4.0      # B_e [N m/A] joint effectiveness of a bidirectional drive (2-5)
    torque_per_amp_knee: float = 4.0
    hysteresis_pw: float = 0.0           # D2 anti-chatter band on the muscle sign decision [us of |u_m|], off
    dwell: float = 0.0                   # D2 minimum dwell time of a muscle choice [s], off
    pretension_current: float = 0.2      # cable: follower (synchronization, D3) current [A]
    sync_current_max: float = 1.0        # cable: follower current limit [A]
    lead_adds_pretension: bool = True    # cable: lead current = pretension + |u| so the net torque is the command
    # cable: P gain k_T of an inner joint-torque loop on the load-cell torque τ_m = r (T_+ − T_−), in the motor
    # layer: i = i_u + k_T (i_u − τ_m / B_e). With the cable's first-order response lag T_c it turns the lag into
    # T_c / (1 + k_T) at unit DC gain: the spec's T_c = 20 ms puts the hip rows of (11) (α = 20, k1 = 0.4 in
    # degrees, 0.32 A/unit) at ~12° phase margin and the k4‖z_κ‖² relay term into a 5 Hz limit cycle that trips
    # S3; k_T = 4 gives ~4 ms, where the loop behaves like the joint drives (exo_fes/README.md, lag sweep).
    # 0 = off (joint drives: their own current loop already is fast).
    torque_feedback_gain: float = 0.0
    # cable: the inner loop compares τ_m with the command through a first-order lag T_f (this) instead of the raw
    # command: i = i_u + k_T (F(s) i_u − τ_m / B_e), F = 1/(1 + T_f s). Closed loop τ/τ_u = (1 + k_T + T_f s) /
    # ((1 + T_f s)(1 + k_T + T_c s)) ≈ a lag of T_f + T_c/(1 + k_T), but the 1 kHz sign chatter of (11) reaches
    # the motors with gain 1 instead of 1 + k_T: amplified, it used up the S3 slew limit (1 A per tick) and the
    # loop lost its bandwidth (k_T ≥ 3 without this filter tripped S3 within seconds). 0 = unfiltered.
    torque_feedback_reference_lag: float = 0.0
    # cable: lead compensator C(s) = (1 + T_lead s)/(1 + T_lead_filter s) on the joint current command of (20),
    # after the S3 raw-command check and BEFORE the ±I_max clamp, so that its phase advance survives the swing
    # phases where the hip command saturates (the torque feedback above has no headroom there). T_lead ≈ T_c
    # cancels the cable lag; 0 = off.
    lead_time_constant: float = 0.0
    lead_filter: float = 0.005

    def validate(self) -> None:
        if self.topology not in ("bidirectional", "cable"):
            raise ValueError(f"allocator: topology must be 'bidirectional' or 'cable', got {self.topology!r}")
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, float) and (not math.isfinite(v) or v < 0):
                raise ValueError(f"allocator: {f.name} must be finite and >= 0, got {v}")
        if min(self.k_e, *self.k_m, self.amps_per_unit_hip, self.amps_per_unit_knee) <= 0:
            raise ValueError("allocator: k_e, k_m and amps_per_unit must be > 0")
        if self.pretension_current > self.sync_current_max:
            raise ValueError("allocator: pretension_current must be <= sync_current_max")

    @property
    def k_m(self) -> np.ndarray:
        return np.array([self.k_m_left_quadriceps, self.k_m_left_hamstrings, self.k_m_right_quadriceps,
                         self.k_m_right_hamstrings])

    @property
    def amps_per_unit(self) -> np.ndarray:
        return np.array([self.amps_per_unit_hip, self.amps_per_unit_knee] * 2)

    @property
    def torque_per_amp(self) -> np.ndarray:
        return np.array([self.torque_per_amp_hip, self.torque_per_amp_knee] * 2)

    @staticmethod
    def from_dict(d: Mapping[str, Any] | None) -> "AllocatorConfig":
        d = dict(d or {})
        names = {f.name: f for f in fields(AllocatorConfig)}
        bad = set(d) - set(names)
        if bad:
            raise ValueError(f"allocator: unknown parameters {sorted(bad)}")
        base = AllocatorConfig()
        cfg = AllocatorConfig(**{k: type(getattr(base, k))(v) for k, v in d.items()})
        cfg.validate()
        return cfg

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


@dataclass(frozen=True, slots=True)
class StimOutput:
    """What goes on ``stim_cmd`` (StimulationCommand), STIM_CHANNELS order."""

    pulse_width: np.ndarray  # [us] 0 or pw_min..PW_max
    current: np.ndarray      # [mA] the fixed amplitude on stimulated channels, 0 otherwise
    frequency: np.ndarray    # [Hz] the fixed frequency
    stop: bool               # stop all channels now (safe state)


@dataclass(frozen=True, slots=True)
class AllocatorOutput:
    t: float
    stim: StimOutput
    motor_current: np.ndarray   # [A] per motor (motor_names(topology) order); cable currents >= 0
    joint_torque: np.ndarray    # [N m] (4) the motor share per joint: B_e · i (bidirectional), nominal net (cable)
    sigma_m: np.ndarray         # (4) muscle switching signals
    sigma_e: np.ndarray         # (n_motors) 1 = lead (upper-layer command), 0 = follower / idle
    u_e: np.ndarray             # (4) (20) joint-level motor command
    u_m: np.ndarray             # (4) (21) signed muscle command per knee channel pair, [LH, LK, RH, RK] rows
    saturated: np.ndarray       # (4) bool: the joint's motor command is saturated (for anti-windup D10)
    safe_state: bool
    reasons: tuple[str, ...]


class StimAllocator:
    """Lower layer: (20)-(21), §3.4 switching, §8 output limits, the latched stop."""

    def __init__(self, cfg: AllocatorConfig, limits: SafetyLimits, dt: float = 1e-3) -> None:
        cfg.validate()
        limits.validate()
        self.cfg = cfg
        self.limits = limits
        self.dt = float(dt)
        self.names = motor_names(cfg.topology)
        self.n_motors = len(self.names)
        imax_joint = limits.current_max
        if cfg.topology == "bidirectional":
            self.i_max = imax_joint.copy()
        else:
            self.i_max = np.repeat(imax_joint, 2)
        self.latch = SafetyLatch()
        self.overcurrent = OverCurrentMonitor(limits.current_stop_factor * imax_joint, limits.current_stop_hold,
                                              JOINT_NAMES)
        self.reset()

    def reset(self) -> None:
        """Explicit reset (S1): clears the latch and all output state."""
        self.latch.reset()
        self.current = np.zeros(self.n_motors)
        self._i_ref = np.zeros(4)          # F(s) i_u of the torque feedback (cable)
        self._i_lead = None                # low-pass state of the lead compensator (cable)
        self._t_last: float | None = None
        self._muscle = np.zeros(2)        # chosen muscle per leg: +1 quadriceps, −1 hamstrings, 0 none
        self._muscle_since = np.full(2, -math.inf)
        for tmr in self.overcurrent.timers:
            tmr.since = None

    def trip(self, reason: str, t: float | None = None) -> None:
        """Latch a stop (e-stop, watchdog, a controller's safety stop): safe state until reset()."""
        self.latch.trip(reason, t)

    @property
    def stopped(self) -> bool:
        return self.latch.tripped

    def safe_output(self, t: float, reasons: tuple[str, ...] = ()) -> AllocatorOutput:
        """S1 action: all pulse widths 0 and stop, all currents 0 (no slew on the way to zero)."""
        self.current = np.zeros(self.n_motors)
        z4 = np.zeros(4)
        stim = StimOutput(z4.copy(), z4.copy(), np.full(4, self.limits.stim_frequency), True)
        return AllocatorOutput(t, stim, self.current.copy(), z4.copy(), z4.copy(), np.zeros(self.n_motors),
                               z4.copy(), z4.copy(), np.zeros(4, bool), True,
                               tuple(reasons) or tuple(self.latch.reasons))

    def _muscle_switch(self, t: float, u_m_knee: np.ndarray) -> np.ndarray:
        """§3.4 sign rule with optional hysteresis band and dwell time (D2). Returns +1/−1/0 per leg."""
        c = self.cfg
        out = np.zeros(2)
        for leg in range(2):
            v = u_m_knee[leg]
            want = 1.0 if v > c.hysteresis_pw else (-1.0 if v < -c.hysteresis_pw else 0.0)
            cur = self._muscle[leg]
            if c.hysteresis_pw > 0 and want == 0.0 and cur != 0.0 and v * cur > 0:
                want = cur  # inside the band: keep the current choice while the sign agrees
            if want != cur and cur != 0.0 and t - self._muscle_since[leg] < c.dwell:
                want = cur if v * cur > 0 else 0.0  # dwell: no switch to the antagonist yet
            if want != cur:
                self._muscle_since[leg] = t
            self._muscle[leg] = want
            out[leg] = want
        return out

    def update(self, t: float, u_kappa: np.ndarray, u_s: np.ndarray,
               measured_torque: np.ndarray | None = None) -> AllocatorOutput:
        """One tick: u_κ (4, kin units) and u_s (2, [left, right]) → stimulation + motor currents.

        ``measured_torque`` (4, N m, joint order): the motors' measured joint torque (load cells, D9) for the
        cable topology's torque feedback (``torque_feedback_gain``); None = no feedback this tick.
        """
        if self.latch.tripped:
            return self.safe_output(t)
        u_kappa = np.asarray(u_kappa, float)
        u_s = np.asarray(u_s, float)
        if u_kappa.shape != (4,) or u_s.shape != (2,):
            self.trip(f"bad command shape u_kappa {u_kappa.shape} u_s {u_s.shape}", t)
            return self.safe_output(t)
        bad = non_finite(u_kappa=u_kappa, u_s=u_s)
        if bad:  # S11
            for r in bad:
                self.trip(r, t)
            return self.safe_output(t)
        c, lim = self.cfg, self.limits
        dt = self.dt if self._t_last is None else min(max(t - self._t_last, 1e-6), 0.05)
        self._t_last = t
        reasons: list[str] = []
        # (20), (21) with D_e, D_s, D_m of §3.3 (D5)
        u_e = c.k_e * np.array([u_kappa[0], u_s[0], u_kappa[2], u_s[1]])
        u_m_knee = np.array([u_kappa[1], u_kappa[3]])
        leg_choice = self._muscle_switch(t, u_m_knee)
        k_m = c.k_m
        pw_raw = np.zeros(4)
        sigma_m = np.zeros(4)
        for leg, (quad, ham) in enumerate(((0, 1), (2, 3))):
            if leg_choice[leg] > 0:
                pw_raw[quad] = k_m[quad] * abs(u_m_knee[leg])
                sigma_m[quad] = 1.0
            elif leg_choice[leg] < 0:
                pw_raw[ham] = k_m[ham] * abs(u_m_knee[leg])
                sigma_m[ham] = 1.0
        pw, r_pw = limit_pulse_widths(pw_raw, lim)  # S5, S6 (last check, independent of the switching above)
        reasons += r_pw
        stim = StimOutput(pw, np.where(pw > 0.0, lim.stim_current, 0.0), np.full(4, lim.stim_frequency), False)
        # motor currents (D1): u_e → A, S3 over-current stop on the raw command
        i_joint_raw = c.amps_per_unit * u_e
        over = self.overcurrent.update(t, i_joint_raw)
        if over:
            for r in over:
                self.trip(r, t)
            return self.safe_output(t)
        imax_j = lim.current_max
        saturated = np.abs(i_joint_raw) > imax_j
        if c.lead_time_constant > 0.0:
            # lead (1 + T_lead s)/(1 + T_f s) = 1 + (T_lead − T_f) s/(1 + T_f s): i + (T_lead/T_f − 1)(i − LPF_Tf(i))
            if self._i_lead is None:
                self._i_lead = i_joint_raw.copy()
            self._i_lead += min(1.0, dt / c.lead_filter) * (i_joint_raw - self._i_lead)
            i_cmd = i_joint_raw + (c.lead_time_constant / c.lead_filter - 1.0) * (i_joint_raw - self._i_lead)
        else:
            i_cmd = i_joint_raw
        i_joint = np.clip(i_cmd, -imax_j, imax_j)
        if c.torque_feedback_gain > 0.0 and measured_torque is not None:
            tau_m = np.asarray(measured_torque, float).reshape(-1)
            if tau_m.shape != (4,) or not np.all(np.isfinite(tau_m)):  # S11: a bad load-cell torque stops
                self.trip(f"measured joint torque not 4 finite values: {tau_m}", t)
                return self.safe_output(t)
            # inner torque loop on the load cells (see torque_feedback_gain), then the same I_max clamp
            if c.torque_feedback_reference_lag > 0.0:
                self._i_ref += min(1.0, dt / c.torque_feedback_reference_lag) * (i_joint - self._i_ref)
            else:
                self._i_ref = i_joint.copy()
            i_fb = i_joint + c.torque_feedback_gain * (self._i_ref - tau_m / c.torque_per_amp)
            i_joint = np.clip(i_fb, -imax_j, imax_j)
        sigma_e = np.zeros(self.n_motors)
        if c.topology == "bidirectional":
            target = i_joint
            sigma_e[:] = (i_joint != 0.0).astype(float)
        else:
            target = np.zeros(self.n_motors)
            for j in range(4):
                pos, neg = 2 * j, 2 * j + 1
                lead, follow = (pos, neg) if i_joint[j] >= 0.0 else (neg, pos)
                base = c.pretension_current if c.lead_adds_pretension else 0.0
                target[lead] = min(base + abs(i_joint[j]), imax_j[j])
                target[follow] = min(c.pretension_current, c.sync_current_max)
                sigma_e[lead] = 1.0
        # S3 slew limit, then saturation again (cables pull only)
        step = lim.current_slew * dt
        new = self.current + np.clip(target - self.current, -step, step)
        if c.topology == "cable":
            new = np.clip(new, 0.0, self.i_max)
        else:
            new = np.clip(new, -self.i_max, self.i_max)
        if np.any(np.abs(new - target) > 1e-9):
            reasons.append("motor current slew-limited")
        self.current = new
        if c.topology == "bidirectional":
            joint_torque = c.torque_per_amp * new
        else:
            joint_torque = c.torque_per_amp * (new[0::2] - new[1::2])
        u_m = np.array([0.0, u_m_knee[0] * (k_m[0] if u_m_knee[0] >= 0 else k_m[1]), 0.0,
                        u_m_knee[1] * (k_m[2] if u_m_knee[1] >= 0 else k_m[3])])
        return AllocatorOutput(t, stim, new.copy(), joint_torque, sigma_m, sigma_e, u_e, u_m, saturated, False,
                               tuple(reasons))


