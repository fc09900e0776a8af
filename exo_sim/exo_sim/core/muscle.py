"""FES-driven knee muscles: quadriceps and hamstrings of both legs (hybrid FES spec §7.2 "Muscle model").

Pure numpy, no rclpy. The paper (spec §2.2) has no muscle model, only an uncertain positive gain B_m; this is the
conventional structure of the literature it cites, per stimulation channel:

1. stimulator: the commanded pulse width / current / frequency is latched at each pulse instant (zero-order hold
   at the pulse frequency, D18) after a short command latency (RehaStim 1 ≈ 2 ms);
2. recruitment: charge-based, ``s = clip((pw·I/I_ref − pw_th)/(pw_sat − pw_th), 0, 1)`` (linear or sigmoidal),
   scaled by a force-frequency factor that is 1 at the reference frequency (60 Hz);
3. electromechanical delay: a short pure delay T_d;
4. activation dynamics: first order ``ȧ = (s(t − T_d) − a)/T_a`` (T_a rising/falling), or two such stages in
   series (second order), so that the total response is the 100-300 ms the FES paper reports (spec §6, §10);
5. torque ``τ = sign · τ_max · f · a · FL(θ) · FV(v)`` with a Gaussian force-length factor in knee flexion θ and a
   clipped linear force-velocity factor;
6. fatigue ``ḟ = −(f − f_min)·a/T_fat + (1 − f)(1 − a)/T_rec`` (switchable).

Conventions of this project (exo_common.joints): channel order STIM_CHANNELS = (left_quadriceps, left_hamstrings,
right_quadriceps, right_hamstrings); knee angle flexion NEGATIVE; the returned knee torque is positive for
EXTENSION (quadriceps +, hamstrings −), order [left knee, right knee].
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace
from typing import Any, Mapping

import numpy as np

try:  # exo_common lives in exo_msgs; keep the model importable on its own too
    from exo_common.joints import STIM_CHANNELS
except ImportError:  # pragma: no cover - only when exo_common is not on the path
    STIM_CHANNELS = ("left_quadriceps", "left_hamstrings", "right_quadriceps", "right_hamstrings")

#: knee index (0 left, 1 right) of each channel, and the torque sign (+ extension) of each channel
CHANNEL_KNEE = np.array([0, 0, 1, 1])
CHANNEL_SIGN = np.array([1.0, -1.0, 1.0, -1.0])
PW_HARDWARE_MAX = 500.0  # [us] RehaStim/ScienceMode upper limit (spec §1)


@dataclass(frozen=True, slots=True)
class ChannelParams:
    """Parameters of one muscle group driven by one stimulation channel (spec §7.2 defaults)."""

    tau_max: float = 40.0            # [Nm] maximal isometric knee torque at full recruitment (quads 40, hams 25)
    pw_threshold: float = 50.0       # [us] recruitment threshold at the reference current
    pw_saturation: float = 400.0     # [us] full recruitment at the reference current
    recruitment: str = "linear"      # "linear" or "sigmoid" (smooth S-curve between threshold and saturation)
    current_ref: float = 80.0        # [mA] current at which pw_threshold/pw_saturation hold (charge scaling)
    current_threshold: float = 10.0  # [mA] below this no fibre is recruited whatever the pulse width
    frequency_ref: float = 60.0      # [Hz] frequency at which the force-frequency factor is 1
    frequency_constant: float = 20.0  # [Hz] force-frequency relation 1 − exp(−f/f_c), normalised at frequency_ref
    emd: float = 0.025               # [s] electromechanical delay (pure delay, short)
    activation_order: int = 1        # 1: one first-order stage; 2: two stages in series (each with T_a)
    tau_rise: float = 0.040          # [s] activation time constant while activation rises (spec §7.2)
    tau_fall: float = 0.080          # [s] activation time constant while activation falls (spec §7.2)
    fl_peak_deg: float = 60.0        # [deg] knee flexion at the force-length optimum (quads 60, hams 30)
    fl_width_deg: float = 50.0       # [deg] Gaussian width of the force-length factor
    fl_floor: float = 0.3            # force-length factor far from the optimum
    fv_coeff: float = 0.1            # [s/rad] FV = clip(1 − c_v · v_shortening, fv_min, fv_max)
    fv_min: float = 0.5
    fv_max: float = 1.3
    fatigue_min: float = 0.2         # f_min
    fatigue_time: float = 200.0      # [s] T_fat at full activation and the reference frequency
    recovery_time: float = 30.0      # [s] T_rec at rest

    def validate(self, name: str = "channel") -> None:
        def bad(msg: str) -> None:
            raise ValueError(f"muscle {name}: {msg}")
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, float) and not math.isfinite(v):
                bad(f"{f.name} must be finite, got {v}")
        if self.tau_max < 0:
            bad("tau_max must be >= 0")
        if not 0.0 <= self.pw_threshold < self.pw_saturation:
            bad(f"need 0 <= pw_threshold < pw_saturation, got {self.pw_threshold}, {self.pw_saturation}")
        if self.recruitment not in ("linear", "sigmoid"):
            bad(f"recruitment must be 'linear' or 'sigmoid', got {self.recruitment!r}")
        if self.current_ref <= 0 or self.frequency_ref <= 0 or self.frequency_constant <= 0:
            bad("current_ref, frequency_ref and frequency_constant must be > 0")
        if self.emd < 0 or self.emd > 1.0:
            bad(f"emd must be in [0, 1] s, got {self.emd}")
        if self.activation_order not in (1, 2):
            bad(f"activation_order must be 1 or 2, got {self.activation_order}")
        if self.tau_rise <= 0 or self.tau_fall <= 0:
            bad("tau_rise and tau_fall must be > 0")
        if self.fl_width_deg <= 0 or not 0.0 <= self.fl_floor <= 1.0:
            bad("fl_width_deg must be > 0 and fl_floor in [0, 1]")
        if not 0.0 < self.fv_min <= 1.0 <= self.fv_max:
            bad("need 0 < fv_min <= 1 <= fv_max")
        if not 0.0 <= self.fatigue_min <= 1.0 or self.fatigue_time <= 0 or self.recovery_time <= 0:
            bad("need fatigue_min in [0, 1], fatigue_time > 0, recovery_time > 0")

    def response_time(self, dt: float = 1e-4, level: float = 0.9) -> float:
        """Time from a stimulation step (rest → full) to ``level`` of the final torque: pure delay + activation."""
        a1 = a2 = 0.0
        t = 0.0
        while t < 5.0:
            a1 += dt * (1.0 - a1) / self.tau_rise
            a2 += dt * (a1 - a2) / self.tau_rise
            t += dt
            if (a1 if self.activation_order == 1 else a2) >= level:
                break
        return self.emd + t


QUADRICEPS = ChannelParams()
HAMSTRINGS = ChannelParams(tau_max=25.0, fl_peak_deg=30.0)


@dataclass(frozen=True, slots=True)
class MuscleParams:
    """Parameters of the four channels in STIM_CHANNELS order, plus the stimulator model."""

    channels: tuple[ChannelParams, ...] = (QUADRICEPS, HAMSTRINGS, QUADRICEPS, HAMSTRINGS)
    stimulator_latency: float = 0.002  # [s] command latency of the stimulator (RehaStim 1: ≈ 2 ms)
    fatigue: bool = True               # fatigue dynamics on/off
    fatigue_frequency_scaling: bool = True  # fatigue rate ∝ frequency/frequency_ref
    names: tuple[str, ...] = field(default=STIM_CHANNELS)

    def __post_init__(self) -> None:
        if len(self.channels) != 4:
            raise ValueError(f"muscle: need 4 channels ({', '.join(STIM_CHANNELS)}), got {len(self.channels)}")
        if not 0.0 <= self.stimulator_latency <= 0.1:
            raise ValueError(f"muscle: stimulator_latency must be in [0, 0.1] s, got {self.stimulator_latency}")
        for name, ch in zip(self.names, self.channels):
            ch.validate(name)

    @staticmethod
    def from_dict(d: Mapping[str, Any] | None) -> "MuscleParams":
        """Build from a config mapping (e.g. config/params/muscle.yaml).

        Keys: ``stimulator_latency``, ``fatigue``, ``fatigue_frequency_scaling``; ``all`` (fields for every
        channel), ``quadriceps`` / ``hamstrings`` (fields for both legs' group), and per channel
        ``left_quadriceps`` ... ``right_hamstrings`` (most specific wins). Unknown keys are an error.
        """
        d = dict(d or {})
        top = {"stimulator_latency", "fatigue", "fatigue_frequency_scaling", "all", "quadriceps", "hamstrings",
               *STIM_CHANNELS}
        unknown = set(d) - top
        if unknown:
            raise ValueError(f"muscle: unknown keys {sorted(unknown)} (allowed: {sorted(top)})")
        valid = {f.name for f in fields(ChannelParams)}

        def overrides(key: str) -> dict[str, Any]:
            sub = dict(d.get(key) or {})
            bad = set(sub) - valid
            if bad:
                raise ValueError(f"muscle.{key}: unknown fields {sorted(bad)} (allowed: {sorted(valid)})")
            return sub

        chans = []
        for name in STIM_CHANNELS:
            group = name.split("_", 1)[1]
            base = QUADRICEPS if group == "quadriceps" else HAMSTRINGS
            kw = {**overrides("all"), **overrides(group), **overrides(name)}
            kw = {k: (type(getattr(base, k))(v) if not isinstance(getattr(base, k), str) else str(v))
                  for k, v in kw.items()}
            chans.append(replace(base, **kw))
        return MuscleParams(channels=tuple(chans),
                            stimulator_latency=float(d.get("stimulator_latency", 0.002)),
                            fatigue=bool(d.get("fatigue", True)),
                            fatigue_frequency_scaling=bool(d.get("fatigue_frequency_scaling", True)))

    @staticmethod
    def from_yaml(path: str) -> "MuscleParams":
        """Load config/params/muscle.yaml (params-file form `<node>: ros__parameters: muscle: ...`, or `muscle:`)."""
        import yaml

        with open(path, encoding="utf-8") as fh:
            doc = yaml.safe_load(fh) or {}
        if "muscle" in doc:
            return MuscleParams.from_dict(doc["muscle"])
        for node in doc.values():
            if isinstance(node, dict) and "muscle" in (node.get("ros__parameters") or {}):
                return MuscleParams.from_dict(node["ros__parameters"]["muscle"])
        raise ValueError(f"{path}: no 'muscle' mapping found")

    def with_emd(self, emd: float) -> "MuscleParams":
        """The same muscles with every channel's electromechanical delay set to ``emd`` (for delay sweeps)."""
        return replace(self, channels=tuple(replace(c, emd=float(emd)) for c in self.channels))

    def response_times(self) -> np.ndarray:
        """Total response (stimulator latency + EMD + activation to 90 %) per channel [s]."""
        return np.array([self.stimulator_latency + c.response_time() for c in self.channels])


def _vec(name: str, x: Any, n: int) -> np.ndarray:
    a = np.asarray(x, dtype=float).reshape(-1)
    if a.size != n:
        raise ValueError(f"KneeMuscles.step: {name} must have {n} entries, got {a.size}")
    return a


class KneeMuscles:
    """Quadriceps and hamstrings of both knees, stepped at a fixed ``dt`` by the simulator."""

    def __init__(self, params: MuscleParams, dt: float) -> None:
        if not (math.isfinite(dt) and 0.0 < dt <= 0.01):
            raise ValueError(f"KneeMuscles: dt must be in (0, 0.01] s, got {dt}")
        self.params = params
        self.dt = float(dt)
        ch = params.channels
        self._tau_max = np.array([c.tau_max for c in ch])
        self._pw_th = np.array([c.pw_threshold for c in ch])
        self._pw_sat = np.array([c.pw_saturation for c in ch])
        self._sigmoid = np.array([c.recruitment == "sigmoid" for c in ch])
        self._i_ref = np.array([c.current_ref for c in ch])
        self._i_th = np.array([c.current_threshold for c in ch])
        self._f_ref = np.array([c.frequency_ref for c in ch])
        self._f_c = np.array([c.frequency_constant for c in ch])
        self._order2 = np.array([c.activation_order == 2 for c in ch])
        self._k_rise = np.array([min(1.0, dt / c.tau_rise) for c in ch])
        self._k_fall = np.array([min(1.0, dt / c.tau_fall) for c in ch])
        self._fl_peak = np.radians([c.fl_peak_deg for c in ch])
        self._fl_width = np.radians([c.fl_width_deg for c in ch])
        self._fl_floor = np.array([c.fl_floor for c in ch])
        self._fv_c = np.array([c.fv_coeff for c in ch])
        self._fv_min = np.array([c.fv_min for c in ch])
        self._fv_max = np.array([c.fv_max for c in ch])
        self._f_min = np.array([c.fatigue_min for c in ch])
        self._t_fat = np.array([c.fatigue_time for c in ch])
        self._t_rec = np.array([c.recovery_time for c in ch])
        # pure delay per channel in steps: stimulator latency + EMD (recruitment is delayed as a whole)
        self._delay_steps = np.array([int(round((params.stimulator_latency + c.emd) / dt)) for c in ch])
        self._buf_len = int(self._delay_steps.max()) + 1
        self._c = [tuple(float(v) if isinstance(v, (np.floating, float)) else v for v in row) for row in zip(
            self._tau_max, self._pw_th, self._pw_sat, self._sigmoid.tolist(), self._i_ref, self._i_th, self._f_ref,
            self._f_c, self._order2.tolist(), self._k_rise, self._k_fall, self._fl_peak, self._fl_width,
            self._fl_floor, self._fv_c, self._fv_min, self._fv_max, self._f_min, self._t_fat, self._t_rec,
            self._delay_steps.tolist(), CHANNEL_SIGN, CHANNEL_KNEE.tolist())]
        self.reset()

    def reset(self) -> None:
        """Rested muscles, no activation, empty delay line, stimulator before its first pulse."""
        self._buf = [[0.0] * 4 for _ in range(self._buf_len)]
        self._k = 0
        self._since_pulse = [math.inf] * 4      # time since the last pulse: the next command pulses at once
        self._latched_s = [0.0] * 4             # recruitment latched at the last pulse (zero-order hold, D18)
        self._a1 = [0.0] * 4
        self._act = [0.0] * 4
        self._fat = [1.0] * 4                   # f: 1 = rested, f_min = fully fatigued (spec §7.2 item 6)
        self.recruitment = [0.0] * 4            # s at the stimulator output (before the delay)
        self.channel_torque = [0.0] * 4         # [Nm] signed knee torque of each channel (+ extension)
        self.bad_input_count = 0                 # steps in which a non-finite input was replaced by 0

    @property
    def activation(self) -> list[float]:
        """Activation a ∈ [0, 1] per channel (item 4)."""
        return self._act

    @property
    def fatigue(self) -> np.ndarray:
        """Fatigue state f per channel: 1 = rested, f_min = fully fatigued (item 6)."""
        return np.array(self._fat)

    @property
    def effectiveness_loss(self) -> np.ndarray:
        """1 − f per channel: the fraction of the muscle's torque lost to fatigue."""
        return 1.0 - self.fatigue

    def recruit(self, pulse_width: np.ndarray, current: np.ndarray, frequency: np.ndarray) -> np.ndarray:
        """Recruitment s ∈ [0, 1] of a steady pulse train (item 2), force-frequency factor included."""
        pw = np.clip(pulse_width, 0.0, PW_HARDWARE_MAX)
        cur = np.clip(current, 0.0, None)
        freq = np.clip(frequency, 0.0, None)
        charge_pw = pw * cur / self._i_ref  # equivalent pulse width at the reference current
        x = np.clip((charge_pw - self._pw_th) / (self._pw_sat - self._pw_th), 0.0, 1.0)
        x = np.where(self._sigmoid, x * x * (3.0 - 2.0 * x), x)
        ff = (1.0 - np.exp(-freq / self._f_c)) / (1.0 - np.exp(-self._f_ref / self._f_c))
        return np.where((cur >= self._i_th) & (pw > 0.0) & (freq > 0.0), x * np.clip(ff, 0.0, 1.5), 0.0)

    def force_length(self, knee_angle: np.ndarray) -> np.ndarray:
        """FL factor per channel; knee_angle [left, right] in the project convention (flexion negative)."""
        theta = -np.asarray(knee_angle, dtype=float)[CHANNEL_KNEE]  # flexion angle, + flexed
        return self._fl_floor + (1.0 - self._fl_floor) * np.exp(-(((theta - self._fl_peak) / self._fl_width) ** 2))

    def force_velocity(self, knee_velocity: np.ndarray) -> np.ndarray:
        """FV factor per channel. Quadriceps shorten while the knee extends (q̇ > 0 here), hamstrings while it flexes."""
        v_short = CHANNEL_SIGN * np.asarray(knee_velocity, dtype=float)[CHANNEL_KNEE]
        return np.clip(1.0 - self._fv_c * v_short, self._fv_min, self._fv_max)

    def step(self, pulse_width, current, frequency, knee_angle, knee_velocity) -> np.ndarray:
        """Advance by dt; return the muscle knee torque [left, right] in Nm (+ extension).

        pulse_width [us], current [mA], frequency [Hz] in STIM_CHANNELS order; knee_angle [rad] and knee_velocity
        [rad/s] at [left, right] (flexion negative). Non-finite inputs are taken as 0 (no stimulation / straight
        knee) and counted in ``bad_input_count``. Scalar code: this runs 1000 times per simulated second.
        """
        pw = _vec("pulse_width", pulse_width, 4).tolist()
        cur = _vec("current", current, 4).tolist()
        freq = _vec("frequency", frequency, 4).tolist()
        q = _vec("knee_angle", knee_angle, 2).tolist()
        qd = _vec("knee_velocity", knee_velocity, 2).tolist()
        isfin = math.isfinite
        if not all(isfin(x) for x in (*pw, *cur, *freq, *q, *qd)):
            self.bad_input_count += 1
            pw, cur, freq, q, qd = ([x if isfin(x) else 0.0 for x in v] for v in (pw, cur, freq, q, qd))
        dt = self.dt
        c = self._c
        k = self._k
        buf = self._buf
        row = buf[k % self._buf_len]
        fatigue_on = self.params.fatigue
        scale_f = self.params.fatigue_frequency_scaling
        tau = [0.0, 0.0]
        for i in range(4):
            (tau_max, pw_th, pw_sat, sigmoid, i_ref, i_th, f_ref, f_c, order2, k_rise, k_fall, fl_peak, fl_width,
             fl_floor, fv_c, fv_min, fv_max, f_min, t_fat, t_rec, delay, sign, knee) = c[i]
            f_i = freq[i]
            # 1. stimulator: a new pulse at 1/f after the last one latches the current command (D18)
            since = self._since_pulse[i] + dt
            if f_i > 0.0:
                if since >= 1.0 / f_i - 1e-12:
                    since = 0.0
                    self._latched_s[i] = self._recruit1(pw[i], cur[i], f_i, pw_th, pw_sat, sigmoid, i_ref, i_th,
                                                        f_ref, f_c)
            else:
                self._latched_s[i] = 0.0
            self._since_pulse[i] = since
            # 2.-3. stimulator latency + electromechanical delay: ring buffer of the recruitment
            row[i] = self._latched_s[i]
            s_del = buf[(k - delay) % self._buf_len][i]
            # 4. activation: one first-order stage, or two in series; rise/fall time constants
            a1 = self._a1[i]
            a1 += (k_rise if s_del > a1 else k_fall) * (s_del - a1)
            self._a1[i] = a1
            if order2:
                a = self._act[i]
                a += (k_rise if a1 > a else k_fall) * (a1 - a)
            else:
                a = a1
            self._act[i] = a
            # 6. fatigue (explicit Euler; f stays in [f_min, 1])
            f = self._fat[i]
            if fatigue_on:
                rate = f_i / f_ref if scale_f else 1.0
                f += dt * (-(f - f_min) * a * rate / t_fat + (1.0 - f) * (1.0 - a) / t_rec)
                f = min(1.0, max(f_min, f))
                self._fat[i] = f
            # 5. torque: sign · τ_max · f · a · FL(θ) · FV(v)
            theta = -q[knee]
            fl = fl_floor + (1.0 - fl_floor) * math.exp(-(((theta - fl_peak) / fl_width) ** 2))
            fv = min(fv_max, max(fv_min, 1.0 - fv_c * sign * qd[knee]))
            t = sign * tau_max * f * a * fl * fv
            self.channel_torque[i] = t
            tau[knee] += t
        self.recruitment = list(self._latched_s)
        self._k = k + 1
        return np.array(tau)

    @staticmethod
    def _recruit1(pw, cur, freq, pw_th, pw_sat, sigmoid, i_ref, i_th, f_ref, f_c) -> float:
        """Scalar form of :meth:`recruit` (item 2)."""
        if pw <= 0.0 or cur < i_th or freq <= 0.0:
            return 0.0
        x = (min(pw, PW_HARDWARE_MAX) * cur / i_ref - pw_th) / (pw_sat - pw_th)
        x = min(1.0, max(0.0, x))
        if sigmoid:
            x = x * x * (3.0 - 2.0 * x)
        ff = (1.0 - math.exp(-freq / f_c)) / (1.0 - math.exp(-f_ref / f_c))
        return x * min(1.5, max(0.0, ff))
