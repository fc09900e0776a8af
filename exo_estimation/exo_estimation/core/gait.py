"""Gait-state machine (WECC spec §2, Fig. 2): FLIGHT / LEFT STANCE / RIGHT STANCE / DOUBLE STANCE from the
vertical foot forces, the load share alpha (8) and the left GRF direction gamma (18).

Rules (spec §2, §10 items 7-9, all parameters in GaitParams):
- contact_j := F_j / (F_l + F_r) > r_lim ('ratio', default) or F_j > f_lim ('absolute'); negative vertical
  readings count as 0 N (a foot cannot pull on the ground);
- FLIGHT whenever F_l + F_r < flight_floor (the ratio is undefined there), else DS / LS / RS from the contacts;
- the state may change at most once every min_dwell s (150 ms): a minimum dwell after each change, not a
  persistence filter (§10 item 8); the first sample after reset() sets the state at once;
- alpha = 1 in LS, 0 in RS, (8) clipped to [0, 1] in DS (optionally rescaled, §10 item 9), 0.5 in FLIGHT (unused);
- gamma = F_l,x / F_l,y (18) in DS, clipped to +-gamma_max, 0 otherwise.
No rclpy here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

# exo_msgs/msg/GaitState.msg constants (kept equal; the node checks them against the message at start-up)
FLIGHT = 0
LEFT_STANCE = 1
RIGHT_STANCE = 2
DOUBLE_STANCE = 3
STATE_NAMES = {FLIGHT: "flight", LEFT_STANCE: "left_stance", RIGHT_STANCE: "right_stance",
               DOUBLE_STANCE: "double_stance"}


class GaitInputError(ValueError):
    """A foot-force sample the machine cannot use (non-finite, wrong shape); the state is left unchanged."""


@dataclass(frozen=True, slots=True)
class GaitParams:
    """Gait-state machine settings (defaults: spec §2 'Suggested thresholds' and §10 items 7-9)."""

    threshold_mode: str = "ratio"  # 'ratio' (F_j / total > r_lim) or 'absolute' (F_j > f_lim)
    r_lim: float = 0.10            # ratio threshold of the total vertical force
    f_lim: float = 20.0            # [N] absolute threshold per foot (threshold_mode 'absolute')
    flight_floor: float = 40.0     # [N] FLIGHT if F_l + F_r is below (0.2 m_exo g = 40.6 N for the exo alone)
    min_dwell: float = 0.150       # [s] minimum time between two state changes (paper: 150 ms)
    alpha_rescale: bool = False    # §10 item 9: alpha_eff = clip((alpha - r_lim) / (1 - 2 r_lim), 0, 1) in DS
    gamma_max: float = 1.0         # |gamma| clip (a GRF steeper than the friction cone mu ~ 1 is not plausible)

    def __post_init__(self):
        if self.threshold_mode not in ("ratio", "absolute"):
            raise ValueError(f"threshold_mode = {self.threshold_mode!r}: must be 'ratio' or 'absolute'")
        checks = [("r_lim", self.r_lim, 0.0, 0.5, False), ("f_lim", self.f_lim, 0.0, math.inf, False),
                  ("flight_floor", self.flight_floor, 0.0, math.inf, True),
                  ("min_dwell", self.min_dwell, 0.0, 10.0, True), ("gamma_max", self.gamma_max, 0.0, math.inf, True)]
        for name, value, lo, hi, lo_ok in checks:
            ok = math.isfinite(value) and (value >= lo if lo_ok else value > lo) and value < hi
            if not ok:
                raise ValueError(f"{name} = {value}: outside {'[' if lo_ok else '('}{lo}, {hi})")


@dataclass(frozen=True, slots=True)
class GaitEstimate:
    """Output of one update (fields as in exo_msgs/msg/GaitState.msg)."""

    t: float
    state: int             # FLIGHT / LEFT_STANCE / RIGHT_STANCE / DOUBLE_STANCE
    left_stance: bool      # per-leg phase: stance when the foot is in contact (spec §2)
    right_stance: bool
    alpha: float           # (8), in [0, 1]
    gamma: float           # (18) in DS, else 0
    left_force: float      # [N] vertical force used for the decision
    right_force: float
    time_in_state: float   # [s]
    changed: bool          # the state changed at this sample

    @property
    def state_name(self) -> str:
        return STATE_NAMES[self.state]


def gamma_from_grf(grf_left, gamma_max: float = 1.0) -> float:
    """(18) gamma = F_l,x / F_l,y of the left foot, clipped to +-gamma_max; 0 without vertical load."""
    fx, fy = float(grf_left[0]), float(grf_left[1])
    if not (math.isfinite(fx) and math.isfinite(fy)) or fy <= 1e-6:
        return 0.0
    return min(max(fx / fy, -gamma_max), gamma_max)


def alpha_from_forces(f_left: float, f_right: float) -> float:
    """(8) alpha = F_l,y / (F_l,y + F_r,y), clipped to [0, 1]; 0.5 when there is no load."""
    total = f_left + f_right
    if total <= 1e-9:
        return 0.5
    return min(max(f_left / total, 0.0), 1.0)


def _leg_flags(state: int) -> tuple[bool, bool]:
    return state in (LEFT_STANCE, DOUBLE_STANCE), state in (RIGHT_STANCE, DOUBLE_STANCE)


class GaitStateMachine:
    """Fig. 2 with a minimum dwell. ``update(t, grf_left, grf_right)`` once per foot-force sample."""

    def __init__(self, params: GaitParams | None = None):
        self.params = params or GaitParams()
        self.reset()

    def reset(self) -> None:
        self._state: int | None = None
        self._t_change = -math.inf
        self._t_last = -math.inf

    @property
    def state(self) -> int | None:
        return self._state

    def classify(self, f_left: float, f_right: float) -> int:
        """The instantaneous state from the vertical forces (no dwell)."""
        p = self.params
        total = f_left + f_right
        if total < p.flight_floor:
            return FLIGHT
        if p.threshold_mode == "ratio":
            left, right = f_left / total > p.r_lim, f_right / total > p.r_lim
        else:
            left, right = f_left > p.f_lim, f_right > p.f_lim
        if left and right:
            return DOUBLE_STANCE
        if left:
            return LEFT_STANCE
        if right:
            return RIGHT_STANCE
        return FLIGHT

    def update(self, t: float, grf_left, grf_right) -> GaitEstimate:
        """One foot-force sample: forces [x forward, y up] in N on each foot at time t [s].

        Raises GaitInputError (state untouched) on non-finite or malformed input. A time that goes backwards
        (a restarted simulation or bag) resets the machine first.
        """
        try:
            if type(grf_left) is np.ndarray and type(grf_right) is np.ndarray:
                (flx, fly), (frx, fry) = grf_left.tolist(), grf_right.tolist()   # plain floats, one call each
            else:
                (flx, fly), (frx, fry) = grf_left, grf_right
            flx, fly, frx, fry, t = float(flx), float(fly), float(frx), float(fry), float(t)
        except (TypeError, ValueError) as exc:
            raise GaitInputError(f"foot forces must be [x, y] pairs of numbers ({exc})") from exc
        if not math.isfinite(flx + fly + frx + fry + t):
            raise GaitInputError(f"non-finite foot force or time (left [{flx}, {fly}], right [{frx}, {fry}], t {t})")
        if t < self._t_last:
            self.reset()
        self._t_last = t
        p = self.params
        f_left, f_right = max(fly, 0.0), max(fry, 0.0)
        raw = self.classify(f_left, f_right)
        changed = False
        if self._state is None:
            self._state, self._t_change, changed = raw, t, True
        elif raw != self._state and t - self._t_change >= p.min_dwell - 1e-9:
            self._state, self._t_change, changed = raw, t, True
        state = self._state
        left_stance, right_stance = _leg_flags(state)
        if state == LEFT_STANCE:
            alpha = 1.0
        elif state == RIGHT_STANCE:
            alpha = 0.0
        elif state == DOUBLE_STANCE:
            alpha = alpha_from_forces(f_left, f_right)  # (8)
            if p.alpha_rescale:  # §10 item 9 (flag): remove the jump of about r_lim at the DS <-> SS boundary
                alpha = min(max((alpha - p.r_lim) / (1.0 - 2.0 * p.r_lim), 0.0), 1.0)
        else:
            alpha = 0.5
        gamma = gamma_from_grf((flx, fly), p.gamma_max) if state == DOUBLE_STANCE else 0.0  # (18)
        return GaitEstimate(t, state, left_stance, right_stance, alpha, gamma, fly, fry, t - self._t_change, changed)
