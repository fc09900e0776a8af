"""The simulator's headless batch plant (exo_sim.core.plant.ExoSim, human_mode "passive_leg") behind the same
``sense()`` / ``step()`` interface as :class:`exo_fes.core.rig.FesRig`, for fes_evaluate ``--plant exo_sim``.

ExoSim is the project's X2-style planar floating-base exoskeleton with rigid ground contact; in passive_leg mode
the person's hips and trunk still walk the simulator's reference gait (torque source), while at the knees only
the passive properties, the person's shank mass and the FES muscle torque (exo_sim.core.muscle, driven by the
allocator's stimulation) act, plus the exo's knee drives. The FES reference is the simulator's own gait, fitted
with a Fourier series (the paper's "passive-mode pre-trial", D13), so the hip motors and the person agree.
"""

from __future__ import annotations

import numpy as np

from .rig import RigSensors
from .trajectory import GaitReference


def sim_gait_reference(sim_config=None, harmonics: int = 8, n: int = 400, **overrides) -> GaitReference:
    """The simulator's reference gait (exo_sim.core.gait.ReferenceGait of a SimConfig: a params file, a mapping or
    None for the defaults) fitted as a time-indexed Fourier reference with phase 0 at t = 0."""
    from exo_sim.core.config import SimConfig
    from exo_sim.core.gait import ReferenceGait

    cfg = SimConfig.from_yaml(sim_config, **overrides)
    return _fit_gait(ReferenceGait(cfg), harmonics, n)


def _fit_gait(g, harmonics: int, n: int) -> GaitReference:
    q = np.zeros(7)
    v = np.zeros(7)
    cyc = np.zeros((n, 4))
    for i in range(n):
        g.sample_into(g.period * i / n, q, v)
        cyc[i] = q[3:]
    return GaitReference.from_cycle(g.period, cyc, harmonics)


def exosim_available() -> bool:
    try:
        from exo_sim.core.plant import ExoSim  # noqa: F401
    except Exception:
        return False
    return True


class ExoSimPlant:
    """ExoSim at 1 kHz control in passive_leg mode; joint torque commands [N m] and stimulation in, sensors out."""

    def __init__(self, muscle: dict | None = None, seed: int = 0, overrides: dict | None = None) -> None:
        from exo_sim.core.plant import EVENT_RIGHT_HEEL_STRIKE, ExoSim, SimConfig, StimInput

        cfg = SimConfig.from_yaml(None, human_mode="passive_leg", control_rate=1000.0, muscle=dict(muscle or {}),
                                  **(overrides or {}))
        self.sim = ExoSim(cfg)
        self._StimInput = StimInput
        self._rhs_bit = EVENT_RIGHT_HEEL_STRIKE
        self.dt = 1.0 / cfg.control_rate
        self.sample = self.sim.reset(seed)
        self.muscles = self.sim.muscles
        self.heel_strike = [False, False]
        self.t = 0.0
        self.topology = "bidirectional"

    def reference(self, harmonics: int = 8, n: int = 400) -> GaitReference:
        """The simulator's reference gait as a time-indexed Fourier reference (phase 0 at t = 0)."""
        return _fit_gait(self.sim.gait, harmonics, n)

    def true_q(self) -> np.ndarray:
        return np.asarray(self.sim.truth.q[3:], float)

    def sense(self) -> RigSensors:
        s = self.sample
        return RigSensors(s.t, np.asarray(s.q, float), np.asarray(s.qd, float),
                          np.array([s.tau_joint[1], s.tau_joint[3]], float), np.zeros(8))

    def step(self, motor: np.ndarray, pulse_width: np.ndarray, current: np.ndarray, frequency: np.ndarray) -> None:
        stim = self._StimInput(np.asarray(pulse_width, float), np.asarray(current, float),
                               np.asarray(frequency, float))
        self.sample = self.sim.step(np.asarray(motor, float), stim)
        tr = self.sim.truth
        self.heel_strike = [False, bool(tr.events & self._rhs_bit)]
        self.t = tr.t
