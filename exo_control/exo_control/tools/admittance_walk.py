"""Walking evaluation of the admittance-shaping hips (issue 5 point 5; pure Python, no rclpy).

The same code scores a batch trial of the simulator core (``exo_sim.core.batch.run_trial``) and a bag recorded from
the node graph (``config/launch/admittance_walk.launch.yaml``): both are turned into a :class:`WalkSeries` of the
simulator's ground truth (hip angles and velocities, the true human hip torque, the cuff torque, the motor torques,
the reference gait phase), cut into gait cycles by the reference phase (left heel strike = 0; the right leg's cycle
starts half a cycle later), and compared per gait cycle against the no-drive baseline:

- motion: RMS hip angle about the cycle mean, RMS hip velocity, hip range of motion;
- effort: RMS of the true human hip torque (the sim's ``human_torque``: the person's muscle torque, impedance
  feedback + feedforward) and of the cuff torque at the hip (``interaction_torque``), over the whole cycle and over
  the swing phase only (the 1-DOF model of the design is the leg swinging about the hip);
- the ratio assisted / baseline of each, beside the 1-DOF prediction of the design (:func:`one_dof_prediction`).

Controllers for the batch (``update(sample) -> torque[4]``, ``reset()``): :class:`AdmittanceHips` (the node's core
:class:`~exo_control.core.admittance_controller.HipAdmittanceRuntime` on the hips, zero torque on the knees) and
:class:`ZeroTorque` (the no-drive baseline), both through the last hop's :func:`exo_common.limits.limit` with the
simulator's limits, as the graph's sim_node applies them.
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Mapping

import numpy as np
import yaml
from exo_common.limits import JointLimits, limit

from exo_control.core.admittance_controller import HipAdmittanceRuntime, LegPhase, RuntimeConfig
from exo_control.core.admittance_model import AdmittanceGains, CoupledModel, LegExoParams

HIPS = (0, 2)              # left_hip, right_hip in joint order
KNEES = (1, 3)
LEG_PHASE_OFFSET = (0.0, 0.5)   # own heel strike of the left / right leg in the reference phase


class WalkEvalError(ValueError):
    """Bad input to the evaluation (empty or too short series, unreadable design or bag)."""


# --- controllers for batch trials ------------------------------------------------------------------------------

def sim_limits(sim_params: Mapping[str, Any]) -> JointLimits:
    """The sim_node's last-hop limits from its parameters (config/params/sim.yaml)."""
    return JointLimits(np.full(4, float(sim_params.get("torque_limit", 80.0))),
                       np.asarray(sim_params.get("power_limit", [math.inf] * 4), float),
                       np.asarray(sim_params.get("velocity_limit", [math.inf] * 4), float),
                       float(sim_params.get("velocity_damping", 5.0)))


class ZeroTorque:
    """No-drive baseline: zero motor torque on every joint (the drives' rotor and friction remain)."""

    name = "no_drive"

    def __init__(self, limits: JointLimits | None = None) -> None:
        self.limits = limits

    def reset(self) -> None:
        pass

    def update(self, sample: Any) -> np.ndarray:
        tau = np.zeros(4)
        if self.limits is not None:   # the last hop's velocity damping acts on zero commands too
            tau, _ = limit(tau, sample.qd, self.limits)
        return tau


