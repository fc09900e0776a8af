"""What moves the emulated joints (no rclpy): a small interface, the project's simulator core behind it when it
is available (exo_sim.core.plant.ExoSim), and a per-joint inertia + friction model as the stand-in."""

from __future__ import annotations

from typing import Protocol

import numpy as np
from exo_common.samples import SensorSample

#: WECC Table III friction in joint order LH, LK, RH, RK (spec/wecc.md §10 item 6: the paper's mapping)
COULOMB = (5.01, 4.30, 3.26, 4.45)    # [Nm]
VISCOUS = (4.58, 3.25, 4.67, 5.16)    # [Nm s/rad]
ROTOR_INERTIA = 1.87                  # [kg m^2] apparent, per joint (WECC Table II)


class Plant(Protocol):
    """Joint motion for the emulated drives: one step per SYNC with the link-side torques the drives apply."""

    def step(self, torque: np.ndarray, dt: float) -> SensorSample: ...


class JointInertiaPlant:
    """Each joint: rotor + link inertia, Coulomb (smoothed) + viscous friction, a passive spring-damper towards a
    rest angle (the leg hanging), hard stops at the joint limits. The strain gauge reads the link-side torque
    tau_motor - friction - G qdd (WECC spec §9: not affected by the rotor inertia)."""

    def __init__(self, q0=(0.0, -0.1, 0.0, -0.1), link_inertia=(0.35, 0.12, 0.35, 0.12), stiffness=20.0,
                 damping=1.0, coulomb=COULOMB, viscous=VISCOUS, rotor=ROTOR_INERTIA,
                 lower=(-0.70, -2.09, -0.70, -2.09), upper=(2.09, 0.0, 2.09, 0.0), substeps: int = 2) -> None:
        self.q0 = np.array(q0, float)
        self.q = self.q0.copy()
        self.qd = np.zeros(4)
        self.J_link = np.array(link_inertia, float)
        self.G = float(rotor)
        self.k, self.d = float(stiffness), float(damping)
        self.c0, self.c1 = np.array(coulomb, float), np.array(viscous, float)
        self.lo, self.hi = np.array(lower, float), np.array(upper, float)
        self.substeps = int(substeps)
        self.t = 0.0
        self.tau_gauge = np.zeros(4)

    def step(self, torque: np.ndarray, dt: float) -> SensorSample:
        tau_m = np.where(np.isfinite(torque), torque, 0.0)
        h = dt / self.substeps
        qdd = np.zeros(4)
        for _ in range(self.substeps):
            friction = self.c0 * np.tanh(self.qd / 0.02) + self.c1 * self.qd
            tau_link = tau_m - friction
            passive = -self.k * (self.q - self.q0) - self.d * self.qd
            qdd = (tau_link + passive) / (self.G + self.J_link)
            self.qd = self.qd + h * qdd
            self.q = self.q + h * self.qd
            hit = (self.q < self.lo) | (self.q > self.hi)
            if hit.any():
                self.q = np.clip(self.q, self.lo, self.hi)
                self.qd[hit] = 0.0
        self.t += dt
        self.tau_gauge = tau_m - (self.c0 * np.tanh(self.qd / 0.02) + self.c1 * self.qd) - self.G * qdd
        return SensorSample(self.t, self.q.copy(), self.qd.copy(), self.tau_gauge.copy(), 0.0, 0.0,
                            np.array([0.0, 294.0]), np.array([0.0, 294.0]))


class ExoSimPlant:
    """Adapter to the project's simulator core: ``ExoSim.step(torque_cmd[4]) -> SensorSample``."""

    def __init__(self, sim) -> None:
        self.sim = sim

    def step(self, torque: np.ndarray, dt: float) -> SensorSample:
        return self.sim.step(np.asarray(torque, float))


def make_plant(kind: str = "auto", dt: float = 0.002, log=print) -> Plant:
    """``simple``: JointInertiaPlant; ``exo_sim``: the simulator core (error if missing); ``auto``: ExoSim when
    importable, else the simple model."""
    if kind not in ("auto", "simple", "exo_sim"):
        raise ValueError(f"plant must be auto, simple or exo_sim, not {kind!r}")
    if kind in ("auto", "exo_sim"):
        try:
            from exo_sim.core.plant import ExoSim  # noqa: PLC0415 (optional peer package)
        except ImportError as exc:
            if kind == "exo_sim":
                raise RuntimeError(f"plant 'exo_sim' asked for but exo_sim.core.plant.ExoSim is not available: "
                                   f"{exc}") from exc
            log("plant: exo_sim.core.plant.ExoSim not available, using the per-joint inertia + friction model")
            return JointInertiaPlant()
        try:
            sim = _make_exo_sim(ExoSim, dt)
        except Exception as exc:  # a peer's constructor we cannot call: say so, fall back only for auto
            if kind == "exo_sim":
                raise RuntimeError(f"could not construct ExoSim: {exc}") from exc
            log(f"plant: ExoSim could not be constructed ({exc}); using the per-joint model")
            return JointInertiaPlant()
        log("plant: exo_sim.core.plant.ExoSim")
        return ExoSimPlant(sim)
    return JointInertiaPlant()


def _make_exo_sim(cls, dt: float):
    """ExoSim(SimConfig(control_rate=...)) at the SYNC rate (the simulator supports 333.33, 500 and 1000 Hz)."""
    from exo_sim.core.config import SimConfig  # noqa: PLC0415

    rate = 1.0 / dt
    rate = 333.33 if abs(rate - 333.33) < 1.0 else rate
    sim = cls(SimConfig(control_rate=rate))
    reset = getattr(sim, "reset", None)
    if callable(reset):
        reset()
    return sim


