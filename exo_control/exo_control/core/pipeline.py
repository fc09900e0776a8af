"""The whole control chain as one object, for the simulator's headless batch mode and offline replay.

``ControlPipeline(controller_name, model).update(sample) -> torque[4]`` chains the same core objects the node graph
runs, in the graph's order and with the graph's latency:

    gait state machine  (gait_state_node, on the foot forces)      gait_k = machine.update(t_k, grf_k)
    estimator           (estimator_node, on joint_states)          est_k  = estimator.update(sample_k, gait_{k-1}
                                                                         with γ from sample_k's foot force)
    haptic renderer     (haptic_renderer_node, on joint_states)    des_k  = renderer.update(t_k, sample_k, gait_{k-1})
    controller          (wecc/simplified/no_drive_node, on joint_states)
                        cmd_k = controller.update(sample_k, gait_{k-1}, est_{k-1}, des_{k-1})

Every node ticks on the sensor sample of tick k as soon as it arrives; what another node computes from the same
sample arrives one hop later, so it is used at tick k+1 (``gait_latency`` and ``estimate_latency``, in ticks, both 1
by default). Parameters come from the same YAML files the nodes load (config/params/*.yaml), so a batch trial and a
graph trial with the same seed run the same numbers.
"""

from __future__ import annotations

import os
from collections import deque
from dataclasses import fields
from pathlib import Path
from typing import Any

import numpy as np
from exo_estimation.core.gait import DOUBLE_STANCE, GaitEstimate, GaitInputError, gamma_from_grf

from exo_control.core.haptic import HapticParams, HapticRenderer
from exo_control.core.no_drive import NoDriveController
from exo_control.core.simplified import SimplifiedController, SimplifiedParams
from exo_control.core.torque_cmd import STATUS_INVALID, TorqueCommand, zero_command
from exo_control.core.wecc import WeccController, WeccParams

CONTROLLERS = ("wecc", "simplified", "no_drive")
#: parameter file (config/params/<file>.yaml) of each node the pipeline stands in for
PARAM_FILES = {"wecc": "wecc.yaml", "simplified": "simplified.yaml", "no_drive": "no_drive.yaml",
               "haptic_renderer": "haptic_renderer.yaml", "gait_state": "gait_state.yaml",
               "estimator": "estimator.yaml"}


def config_dir() -> Path:
    """config/ (params, urdf, launch): the installed ``exo_config`` share first, else the repository's sources."""
    try:
        from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

        try:
            p = Path(get_package_share_directory("exo_config"))
            if (p / "params").is_dir():
                return p
        except (PackageNotFoundError, ValueError, KeyError):
            pass
    except ImportError:
        pass
    for p in ([Path(os.environ["EXO_ROOT"]) / "config"] if os.environ.get("EXO_ROOT") else []) + [
            Path(__file__).resolve().parents[3] / "config"]:
        if (p / "params").is_dir():
            return p
    raise FileNotFoundError("config/params not found (no exo_config share, no <repo>/config): build ros_ws first")


def load_node_params(name: str, directory: Path | None = None) -> dict[str, Any]:
    """The ``ros__parameters`` of config/params/<PARAM_FILES[name]> (the first node in the file); {} if absent."""
    import yaml

    path = (directory or config_dir() / "params") / PARAM_FILES.get(name, f"{name}.yaml")
    if not path.is_file():
        return {}
    with open(path, encoding="utf-8") as f:
        doc = yaml.safe_load(f) or {}
    for node_doc in doc.values():
        if isinstance(node_doc, dict) and isinstance(node_doc.get("ros__parameters"), dict):
            return dict(node_doc["ros__parameters"])
    return {}


def _dataclass_from(cls: type, d: dict[str, Any]) -> Any:
    names = {f.name for f in fields(cls)}
    return cls(**{k: v for k, v in d.items() if k in names})


def make_controller(name: str, model: Any, params: dict[str, Any] | None = None) -> Any:
    """The controller core ``name`` ('wecc' | 'simplified' | 'no_drive') with params from a flat dict."""
    if name == "wecc":
        return WeccController(model, WeccParams.from_dict(params))
    if name == "simplified":
        return SimplifiedController(model, SimplifiedParams.from_dict(params))
    if name == "no_drive":
        return NoDriveController(model)
    raise ValueError(f"unknown controller {name!r}: one of {', '.join(CONTROLLERS)}")


def estimator_params_for(controller_name: str, d: dict[str, Any]) -> dict[str, Any]:
    """The estimator the condition runs with: the simplified controller uses the per-leg estimate (20)."""
    out = dict(d)
    mode = out.pop("mode", None)
    if mode is not None:
        out["use_simplified"] = mode == "simplified"
    if controller_name == "simplified":
        out["use_simplified"] = True
    elif controller_name == "wecc":
        out["use_simplified"] = False
    return out


