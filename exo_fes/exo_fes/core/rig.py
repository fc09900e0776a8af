"""The FES paper's treadmill rig as a headless plant for the evaluation (hybrid FES spec §2.4, §7.2).

Two legs (thigh + shank/foot, ankle locked), hip pivot fixed in space (harness), "passive leg" human: only the
FES muscles (exo_sim.core.muscle) and the passive joint properties act on the person, plus the exoskeleton's
motors (bidirectional joint drives, or the antagonistic cables of exo_sim.core.cable). Treadmill contact by a
compliant penalty model at the sole point, belt moving backward; band-limited disturbance torques; sensors with
encoder quantisation, filtered differentiation (D11) and noisy knee-torque sensing (D9).

This stands in for exo_sim's "passive_leg" mode of the floating-base simulator until that lands, and is the
model the paper's analysis uses (hip fixed, legs decoupled: D22). Scalar code: it runs 180,000 steps a trial.

Interface in this project's order and convention ([LH, LK, RH, RK], knee flexion NEGATIVE); internally the
§2.4 equations use the paper's flexion-positive coordinates.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields
from typing import Any, Mapping

import numpy as np
from exo_sim.core.cable import CableDrives, CableParams
from exo_sim.core.muscle import KneeMuscles, MuscleParams
from scipy.signal import butter

G = 9.81


@dataclass(frozen=True, slots=True)
class RigParams:
    # §2.4 anthropometrics (Winter, 70 kg, 1.75 m) + exoskeleton links
    thigh_mass: float = 7.0
    thigh_length: float = 0.429
    thigh_com: float = 0.186
    thigh_inertia: float = 0.134
    shank_mass: float = 4.27
    shank_com: float = 0.255
    shank_inertia: float = 0.121
    shank_length: float = 0.51          # knee to sole
    exo_thigh_mass: float = 1.0
    exo_shank_mass: float = 0.7
    # §7.2 passive joint properties
    knee_damping: float = 0.5           # [N m s/rad]
    hip_damping: float = 1.0
    stop_stiffness: float = 300.0       # [N m/rad] beyond the stops (50 lets stance hyperextend past S7)
    knee_flexion_range_deg: tuple = (-5.0, 90.0)
    hip_range_deg: tuple = (-30.0, 50.0)
    # treadmill contact
    contact_stiffness: float = 2.0e4    # k_g [N/m]
    contact_damping: float = 500.0      # b_g [N s/m]
    belt_damping: float = 300.0         # b_t [N s/m]
    friction: float = 0.8               # μ
    belt_penetration: float = 0.002     # [m] deepest penetration of the REFERENCE gait's sole (sets belt height)
    ramp_cycles: float = 5.0            # belt speed ramp over the first gait cycles
    contact: bool = True                # False: "suspended" (no treadmill)
    # disturbance d
    noise_torque: float = 1.0           # [N m] std of the band-limited noise torque per joint
    noise_bandwidth: float = 5.0        # [Hz]
    # actuators
    drive_lag: float = 0.002            # [s] bidirectional drive current loop
    drive_torque_per_amp: float = 4.0   # B_e [N m/A] of a bidirectional drive (the allocator's nominal value)
    # sensors
    encoder_resolution_deg: float = 0.088
    velocity_cutoff: float = 30.0       # [Hz] D11 2nd-order Butterworth
    torque_noise: float = 0.3           # [N m] strain gauge / load-cell torque noise std
    load_cell_noise: float = 2.0        # [N] (cable topology)
    substeps: int = 2

    @staticmethod
    def from_dict(d: Mapping[str, Any] | None) -> "RigParams":
        d = dict(d or {})
        names = {f.name for f in fields(RigParams)}
        bad = set(d) - names
        if bad:
            raise ValueError(f"rig: unknown parameters {sorted(bad)}")
        base = RigParams()
        kw = {k: (tuple(float(x) for x in v) if isinstance(getattr(base, k), tuple) else type(getattr(base, k))(v))
              for k, v in d.items()}
        return RigParams(**kw)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


class _Biquad:
    """Direct-form II transposed 2nd-order section, scalar."""

    __slots__ = ("b0", "b1", "b2", "a1", "a2", "z1", "z2")

    def __init__(self, b: np.ndarray, a: np.ndarray) -> None:
        self.b0, self.b1, self.b2 = (float(x) for x in b)
        self.a1, self.a2 = float(a[1]), float(a[2])
        self.z1 = self.z2 = 0.0

    def reset(self, x: float) -> None:
        gain_dc = 1.0  # Butterworth low-pass: unit DC gain; start at steady state for input x
        y = gain_dc * x
        self.z1 = y - self.b0 * x
        self.z2 = self.b2 * x - self.a2 * y

    def __call__(self, x: float) -> float:
        y = self.b0 * x + self.z1
        self.z1 = self.b1 * x - self.a1 * y + self.z2
        self.z2 = self.b2 * x - self.a2 * y
        return y


@dataclass(frozen=True, slots=True)
class RigSensors:
    t: float
    q: np.ndarray          # [rad] encoder angles (4), quantised
    qd: np.ndarray         # [rad/s] filtered backward difference (4)
    tau_knee: np.ndarray   # [N m] measured motor knee torque [left, right] (strain gauge / load cells, D9)
    tension: np.ndarray    # [N] measured cable tensions (8), zeros for joint drives
    joint_torque: np.ndarray | None = None  # [N m] (4) measured motor joint torque r (T_+ − T_−) (cable only)


class FesRig:
    """Plant: ``sense()`` then ``step(motor, stim)`` at dt; ground truth in attributes."""

    def __init__(self, params: RigParams, muscles: MuscleParams, topology: str = "bidirectional",
                 cable: CableParams | None = None, reference=None, speed: float = 0.3576, dt: float = 1e-3,
                 seed: int = 0) -> None:
        if topology not in ("bidirectional", "cable"):
            raise ValueError(f"rig: topology must be 'bidirectional' or 'cable', got {topology!r}")
        self.p = params
        self.dt = float(dt)
        self.topology = topology
        self.speed = float(speed)
        self.muscles = KneeMuscles(muscles, dt)
        self.cables = CableDrives(cable or CableParams(), dt) if topology == "cable" else None
        self.reference = reference
        p = params
        m1 = p.thigh_mass + p.exo_thigh_mass
        m2 = p.shank_mass + p.exo_shank_mass
        self._a = p.thigh_inertia + m1 * p.thigh_com ** 2 + m2 * p.thigh_length ** 2
        self._b = p.shank_inertia + m2 * p.shank_com ** 2
        self._ml = m2 * p.thigh_length * p.shank_com
        self._g1 = (m1 * p.thigh_com + m2 * p.thigh_length) * G
        self._g2 = m2 * p.shank_com * G
        self._kn_lo, self._kn_hi = (math.radians(x) for x in p.knee_flexion_range_deg)
        self._hp_lo, self._hp_hi = (math.radians(x) for x in p.hip_range_deg)
        b, a = butter(2, p.velocity_cutoff, fs=1.0 / dt)
        self._filt = [_Biquad(b, a) for _ in range(4)]
        self._belt_y = self._belt_height()
        self.rng = np.random.default_rng(seed)
        self.reset()

    def _belt_height(self) -> float:
        """Belt height (below the hip) so that the reference sole penetrates ``belt_penetration`` at its deepest."""
        if self.reference is None:
            return -(self.p.thigh_length + self.p.shank_length) + self.p.belt_penetration
        lowest = 0.0
        for i in range(200):
            s = self.reference.sample(self.reference.period * i / 200)
            qh, qk = s.q[2], -s.q[3]
            y = -self.p.thigh_length * math.cos(qh) - self.p.shank_length * math.cos(qh - qk)
            lowest = min(lowest, y)
        return lowest + self.p.belt_penetration

    def reset(self, q0: np.ndarray | None = None) -> None:
        """Start at ``q0`` (project convention) at rest, or at the reference's initial state."""
        if q0 is None:
            q0 = self.reference.sample(0.0).q if self.reference is not None else np.array([0.0, -0.1, 0.0, -0.1])
        # internal state, paper convention per leg: [qh, qk(flexion +)], velocities
        self.x = [[float(q0[0]), -float(q0[1]), 0.0, 0.0], [float(q0[2]), -float(q0[3]), 0.0, 0.0]]
        self.t = 0.0
        self.muscles.reset()
        if self.cables is not None:
            self.cables.reset()
        self.drive_torque = np.zeros(4)
        self.muscle_torque = np.zeros(2)     # [left, right] + extension
        self.grf = np.zeros((2, 2))          # [leg][Fx, Fy] on the sole
        self.contact = [False, False]
        self._stance = [False, False]
        self.heel_strike = [False, False]
        self._noise = np.zeros(4)
        self._noise_k = math.exp(-2 * math.pi * self.p.noise_bandwidth * self.dt)
        self._noise_in = self.p.noise_torque * math.sqrt(1 - self._noise_k ** 2)
        qs = self.true_q()
        self._q_prev = self._quantise(qs)
        for f in self._filt:
            f.reset(0.0)

    # ---- ground truth -------------------------------------------------------------------------------------
    def true_q(self) -> np.ndarray:
        (h0, k0, _, _), (h1, k1, _, _) = self.x
        return np.array([h0, -k0, h1, -k1])

    def true_qd(self) -> np.ndarray:
        (_, _, vh0, vk0), (_, _, vh1, vk1) = self.x
        return np.array([vh0, -vk0, vh1, -vk1])

    def belt_speed(self) -> float:
        if self.reference is None or self.p.ramp_cycles <= 0:
            return self.speed
        return self.speed * min(1.0, self.t / (self.p.ramp_cycles * self.reference.period))

    def _quantise(self, q: np.ndarray) -> np.ndarray:
        res = math.radians(self.p.encoder_resolution_deg)
        return np.round(q / res) * res if res > 0 else q.copy()

    # ---- sensors ------------------------------------------------------------------------------------------
    def sense(self) -> RigSensors:
        q = self._quantise(self.true_q())
        raw_v = (q - self._q_prev) / self.dt
        self._q_prev = q
        qd = np.array([self._filt[i](raw_v[i]) for i in range(4)])
        if self.cables is None:
            tau_knee = np.array([self.drive_torque[1], self.drive_torque[3]])
            tau_knee = tau_knee + self.rng.normal(0.0, self.p.torque_noise, 2)
            tension = np.zeros(8)
        else:
            tension = self.cables.tension + self.rng.normal(0.0, self.p.load_cell_noise, 8)
            r = self.cables.params.moment_arm
            joint_torque = r * (tension[0::2] - tension[1::2])
            return RigSensors(self.t, q, qd, joint_torque[[1, 3]], tension, joint_torque)
        return RigSensors(self.t, q, qd, tau_knee, tension)

    # ---- dynamics -----------------------------------------------------------------------------------------
    def step(self, motor: np.ndarray, pulse_width: np.ndarray, current: np.ndarray, frequency: np.ndarray) -> None:
        """Advance dt. ``motor``: joint torque commands [N m] (bidirectional, via current = τ/B_e) or 8 currents."""
        p = self.p
        dt = self.dt
        q = self.true_q()
        qd = self.true_qd()
        self.muscle_torque = self.muscles.step(pulse_width, current, frequency, q[[1, 3]], qd[[1, 3]])
        motor = np.asarray(motor, float)
        if self.cables is None:
            k = min(1.0, dt / p.drive_lag) if p.drive_lag > 0 else 1.0
            cmd = np.where(np.isfinite(motor), motor, 0.0)
            self.drive_torque = self.drive_torque + k * (cmd - self.drive_torque)
        else:
            self.drive_torque = self.cables.step(motor)
        # band-limited noise torque (first-order filtered white noise)
        self._noise = self._noise_k * self._noise + self._noise_in * self.rng.standard_normal(4)
        tau = self.drive_torque + self._noise
        v_belt = self.belt_speed()
        h = dt / p.substeps
        for leg in range(2):
            jh, jk = 2 * leg, 2 * leg + 1
            # paper convention: knee torque flexion + = − project knee torque
            tau_h = tau[jh]
            tau_k = -(tau[jk] + self.muscle_torque[leg])
            x = self.x[leg]
            for _ in range(p.substeps):
                self._substep(leg, x, tau_h, tau_k, v_belt, h)
            # stance detection with hysteresis (F_on 20 N, F_off 10 N), heel strike = rising edge
            fy = self.grf[leg][1]
            was = self._stance[leg]
            self._stance[leg] = fy > 20.0 or (was and fy > 10.0)
            self.heel_strike[leg] = self._stance[leg] and not was
        self.t += dt

    def _substep(self, leg: int, x: list, tau_h: float, tau_k: float, v_belt: float, h: float) -> None:
        p = self.p
        qh, qk, vh, vk = x
        c = self._ml * math.cos(qk)
        s = self._ml * math.sin(qk)
        m11 = self._a + self._b + 2 * c
        m12 = -(self._b + c)
        m22 = self._b
        beta = qh - qk
        sb, cb = math.sin(beta), math.cos(beta)
        # (1) with §2.4 terms: C q̇, G, P (damping + stops)
        n1 = s * (vk * vk - 2 * vh * vk) + self._g1 * math.sin(qh) + self._g2 * sb + p.hip_damping * vh
        n2 = s * vh * vh - self._g2 * sb + p.knee_damping * vk
        if qk < self._kn_lo:
            n2 += p.stop_stiffness * (qk - self._kn_lo)
        elif qk > self._kn_hi:
            n2 += p.stop_stiffness * (qk - self._kn_hi)
        if qh < self._hp_lo:
            n1 += p.stop_stiffness * (qh - self._hp_lo)
        elif qh > self._hp_hi:
            n1 += p.stop_stiffness * (qh - self._hp_hi)
        # treadmill contact at the sole point (d_ρ of (1)): p_f = [L1 sin qh + L2 sin β, −L1 cos qh − L2 cos β]
        fx = fy = 0.0
        L1, L2 = p.thigh_length, p.shank_length
        # Jacobian of p_f w.r.t. (qh, qk)
        jx_h = L1 * math.cos(qh) + L2 * cb
        jx_k = -L2 * cb
        jy_h = L1 * math.sin(qh) + L2 * sb
        jy_k = -L2 * sb
        if p.contact:
            yf = -L1 * math.cos(qh) - L2 * cb
            depth = self._belt_y - yf
            if depth > 0.0:
                vxf = jx_h * vh + jx_k * vk
                vyf = jy_h * vh + jy_k * vk
                fy = max(0.0, p.contact_stiffness * depth - p.contact_damping * vyf)
                fx = -p.belt_damping * (vxf + v_belt)
                lim = p.friction * fy
                fx = min(lim, max(-lim, fx))
        self.grf[leg][0], self.grf[leg][1] = fx, fy
        self.contact[leg] = fy > 0.0
        g1 = tau_h - n1 + jx_h * fx + jy_h * fy
        g2 = tau_k - n2 + jx_k * fx + jy_k * fy
        det = m11 * m22 - m12 * m12
        ah = (m22 * g1 - m12 * g2) / det
        ak = (m11 * g2 - m12 * g1) / det
        # semi-implicit Euler
        vh += h * ah
        vk += h * ak
        x[0] = qh + h * vh
        x[1] = qk + h * vk
        x[2], x[3] = vh, vk

    @property
    def stance(self) -> list[bool]:
        return list(self._stance)