class AdmittanceHips:
    """The admittance law on both hips (enabled from t = 0 with the node's ramp), the knees at zero torque.

    With ``config.gating == "swing"`` the gait-state machine of exo_estimation (``gait`` = its parameters, as
    config/params/gait_state.yaml gives them to gait_state_node) classifies each sample's measured foot forces, and
    the law gets the estimate of the PREVIOUS sample: in the graph, gait_state of sample k leaves gait_state_node
    after joint_states k reached the admittance node, which therefore works with the gait state of sample k − 1."""

    def __init__(self, gains: AdmittanceGains, config: RuntimeConfig, limits: JointLimits | None = None,
                 name: str = "admittance", gait: Any = None) -> None:
        self.gains = gains
        self.config = config
        self.limits = limits
        self.name = name
        self.gait_params = gait
        self.reset()

    def reset(self) -> None:
        self.runtime = HipAdmittanceRuntime(self.gains, self.config)
        self.runtime.set_enabled(True)
        self.saturated_ticks = 0
        self.ticks = 0
        self.states: set[str] = set()
        self.gait = None
        self._phase: LegPhase | None = None
        if self.config.gating != "none":
            from exo_estimation.core.gait import GaitStateMachine

            self.gait = GaitStateMachine(self.gait_params)

    def update(self, sample: Any) -> np.ndarray:
        out = self.runtime.step(float(sample.t), sample.q[list(HIPS)], sample.qd[list(HIPS)], self._phase)
        if self.gait is not None:
            from exo_estimation.core.gait import FLIGHT, GaitInputError

            try:
                g = self.gait.update(float(sample.t), sample.grf_left, sample.grf_right)
                self._phase = LegPhase(g.t, g.left_stance, g.right_stance, g.state == FLIGHT)
            except GaitInputError:
                self._phase = None       # a bad foot-force sample: no gait state, zero torque (as the node)
        self.ticks += 1
        self.saturated_ticks += int(any(out.saturated))
        self.states.add(out.state)
        tau = np.zeros(4)
        tau[HIPS[0]], tau[HIPS[1]] = out.torque
        if self.limits is not None:
            tau, _ = limit(tau, sample.qd, self.limits)
        return tau


# --- the series every evaluation reads ---------------------------------------------------------------------------

@dataclass(frozen=True, slots=True)
class WalkSeries:
    """Ground truth of one walking trial, one row per control sample (hips: [left, right])."""

    t: np.ndarray                 # [s]
    phase: np.ndarray             # reference gait phase [0, 1), left heel strike = 0
    hip_angle: np.ndarray         # [n, 2] rad
    hip_velocity: np.ndarray      # [n, 2] rad/s
    human_torque: np.ndarray      # [n, 2] N m, the human model's hip torque (muscle torque)
    cuff_torque: np.ndarray       # [n, 2] N m, interaction (cuff) torque at the hips, generalized forces
    motor_torque: np.ndarray      # [n, 4] N m, applied motor torque (after the last hop)
    swing: np.ndarray             # [n, 2] bool, the leg has no ground contact
    knee_velocity: np.ndarray     # [n, 2] rad/s (the knees get only the last hop's damping beyond its limit)
    fallen: bool
    label: str = ""

    def __post_init__(self) -> None:
        n = self.t.size
        for name in ("phase", "hip_angle", "hip_velocity", "human_torque", "cuff_torque", "motor_torque", "swing",
                     "knee_velocity"):
            if getattr(self, name).shape[0] != n:
                raise WalkEvalError(f"walk series '{self.label}': {name} has {getattr(self, name).shape[0]} rows, "
                                    f"t has {n}")

    @staticmethod
    def from_truth(t: np.ndarray, truth: Mapping[str, np.ndarray], fallen: bool, label: str = "") -> "WalkSeries":
        """From stacked GroundTruth fields (``TrialLog.truth`` or a bag's sim/ground_truth)."""
        q = np.asarray(truth["q"], float)
        v = np.asarray(truth["v"], float)
        hum = np.asarray(truth["human_torque"], float)
        cuff = np.asarray(truth["interaction_torque"], float)
        swing = np.column_stack([~np.asarray(truth["left_contact"], bool), ~np.asarray(truth["right_contact"], bool)])
        return WalkSeries(np.asarray(t, float), np.asarray(truth["gait_phase"], float), q[:, [3, 5]], v[:, [3, 5]],
                          hum[:, [1, 3]], cuff[:, [1, 3]], np.asarray(truth["motor_torque"], float), swing,
                          v[:, [4, 6]], bool(fallen), label)

    @staticmethod
    def from_trial_log(log: Any, label: str = "") -> "WalkSeries":
        return WalkSeries.from_truth(log.t, log.truth, bool(log.meta.get("fallen", False)), label)

    def save(self, path: str | Path) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(path, t=self.t, phase=self.phase, hip_angle=self.hip_angle,
                            hip_velocity=self.hip_velocity, human_torque=self.human_torque,
                            cuff_torque=self.cuff_torque, motor_torque=self.motor_torque, swing=self.swing,
                            knee_velocity=self.knee_velocity, fallen=np.array(self.fallen), label=np.array(self.label))
        return path

    @staticmethod
    def load(path: str | Path) -> "WalkSeries":
        with np.load(path) as z:
            # files written before the knee velocity was kept: NaN (the figures do not use it)
            kv = z["knee_velocity"] if "knee_velocity" in z.files else np.full((z["t"].size, 2), np.nan)
            return WalkSeries(z["t"], z["phase"], z["hip_angle"], z["hip_velocity"], z["human_torque"],
                              z["cuff_torque"], z["motor_torque"], z["swing"], kv, bool(z["fallen"]), str(z["label"]))

    def until(self, t_end: float) -> "WalkSeries":
        """The samples up to ``t_end`` [s] (e.g. a batch trial cut to a graph bag's length)."""
        m = self.t <= t_end
        return WalkSeries(self.t[m], self.phase[m], self.hip_angle[m], self.hip_velocity[m], self.human_torque[m],
                          self.cuff_torque[m], self.motor_torque[m], self.swing[m], self.knee_velocity[m],
                          self.fallen, self.label)

    def knee_torque_outside_damping(self, velocity_limit: float, margin: float = 0.2) -> float:
        """Largest |knee motor torque| where the last hop's velocity damping cannot explain it (the knee, in this
        or the two previous samples, under ``velocity_limit − margin``; or the torque along the motion). 0 = the
        knees got no torque but that damping."""
        worst = 0.0
        for j, k in enumerate(KNEES):
            v = self.knee_velocity[:, j]
            tau = self.motor_torque[:, k]
            fast = np.abs(v) > velocity_limit - margin
            near = fast | np.roll(fast, 1) | np.roll(fast, 2)
            bad = np.abs(tau[~near])
            along = np.abs(tau[near & (tau * v > 1e-9)])
            worst = max(worst, float(bad.max()) if bad.size else 0.0, float(along.max()) if along.size else 0.0)
        return worst


