"""One headless batch trial and the trial log every scoring step reads (batch and graph alike).

A batch trial steps the simulator core (exo_sim ExoSim) with the same control chain the node graph runs
(exo_control.core.pipeline.ControlPipeline: gait state machine -> estimator -> haptic renderer -> controller, with
the graph's one-hop latency). Row k of the log is the sensor sample at t_k = k Δt, the ground truth of the tick that
ended there, and what the pipeline computed from that sample (command, estimate, desired torque).

After the run, :func:`derive` adds what the paper computed offline from the logged data (spec §9 (b)): the
whole-body estimate (15)/(19) without any filter ("paper method"), the same with γ = 0 (claim C4), and the
inertial term M q̈ neglected by (15) next to the total M q̈ + b + g (claim C3).
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

from .protocol import TrialSpec

#: arrays of a trial log: name -> (columns or None for 1-D, dtype)
LOG_FIELDS: dict[str, tuple[int | None, Any]] = {
    "t": (None, float),
    "q5": (5, float), "qd5": (5, float), "tau_joint": (4, float),
    "grf_left": (2, float), "grf_right": (2, float),
    "true_q5": (5, float), "true_v5": (5, float), "true_tau_int": (5, float),
    "true_grf_left": (2, float), "true_grf_right": (2, float), "true_contact": (2, bool),
    "true_alpha": (None, float), "events": (None, np.int64), "gait_phase": (None, float),
    "cmd": (4, float), "motor": (4, float),
    "est": (5, float), "est_valid": (None, bool), "desired": (5, float), "desired_raw": (5, float),
    "gait_state": (None, np.int64),
}
DERIVED_FIELDS = ("paper_est", "paper_est_g0", "inertial", "dyn_total")


@dataclass
class TrialLog:
    """Arrays of one trial (see LOG_FIELDS / DERIVED_FIELDS) plus its metadata (spec, timing, fall, source)."""

    arrays: dict[str, np.ndarray]
    meta: dict[str, Any] = field(default_factory=dict)

    def __getitem__(self, name: str) -> np.ndarray:
        return self.arrays[name]

    def __contains__(self, name: str) -> bool:
        return name in self.arrays

    @property
    def n(self) -> int:
        return int(self.arrays["t"].shape[0])

    @property
    def dt(self) -> float:
        t = self.arrays["t"]
        return float(np.median(np.diff(t))) if t.size > 1 else 0.003

    def save(self, directory: str | Path, trial_id: str) -> Path:
        """``<id>.npz`` then ``<id>.json`` (written last, atomically: its presence marks a finished trial)."""
        d = Path(directory)
        d.mkdir(parents=True, exist_ok=True)
        tmp = d / f".{trial_id}.tmp.npz"
        np.savez_compressed(tmp, **self.arrays)
        os.replace(tmp, d / f"{trial_id}.npz")
        tmpj = d / f".{trial_id}.tmp.json"
        tmpj.write_text(json.dumps(self.meta, indent=1, sort_keys=True, default=_json_default))
        os.replace(tmpj, d / f"{trial_id}.json")
        return d / f"{trial_id}.json"

    @staticmethod
    def load(directory: str | Path, trial_id: str) -> "TrialLog":
        d = Path(directory)
        meta = json.loads((d / f"{trial_id}.json").read_text())
        with np.load(d / f"{trial_id}.npz") as z:
            arrays = {k: z[k] for k in z.files}
        return TrialLog(arrays, meta)


def _json_default(o: Any) -> Any:
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f"not JSON serializable: {type(o).__name__}")


def empty_arrays(n: int) -> dict[str, np.ndarray]:
    return {k: (np.zeros(n, dtype) if c is None else np.zeros((n, c), dtype)) for k, (c, dtype) in LOG_FIELDS.items()}


def sim_config_for(spec: TrialSpec) -> Any:
    """The plant of a trial: the no-drive condition is the exo without drives (spec §5.2: no rotor, no friction)."""
    from exo_sim.core.config import SimConfig

    over = dict(spec.sim)
    over["seed"] = int(spec.seed)
    if spec.controller == "no_drive":
        over["drives_enabled"] = False
    return SimConfig.from_yaml(None, **over)


def run_batch_trial(spec: TrialSpec, progress: Callable[[float], None] | None = None,
                    progress_period: float = 5.0) -> TrialLog:
    """Run one trial headless; ``progress(sim_seconds_done)`` is called every ``progress_period`` simulated s."""
    from exo_common.joints import JOINT_NAMES
    from exo_common.limits import limit
    from exo_common.sensor_io import ns_seconds, pitch_round_trip
    from exo_sim.core.last_hop import POWER_LIMIT, VELOCITY_DAMPING, VELOCITY_LIMIT, plant_limits
    from exo_sim.core.plant import ExoSim

    from exo_control.core.pipeline import ControlPipeline

    wall0 = time.perf_counter()
    sim = ExoSim(sim_config_for(spec))
    # the drives get what the sim node's last hop lets through (torque, power, velocity limits on the measured
    # velocity), as in a graph trial: without it a command over a limit drives the batch plant and not the graph's
    limits = plant_limits(sim.config.torque_limit, spec.sim.get("power_limit", POWER_LIMIT),
                          spec.sim.get("velocity_limit", VELOCITY_LIMIT),
                          spec.sim.get("velocity_damping", VELOCITY_DAMPING))
    pipe = ControlPipeline(spec.controller, mode=spec.mode, overrides=spec.pipeline)
    dt = sim.dt
    n = int(round(spec.duration / dt)) + 1
    a = empty_arrays(n)
    sample = sim.reset(spec.seed)
    pipe.reset()
    truth = sim.truth
    fallen_at = None
    next_report = progress_period
    k = 0
    dt_ns = int(round(dt * 1e9))     # the sim node stamps sample k with k * dt_ns
    for k in range(n):
        # in the graph the nodes read the sample time from the header stamp and the pitch from the imu quaternion:
        # the same values here, so that the batch computes bit for bit what the graph computes
        cmd = pipe.update(dataclasses.replace(sample, t=ns_seconds(k * dt_ns), pitch=pitch_round_trip(sample.pitch)))
        _log_row(a, k, sample, truth, pipe, cmd)
        if truth.fallen:
            fallen_at = float(sample.t)
            break
        if k == n - 1:
            break
        sample = sim.step(limit(cmd, sample.qd, limits, JOINT_NAMES)[0])
        truth = sim.truth
        if progress is not None and sample.t >= next_report:
            progress(float(sample.t))
            next_report += progress_period
    rows = k + 1
    arrays = {name: v[:rows].copy() for name, v in a.items()}
    wall = time.perf_counter() - wall0
    meta = {"spec": spec.to_dict(), "trial_id": spec.trial_id, "digest": spec.digest(), "source": "batch",
            "dt": dt, "rows": rows, "fallen": fallen_at is not None, "fall_time": fallen_at,
            "wall_time": wall, "realtime_factor": (rows - 1) * dt / max(wall, 1e-9),
            "controller_counters": controller_counters(pipe.controller)}
    log = TrialLog(arrays, meta)
    derive(log, pipe.model, spec.pipeline)
    log.meta["wall_time_total"] = time.perf_counter() - wall0
    if progress is not None:
        progress(float(arrays["t"][-1]))
    return log


def controller_counters(controller: Any) -> dict[str, Any]:
    """WECC's QP counters (slackened / held solutions, flight, invalid ticks); {} for the other controllers."""
    c = getattr(controller, "counters", None)
    if c is None:
        return {}
    return {k: getattr(c, k) for k in ("ticks", "ok", "slack", "hold", "flight", "invalid", "last_failure")}


