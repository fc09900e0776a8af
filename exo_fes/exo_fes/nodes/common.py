"""Message conversion and parameter helpers shared by the two FES nodes (the one place that touches messages)."""

from __future__ import annotations

import math
from dataclasses import fields

import numpy as np
from exo_common.joints import JOINT_INDEX, JOINT_NAMES, STIM_CHANNELS
from exo_common.node_util import declare

from exo_msgs.msg import JointTorqueCommand, SafetyState, StimulationChannel, StimulationCommand

#: names carried by fes/joint_command: u_κ of (11) per joint, then u_s of (18) per knee
UPPER_NAMES: tuple[str, ...] = JOINT_NAMES + ("left_knee/stiffness", "right_knee/stiffness")
UPPER_SOURCE = "fes"


def stamp_to_sec(stamp) -> float:
    return float(stamp.sec) + 1e-9 * float(stamp.nanosec)


def joint_state_arrays(msg) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """(q, qd, effort) in JOINT_NAMES order from a sensor_msgs/JointState, or None if a joint is missing."""
    q = np.full(4, math.nan)
    qd = np.full(4, math.nan)
    eff = np.full(4, math.nan)
    seen = 0
    for k, name in enumerate(msg.name):
        i = JOINT_INDEX.get(name)
        if i is None:
            continue
        seen += 1
        q[i] = msg.position[k] if k < len(msg.position) else math.nan
        qd[i] = msg.velocity[k] if k < len(msg.velocity) else math.nan
        eff[i] = msg.effort[k] if k < len(msg.effort) else math.nan
    if seen < 4:
        return None
    return q, qd, eff


def upper_command_msg(stamp, u_kappa: np.ndarray, u_s: np.ndarray) -> JointTorqueCommand:
    m = JointTorqueCommand()
    m.header.stamp = stamp
    m.name = list(UPPER_NAMES)
    m.torque = [float(x) for x in (*u_kappa, *u_s)]
    m.source = UPPER_SOURCE
    return m


def parse_upper_command(msg: JointTorqueCommand) -> tuple[np.ndarray, np.ndarray] | str:
    """(u_κ[4], u_s[2]) from fes/joint_command, or an error text."""
    if len(msg.name) != len(msg.torque):
        return f"fes/joint_command: {len(msg.name)} names but {len(msg.torque)} values"
    values = dict(zip(msg.name, msg.torque))
    missing = [n for n in UPPER_NAMES if n not in values]
    if missing:
        return f"fes/joint_command: missing {', '.join(missing)}"
    u = np.array([values[n] for n in UPPER_NAMES], float)
    return u[:4], u[4:]


def stim_msg(stamp, pw: np.ndarray, current: np.ndarray, frequency: np.ndarray, stop: bool) -> StimulationCommand:
    m = StimulationCommand()
    m.header.stamp = stamp
    for i, name in enumerate(STIM_CHANNELS):
        ch = StimulationChannel()
        ch.name = name
        ch.pulse_width = float(pw[i])
        ch.current = float(current[i])
        ch.frequency = float(frequency[i])
        m.channels.append(ch)
    m.stop = bool(stop)
    return m


def torque_msg(stamp, torque: np.ndarray, source: str) -> JointTorqueCommand:
    m = JointTorqueCommand()
    m.header.stamp = stamp
    m.name = list(JOINT_NAMES)
    m.torque = [float(x) for x in torque]
    m.source = source
    return m


def safety_msg(stamp, tripped: bool, limiting: bool, reasons) -> SafetyState:
    m = SafetyState()
    m.header.stamp = stamp
    m.level = SafetyState.ESTOP if tripped else (SafetyState.LIMITING if limiting else SafetyState.OK)
    m.estop_latched = bool(tripped)
    m.reasons = [str(r) for r in reasons][:16]
    return m


#: parameter ranges (lo, hi) for numeric dataclass fields; anything not listed gets [0, 1e6]
RANGES = {"alpha": (1e-6, 1e3), "k1": (1e-9, 1e3), "k6": (1e-9, 1e3), "stiffness_harmonics": (1, 200),
          "watchdog": (1e-4, 10.0), "stim_current": (1.0, 126.0), "stim_frequency": (1.0, 100.0),
          "knee_flexion_min_deg": (-30.0, 30.0), "knee_flexion_max_deg": (30.0, 150.0), "hip_min_deg": (-90.0, 0.0),
          "hip_max_deg": (0.0, 120.0), "tension_min_valid": (-1e3, 0.0), "activation_order": (1, 2)}
CHOICES = {"kin_angle_unit": ("deg", "rad"), "switching": ("sign", "sat"), "k7_form": ("norm", "literal", "abs"),
           "k8_knee_command_unit": ("si", "native"), "stiffness_clock": ("time", "gait"),
           "delay_compensation": ("none", "feedforward"), "topology": ("bidirectional", "cable"),
           "robust_norm": ("joint", "leg")}


def declare_dataclass(node, cls, prefix: str = "", read_only: bool = True) -> dict:
    """Declare one parameter per field of a config dataclass (with descriptor and range); return the values."""
    base = cls()
    out = {}
    for f in fields(cls):
        default = getattr(base, f.name)
        if isinstance(default, tuple):
            continue
        doc = f"{cls.__name__}.{f.name} (see the exo_fes core docstrings and spec/hybrid_fes.md)"
        lo, hi = RANGES.get(f.name, (None, None))
        if lo is None and isinstance(default, (int, float)) and not isinstance(default, bool):
            lo, hi = (0.0, 1e6) if isinstance(default, float) else (0, 1000000)
        out[f.name] = declare(node, prefix + f.name, default, doc, lo=lo, hi=hi, read_only=read_only,
                              choices=CHOICES.get(f.name))
    return out