@dataclass(frozen=True, slots=True)
class BagContents:
    """What a graph bag holds for the evaluation: the series and the commands' names/sources."""

    series: WalkSeries
    command_names: tuple[tuple[str, ...], ...]   # distinct name lists of joint_torque_cmd
    command_sources: tuple[str, ...]             # distinct sources
    commands: int
    hip_command: np.ndarray                      # [m, 2] N m, the commanded hip torques
    diagnostics_errors: tuple[str, ...]          # names of diagnostics statuses that reached ERROR
    admittance_states: tuple[str, ...]           # distinct 'state' values of the admittance node's diagnostics


def _level(level: Any) -> int:
    """diagnostic_msgs/DiagnosticStatus.level (a byte) as an int."""
    return int.from_bytes(level, "little") if isinstance(level, (bytes, bytearray)) else int(level)


def read_walk_bag(path: str | Path, label: str = "") -> BagContents:
    """Read a bag of admittance_walk.launch.yaml (sim/ground_truth, joint_torque_cmd, diagnostics)."""
    from exo_tools.core.bag import BagError, read_bag

    cols: dict[str, list] = {k: [] for k in ("q", "v", "human_torque", "interaction_torque", "motor_torque",
                                              "gait_phase", "left_contact", "right_contact")}
    t: list[float] = []
    fallen = False
    names: set[tuple[str, ...]] = set()
    sources: set[str] = set()
    hip_cmd: list[tuple[float, float]] = []
    errors: set[str] = set()
    states: set[str] = set()
    n_cmd = 0
    try:
        for m in read_bag(path, ["/sim/ground_truth", "/joint_torque_cmd", "/diagnostics"]):
            msg = m.msg
            if m.topic.endswith("ground_truth"):
                t.append(msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9)
                for k in cols:
                    cols[k].append(np.asarray(getattr(msg, k), float) if k not in ("left_contact", "right_contact")
                                   else bool(getattr(msg, k)))
                fallen = fallen or bool(msg.fallen)
            elif m.topic.endswith("joint_torque_cmd"):
                n_cmd += 1
                nm = tuple(str(x) for x in msg.name)
                names.add(nm)
                sources.add(str(msg.source))
                d = dict(zip(nm, msg.torque))
                if "left_hip" in d and "right_hip" in d:
                    hip_cmd.append((float(d["left_hip"]), float(d["right_hip"])))
            else:
                for st in msg.status:
                    if _level(st.level) >= 2:
                        errors.add(str(st.name))
                    if "admittance" in str(st.name):
                        for kv in st.values:
                            if kv.key == "state":
                                states.add(str(kv.value))
    except (BagError, OSError, ValueError) as exc:
        raise WalkEvalError(f"bag {path}: {exc}") from exc
    if len(t) < 2:
        raise WalkEvalError(f"bag {path}: fewer than 2 sim/ground_truth messages ({len(t)})")
    order = np.argsort(np.asarray(t), kind="stable")
    truth = {k: np.asarray(v)[order] for k, v in cols.items()}
    series = WalkSeries.from_truth(np.asarray(t)[order], truth, fallen, label or Path(path).name)
    return BagContents(series, tuple(sorted(names)), tuple(sorted(sources)), n_cmd,
                       np.asarray(hip_cmd, float).reshape(-1, 2), tuple(sorted(errors)), tuple(sorted(states)))