def _log_row(a: dict[str, np.ndarray], k: int, sample: Any, truth: Any, pipe: Any, cmd: np.ndarray) -> None:
    a["t"][k] = sample.t
    a["q5"][k, 0] = sample.pitch
    a["q5"][k, 1:] = sample.q
    a["qd5"][k, 0] = sample.pitch_rate
    a["qd5"][k, 1:] = sample.qd
    a["tau_joint"][k] = sample.tau_joint
    a["grf_left"][k] = sample.grf_left
    a["grf_right"][k] = sample.grf_right
    a["true_q5"][k] = truth.q[2:]
    a["true_v5"][k] = truth.v[2:]
    a["true_tau_int"][k] = truth.interaction_torque
    a["true_grf_left"][k] = truth.grf_left
    a["true_grf_right"][k] = truth.grf_right
    a["true_contact"][k] = (truth.left_contact, truth.right_contact)
    a["true_alpha"][k] = truth.alpha
    a["events"][k] = truth.events
    a["gait_phase"][k] = truth.gait_phase
    a["cmd"][k] = cmd
    a["motor"][k] = truth.motor_torque
    est = pipe.last_estimate
    if est is not None and est.valid:
        a["est"][k] = est.torque
        a["est_valid"][k] = True
    if pipe.last_desired is not None:
        a["desired"][k] = pipe.last_desired
    a["desired_raw"][k] = pipe.renderer.raw
    g = pipe.last_gait
    a["gait_state"][k] = -1 if g is None else int(g.state)


