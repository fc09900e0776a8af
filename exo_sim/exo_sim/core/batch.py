"""Headless batch mode: the same plant core stepped in-process with a controller object, no ROS.

A controller has ``reset()`` and ``update(sample: SensorSample) -> np.ndarray[4]`` (link-side torque command,
joint order LH, LK, RH, RK), and optionally ``stim(sample) -> StimInput | None``. ``run_trial`` steps the plant
once per control tick, exactly as the simulator node does (one-cycle delay, limits and sensors live in the plant).
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np
from exo_common.samples import SensorSample

from .plant import ExoSim, StimInput


class Controller(Protocol):
    def reset(self) -> None: ...

    def update(self, sample: SensorSample) -> np.ndarray: ...


class ZeroTorque:
    """No-drive style controller: always commands zero torque (the drives' friction and rotor inertia remain
    unless the plant runs with ``drives_enabled: false``)."""

    name = "zero_torque"

    def reset(self) -> None:
        pass

    def update(self, sample: SensorSample) -> np.ndarray:
        return np.zeros(4)


class JointPD:
    """Joint PD towards fixed set points (default: the standing pose in exo_common joint order)."""

    name = "joint_pd"

    def __init__(self, kp: float | np.ndarray = 40.0, kd: float | np.ndarray = 2.0,
                 target: np.ndarray | None = None) -> None:
        self.kp = np.broadcast_to(np.asarray(kp, float), (4,)).copy()
        self.kd = np.broadcast_to(np.asarray(kd, float), (4,)).copy()
        self.target = np.zeros(4) if target is None else np.asarray(target, float).reshape(4)

    def reset(self) -> None:
        pass

    def update(self, sample: SensorSample) -> np.ndarray:
        return self.kp * (self.target - sample.q) - self.kd * sample.qd


@dataclass
class TrialLog:
    """Numpy arrays of one trial, one row per control tick."""

    t: np.ndarray
    q: np.ndarray            # [n, 4] measured joint angles
    qd: np.ndarray           # [n, 4]
    tau_joint: np.ndarray    # [n, 4] gauge torques
    pitch: np.ndarray        # [n]
    pitch_rate: np.ndarray   # [n]
    grf_left: np.ndarray     # [n, 2] measured foot force
    grf_right: np.ndarray    # [n, 2]
    command: np.ndarray      # [n, 4] controller output of the tick (before the plant's delay/limit)
    truth: dict[str, np.ndarray] = field(default_factory=dict)   # GroundTruth fields stacked
    meta: dict[str, Any] = field(default_factory=dict)

    def save_npz(self, path: str | Path) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        arrays = {k: getattr(self, k) for k in ("t", "q", "qd", "tau_joint", "pitch", "pitch_rate", "grf_left",
                                                   "grf_right", "command")}
        arrays.update({f"truth_{k}": v for k, v in self.truth.items()})
        arrays["meta"] = np.array(repr(self.meta))
        np.savez_compressed(path, **arrays)
        return path

    @property
    def steps(self) -> int:
        return int(self.t.size)


_TRUTH_FIELDS = ("interaction_torque", "human_torque", "motor_torque", "friction_torque", "muscle_torque",
                 "grf_left", "grf_right", "left_contact", "right_contact", "alpha", "q", "v", "gait_phase", "events",
                 "fallen", "link_torque")


def run_trial(sim: ExoSim, controller, duration: float, progress: bool = True, reset: bool = True,
              stop_on_fall: bool = True) -> TrialLog:
    """Run ``duration`` seconds of simulated time; returns the log. Progress goes to stderr every ~2 s wall."""
    if not (np.isfinite(duration) and duration > 0.0):
        raise ValueError(f"run_trial: duration must be > 0 s, got {duration}")
    n = int(round(duration / sim.dt))
    sample = sim.reset() if reset else sim.last_sample
    controller.reset()
    stim_fn = getattr(controller, "stim", None)
    command = np.zeros((n, 4))      # copied per tick: a controller may hand back the same buffer every time
    # per tick the sample's fields and the truth record as tuples (the plant's fresh arrays; tuples of arrays and
    # numbers leave the garbage collector's care), stacked into columns once at the end
    samples: list[tuple] = []
    records: list[tuple] = []
    wall0 = time.monotonic()
    last = wall0
    for k in range(n):
        cmd = np.asarray(controller.update(sample), dtype=float)
        stim = stim_fn(sample) if stim_fn is not None else None
        if stim is not None and not isinstance(stim, StimInput):
            raise TypeError("controller.stim must return a StimInput or None")
        sample = sim.step(cmd, stim)
        command[k] = cmd
        samples.append((sample.t, sample.q, sample.qd, sample.tau_joint, sample.pitch, sample.pitch_rate,
                        sample.grf_left, sample.grf_right))
        records.append(sim.truth_record())
        if progress and (k & 255) == 0:
            now = time.monotonic()
            if now - last > 2.0:
                last = now
                print(f"[run_trial] sim {sample.t:6.1f}/{duration:.1f} s, heel strikes {sim.heel_strikes}, "
                      f"{sample.t / (now - wall0):.1f}x real time", file=sys.stderr, flush=True)
        if stop_on_fall and sim.fallen:
            break
    done = len(samples)
    truth = {k: np.asarray([r[j] for r in records]) for j, k in enumerate(_TRUTH_FIELDS)}
    columns = [np.asarray([s[j] for s in samples], dtype=float).reshape(done, *([width] if width else []))
               for j, width in enumerate((0, 4, 4, 4, 0, 0, 2, 2))] + [command[:done]]
    wall = time.monotonic() - wall0     # the whole trial, the log's assembly included
    log = TrialLog(*columns, truth,
                   {"controller": getattr(controller, "name", type(controller).__name__), "duration": duration,
                    "dt": sim.dt, "seed": sim.seed, "wall_time": wall, "fallen": bool(sim.fallen),
                    "heel_strikes": list(sim.heel_strikes), "muscle": sim.muscle_status})
    if progress:
        print(f"[run_trial] done: {done * sim.dt:.1f} s simulated in {wall:.1f} s wall "
              f"({done * sim.dt / max(wall, 1e-9):.1f}x), heel strikes {sim.heel_strikes}, fallen={sim.fallen}",
              file=sys.stderr, flush=True)
    return log