# --- per-cycle figures ----------------------------------------------------------------------------------------

FIGURES = ("angle_rms", "velocity_rms", "angle_range", "swing_angle_range", "human_rms", "human_swing_rms",
           "human_stance_rms", "cuff_rms", "cuff_swing_rms", "cuff_stance_rms", "motor_rms", "motor_stance_rms",
           "heel_strikes")
FIGURE_TEXT = {
    "angle_rms": ("hip angle RMS about the cycle mean", "rad"),
    "velocity_rms": ("hip velocity RMS", "rad/s"),
    "angle_range": ("hip range of motion", "rad"),
    "swing_angle_range": ("hip angle excursion in swing", "rad"),
    "human_rms": ("human hip torque RMS (cycle)", "N m"),
    "human_swing_rms": ("human hip torque RMS (swing)", "N m"),
    "human_stance_rms": ("human hip torque RMS (stance)", "N m"),
    "cuff_rms": ("cuff hip torque RMS (cycle)", "N m"),
    "cuff_swing_rms": ("cuff hip torque RMS (swing)", "N m"),
    "cuff_stance_rms": ("cuff hip torque RMS (stance)", "N m"),
    "motor_rms": ("exo hip motor torque RMS (cycle)", "N m"),
    "motor_stance_rms": ("exo hip motor torque RMS (stance)", "N m"),
    "heel_strikes": ("heel strikes (touch-downs) per cycle", "1"),
}


@dataclass(frozen=True, slots=True)
class CycleFigures:
    """One row per (gait cycle, hip): the figures of :data:`FIGURES`."""

    values: dict[str, np.ndarray]      # figure -> [cycles * 2]
    cycles: int
    label: str = ""

    def mean(self, name: str) -> float:
        return float(np.mean(self.values[name]))


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(x)))) if x.size else math.nan


