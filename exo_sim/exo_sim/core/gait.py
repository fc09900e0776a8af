"""Reference gait of the human model, built from the exoskeleton's own kinematics (pure numpy).

Walking in the treadmill belt frame (Galilean, WECC spec §9.2): the hip (the backpack frame origin) moves forward
at the gait speed; each ankle stays pinned where it landed for the whole stance, so the reference is exactly
consistent with pinned-ankle stance, and the joint angles come from the planar two-link inverse kinematics of
each leg. Left heel strike is phase 0; the right leg runs half a cycle later.

- stance foot: fixed; it lands ``d = v T β / 2`` ahead of the hip and leaves ``d`` behind it (β = stance share);
- swing ankle: smoothstep in x from toe-off to the next foothold (reached at ``swing_x_end`` of the swing), and a
  lift ``swing_clearance · s^a (1 − s)^b`` (normalised) in y, by default a = b = 2: zero velocity at lift-off
  (the landing leg is nearly straight, so large vertical ankle speeds there mean large knee speeds), plus a
  heel-strike term so that the ankle meets the belt descending at ``swing_landing_velocity`` (a foot that hovers
  just above the belt with zero vertical speed touches down early at any millimetre of error and bounces);
- a compliant ground (stiffness k) holds the stance ankles α W / k below the belt surface: the reference puts them
  there (and the hip W / k lower), so the plant and the reference agree;
  DESIGN.md: a minimum-jerk swing exceeds the 3 rad/s limit, smoothstep does not;
- hip height: ``hip_height_double_stance`` in double stance (<= ~0.72 m with 0.79 m legs, or the stance knee
  straightens at heel strike), rising by a sin² bump to ``hip_height_single_stance`` at mid single stance;
- backpack upright (pitch 0).

The reference is tabulated once per cycle at 1 ms or finer and interpolated linearly; velocities are central
differences of the table (periodic).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


def leg_ik(dx: np.ndarray, dy: np.ndarray, l1: float, l2: float, pitch: np.ndarray | float = 0.0
           ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Hip and knee angles that put the ankle at (dx, dy) from the hip; knee flexion negative.

    Returns (hip, knee, reach) where reach = |d| / (l1 + l2). Raises ValueError when out of reach.
    """
    r2 = dx * dx + dy * dy
    cos_k = (r2 - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
    if np.any(cos_k > 1.0 + 1e-12) or np.any(cos_k < -1.0):
        raise ValueError("reference gait: ankle out of reach of the leg (lower the hip height or the speed)")
    knee = -np.arccos(np.clip(cos_k, -1.0, 1.0))
    psi = np.arctan2(dx, -dy)                     # ankle direction from the downward vertical, + forward
    thigh = psi - np.arctan2(l2 * np.sin(knee), l1 + l2 * np.cos(knee))
    return thigh - pitch, knee, np.sqrt(r2) / (l1 + l2)


def _smoothstep(s: np.ndarray) -> np.ndarray:
    return s * s * (3.0 - 2.0 * s)


def _lift(s: np.ndarray, a: float, b: float) -> np.ndarray:
    """Ankle lift profile s^a (1 - s)^b normalised to a peak of 1 (at s = a / (a + b)).

    a, b > 1 lift off and touch down with zero vertical velocity; b = 1 lands with a finite downward velocity."""
    peak = (a / (a + b)) ** a * (b / (a + b)) ** b
    return np.clip(s, 0.0, 1.0) ** a * np.clip(1.0 - s, 0.0, 1.0) ** b / peak


def _planned_load_share(phi: np.ndarray, beta: float) -> np.ndarray:
    """α(φ): left heel strike at φ = 0 moves the load right -> left over the double stance [0, β - 0.5], the
    right heel strike at 0.5 moves it back over [0.5, β]; 1 in left, 0 in right single stance."""
    width = beta - 0.5
    s1 = np.clip(phi / width, 0.0, 1.0)
    s2 = np.clip((phi - 0.5) / width, 0.0, 1.0)
    return np.where(phi < 0.5, _smoothstep(s1), 1.0 - _smoothstep(s2))


@dataclass(frozen=True, slots=True)
class GaitReference:
    """One sample of the reference: flight-model coordinates and velocities, phase and planned contacts."""

    q: np.ndarray       # [7] x0, y0, theta0, LH, LK, RH, RK (belt frame, ankles on y = 0)
    v: np.ndarray       # [7]
    phase: float        # [0, 1), left heel strike = 0
    left_stance: bool
    right_stance: bool


class ReferenceGait:
    """Periodic walking reference (``gait = walk``) or a static double-stance pose (``gait = stand``)."""

    def __init__(self, cfg, resolution: float = 1e-3, body_weight: float = 0.0) -> None:
        """``body_weight`` [N]: weight the stance feet carry; with a compliant ground (``contact_stiffness`` k > 0)
        the reference puts each stance ankle at its static sink −α W / k below the belt surface and the hip W / k
        lower, where the plant's contact really holds them (else the body runs ~4 mm below the reference and the
        swinging foot touches down early, still moving forward)."""
        self.cfg = cfg
        k = float(getattr(cfg, "contact_stiffness", 0.0))
        self.sink = float(body_weight) / k if k > 0.0 and body_weight > 0.0 else 0.0
        self.l1 = tuple(float(x) for x in cfg.thigh_length)
        self.l2 = tuple(float(x) for x in cfg.shank_length)
        self.walking = cfg.gait == "walk"
        self.period = float(cfg.gait_cycle)
        self.speed = float(cfg.gait_speed) if self.walking else 0.0
        n = max(200, int(round(self.period / resolution)))
        self.n = n
        self.phase_grid = np.arange(n) / n
        if self.walking:
            self._table, self._stance = self._walk_table(self.phase_grid)
        else:
            self._table, self._stance = self._stand_table(n)
        # periodic central differences (x0 handled separately: it grows linearly)
        dphi_dt = 1.0 / self.period
        h = 1.0 / n
        self._dtable = (np.roll(self._table, -1, axis=0) - np.roll(self._table, 1, axis=0)) / (2 * h) * dphi_dt
        self._ddtable = (np.roll(self._dtable, -1, axis=0) - np.roll(self._dtable, 1, axis=0)) / (2 * h) * dphi_dt
        # heel strike: the landing ankle's descent stops at the belt (an impact the ground absorbs, not the legs):
        # the differences across it are not an acceleration of the trajectory, so take one-sided ones there
        for leg in (0, 1):
            cols = [2 + 2 * leg, 3 + 2 * leg]        # hip, knee columns of the table (y0, theta0, LH, LK, RH, RK)
            st = self._stance[:, leg]
            for i in np.flatnonzero(st & ~np.roll(st, 1)):
                for j, src in ((i - 2, i - 3), (i - 1, i - 3), (i, i + 2), (i + 1, i + 2)):
                    self._ddtable[j % n, cols] = self._ddtable[src % n, cols]
        self.max_joint_speed = float(np.abs(self._dtable[:, 2:]).max())
        self.min_knee_flexion = float((-self._table[:, [3, 5]]).min())

    # ------------------------------------------------------------------------------------------------------
    def _walk_table(self, phi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        c = self.cfg
        T, v, beta = self.period, self.speed, float(c.stance_fraction)
        stride = v * T
        d = stride * beta / 2.0                     # foothold ahead of the hip at heel strike
        ds = beta - 0.5                             # duration (phase) of each double stance
        x_hip = v * T * phi
        # hip height: low in double stance, sin^2 bump over single stance
        y_hip = np.full_like(phi, c.hip_height_double_stance)
        for start in (ds, 0.5 + ds):                # single stance after each double stance
            s = (phi - start) / (0.5 - ds)
            inside = (s >= 0.0) & (s <= 1.0)
            y_hip[inside] += (c.hip_height_single_stance - c.hip_height_double_stance) * np.sin(np.pi * s[inside]) ** 2
        y_hip = y_hip - self.sink                   # the compliant ground holds the body W / k lower
        table = np.zeros((phi.size, 6))            # y0, theta0, LH, LK, RH, RK (x0 = v t)
        table[:, 0] = y_hip
        stance = np.zeros((phi.size, 2), dtype=bool)
        alpha = _planned_load_share(phi, beta)
        for leg, offset in ((0, 0.0), (1, 0.5)):
            p = (phi - offset) % 1.0               # this leg's phase, own heel strike = 0
            cycle_start = phi - p                  # global phase of this leg's last heel strike (may be < 0)
            x_land = v * T * cycle_start + d       # foothold of the current stance
            in_stance = p < beta
            s = np.clip((p - beta) / (1.0 - beta), 0.0, 1.0)
            sx = np.clip(s / c.swing_x_end, 0.0, 1.0)
            x_ank = np.where(in_stance, x_land, x_land + stride * _smoothstep(sx))
            share = alpha if leg == 0 else 1.0 - alpha
            # lift, plus a heel-strike descent: q(s) = s^3 (s - 1) has q(0) = q(1) = 0, q'(1) = 1, so the ankle meets
            # the belt at swing_landing_velocity, still descending (accelerating down), not hovering above it
            t_swing = (1.0 - beta) * T
            y_swing = (c.swing_clearance * _lift(s, *c.swing_shape)
                       - c.swing_landing_velocity * t_swing * s**3 * (s - 1.0))
            # the person presses the landing foot into the belt: the swing ends landing_depth below the surface,
            # released over the double stance (an unloaded foot resting on a compliant belt rebounds off it)
            depth = c.swing_landing_depth
            y_swing = y_swing - depth * _smoothstep(s)
            y_stance = -self.sink * share - depth * (1.0 - _smoothstep(np.clip(p / (beta - 0.5), 0.0, 1.0)))
            y_ank = np.where(in_stance, y_stance, y_swing)
            hip, knee, _ = leg_ik(x_ank - x_hip, y_ank - y_hip, self.l1[leg], self.l2[leg])
            table[:, 2 + 2 * leg] = hip
            table[:, 3 + 2 * leg] = knee
            stance[:, leg] = in_stance
        return table, stance

    def _stand_table(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        c = self.cfg
        table = np.zeros((n, 6))
        table[:, 0] = c.stand_hip_height
        for leg in (0, 1):
            hip, knee, _ = leg_ik(np.array([c.stand_foot_offset[leg]]), np.array([-c.stand_hip_height]),
                                  self.l1[leg], self.l2[leg])
            table[:, 2 + 2 * leg] = hip[0]
            table[:, 3 + 2 * leg] = knee[0]
        return table, np.ones((n, 2), dtype=bool)

    # ------------------------------------------------------------------------------------------------------
    def phase(self, t: float) -> float:
        return (t / self.period) % 1.0

    def sample_into(self, t: float, q: np.ndarray, v: np.ndarray) -> float:
        """Write q_ref(t), v_ref(t) (7 each) into the given arrays (no allocation); return the phase."""
        u = (t / self.period) % 1.0 * self.n
        i = int(u)
        w = u - i
        i %= self.n
        j = (i + 1) % self.n
        tab, dtab = self._table, self._dtable
        q[1:] = tab[i] + w * (tab[j] - tab[i])
        v[1:] = dtab[i] + w * (dtab[j] - dtab[i])
        q[0] = self.speed * t
        v[0] = self.speed
        return u / self.n

    def stack(self, extra: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """For ``sample_stacked``: the [n, 14 + k] table [q (7), v (7), ``extra`` ([n, k] on the same phase grid)]
        with zero x0 and ẋ0 columns (x0 = v t is not periodic: ``sample_stacked`` writes it), and its periodic
        forward differences (row i+1 − row i)."""
        zero = np.zeros((self.n, 1))
        table = np.hstack((zero, self._table, zero, self._dtable, np.asarray(extra, float).reshape(self.n, -1)))
        return table, np.roll(table, -1, axis=0) - table

    def sample_stacked(self, t: float, stacked: tuple[np.ndarray, np.ndarray], out: np.ndarray) -> None:
        """``sample_into`` and the ``extra`` columns of a ``stack`` table at t with one interpolation, written to
        ``out`` [14 + k] = [q_ref (7), v_ref (7), extra] (the same arithmetic as ``sample_into``, so the same
        values)."""
        table, step = stacked
        u = (t / self.period) % 1.0 * self.n
        i = int(u)
        w = u - i
        i %= self.n
        np.add(table[i], np.multiply(w, step[i]), out)     # row i + w (row i+1 − row i)
        out[0] = self.speed * t
        out[7] = self.speed

    def sample(self, t: float) -> GaitReference:
        q = np.zeros(7)
        v = np.zeros(7)
        ph = self.sample_into(t, q, v)
        i = int(ph * self.n) % self.n
        return GaitReference(q, v, ph, bool(self._stance[i, 0]), bool(self._stance[i, 1]))

    def swing_table(self) -> np.ndarray:
        """[n, 2] bool: the planned swing of the left and right leg on the phase grid."""
        return ~self._stance

    def load_share(self) -> np.ndarray:
        """[n] planned share α of the ground force on the left foot (8) on the phase grid: 1 in left single
        stance, 0 in right single stance, a smoothstep from the trailing to the leading foot over each double
        stance (standing: 0.5)."""
        if not self.walking:
            return np.full(self.n, 0.5)
        return _planned_load_share(self.phase_grid, float(self.cfg.stance_fraction))

    def flight_trajectory(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q, v, a) [n, 7] of one cycle on the phase grid, flight coordinates (x0 from the cycle start)."""
        n = self.n
        q = np.zeros((n, 7))
        v = np.zeros((n, 7))
        a = np.zeros((n, 7))
        q[:, 0] = self.speed * self.period * self.phase_grid
        q[:, 1:] = self._table
        v[:, 0] = self.speed
        v[:, 1:] = self._dtable
        a[:, 1:] = self._ddtable
        return q, v, a

    def table(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(phase grid, [y0, theta0, LH, LK, RH, RK] table, its time derivative) over one cycle."""
        return self.phase_grid, self._table.copy(), self._dtable.copy()

    def foothold_spacing(self) -> float:
        return self.speed * self.period / 2.0 if self.walking else math.nan