class ControlPipeline:
    """gait state machine → estimator → haptic renderer → controller, as the node graph runs them.

    ``overrides`` maps a node name ('gait_state', 'estimator', 'haptic_renderer', or the controller name) to
    parameters that replace the YAML values; ``mode`` ('transparency' | 'rendering') overrides the renderer's.
    ``record=True`` keeps every tick's values in ``history`` (lists) for the experiment's logs.
    """

    def __init__(self, controller_name: str, model: Any = None, *, mode: str | None = None,
                 overrides: dict[str, dict[str, Any]] | None = None, params_dir: Path | None = None,
                 gait_latency: int = 1, estimate_latency: int = 1, record: bool = False) -> None:
        from exo_estimation.core.estimator import EstimatorParams, InteractionTorqueEstimator
        from exo_estimation.core.gait import GaitParams, GaitStateMachine

        if controller_name not in CONTROLLERS:
            raise ValueError(f"unknown controller {controller_name!r}: one of {', '.join(CONTROLLERS)}")
        if gait_latency not in (0, 1) or estimate_latency not in (0, 1):
            raise ValueError("gait_latency and estimate_latency are 0 or 1 tick")
        overrides = overrides or {}

        def params(name: str) -> dict[str, Any]:
            d = load_node_params(name, params_dir)
            d.update(overrides.get(name, {}))
            return d

        if model is None:
            from exo_estimation.core.model import ExoModel

            est = params("estimator")
            model = ExoModel.from_urdf(est.get("urdf_path") or None,
                                       thigh_length=tuple(est.get("thigh_length", (0.39, 0.39))),
                                       shank_length=tuple(est.get("shank_length", (0.40, 0.40))),
                                       rotor_inertia=float(est.get("rotor_inertia", 1.87)))
        self.controller_name = controller_name
        self.model = model
        self.gait_machine = GaitStateMachine(_dataclass_from(GaitParams, params("gait_state")))
        self._gamma_max = float(params("estimator").get("gamma_max", 1.0))
        self.estimator = InteractionTorqueEstimator(
            model, _dataclass_from(EstimatorParams, estimator_params_for(controller_name, params("estimator"))))
        self._gamma_zero = bool(self.estimator.params.gamma_zero)
        haptic = params("haptic_renderer")
        if mode is not None:
            haptic["mode"] = mode
        self.renderer = HapticRenderer(HapticParams.from_dict(haptic))
        self.controller = make_controller(controller_name, model, params(controller_name))
        self.gait_latency = gait_latency
        self.estimate_latency = estimate_latency
        self.record = record
        self.reset()

    @property
    def mode(self) -> str:
        return self.renderer.params.mode

    def reset(self) -> None:
        for part in (self.gait_machine, self.estimator, self.renderer, self.controller):
            part.reset()
        self._gaits: deque = deque([None], maxlen=self.gait_latency + 1)
        self._inputs: deque = deque([(None, None)], maxlen=self.estimate_latency + 1)
        self.last_gait = None
        self.last_estimate = None
        self.last_desired: np.ndarray | None = None
        self.last_command: TorqueCommand = zero_command("not started", STATUS_INVALID)
        self.history: dict[str, list] = {k: [] for k in ("t", "gait_state", "tau_int", "tau_int_valid",
                                                          "tau_int_desired", "torque", "status")}

    def _estimator_gait(self, gait: Any, sample: Any) -> Any:
        """The gait estimate as estimator_node builds it from the (one hop old) gait_state message: state and α
        from the message, γ (18) recomputed from the left foot force of the sample itself (in DS; 0 otherwise)."""
        if gait is None or self._gamma_zero or gait.state != DOUBLE_STANCE:
            return gait   # outside DS the message's γ is 0 already, as the node would set it (and (19) alone uses γ)
        g = gait
        return GaitEstimate(g.t, g.state, g.left_stance, g.right_stance, g.alpha,
                            gamma_from_grf(sample.grf_left, self._gamma_max), g.left_force, g.right_force,
                            g.time_in_state, g.changed)

    def update(self, sample: Any) -> np.ndarray:
        """One control tick on a SensorSample; returns the joint torque command [4] (zeros on bad inputs)."""
        t = float(sample.t)
        try:
            gait = self.gait_machine.update(t, sample.grf_left, sample.grf_right)
        except (GaitInputError, ValueError):
            gait = None          # the gait node publishes nothing for a bad foot-force sample
        self._gaits.append(gait)
        gait_seen = self._gaits[0]                                         # what the other nodes have received
        estimate = self.estimator.update(sample, self._estimator_gait(gait_seen, sample))
        desired = self.renderer.update(t, sample, gait_seen)
        desired = desired if self.renderer.valid else None
        self._inputs.append((estimate, desired))
        est_used, des_used = self._inputs[0]
        tau_int = est_used.torque if est_used is not None and est_used.valid else None
        cmd = self.controller.update(sample, gait_seen, tau_int, des_used)
        self.last_gait, self.last_estimate, self.last_desired, self.last_command = gait, estimate, desired, cmd
        if self.record:
            h = self.history
            h["t"].append(t)
            h["gait_state"].append(-1 if gait is None else int(gait.state))
            h["tau_int"].append(np.array(estimate.torque))
            h["tau_int_valid"].append(bool(estimate.valid))
            h["tau_int_desired"].append(np.zeros(5) if desired is None else np.array(desired))
            h["torque"].append(np.array(cmd.torque))
            h["status"].append(cmd.status)
        return np.array(cmd.torque, dtype=float)
