"""Configuration of the simulated plant (pure Python): one flat, validated dataclass.

Every field carries its description and range in the dataclass metadata, so the simulator node can declare each
one as a ROS parameter with a descriptor (exo_common.node_util.declare) and the YAML file config/params/sim.yaml
holds the defaults. Suggested spec choices are fields here, never constants in the plant.
"""

from __future__ import annotations

import math
import os
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any, Mapping

import yaml

HUMAN_MODES = ("torque_source", "cuffs", "passive_leg")
GAITS = ("walk", "stand")
HUMAN_FEEDFORWARDS = ("inverse_dynamics", "swing_dynamics", "none")
TRANSMISSIONS = ("rigid", "compliant")
CONTROL_RATES = (333.33, 500.0, 1000.0)


def _f(default: Any, description: str, lo: float | None = None, hi: float | None = None,
       choices: tuple[str, ...] | None = None, read_only: bool = True) -> Any:
    meta = {"description": description, "lo": lo, "hi": hi, "choices": choices, "read_only": read_only}
    if isinstance(default, list):
        return field(default_factory=lambda d=tuple(default): list(d), metadata=meta)
    return field(default=default, metadata=meta)


@dataclass
class SimConfig:
    """All parameters of the plant, the human, the drives and the sensors (SI units; joint order LH, LK, RH, RK)."""

    # --- timing -------------------------------------------------------------------------------------------
    control_rate: float = _f(333.33, "control (command and sensor) rate [Hz]: 333.33 (WECC, dt = 3 ms), 500 "
                             "(CORC) or 1000 (FES)", 100.0, 2000.0)
    internal_rate: float = _f(1000.0, "lowest internal integration rate [Hz]; each control tick is split into "
                              "ceil(internal_rate / control_rate) equal substeps", 1000.0, 20000.0)
    seed: int = _f(0, "seed of the numpy Generator for all sensor noise (same seed, identical run)", 0, 2**31 - 1)
    # --- model --------------------------------------------------------------------------------------------
    urdf_path: str = _f("", "URDF of the exoskeleton; empty = config/urdf/exo.urdf of exo_config")
    thigh_length: list = _f([0.39, 0.39], "hip-to-knee length [m] of the left and right leg", 0.2, 0.6)
    shank_length: list = _f([0.40, 0.40], "knee-to-ankle length [m] of the left and right leg", 0.2, 0.6)
    gravity: float = _f(9.81, "gravitational acceleration [m/s^2] (0 for energy checks)", 0.0, 20.0)
    mass_factor: float = _f(1.0, "plant/model mismatch: factor on every link mass and inertia", 0.5, 1.5)
    com_factor: float = _f(1.0, "plant/model mismatch: factor on every link CoM offset", 0.5, 1.5)
    friction_factor: float = _f(1.0, "plant/model mismatch: factor on both friction coefficients", 0.0, 3.0)
    # --- gait reference ------------------------------------------------------------------------------------
    gait: str = _f("walk", "reference the human follows: walk (treadmill gait) or stand (static double stance)",
                   choices=GAITS)
    gait_speed: float = _f(0.306, "walking speed in the belt frame [m/s] (WECC: 1.1 km/h)", 0.05, 1.5)
    gait_cycle: float = _f(3.0, "gait cycle duration [s] (WECC transparency: 3.0)", 1.0, 6.0)
    stance_fraction: float = _f(0.7, "stance share of the gait cycle per leg", 0.55, 0.8)
    hip_height_double_stance: float = _f(0.715, "hip height above the ankles in double stance [m] (<= ~0.72 "
                                         "with 0.39 + 0.40 m legs, or the stance knee straightens)", 0.3, 1.2)
    hip_height_single_stance: float = _f(0.78, "hip height at mid single stance [m]", 0.3, 1.2)
    swing_clearance: float = _f(0.06, "ankle lift at mid swing [m]", 0.0, 0.3)
    swing_shape: list = _f([2.0, 2.0], "ankle lift profile exponents [a, b] of s^a (1 - s)^b: > 1 lifts off "
                           "and touches down with zero vertical velocity", 1.0, 4.0)
    swing_landing_velocity: float = _f(0.0, "vertical ankle speed [m/s] at heel strike: the swing ends descending "
                                       "onto the belt instead of hovering above it", 0.0, 0.5)
    swing_landing_depth: float = _f(0.0, "the swing ends this far [m] below the belt surface (the person presses "
                                    "the landing foot down; released over the double stance)", 0.0, 0.02)
    swing_x_end: float = _f(1.0, "share of the swing by which the ankle reaches its foothold in x (the last "
                            "part is a vertical descent, so an early touch-down does not brake a moving foot)",
                            0.5, 1.0)
    stand_foot_offset: list = _f([0.08, -0.08], "gait=stand: ankle x relative to the hip [m], left and right",
                                 -0.4, 0.4)
    stand_hip_height: float = _f(0.74, "gait=stand: hip height above the ankles [m]", 0.3, 1.2)
    # --- human ---------------------------------------------------------------------------------------------
    human_mode: str = _f("torque_source", "torque_source: impedance torque pairs across the joints + backpack "
                         "moment; cuffs: human segments coupled by torsional spring-dampers; passive_leg: knees "
                         "get only passive properties and FES muscle torque", choices=HUMAN_MODES)
    human_joint_stiffness: list = _f([1000.0, 1000.0, 1000.0, 1000.0], "human impedance K on the joints [Nm/rad]",
                                     0.0, 1e5)
    human_joint_damping: list = _f([60.0, 60.0, 60.0, 60.0], "human impedance B on the joints [Nm s/rad] "
                                   "(30 leaves the whole-body sway mode about the stance ankle at zeta ~0.15: the "
                                   "exo rocks and the trailing foot lifts at heel strike; 60 does not)",
                                   0.0, 1e4)
    human_backpack_stiffness: float = _f(3000.0, "human trunk impedance K on the backpack pitch [Nm/rad]",
                                         0.0, 1e5)
    human_backpack_damping: float = _f(200.0, "human trunk impedance B on the backpack pitch [Nm s/rad]",
                                       0.0, 1e4)
    human_learning_rate: float = _f(0.3, "feedback-error learning of the human: per gait cycle, this share of "
                                    "the phase-averaged feedback torque moves into a phase-indexed feedforward "
                                    "(a person adapts to the exo they wear); 0 = pure impedance", 0.0, 1.0)
    human_feedforward: str = _f("inverse_dynamics", "the human's model-based feedforward along the reference: "
                                "inverse_dynamics = whole-body inverse dynamics with the planned stance feet and "
                                "load share (the person carries their body, it does not sway over the stance ankle "
                                "and land the swing foot early); swing_dynamics = only the swinging legs; none = "
                                "impedance and learning only", choices=HUMAN_FEEDFORWARDS)
    human_landing_load: float = _f(80.0, "loading response [N]: from the touch-down of the leading foot (late "
                                   "swing or the first double stance) the person presses it onto the belt with "
                                   "at least this force, less the planned load share it already carries (a "
                                   "touched-down foot is stance for the person, it does not hover and rebound); "
                                   "0 = off", 0.0, 500.0)
    human_learning_bins: int = _f(150, "phase bins of the learnt feedforward per gait cycle", 20, 2000)
    cuff_stiffness: list = _f([1905.0, 1905.0, 1905.0, 1905.0, 1905.0], "cuffs: torsional cuff stiffness "
                              "[Nm/rad] of backpack, L thigh, L shank, R thigh, R shank (admittance-shaping paper "
                              "reference: 1905)", 1.0, 1e6)
    cuff_damping: list = _f([9.47, 9.47, 9.47, 9.47, 9.47], "cuffs: torsional cuff damping [Nm s/rad] "
                            "(reference: 9.47)", 0.0, 1e4)
    human_segment_inertia: list = _f([2.0, 0.30, 0.15, 0.30, 0.15], "cuffs: inertia [kg m^2] of the person's "
                                     "trunk, thighs and shanks about the exo joint centres", 0.01, 50.0)
    passive_knee_stiffness: float = _f(2.0, "passive_leg: knee elastic stiffness [Nm/rad] about the rest angle",
                                       0.0, 500.0)
    passive_knee_rest_angle: float = _f(-0.3, "passive_leg: knee rest angle [rad] (flexion negative)", -2.0, 0.0)
    passive_knee_damping: float = _f(0.5, "passive_leg: knee viscous damping [Nm s/rad] (FES spec §7.2)",
                                     0.0, 50.0)
    passive_knee_stop_stiffness: float = _f(50.0, "passive_leg: stiffness beyond the knee stops [Nm/rad]",
                                            0.0, 5000.0)
    passive_knee_limits: list = _f([-1.571, 0.087], "passive_leg: knee range [rad] beyond which the stop "
                                   "springs act (flexion negative)", -2.5, 0.5)
    human_shank_mass: float = _f(4.27, "passive_leg: the person's shank+foot mass carried by the exo shank "
                                 "[kg] (Winter, 70 kg)", 0.0, 20.0)
    human_shank_com: float = _f(0.255, "passive_leg: its CoM distance from the knee [m]", 0.0, 0.6)
    human_shank_inertia: float = _f(0.121, "passive_leg: its inertia about its CoM [kg m^2]", 0.0, 2.0)
    muscle: dict = field(default_factory=dict, metadata={
        "description": "FES muscle parameters (exo_sim.core.muscle.MuscleParams.from_dict); empty = defaults",
        "lo": None, "hi": None, "choices": None, "read_only": True})
    # --- drives --------------------------------------------------------------------------------------------
    drives_enabled: bool = _f(True, "false = the no-drive exo (no rotor inertia, no friction, no motor torque)")
    rotor_inertia: float = _f(1.87, "apparent rotor inertia on each joint [kg m^2] (Table II)", 0.0, 10.0)
    friction_coulomb: list = _f([5.01, 4.30, 3.26, 4.45], "Coulomb friction c0 [Nm] per joint (Table III, "
                                "paper mapping: LH 5.01, LK 4.30, RH 3.26, RK 4.45)", 0.0, 50.0)
    friction_viscous: list = _f([4.58, 3.25, 4.67, 5.16], "viscous friction c1 [Nm s/rad] per joint (Table "
                                "III: LH 4.58, LK 3.25, RH 4.67, RK 5.16)", 0.0, 50.0)
    friction_smoothing: float = _f(0.02, "Coulomb smoothing velocity [rad/s]: c0 tanh(qd / v_s) (spec §10 #12)",
                                   1e-4, 1.0)
    stiction_factor: float = _f(1.0, "static/Coulomb friction ratio (1 = no stiction; Stribeck bump above 1)",
                                1.0, 3.0)
    stiction_velocity: float = _f(0.05, "Stribeck velocity of the stiction bump [rad/s]", 1e-3, 1.0)
    torque_limit: float = _f(80.0, "drive peak torque [Nm] (link side)", 0.0, 200.0)
    one_cycle_delay: bool = _f(True, "apply each command one control tick late (WECC spec §9.2)")
    transmission: str = _f("rigid", "rigid, or compliant (rotor and link joined by a spring-damper, the gauge "
                           "reads the spring torque)", choices=TRANSMISSIONS)
    transmission_stiffness: float = _f(1.0e4, "compliant transmission stiffness [Nm/rad]", 100.0, 1e6)
    transmission_damping: float = _f(20.0, "compliant transmission damping [Nm s/rad]", 0.0, 1e4)
    # --- contact -------------------------------------------------------------------------------------------
    contact_enabled: bool = _f(True, "ankle point contacts with the belt (false: no ground, e.g. energy checks)")
    suspended: bool = _f(False, "backpack welded in place (exo hung by the backpack, friction identification)")
    friction_coefficient: float = _f(0.9, "Coulomb friction coefficient mu of the ankle contacts", 0.05, 3.0)
    contact_stiffness: float = _f(5.0e4, "ankle contact stiffness [N/m], normal and tangential anchor spring "
                                  "(prototype: 5e4); 0 = rigid constraints with Baumgarte correction", 0.0, 1e8)
    contact_damping: float = _f(2.0e3, "ankle contact damping [N s/m] (prototype: 2e3)", 0.0, 1e6)
    contact_correction: float = _f(0.2, "share of a contact position error corrected per substep (Baumgarte)",
                                   0.0, 1.0)
    # --- sensors -------------------------------------------------------------------------------------------
    gauge_resolution: list = _f([0.3, 0.1, 0.3, 0.1], "strain-gauge resolution [Nm] (WECC: 0.3 hip, 0.1 knee)",
                                0.0, 5.0)
    gauge_noise: list = _f([0.3, 0.1, 0.3, 0.1], "strain-gauge white noise std [Nm] before quantization",
                           0.0, 10.0)
    encoder_resolution: float = _f(1.2523e-5, "joint angle resolution [rad] (4096-count motor encoder x4 "
                                   "through 1:122.5)", 0.0, 0.1)
    encoder_velocity_noise: float = _f(0.005, "joint velocity noise std [rad/s]", 0.0, 1.0)
    imu_pitch_noise: float = _f(0.002, "backpack pitch noise std [rad]", 0.0, 0.2)
    imu_rate_noise: float = _f(0.01, "backpack pitch-rate noise std [rad/s]", 0.0, 1.0)
    foot_force_noise: float = _f(2.0, "foot-force noise std per axis [N]", 0.0, 50.0)
    # --- trial validity -------------------------------------------------------------------------------------
    fall_hip_height: float = _f(0.45, "the plant has fallen when the hip is lower than this above the belt [m]",
                                0.0, 1.0)
    fall_pitch: float = _f(1.0, "... or when |backpack pitch| exceeds this [rad]", 0.1, 3.2)

    # ---------------------------------------------------------------------------------------------------------
    def __post_init__(self) -> None:
        self.validate()

    @property
    def dt(self) -> float:
        """Control period [s]: 0.003 at 333.33 Hz (WECC spec §10 item 16)."""
        return 0.003 if abs(self.control_rate - 333.33) < 0.5 else 1.0 / self.control_rate

    @property
    def substeps(self) -> int:
        return max(1, math.ceil(self.internal_rate * self.dt - 1e-9))

    def validate(self) -> None:
        """Raise ValueError with a clear message for any value the plant cannot run with."""
        for f in fields(self):
            v = getattr(self, f.name)
            meta = f.metadata
            name = f.name
            if meta.get("choices") and v not in meta["choices"]:
                raise ValueError(f"sim config '{name}' = {v!r}: must be one of {', '.join(meta['choices'])}")
            vals = v if isinstance(v, list) else [v]
            if isinstance(v, (bool, str, dict)):
                continue
            for x in vals:
                if not isinstance(x, (int, float)) or isinstance(x, bool) or not math.isfinite(float(x)):
                    raise ValueError(f"sim config '{name}' = {v!r}: must be finite numbers")
                if meta.get("lo") is not None and x < meta["lo"]:
                    raise ValueError(f"sim config '{name}' = {v!r}: below the minimum {meta['lo']}")
                if meta.get("hi") is not None and x > meta["hi"]:
                    raise ValueError(f"sim config '{name}' = {v!r}: above the maximum {meta['hi']}")
        sizes = {"thigh_length": 2, "shank_length": 2, "stand_foot_offset": 2, "swing_shape": 2,
                 "human_joint_stiffness": 4, "human_joint_damping": 4, "friction_coulomb": 4, "friction_viscous": 4,
                 "gauge_resolution": 4, "gauge_noise": 4, "cuff_stiffness": 5, "cuff_damping": 5,
                 "human_segment_inertia": 5,
                 "passive_knee_limits": 2}
        for name, n in sizes.items():
            if len(getattr(self, name)) != n:
                raise ValueError(f"sim config '{name}' needs {n} values, got {len(getattr(self, name))}")
        if not any(abs(self.control_rate - r) < 0.5 for r in CONTROL_RATES):
            raise ValueError(f"sim config 'control_rate' = {self.control_rate}: must be 333.33, 500 or 1000 Hz")
        if self.hip_height_single_stance < self.hip_height_double_stance:
            raise ValueError("sim config: hip_height_single_stance must be >= hip_height_double_stance")
        if self.passive_knee_limits[0] >= self.passive_knee_limits[1]:
            raise ValueError("sim config 'passive_knee_limits': need [lower, upper] with lower < upper")

    # ---------------------------------------------------------------------------------------------------------
    @classmethod
    def from_yaml(cls, source: str | os.PathLike | Mapping[str, Any] | None = None, **overrides: Any) -> "SimConfig":
        """Build from a YAML file or a mapping; accepts the ROS params-file layout
        ``<node>: {ros__parameters: {...}}`` (config/params/sim.yaml) as well as a plain mapping. Keys that are
        not plant fields (the node's own parameters such as ``sim_time_mode``) are ignored; ``overrides`` win."""
        if source is None:
            data: dict[str, Any] = {}
        elif isinstance(source, Mapping):
            data = dict(source)
        else:
            path = Path(source)
            if not path.is_file():
                raise ValueError(f"sim config: no such file {path}")
            data = yaml.safe_load(path.read_text()) or {}
            if not isinstance(data, dict):
                raise ValueError(f"sim config: {path} must hold a mapping")
        data = _unwrap_ros_params(data)
        data.update(overrides)
        names = {f.name for f in fields(cls)}
        defaults = {f.name: getattr(cls, f.name, None) for f in fields(cls)}
        kwargs = {}
        for k, v in data.items():
            if k not in names:
                continue
            v = _plain(v)
            if isinstance(defaults.get(k), float) and isinstance(v, int) and not isinstance(v, bool):
                v = float(v)
            kwargs[k] = v
        return cls(**kwargs)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def field_specs(cls) -> list[tuple[str, Any, dict]]:
        """(name, default, metadata) of every field, for declaring ROS parameters."""
        proto = cls()
        return [(f.name, getattr(proto, f.name), dict(f.metadata)) for f in fields(cls)]