def cycle_figures(series: WalkSeries, drop: float = 5.0) -> CycleFigures:
    """Cut into whole gait cycles per leg (own heel strike to the next by the reference phase), after ``drop`` s."""
    keep = series.t >= series.t[0] + drop if series.t.size else np.zeros(0, bool)
    vals: dict[str, list[float]] = {k: [] for k in FIGURES}
    n_cycles = 0
    for leg in (0, 1):
        ph = (series.phase - LEG_PHASE_OFFSET[leg]) % 1.0
        starts = np.flatnonzero(np.diff(ph) < -0.5) + 1          # the leg's own heel strike (phase wrap)
        for a, b in zip(starts[:-1], starts[1:]):
            if not keep[a]:
                continue
            sl = slice(a, b)
            th = series.hip_angle[sl, leg]
            sw = series.swing[sl, leg]
            hum = series.human_torque[sl, leg]
            cuff = series.cuff_torque[sl, leg]
            mot = series.motor_torque[sl, HIPS[leg]]
            vals["angle_rms"].append(_rms(th - th.mean()))
            vals["velocity_rms"].append(_rms(series.hip_velocity[sl, leg]))
            vals["angle_range"].append(float(th.max() - th.min()))
            vals["swing_angle_range"].append(float(th[sw].max() - th[sw].min()) if sw.any() else math.nan)
            vals["human_rms"].append(_rms(hum))
            vals["human_swing_rms"].append(_rms(hum[sw]))
            vals["human_stance_rms"].append(_rms(hum[~sw]))
            vals["cuff_rms"].append(_rms(cuff))
            vals["cuff_swing_rms"].append(_rms(cuff[sw]))
            vals["cuff_stance_rms"].append(_rms(cuff[~sw]))
            vals["motor_rms"].append(_rms(mot))
            vals["motor_stance_rms"].append(_rms(mot[~sw]))
            # touch-downs: swing -> contact edges inside the cycle, plus the one that opens it (the sample before a
            # is the previous cycle's end); one per cycle in a clean gait
            prev_sw = series.swing[a - 1, leg] if a > 0 else False
            edges = np.flatnonzero(np.diff(np.concatenate(([prev_sw], sw)).astype(np.int8)) == -1)
            vals["heel_strikes"].append(float(edges.size))
            n_cycles += int(leg == 0)
    if not vals["angle_rms"]:
        raise WalkEvalError(f"walk series '{series.label}': no whole gait cycle after the first {drop:g} s "
                            f"({series.t[-1] - series.t[0] if series.t.size else 0:.1f} s recorded)")
    return CycleFigures({k: np.asarray(v) for k, v in vals.items()}, n_cycles, series.label)


@dataclass(frozen=True, slots=True)
class PhaseProfile:
    """Mean over cycles and both hips of the hip angle and human hip torque vs gait-cycle percent."""

    percent: np.ndarray       # bin centres [0, 100)
    hip_angle: np.ndarray     # [bins] rad
    human_torque: np.ndarray  # [bins] N m
    motor_torque: np.ndarray  # [bins] N m
    label: str = ""


def phase_profile(series_list: Iterable[WalkSeries], drop: float = 5.0, bins: int = 100,
                  label: str = "") -> PhaseProfile:
    """Each hip against its own gait-cycle percent (own heel strike = 0 %), averaged over series and hips."""
    acc = np.zeros((3, bins))
    cnt = np.zeros(bins)
    for s in series_list:
        keep = s.t >= s.t[0] + drop
        for leg in (0, 1):
            ph = ((s.phase - LEG_PHASE_OFFSET[leg]) % 1.0)[keep]
            idx = np.minimum((ph * bins).astype(int), bins - 1)
            for r, x in enumerate((s.hip_angle[keep, leg], s.human_torque[keep, leg],
                                   s.motor_torque[keep, HIPS[leg]])):
                acc[r] += np.bincount(idx, weights=x, minlength=bins)
            cnt += np.bincount(idx, minlength=bins)
    if not cnt.any():
        raise WalkEvalError(f"phase profile '{label}': no samples after {drop:g} s")
    cnt = np.where(cnt > 0, cnt, np.nan)
    return PhaseProfile((np.arange(bins) + 0.5) * 100.0 / bins, acc[0] / cnt, acc[1] / cnt, acc[2] / cnt, label)


@dataclass(frozen=True, slots=True)
class Comparison:
    """Figures of a condition beside the baseline's: per figure (baseline mean, condition mean, ratio, spread)."""

    label: str
    baseline: dict[str, float]
    condition: dict[str, float]
    ratio: dict[str, float]
    ratio_spread: dict[str, float]   # std over the per-series ratios (0 with a single series)
    series: int
    cycles: int


