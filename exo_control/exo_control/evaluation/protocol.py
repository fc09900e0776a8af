"""Experiment settings and the list of trials of the WECC protocol (spec/wecc.md §8.1, §9).

The paper: transparency with WECC, simplified and no-drive, haptic rendering (Table V) with WECC and simplified,
3 trials of about 65 s per condition, first 5 s discarded. Here every controller runs in both modes (no-drive in
rendering shows the error of doing nothing against the same τ*), on several seeds, on the nominal plant and on at
least one plant/model mismatch. Extra settings serve single claims: the virtual-mass sweep (C11), the estimate
filter switched off (DESIGN.md), the overground-style run (C15). All values come from
config/params/wecc_experiment.yaml (``wecc_experiment: {ros__parameters: {...}}``), every one overridable.
"""

from __future__ import annotations

import copy
import hashlib
import json
import os
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Mapping

import yaml

CONTROLLERS = ("wecc", "simplified", "no_drive")
MODES = ("transparency", "rendering")
#: the paper's subject mass for the Nm/kg normalization (spec §8.1: 71.6 ± 12.9 kg)
BODY_MASS = 71.6


@dataclass(frozen=True, slots=True)
class TrialSpec:
    """One trial: a controller in a mode, on one plant setting and seed. ``trial_id`` names its result files."""

    setting: str                    # e.g. "nominal", "mismatch", "mvirt_x0.5", "nofilter", "overground"
    controller: str                 # wecc | simplified | no_drive
    mode: str                       # transparency | rendering
    seed: int
    duration: float                 # [s] simulated
    drop: float                     # [s] discarded at the start (spec §8.1: 5 s)
    sim: dict = field(default_factory=dict)        # SimConfig overrides
    pipeline: dict = field(default_factory=dict)   # ControlPipeline overrides {node: {param: value}}

    @property
    def trial_id(self) -> str:
        return f"{self.setting}__{self.controller}__{self.mode}__s{self.seed}"

    def digest(self) -> str:
        """Hash of everything that changes the result: a finished trial with another digest is run again."""
        text = json.dumps(asdict(self), sort_keys=True, default=str)
        return hashlib.sha1(text.encode()).hexdigest()[:12]

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @staticmethod
    def from_dict(d: Mapping[str, Any]) -> "TrialSpec":
        return TrialSpec(**{k: d[k] for k in ("setting", "controller", "mode", "seed", "duration", "drop")},
                         sim=dict(d.get("sim", {})), pipeline=copy.deepcopy(dict(d.get("pipeline", {}))))


@dataclass(frozen=True, slots=True)
class SettingSpec:
    """A plant/controller setting applied to a set of conditions and seeds."""

    name: str
    conditions: tuple[tuple[str, str], ...]
    seeds: int
    sim: dict
    pipeline: dict
    duration: float
    drop: float


