"""Safety at the last hop before the drives (DESIGN.md "Safety chain"). No rclpy.

Explicit and boring: every command goes through ``exo_common.limits.limit`` (torque, power, velocity); a per-joint
command watchdog (stale -> zero torque, still stale after ``quick_stop_delay`` -> quick stop, latched); faults
(drive fault, EMCY, heartbeat or PDO loss, bus errors) and the e-stop latch the safe state until an explicit
``reset()``. Nothing here resets itself.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum

import numpy as np
from exo_common.joints import JOINT_INDEX, JOINT_NAMES
from exo_common.limits import JointLimits, limit


class Level(IntEnum):
    """Values match exo_msgs/SafetyState.level."""

    OK = 0
    LIMITING = 1
    SAFE_STATE = 2
    ESTOP = 3


@dataclass(frozen=True, slots=True)
class SafetyConfig:
    limits: JointLimits
    command_timeout: float = 0.05      # [s] a joint's command older than this is stale -> zero torque on it
    quick_stop_delay: float = 0.2      # [s] stale this much longer -> quick stop of all drives (latched)

    def __post_init__(self) -> None:
        if not (self.command_timeout > 0 and math.isfinite(self.command_timeout)):
            raise ValueError(f"command_timeout must be positive, got {self.command_timeout}")
        if not (self.quick_stop_delay >= 0 and math.isfinite(self.quick_stop_delay)):
            raise ValueError(f"quick_stop_delay must be >= 0, got {self.quick_stop_delay}")


@dataclass(frozen=True, slots=True)
class Decision:
    """What the drives get this cycle."""

    torque: np.ndarray          # [Nm] link side, joint order; zeros unless ``enable``
    enable: bool                # False: quick stop (safe state); True: enable sequence / operation
    level: Level
    reasons: tuple[str, ...]
    estop_latched: bool


class LastHopSafety:
    """Latest command per joint, watchdog, latched faults and e-stop; ``decide()`` gives the drives' command."""

    def __init__(self, config: SafetyConfig, names: tuple[str, ...] = JOINT_NAMES) -> None:
        self.config = config
        self.names = names
        n = len(names)
        self._cmd = np.zeros(n)
        self._stamp = np.full(n, -math.inf)          # time of the last accepted command, -inf = never
        self._commanded = np.zeros(n, dtype=bool)     # the watchdog arms per joint at its first command
        self._latched: list[str] = []                 # fault reasons, in order of arrival
        self._estop_latched = False
        self._estop_input = False
        self._input_errors: tuple[str, ...] = ()

    # --- inputs -------------------------------------------------------------------------------------------
    def command(self, names, torques, now: float) -> list[str]:
        """Take a (possibly partial) command; returns what was wrong with it (empty when fully accepted).

        Wrong lengths or duplicate names reject the whole message (the watchdog then acts); an unknown name
        rejects that entry; a non-finite value is kept (``limit`` then gives 0 Nm on that joint, with a reason).
        """
        problems: list[str] = []
        try:
            names = [str(n) for n in names]
            values = [float(t) for t in torques]
        except (TypeError, ValueError) as exc:
            self._input_errors = (f"joint_torque_cmd rejected: {exc}",)
            return list(self._input_errors)
        if len(names) != len(values):
            problems.append(f"joint_torque_cmd rejected: {len(names)} names but {len(values)} torques")
        elif len(set(names)) != len(names):
            problems.append(f"joint_torque_cmd rejected: duplicate joint names {names}")
        else:
            for name, tau in zip(names, values):
                i = JOINT_INDEX.get(name) if self.names == JOINT_NAMES else (
                    self.names.index(name) if name in self.names else None)
                if i is None:
                    problems.append(f"unknown joint '{name}' in joint_torque_cmd")
                    continue
                if not math.isfinite(tau):
                    problems.append(f"non-finite torque for {name} in joint_torque_cmd")
                self._cmd[i] = tau
                self._stamp[i] = now
                self._commanded[i] = True
        self._input_errors = tuple(problems)
        return problems

    def estop(self, active: bool) -> None:
        """E-stop input; true latches the safe state until ``reset()`` (with the input released)."""
        self._estop_input = bool(active)
        if active:
            self._estop_latched = True

    def latch(self, reason: str) -> bool:
        """A fault: safe state until ``reset()``. Returns True when the reason is new."""
        if reason in self._latched:
            return False
        self._latched.append(reason)
        return True

    def reset(self) -> tuple[bool, str]:
        """Explicit reset of latched faults and the e-stop (refused while the e-stop input is still active)."""
        if self._estop_input:
            return False, "e-stop input still active: release it before the reset"
        cleared = list(self._latched) + (["e-stop"] if self._estop_latched else [])
        self._latched.clear()
        self._estop_latched = False
        # commands from before the fault must not come back: the controllers must command again
        self._cmd[:] = 0.0
        self._commanded[:] = False
        self._stamp[:] = -math.inf
        return True, ("cleared: " + "; ".join(cleared)) if cleared else "nothing to clear"

    # --- state --------------------------------------------------------------------------------------------
    @property
    def latched(self) -> tuple[str, ...]:
        return tuple(self._latched)

    @property
    def estop_latched(self) -> bool:
        return self._estop_latched

    @property
    def safe(self) -> bool:
        """True while the drives must be held in the safe state (fault or e-stop latched)."""
        return self._estop_latched or bool(self._latched)

    # --- the decision -------------------------------------------------------------------------------------
    def decide(self, velocity: np.ndarray, now: float, ready: bool = True) -> Decision:
        """Torque and enable flag for this cycle. ``ready``: every drive reports OPERATION ENABLED."""
        n = len(self.names)
        if self._estop_latched:
            return Decision(np.zeros(n), False, Level.ESTOP, ("e-stop latched",) + self.latched, True)
        # watchdog: stale joints get zero torque; stale for long -> quick stop, latched
        age = now - self._stamp
        stale = self._commanded & (age > self.config.command_timeout)
        for i in np.flatnonzero(self._commanded & (age > self.config.command_timeout + self.config.quick_stop_delay)):
            head = f"command watchdog: {self.names[i]} stale"       # latched once per joint, with its first age
            if not any(r.startswith(head + " ") for r in self._latched):
                self.latch(f"{head} for {age[i]:.3f} s -> quick stop")
        if self._latched:
            return Decision(np.zeros(n), False, Level.SAFE_STATE, self.latched, False)
        reasons = list(self._input_errors)
        cmd = np.where(stale, 0.0, self._cmd)
        for i in np.flatnonzero(stale):
            reasons.append(f"stale command {self.names[i]} {age[i]:.3f} s -> zero torque")
        if not ready:
            return Decision(np.zeros(n), True, Level.SAFE_STATE, tuple(reasons) + ("drives not enabled",), False)
        tau, why = limit(cmd, velocity, self.config.limits, self.names)
        reasons += why
        if stale.any() or any("non-finite" in r for r in why):
            level = Level.SAFE_STATE
        elif why:
            level = Level.LIMITING
        else:
            level = Level.OK
        return Decision(tau, True, level, tuple(reasons), False)