def _unwrap_ros_params(data: dict[str, Any]) -> dict[str, Any]:
    if len(data) == 1:
        (only,) = data.values()
        if isinstance(only, dict) and "ros__parameters" in only:
            return dict(only["ros__parameters"] or {})
    if "ros__parameters" in data:
        return dict(data["ros__parameters"] or {})
    return data


def _plain(v: Any) -> Any:
    if isinstance(v, tuple):
        return [float(x) for x in v]
    if isinstance(v, list):
        return [float(x) if isinstance(x, (int, float)) and not isinstance(x, bool) else x for x in v]
    return v


def default_urdf_path() -> Path:
    """config/urdf/exo.urdf: from $EXO_ROOT, then the source tree, then the installed exo_config share."""
    candidates = []
    if os.environ.get("EXO_ROOT"):
        candidates.append(Path(os.environ["EXO_ROOT"]) / "config/urdf/exo.urdf")
    candidates.append(Path(__file__).resolve().parents[3] / "config/urdf/exo.urdf")
    try:
        from ament_index_python.packages import get_package_share_directory

        candidates.append(Path(get_package_share_directory("exo_config")) / "urdf/exo.urdf")
    except Exception:  # not installed, or no ament index: the other candidates remain
        pass
    for c in candidates:
        if c.is_file():
            return c
    raise FileNotFoundError("exo.urdf not found (set urdf_path, EXO_ROOT, or install exo_config)")