def compare(baseline: list[CycleFigures], condition: list[CycleFigures], label: str) -> Comparison:
    """Ratios condition / baseline of the per-cycle means; series are paired by position (same seed)."""
    if not baseline or not condition:
        raise WalkEvalError("compare: need at least one baseline and one condition series")
    b = {k: float(np.mean([c.mean(k) for c in baseline])) for k in FIGURES}
    c = {k: float(np.mean([x.mean(k) for x in condition])) for k in FIGURES}
    ratio = {k: c[k] / b[k] if b[k] > 0 else math.nan for k in FIGURES}
    pairs = list(zip(baseline, condition))
    spread = {k: float(np.std([y.mean(k) / x.mean(k) for x, y in pairs if x.mean(k) > 0])) if len(pairs) > 1
              else 0.0 for k in FIGURES}
    return Comparison(label, b, c, ratio, spread, len(condition), sum(x.cycles for x in condition))


# --- the 1-DOF prediction -------------------------------------------------------------------------------------

@dataclass(frozen=True, slots=True)
class Design:
    """A gains file of admittance_synthesize: gains, the model it was made for, its margins."""

    path: Path
    gains: AdmittanceGains
    params: LegExoParams
    target: float
    assistance_ratio: float
    margins: dict[str, Any] = field(default_factory=dict)

    @property
    def label(self) -> str:
        return f"A_d={self.assistance_ratio:.2f}"

    def digest(self) -> str:
        return hashlib.sha1(repr((self.gains.as_dict(), self.params.as_dict())).encode()).hexdigest()[:10]


def load_design(path: str | Path) -> Design:
    from exo_control.core.admittance_io import DesignFileError, load_gains

    p = Path(path)
    try:
        gains = load_gains(p)
        doc = yaml.safe_load(p.read_text()) or {}
        params = LegExoParams.from_dict(doc["model"])
    except (DesignFileError, OSError, KeyError, TypeError, ValueError, yaml.YAMLError) as exc:
        raise WalkEvalError(f"design {p}: {exc}") from exc
    margins = doc.get("margins") or {}
    return Design(p, gains, params, float(doc.get("target_assistance_ratio", math.nan)),
                  float(margins.get("assistance_ratio", math.nan)), dict(margins))


@dataclass(frozen=True, slots=True)
class Prediction:
    """What the 1-DOF coupled model of the design says at the gait frequency ω_g (and for the gait's harmonics)."""

    omega_gait: float                 # [rad/s]
    amplification_vs_leg: float       # |X_heu(K)| / |X_h| at ω_g (the paper's measure: same τ_h, more motion)
    amplification_vs_unpowered: float  # |X_heu(K)| / |X_heu(0)| at ω_g
    muscle_ratio: float               # |H_m(K)| / |H_m(0)| at ω_g: human hip torque for the same motion
    muscle_ratio_gait: float          # the same over the baseline's hip-angle harmonics (NaN without a profile)


def muscle_torque_per_angle(model: CoupledModel, w) -> np.ndarray:
    """Human (muscle) hip torque per unit hip angle for a prescribed motion, H_m = I_h s² + τ_c/Θ_h, with
    τ_c/Θ_h = C (N − C F)/N from (2)-(3) and Θ_e/Θ_h = C F/N (spec §1.3). In the simulator's cuffs mode the person's
    impedance about the reference is part of the muscle torque, so k_h and b_h of the design model (the person's
    impedance) are not in H_m: the person tracking a motion pays the thigh's inertia and the cuff torque."""
    s = 1j * np.asarray(w, dtype=float)
    C = np.polyval(model.C, s)
    F = np.polyval(model.F, s)
    N = np.polyval(model.N, s)
    return model.params.I_h * s * s + C * (N - C * F) / N


