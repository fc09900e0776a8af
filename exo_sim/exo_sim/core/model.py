"""The plant's own pinocchio model of the planar exoskeleton (the simulator never borrows the estimator's model).

Planar floating base as one JointModelComposite (prismatic x, prismatic y, revolute z: nq = nv = 3, WECC spec
§3.2 / ENV.md), gravity along -y, then the URDF's four revolute joints in depth-first order. Per-subject link
lengths are applied by editing the ``<leg>_thigh_length`` / ``<leg>_shank_length`` fixed-joint origins before
parsing (see the URDF comment). Plant/model mismatch scales every body's mass and rotational inertia
(``mass_factor``) and every CoM offset (``com_factor``) after parsing.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin
from exo_common.joints import JOINT_NAMES

LEGS = ("left", "right")
NQ = 7  # [x0, y0, theta0, LH, LK, RH, RK]


def urdf_with_lengths(urdf_text: str, thigh: tuple[float, float], shank: tuple[float, float]) -> str:
    """URDF text with the per-subject thigh/shank lengths written into the length fixed joints."""
    root = ET.fromstring(urdf_text)
    found = set()
    for j in root.iter("joint"):
        name = j.get("name", "")
        for i, leg in enumerate(LEGS):
            for part, lengths in (("thigh", thigh), ("shank", shank)):
                if name == f"{leg}_{part}_length":
                    origin = j.find("origin")
                    if origin is None:
                        raise ValueError(f"URDF joint {name} has no <origin>")
                    origin.set("xyz", f"0 {-float(lengths[i]):.9g} 0")
                    found.add(name)
    need = {f"{leg}_{part}_length" for leg in LEGS for part in ("thigh", "shank")}
    if found != need:
        raise ValueError(f"URDF lacks the length joints {sorted(need - found)}")
    return ET.tostring(root, encoding="unicode")


@dataclass(frozen=True, slots=True)
class PlantModel:
    """pinocchio model + frame ids of the ankles and the masses the checks need."""

    model: pin.Model
    ankle_frames: tuple[int, int]        # left, right ankle frame ids (contact points)
    total_mass: float                    # [kg]
    joint_v_index: tuple[int, ...]       # velocity index of LH, LK, RH, RK (3..6)


def build_plant_model(urdf_path: str | Path, thigh: tuple[float, float], shank: tuple[float, float],
                      gravity: float = 9.81, mass_factor: float = 1.0, com_factor: float = 1.0,
                      extra_shank: tuple[float, float, float] | None = None) -> PlantModel:
    """Build the 7-DOF planar flight model.

    ``extra_shank`` = (mass, CoM distance below the knee, inertia about the CoM) rigidly added to both shank
    bodies: the person's passive shank in the "passive_leg" mode (its gravity and inertia then come from the
    dynamics).
    """
    text = urdf_with_lengths(Path(urdf_path).read_text(), thigh, shank)
    base = pin.JointModelComposite()
    base.addJoint(pin.JointModelPX())
    base.addJoint(pin.JointModelPY())
    base.addJoint(pin.JointModelRZ())
    model = pin.buildModelFromXML(text, base)
    if model.nq != NQ or model.nv != NQ:
        raise ValueError(f"expected a 7-DOF planar model, got nq={model.nq}, nv={model.nv}")
    names = tuple(model.names[2:])
    if names != JOINT_NAMES:
        raise ValueError(f"URDF joints {names} do not match the joint order {JOINT_NAMES}")
    model.gravity.linear[:] = (0.0, -float(gravity), 0.0)
    for jid in range(1, model.njoints):
        ine = model.inertias[jid]
        m = ine.mass * mass_factor
        c = np.array(ine.lever) * com_factor
        # rotational inertia about the CoM, scaled with the mass (same shape)
        i_com = np.array(ine.inertia) * mass_factor
        model.inertias[jid] = pin.Inertia(m, c, i_com)
    if extra_shank is not None and extra_shank[0] > 0.0:
        m_h, c_h, i_h = extra_shank
        for leg in LEGS:
            jid = model.getJointId(f"{leg}_knee")
            add = pin.Inertia(m_h, np.array([0.0, -c_h, 0.0]), np.diag([1e-4, 1e-4, i_h]))
            model.inertias[jid] = model.inertias[jid] + add
    ankles = (model.getFrameId("left_ankle"), model.getFrameId("right_ankle"))
    total = float(sum(model.inertias[j].mass for j in range(1, model.njoints)))
    jv = tuple(int(model.joints[model.getJointId(n)].idx_v) for n in JOINT_NAMES)
    return PlantModel(model, ankles, total, jv)
