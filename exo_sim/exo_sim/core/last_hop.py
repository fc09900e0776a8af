"""The simulator's last hop before the simulated drives and stimulator, behaving like the hardware (no rclpy).

DESIGN.md "Safety chain": whatever the controllers send, the plant only ever gets
- per joint the latest GOOD command (a command may name a subset of the joints); a message with NaN/inf, an
  unknown or duplicate joint name, or a name/torque length mismatch is rejected as a whole, with a reason, and the
  previous good values stay in force until their watchdog expires;
- zero torque on a joint whose last good command is older than ``command_timeout`` (the watchdog arms per joint
  at its first command, so a joint nobody commands simply stays at zero without a fault on the others);
- ``exo_common.limits.limit`` (torque, power, velocity) on what remains;
- stimulation off when the stimulation command is stale (``stim_timeout``), on ``stop = true``, or on e-stop;
  pulse width, current and frequency clamped to the stimulator's range;
- the e-stop latched (zero torque, stimulation off) until an explicit ``reset()`` with the e-stop input released.

Times are whatever clock the caller runs on (simulated seconds in simulated-time mode, wall seconds otherwise).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum

import numpy as np
from exo_common.joints import JOINT_INDEX, JOINT_NAMES, STIM_CHANNELS
from exo_common.limits import JointLimits, limit

from .plant import StimInput

_STIM_INDEX = {n: i for i, n in enumerate(STIM_CHANNELS)}


class Level(IntEnum):
    """Values match exo_msgs/SafetyState.level."""

    OK = 0
    LIMITING = 1
    SAFE_STATE = 2
    ESTOP = 3


#: the last hop's limit defaults (config/params/sim.yaml: power_limit, velocity_limit, velocity_damping)
POWER_LIMIT = 100.0          # [W] per joint, WECC (26)
VELOCITY_LIMIT = 3.0         # [rad/s] per joint, WECC (27)
VELOCITY_DAMPING = 5.0       # [Nm s/rad] beyond the velocity limit


def plant_limits(torque_limit: float, power_limit=POWER_LIMIT, velocity_limit=VELOCITY_LIMIT,
                 velocity_damping: float = VELOCITY_DAMPING) -> JointLimits:
    """The limits the simulated drives apply to every command (the sim node's last hop; a batch trial applies the
    same, so that batch and node graph drive the same plant)."""
    return JointLimits(np.full(4, float(torque_limit)), np.broadcast_to(np.asarray(power_limit, float), (4,)).copy(),
                       np.broadcast_to(np.asarray(velocity_limit, float), (4,)).copy(), float(velocity_damping))


@dataclass(frozen=True, slots=True)
class LastHopConfig:
    limits: JointLimits                 # torque / power / velocity per joint (exo_common.limits)
    command_timeout: float = 0.05       # [s] a joint's command older than this -> zero torque on it
    stim_timeout: float = 0.1           # [s] stimulation command older than this -> stimulation off
    max_pulse_width: float = 500.0      # [us] stimulator range (RehaStim/ScienceMode: 0 or 20..500)
    max_current: float = 130.0          # [mA]
    max_frequency: float = 100.0        # [Hz]

    def __post_init__(self) -> None:
        for name in ("command_timeout", "stim_timeout", "max_pulse_width", "max_current", "max_frequency"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0.0):
                raise ValueError(f"last hop: {name} must be a positive number, got {v}")


@dataclass(frozen=True, slots=True)
class TorqueDecision:
    """What the simulated drives get this tick."""

    torque: np.ndarray          # [4] Nm, joint order
    level: Level
    reasons: tuple[str, ...]
    estop_latched: bool
    stale: tuple[str, ...]      # joints held at zero by the watchdog


class LastHop:
    """Latest good command per joint + stimulation, watchdogs, limits and the latched e-stop."""

    def __init__(self, config: LastHopConfig) -> None:
        self.config = config
        self._cmd = np.zeros(4)
        self._stamp = np.full(4, -math.inf)       # time the joint's last good command arrived
        self._armed = np.zeros(4, dtype=bool)
        self._stim = StimInput.off()
        self._stim_stamp = -math.inf
        self._stim_stop = False
        self._estop_input = False
        self._estop_latched = False
        self._input_errors: tuple[str, ...] = ()   # problems of the last torque message (empty when it was good)
        self._stim_errors: tuple[str, ...] = ()
        self.rejected_commands = 0
        self.rejected_stims = 0

    # --- inputs -----------------------------------------------------------------------------------------------
    def command(self, names, torques, now: float) -> list[str]:
        """Take a (possibly partial) joint torque command; returns why it was rejected (empty = accepted)."""
        problems: list[str] = []
        try:
            names = [str(n) for n in names]
            values = [float(t) for t in torques]
        except (TypeError, ValueError) as exc:
            problems.append(f"joint_torque_cmd rejected: {exc}")
            names, values = [], []
        if not problems:
            if len(names) != len(values):
                problems.append(f"joint_torque_cmd rejected: {len(names)} names but {len(values)} torques")
            elif not names:
                problems.append("joint_torque_cmd rejected: no joints named")
            elif len(set(names)) != len(names):
                problems.append(f"joint_torque_cmd rejected: duplicate joint names {names}")
            else:
                for n, v in zip(names, values):
                    if n not in JOINT_INDEX:
                        problems.append(f"joint_torque_cmd rejected: unknown joint '{n}' "
                                        f"(known: {', '.join(JOINT_NAMES)})")
                    elif not math.isfinite(v):
                        problems.append(f"joint_torque_cmd rejected: non-finite torque {v} for {n}")
        self._input_errors = tuple(problems)
        if problems:
            self.rejected_commands += 1
            return problems
        for n, v in zip(names, values):
            i = JOINT_INDEX[n]
            self._cmd[i] = v
            self._stamp[i] = now
            self._armed[i] = True
        return problems

    def stim(self, names, pulse_width, current, frequency, stop: bool, now: float) -> list[str]:
        """Take a stimulation command (channels by name, any subset; unnamed channels are off)."""
        problems: list[str] = []
        if stop:
            self._stim = StimInput.off()
            self._stim_stop = True
            self._stim_stamp = now
            self._stim_errors = ()
            return problems
        names = [str(n) for n in names]
        pw, cur, fr = np.zeros(4), np.zeros(4), np.zeros(4)
        if not (len(names) == len(pulse_width) == len(current) == len(frequency)):
            problems.append("stim_cmd rejected: channel field lengths differ")
        elif len(set(names)) != len(names):
            problems.append(f"stim_cmd rejected: duplicate channel names {names}")
        else:
            for n, p, c, f in zip(names, pulse_width, current, frequency):
                i = _STIM_INDEX.get(n)
                if i is None:
                    problems.append(f"stim_cmd rejected: unknown channel '{n}' (known: {', '.join(STIM_CHANNELS)})")
                    continue
                p, c, f = float(p), float(c), float(f)
                if not (math.isfinite(p) and math.isfinite(c) and math.isfinite(f)):
                    problems.append(f"stim_cmd rejected: non-finite value on {n}")
                elif p < 0.0 or c < 0.0 or f < 0.0:
                    problems.append(f"stim_cmd rejected: negative value on {n}")
                else:
                    pw[i], cur[i], fr[i] = p, c, f
        self._stim_errors = tuple(problems)
        if problems:
            self.rejected_stims += 1
            return problems
        cfg = self.config
        over = []
        if pw.max() > cfg.max_pulse_width:
            over.append(f"pulse width clamped to {cfg.max_pulse_width:g} us")
        if cur.max() > cfg.max_current:
            over.append(f"current clamped to {cfg.max_current:g} mA")
        if fr.max() > cfg.max_frequency:
            over.append(f"frequency clamped to {cfg.max_frequency:g} Hz")
        self._stim_errors = tuple(over)
        self._stim = StimInput(np.minimum(pw, cfg.max_pulse_width), np.minimum(cur, cfg.max_current),
                               np.minimum(fr, cfg.max_frequency))
        self._stim_stop = False
        self._stim_stamp = now
        return problems

    def estop(self, active: bool) -> None:
        """E-stop input; true latches the safe state until ``reset()`` (with the input released)."""
        self._estop_input = bool(active)
        if active:
            self._estop_latched = True

    def reset(self) -> tuple[bool, str]:
        """Clear the e-stop latch (refused while the e-stop input is still true). Old commands do not come back."""
        if self._estop_input:
            return False, "e-stop input still active: release it (estop false) before the reset"
        was = self._estop_latched
        self._estop_latched = False
        self._cmd[:] = 0.0
        self._stamp[:] = -math.inf
        self._armed[:] = False
        self._stim = StimInput.off()
        self._stim_stamp = -math.inf
        return True, "cleared: e-stop" if was else "nothing to clear"

    # --- state ------------------------------------------------------------------------------------------------
    @property
    def estop_latched(self) -> bool:
        return self._estop_latched

    @property
    def input_errors(self) -> tuple[str, ...]:
        return self._input_errors + self._stim_errors

    # --- decisions --------------------------------------------------------------------------------------------
    def decide(self, velocity: np.ndarray, now: float) -> TorqueDecision:
        """Torque for this tick from the latest good commands, the watchdog and the limits."""
        if self._estop_latched:
            return TorqueDecision(np.zeros(4), Level.ESTOP, ("e-stop latched",), True, ())
        age = now - self._stamp
        stale = self._armed & (age > self.config.command_timeout)
        cmd = np.where(stale, 0.0, self._cmd)
        reasons = list(self._input_errors)
        stale_names = tuple(JOINT_NAMES[i] for i in np.flatnonzero(stale))
        for i in np.flatnonzero(stale):
            reasons.append(f"stale command {JOINT_NAMES[i]} {age[i]:.3f} s -> zero torque")
        tau, why = limit(cmd, velocity, self.config.limits, JOINT_NAMES)
        reasons += why
        if stale.any():
            level = Level.SAFE_STATE
        elif why or self._input_errors:
            level = Level.LIMITING
        else:
            level = Level.OK
        return TorqueDecision(tau, level, tuple(reasons), False, stale_names)

    def stim_decide(self, now: float) -> tuple[StimInput, str]:
        """Stimulation for this tick and why it is off ('' when it is applied as commanded)."""
        if self._estop_latched:
            return StimInput.off(), "e-stop latched"
        if self._stim_stop:
            return StimInput.off(), "stop requested"
        if not math.isfinite(self._stim_stamp):
            return StimInput.off(), ""
        if now - self._stim_stamp > self.config.stim_timeout:
            return StimInput.off(), f"stale stim_cmd {now - self._stim_stamp:.3f} s -> stimulation off"
        return self._stim, ""