@dataclass
class ExperimentConfig:
    """Everything the experiment needs; see config/params/wecc_experiment.yaml for each value's meaning."""

    duration: float = 65.0
    drop: float = 5.0
    seeds: int = 3
    seed_base: int = 0
    workers: int = 2
    body_mass: float = BODY_MASS
    conditions: list = field(default_factory=lambda: [[c, m] for m in MODES for c in CONTROLLERS])
    mismatch: dict = field(default_factory=lambda: {"mass_factor": 1.1, "friction_factor": 1.2})
    mvirt_scales: list = field(default_factory=lambda: [0.25, 0.5, 1.0, 2.0])
    mvirt_seeds: int = 1
    nofilter_duration: float = 20.0
    nofilter_modes: list = field(default_factory=lambda: ["transparency"])
    overground_seeds: int = 3
    overground_sim: dict = field(default_factory=lambda: {"foot_force_noise": 15.0})
    overground_estimator: dict = field(default_factory=lambda: {"gamma_zero": True})
    sim: dict = field(default_factory=dict)
    contact_min_duration: float = 0.25
    oscillation_band_hz: float = 40.0
    oscillation_ratio: float = 0.25
    saturation_fraction: float = 0.2
    swing_tolerance: float = 0.02
    c4_tolerance: float = 0.2
    c3_band: list = field(default_factory=lambda: [0.10, 0.20])
    c3_lowpass_hz: float = 10.0
    c8_peak_window: float = 0.1
    c9_limit: float = 15.0
    c13_ratio: float = 0.5
    c15_swing_tolerance: float = 0.05
    graph_seeds: int = 1
    graph_duration: float = 65.0
    graph_tolerance: float = 0.02
    graph_time_mode: str = "auto"
    graph_timeout_factor: float = 15.0
    quick: bool = False

    @classmethod
    def load(cls, path: str | Path | None = None, quick: bool = False, **overrides: Any) -> "ExperimentConfig":
        """From config/params/wecc_experiment.yaml (or ``path``); ``quick=True`` applies its ``quick:`` block."""
        data: dict[str, Any] = {}
        if path is None:
            path = default_params_file()
        if path is not None:
            p = Path(path)
            if not p.is_file():
                raise ValueError(f"wecc_experiment: no such parameter file {p}")
            doc = yaml.safe_load(p.read_text()) or {}
            if not isinstance(doc, dict):
                raise ValueError(f"wecc_experiment: {p} must hold a mapping")
            if len(doc) == 1 and isinstance(next(iter(doc.values())), dict) and \
                    "ros__parameters" in next(iter(doc.values())):
                doc = next(iter(doc.values()))["ros__parameters"] or {}
            data.update(doc)
        quick_block = data.pop("quick", {}) or {}
        if quick:
            if not isinstance(quick_block, dict):
                raise ValueError("wecc_experiment: 'quick' must be a mapping of overrides")
            data.update(quick_block)
        data.update({k: v for k, v in overrides.items() if v is not None})
        known = set(cls.__dataclass_fields__)
        unknown = sorted(set(data) - known)
        if unknown:
            raise ValueError(f"wecc_experiment: unknown parameter(s) {', '.join(unknown)}")
        cfg = cls(**data)
        cfg.quick = quick
        cfg.validate()
        return cfg

    def validate(self) -> None:
        if not (self.duration > self.drop >= 0.0):
            raise ValueError(f"wecc_experiment: need duration > drop >= 0 (got {self.duration}, {self.drop})")
        if not (1 <= int(self.workers) <= 2):
            raise ValueError(f"wecc_experiment: workers = {self.workers}: 1 or 2 (2 cores shared)")
        if int(self.seeds) < 1:
            raise ValueError("wecc_experiment: seeds must be >= 1")
        if not (self.body_mass > 0):
            raise ValueError("wecc_experiment: body_mass must be > 0")
        for c in self.conditions:
            if len(c) != 2 or c[0] not in CONTROLLERS or c[1] not in MODES:
                raise ValueError(f"wecc_experiment: condition {c!r}: need [controller, mode] with controller in "
                                 f"{CONTROLLERS} and mode in {MODES}")
        if any(not (s > 0) for s in self.mvirt_scales):
            raise ValueError("wecc_experiment: mvirt_scales must be > 0")
        if self.graph_time_mode not in ("auto", "sim", "wall"):
            raise ValueError("wecc_experiment: graph_time_mode is auto, sim or wall")

    # ------------------------------------------------------------------------------------------------
    def settings(self) -> list[SettingSpec]:
        conds = tuple((str(c), str(m)) for c, m in self.conditions)
        wecc_t = (("wecc", "transparency"),)
        out = [SettingSpec("nominal", conds, int(self.seeds), dict(self.sim), {}, self.duration, self.drop)]
        if self.mismatch:
            out.append(SettingSpec("mismatch", conds, int(self.seeds), {**self.sim, **self.mismatch}, {},
                                   self.duration, self.drop))
        for s in self.mvirt_scales:
            if abs(s - 1.0) < 1e-12:
                continue       # x1 is the nominal WECC trial
            out.append(SettingSpec(f"mvirt_x{s:g}", wecc_t, int(self.mvirt_seeds), dict(self.sim),
                                   {"wecc": mvirt_override(s)}, self.duration, self.drop))
        if self.nofilter_modes:
            nf = tuple(("wecc", m) for m in self.nofilter_modes)
            dur = max(self.nofilter_duration, self.drop + 1.0)
            out.append(SettingSpec("nofilter", nf, 1, dict(self.sim), {"estimator": {"lowpass_hz": 0.0}},
                                   dur, self.drop))
        if self.overground_seeds:
            og = (("wecc", "transparency"), ("simplified", "transparency"))
            out.append(SettingSpec("overground", og, int(self.overground_seeds), {**self.sim, **self.overground_sim},
                                   {"estimator": dict(self.overground_estimator)}, self.duration, self.drop))
        return out

    def trials(self) -> list[TrialSpec]:
        """Every batch trial of the protocol in a stable order: the first seed of every setting first, so that an
        interrupted run already covers every table and claim once."""
        out = []
        for rank, st in enumerate(self.settings()):
            for k, seed in enumerate(range(int(self.seed_base), int(self.seed_base) + st.seeds)):
                for ctrl, mode in st.conditions:
                    out.append(((k, rank), TrialSpec(st.name, ctrl, mode, seed, float(st.duration), float(st.drop),
                                                     sim=dict(st.sim), pipeline=copy.deepcopy(st.pipeline))))
        return [spec for _, spec in sorted(out, key=lambda x: x[0])]

    def graph_trials(self) -> list[TrialSpec]:
        """Graph runs: the nominal conditions on ``graph_seeds`` seeds, ``graph_duration`` s each."""
        out = []
        for seed in range(int(self.seed_base), int(self.seed_base) + int(self.graph_seeds)):
            for ctrl, mode in self.conditions:
                out.append(TrialSpec("graph", str(ctrl), str(mode), seed, float(self.graph_duration),
                                     float(self.drop), sim=dict(self.sim), pipeline={}))
        return out


def default_params_file() -> Path:
    """params/wecc_experiment.yaml: the installed exo_config share, else $EXO_ROOT/config or the source tree."""
    from exo_control.core.pipeline import config_dir

    candidates = []
    try:
        candidates.append(config_dir() / "params")
    except FileNotFoundError:
        pass
    for root in ([Path(os.environ["EXO_ROOT"])] if os.environ.get("EXO_ROOT") else []) + \
            [Path(__file__).resolve().parents[3]]:
        candidates.append(root / "config" / "params")
    for c in candidates:
        if (c / "wecc_experiment.yaml").is_file():
            return c / "wecc_experiment.yaml"
    raise ValueError("wecc_experiment: params/wecc_experiment.yaml not found (build ros_ws or pass --params)")


def mvirt_override(scale: float) -> dict[str, list[float]]:
    """Table IV (config/params/wecc.yaml) scaled by ``scale`` on every coordinate (claim C11)."""
    from exo_control.core.pipeline import load_node_params
    from exo_control.core.torque_cmd import TABLE_IV_DOUBLE, TABLE_IV_SINGLE

    p = load_node_params("wecc")
    single = p.get("m_virt_single", TABLE_IV_SINGLE)
    double = p.get("m_virt_double", TABLE_IV_DOUBLE)
    return {"m_virt_single": [float(x) * scale for x in single], "m_virt_double": [float(x) * scale for x in double]}