def one_dof_prediction(design: Design, omega_gait: float, baseline_profile: PhaseProfile | None = None,
                       harmonics: int = 8) -> Prediction:
    m = CoupledModel(design.params, design.gains)
    m0 = CoupledModel(design.params, AdmittanceGains.zero(design.gains.omega_l0))
    w = float(omega_gait)
    amp_leg = float(abs(m.X_heu(w)) / abs(m.X_h(w)))
    amp_unp = float(abs(m.X_heu(w)) / abs(m0.X_heu(w)))
    mus = float(abs(muscle_torque_per_angle(m, w)) / abs(muscle_torque_per_angle(m0, w)))
    mus_gait = math.nan
    if baseline_profile is not None and np.all(np.isfinite(baseline_profile.hip_angle)):
        spec = np.fft.rfft(baseline_profile.hip_angle - np.mean(baseline_profile.hip_angle))
        k = np.arange(1, min(harmonics, spec.size - 1) + 1)
        wk = k * w
        num = np.sum(np.abs(spec[k]) ** 2 * np.abs(muscle_torque_per_angle(m, wk)) ** 2)
        den = np.sum(np.abs(spec[k]) ** 2 * np.abs(muscle_torque_per_angle(m0, wk)) ** 2)
        mus_gait = float(math.sqrt(num / den))
    return Prediction(w, amp_leg, amp_unp, mus, mus_gait)


# --- text and plot ---------------------------------------------------------------------------------------------

def format_comparison(comps: list[Comparison], preds: dict[str, Prediction] | None = None,
                      title: str = "") -> str:
    """A plain-text table: one block per condition, each figure with baseline, condition and the ratio."""
    lines = [title] if title else []
    for c in comps:
        lines.append(f"{c.label} vs no-drive ({c.series} series, {c.cycles} gait cycles per hip):")
        lines.append(f"  {'figure':42s} {'no-drive':>10s} {'assisted':>10s} {'ratio':>8s} {'+-':>6s}")
        for k in FIGURES:
            text, unit = FIGURE_TEXT[k]
            lines.append(f"  {text + ' [' + unit + ']':42s} {c.baseline[k]:10.4f} {c.condition[k]:10.4f} "
                         f"{c.ratio[k]:8.3f} {c.ratio_spread[k]:6.3f}")
        p = (preds or {}).get(c.label)
        if p is not None:
            lines.append(f"  1-DOF prediction at the gait frequency {p.omega_gait:.3f} rad/s: motion amplification "
                         f"{p.amplification_vs_unpowered:.3f} vs the unpowered exo ({p.amplification_vs_leg:.3f} vs "
                         f"the bare leg, the design's measure); human hip torque for the same motion x"
                         f"{p.muscle_ratio:.3f} (x{p.muscle_ratio_gait:.3f} over the gait's harmonics)")
    return "\n".join(lines)


def plot_profiles(path: str | Path, profiles: list[PhaseProfile], title: str = "",
                  swing_from: float | None = None) -> Path:
    """Hip angle, human hip torque and exo hip torque vs gait-cycle percent, one line per condition (PNG);
    ``swing_from`` [%] shades the planned swing (the stance share of the reference gait)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 1, figsize=(7.5, 7.5), sharex=True)
    for i, p in enumerate(profiles):
        style = dict(color="k" if i == 0 else f"C{i}", lw=1.6 if i == 0 else 1.2, ls="-" if i == 0 else "--")
        axes[0].plot(p.percent, np.degrees(p.hip_angle), label=p.label, **style)
        axes[1].plot(p.percent, p.human_torque, label=p.label, **style)
        axes[2].plot(p.percent, p.motor_torque, label=p.label, **style)
    axes[0].set_ylabel("hip angle [deg]\n(flexion +)")
    axes[1].set_ylabel("human hip torque [N m]")
    axes[2].set_ylabel("exo hip motor\ntorque [N m]")
    axes[2].set_xlabel("gait cycle [%] (own heel strike = 0)")
    for ax in axes:
        ax.grid(True, alpha=0.3)
        if swing_from is not None:
            ax.axvspan(swing_from, 100.0, color="C0", alpha=0.07, label="swing" if ax is axes[0] else None)
    axes[0].legend(fontsize=8, loc="best")
    if title:
        axes[0].set_title(title, fontsize=9)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return path