# ----------------------------------------------------------------------------------------------------------
def samples_of(log: TrialLog) -> list:
    """The logged sensor samples as exo_common SensorSample objects (what the estimator consumes)."""
    from exo_common.samples import SensorSample

    q5, qd5, tj, gl, gr, t = (log[k] for k in ("q5", "qd5", "tau_joint", "grf_left", "grf_right", "t"))
    return [SensorSample(t=float(t[i]), q=q5[i, 1:], qd=qd5[i, 1:], tau_joint=tj[i], pitch=float(q5[i, 0]),
                         pitch_rate=float(qd5[i, 0]), grf_left=gl[i], grf_right=gr[i]) for i in range(log.n)]


def derive(log: TrialLog, model: Any = None, pipeline_overrides: dict | None = None) -> None:
    """Add the offline quantities (paper-method estimates and the C3 inertial terms) to ``log`` in place."""
    from exo_estimation.core.estimator import EstimatorParams, estimate_log
    from exo_estimation.core.gait import GaitParams

    from exo_control.core.pipeline import load_node_params

    if model is None:
        from exo_estimation.core.model import ExoModel

        est = load_node_params("estimator")
        model = ExoModel.from_urdf(est.get("urdf_path") or None,
                                   thigh_length=tuple(est.get("thigh_length", (0.39, 0.39))),
                                   shank_length=tuple(est.get("shank_length", (0.40, 0.40))),
                                   rotor_inertia=float(est.get("rotor_inertia", 1.87)))
    gp = {k: v for k, v in load_node_params("gait_state").items() if k in GaitParams.__dataclass_fields__}
    gait_params = GaitParams(**gp)
    samples = samples_of(log)
    # the paper's method: the whole-body estimate on the logged data, no filter, for every condition (§9 (b))
    log.arrays["paper_est"] = estimate_log(model, EstimatorParams(lowpass_hz=0.0), samples, gait_params)
    log.arrays["paper_est_g0"] = estimate_log(model, EstimatorParams(lowpass_hz=0.0, gamma_zero=True), samples,
                                              gait_params)
    inertial, total = inertial_terms(model, log)
    log.arrays["inertial"] = inertial
    log.arrays["dyn_total"] = total


def inertial_terms(model: Any, log: TrialLog) -> tuple[np.ndarray, np.ndarray]:
    """Claim C3: M_i q̈ and M_i q̈ + b_i + g_i along the true motion (stance model from the true contacts, α from
    the true load split in double stance); q̈ by central differences of the true velocity. NaN rows in flight."""
    q, v = log["true_q5"], log["true_v5"]
    n = log.n
    inertial = np.full((n, 5), np.nan)
    total = np.full((n, 5), np.nan)
    if n < 3:
        return inertial, total
    t = log["t"]
    acc = np.full((n, 5), np.nan)
    acc[1:-1] = (v[2:] - v[:-2]) / (t[2:] - t[:-2])[:, None]
    contact = log["true_contact"]
    alpha = log["true_alpha"]
    for i in range(1, n - 1):
        left, right = bool(contact[i, 0]), bool(contact[i, 1])
        if left and right:
            M, b, g = model.double_stance_terms(q[i], v[i], float(alpha[i]))
        elif left or right:
            M, b, g = model.stance_terms(q[i], v[i], "left" if left else "right")
        else:
            continue
        m_acc = M @ acc[i]
        inertial[i] = m_acc
        total[i] = m_acc + b + g
    return inertial, total


def trial_finished(directory: str | Path, spec: TrialSpec) -> bool:
    """True when ``<id>.json`` and ``<id>.npz`` exist and the json's digest matches ``spec`` (resume)."""
    d = Path(directory)
    j, z = d / f"{spec.trial_id}.json", d / f"{spec.trial_id}.npz"
    if not (j.is_file() and z.is_file()):
        return False
    try:
        meta = json.loads(j.read_text())
    except (OSError, ValueError):
        return False
    return meta.get("digest") == spec.digest()


def is_finite_log(log: TrialLog) -> bool:
    return all(np.all(np.isfinite(log[k])) for k in ("t", "true_tau_int")) and math.isfinite(log.dt)
