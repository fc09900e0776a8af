"""The planar whole-exoskeleton model (WECC spec §3.1-§3.2, App. B-D) built in pinocchio from the shared URDF.

One pinocchio *flight model* (spec §3.2 "How to get these with pinocchio"): a composite root joint
prismatic-x + prismatic-y + revolute-z at the backpack (hip axis), then the four revolute joints, gravity along -y.
Everything else is a projection of it:

- flight (9): ``flight_terms(q7, v7) -> (M_fly, b_fly, g_fly)``;
- single stance (1), (29)-(31): the stance ankle pinned, ``stance_terms(q5, v5, 'left'|'right')``;
- double stance (4)-(8): ``double_stance_terms(q5, v5, alpha)``;
- the other ankle's Jacobian in a stance model (2), (16), (17): ``other_ankle_jacobian(q5, stance)``;
- the simplified per-leg 2x2 models (10), App. C (32)-(34): ``simplified_leg_terms(q5, v5, leg, leg_in_stance)``.

Coordinates: q5 = [theta0, LH, LK, RH, RK] (stance models), q7 = [x0, y0, theta0, LH, LK, RH, RK] (flight model),
signs as in exo_common.joints (hip flexion +, knee flexion -, theta0 = 0 upright, + leaning back).
Generalized gravity is g = dV/dq with y up (spec §10 item 5); b = nle - g (Coriolis/centrifugal).
The apparent rotor inertia is NOT in these M (link-side equations (1), (15)-(17)); ``rotor_matrix()`` gives it for
the places where tau_motor is the actuation (QP (24), identification (14)), spec §3.2 and §10 item 25.

No rclpy here. Hot-path methods reuse pinocchio Data objects and cache the last (q5, v5) pass, so asking for the
left and right stance terms and the Jacobians of the same sample costs one pinocchio pass (the estimator and the
controller of one tick share it when they share the model, as in ControlPipeline). Returned arrays are copies. An
ExoModel is therefore not thread-safe: share one only between callers on one thread (e.g. nodes on one
single-threaded executor).
"""

from __future__ import annotations

import math
import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

#: the URDF's fixed joints that carry the per-subject link lengths (config/urdf/exo.urdf header).
_THIGH_JOINT = "{leg}_thigh_length"
_SHANK_JOINT = "{leg}_shank_length"
_ANKLE_FRAME = "{leg}_ankle"
_LEGS = ("left", "right")
#: q5 indices of each leg's [hip, knee]
LEG_COORDS: dict[str, tuple[int, int]] = {"left": (1, 2), "right": (3, 4)}


class ModelError(ValueError):
    """The URDF or a model argument is unusable."""


def default_urdf_path() -> Path:
    """config/urdf/exo.urdf: the installed ``exo_config`` share first, else the repository's sources."""
    try:
        from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

        try:
            p = Path(get_package_share_directory("exo_config")) / "urdf" / "exo.urdf"
            if p.is_file():
                return p
        except (PackageNotFoundError, ValueError, KeyError):
            pass
    except ImportError:  # ament_index_python not installed: source-only use
        pass
    candidates = []
    if os.environ.get("EXO_ROOT"):
        candidates.append(Path(os.environ["EXO_ROOT"]) / "config" / "urdf" / "exo.urdf")
    candidates.append(Path(__file__).resolve().parents[3] / "config" / "urdf" / "exo.urdf")
    for p in candidates:
        if p.is_file():
            return p
    raise ModelError("exo.urdf not found: neither the exo_config share nor <repo>/config/urdf/exo.urdf exists "
                     "(build the workspace with ros_ws/setup.sh, or pass path=)")


def _set_length(robot: ET.Element, joint_name: str, length: float) -> None:
    """Scale the origin of the fixed joint ``joint_name`` to ``length`` (keeps the URDF's direction)."""
    for j in robot.iter("joint"):
        if j.get("name") == joint_name:
            origin = j.find("origin")
            if origin is None:
                raise ModelError(f"URDF joint '{joint_name}' has no <origin>")
            xyz = np.array([float(s) for s in origin.get("xyz", "0 0 0").split()])
            n = float(np.linalg.norm(xyz))
            direction = xyz / n if n > 0 else np.array([0.0, -1.0, 0.0])
            origin.set("xyz", " ".join(f"{c:.9g}" for c in direction * length))
            return
    raise ModelError(f"URDF has no joint '{joint_name}' (needed to set the link length)")


def _pair(value, name: str) -> tuple[float, float]:
    arr = np.broadcast_to(np.asarray(value, dtype=float), (2,))
    if not np.all(np.isfinite(arr)) or np.any(arr <= 0.05) or np.any(arr > 1.0):
        raise ModelError(f"{name} = {value}: need two finite lengths in (0.05, 1.0] m (left, right)")
    return float(arr[0]), float(arr[1])


@dataclass(frozen=True, slots=True)
class FlightPass:
    """One pinocchio pass at (q5, v5) with the base at rest and at the origin (b_fly, the drifts and the Jacobians
    do not depend on the base position or linear velocity in the plane). Arrays are owned (copies)."""

    M: np.ndarray       # (7, 7) M_fly, symmetric
    b: np.ndarray       # (7,) b_fly = nle - g
    g: np.ndarray       # (7,) g_fly = dV/dq
    J_left: np.ndarray  # (2, 5) theta columns of the left-ankle Jacobian (world x, y rows): J-hat_l
    J_right: np.ndarray  # (2, 5) J-hat_r
    a_left: np.ndarray  # (2,) left-ankle drift acceleration J-dot_l v (classical, q-ddot = 0)
    a_right: np.ndarray  # (2,)
    p_left: np.ndarray  # (2,) left-ankle position relative to the hip axis (world-aligned)
    p_right: np.ndarray  # (2,)


class _Kinematics:
    """Ankle Jacobians (theta columns, world x/y rows) and drifts of one configuration, read on demand from a forward
    pass kept in its own pinocchio Data (single stance needs one ankle only). Valid until the model's next pass."""

    __slots__ = ("_model", "_data", "_frames", "_J", "_a")

    def __init__(self, model, data, frames: tuple[int, int]) -> None:
        self._model, self._data, self._frames = model, data, frames
        self._J: list = [None, None]
        self._a: list = [None, None]

    def _leg(self, i: int) -> None:
        m, d, fid = self._model, self._data, self._frames[i]
        lwa = pin.LOCAL_WORLD_ALIGNED
        # getFrameJacobian returns a fresh 6x7 array, so the view owns its data (same values as
        # computeFrameJacobian, bit for bit)
        self._J[i] = pin.getFrameJacobian(m, d, fid, lwa)[:2, 2:]
        self._a[i] = pin.getFrameClassicalAcceleration(m, d, fid, lwa).linear[:2]

    @property
    def J_left(self) -> np.ndarray:
        if self._J[0] is None:
            self._leg(0)
        return self._J[0]

    @property
    def J_right(self) -> np.ndarray:
        if self._J[1] is None:
            self._leg(1)
        return self._J[1]

    @property
    def a_left(self) -> np.ndarray:
        if self._a[0] is None:
            self._leg(0)
        return self._a[0]

    @property
    def a_right(self) -> np.ndarray:
        if self._a[1] is None:
            self._leg(1)
        return self._a[1]


def _build(urdf_text: str, lengths: dict[str, tuple[float, float]], keep_mass: tuple[str, ...] | None):
    robot = ET.fromstring(urdf_text)
    for i, leg in enumerate(_LEGS):
        _set_length(robot, _THIGH_JOINT.format(leg=leg), lengths["thigh"][i])
        _set_length(robot, _SHANK_JOINT.format(leg=leg), lengths["shank"][i])
    root = pin.JointModelComposite(3)
    root.addJoint(pin.JointModelPX())
    root.addJoint(pin.JointModelPY())
    root.addJoint(pin.JointModelRZ())
    model = pin.buildModelFromXML(ET.tostring(robot, encoding="unicode"), root)
    expected = ["universe", "root_joint", "left_hip", "left_knee", "right_hip", "right_knee"]
    if list(model.names) != expected or model.nq != 7 or model.nv != 7:
        raise ModelError(f"URDF must give the joints {expected[2:]} in this order under the backpack "
                         f"(got {list(model.names)[2:]}, nv={model.nv})")
    model.gravity.linear = np.array([0.0, -9.81, 0.0])
    if keep_mass is not None:
        # App. C (32)-(34): the simplified models keep only one leg's links (spec §3.2 item 7)
        keep = {f"{leg}_{j}" for leg in keep_mass for j in ("hip", "knee")}
        for jid in range(1, model.njoints):
            if model.names[jid] not in keep:
                model.inertias[jid] = pin.Inertia.Zero()
    return model


class ExoModel:
    """Planar exoskeleton model: the flight model (9) and its stance projections, App. B (29)-(31)."""

    def __init__(self, urdf_text: str, thigh_length=(0.39, 0.39), shank_length=(0.40, 0.40),
                 rotor_inertia: float = 1.87, source: str = "<string>"):
        if not np.isfinite(rotor_inertia) or rotor_inertia < 0:
            raise ModelError(f"rotor_inertia = {rotor_inertia}: must be finite and >= 0 kg m^2")
        lengths = {"thigh": _pair(thigh_length, "thigh_length"), "shank": _pair(shank_length, "shank_length")}
        try:
            self.model = _build(urdf_text, lengths, None)
            self._leg_models = {leg: _build(urdf_text, lengths, (leg,)) for leg in _LEGS}
        except ET.ParseError as exc:
            raise ModelError(f"URDF {source}: not valid XML ({exc})") from exc
        self.source = source
        self.thigh_length = lengths["thigh"]
        self.shank_length = lengths["shank"]
        self.rotor_inertia = float(rotor_inertia)
        self.gravity = 9.81
        self.data = self.model.createData()
        self._kin_data = self.model.createData()   # the forward pass the ankle kinematics are read from
        self._pos_data = self.model.createData()
        self._leg_data = {leg: m.createData() for leg, m in self._leg_models.items()}
        self._frames = {leg: self.model.getFrameId(_ANKLE_FRAME.format(leg=leg)) for leg in _LEGS}
        for leg, fid in self._frames.items():
            if fid >= self.model.nframes:
                raise ModelError(f"URDF {source}: no link '{_ANKLE_FRAME.format(leg=leg)}'")
        self.total_mass = float(pin.computeTotalMass(self.model))
        self._q7 = np.zeros(7)
        self._v7 = np.zeros(7)
        self._zero7 = np.zeros(7)
        self._acc7 = np.zeros(7)
        self._leg_q7, self._leg_v7, self._leg_a7 = np.zeros(7), np.zeros(7), np.zeros(7)
        self._cache_key: tuple[bytes, bytes] | None = None
        self._kin_cache: _Kinematics | None = None
        self._mass_cache: np.ndarray | None = None    # M of the flight model at the cached configuration
        self._dyn_cache: tuple[np.ndarray, np.ndarray] | None = None   # (b, g) of the flight model
        self._bias_left: np.ndarray | None = None   # stance_bias of the cached configuration, per stance
        self._bias_right: np.ndarray | None = None
        self._frame_left, self._frame_right = self._frames["left"], self._frames["right"]
        self._leg_cache: dict[str, tuple] = {}   # leg -> (key, b + g, Jc, M, b, g) of the last leg pass
        self._leg_idx = {leg: [2 + c for c in LEG_COORDS[leg]] for leg in _LEGS}
        self._leg_T = {leg: np.zeros((7, 2)) for leg in _LEGS}
        for leg, T in self._leg_T.items():
            i, k = LEG_COORDS[leg]
            T[2 + i, 0] = 1.0
            T[2 + k, 1] = 1.0
        # T_s = [[-J-hat_s], [I5]] (spec §3.2 item 5), lower block fixed
        self._T_left = np.vstack((np.zeros((2, 5)), np.eye(5)))
        self._T_right = np.vstack((np.zeros((2, 5)), np.eye(5)))

    # ---------------------------------------------------------------- construction
    @classmethod
    def from_urdf(cls, path: str | os.PathLike | None = None, thigh_length=(0.39, 0.39), shank_length=(0.40, 0.40),
                  rotor_inertia: float = 1.87) -> "ExoModel":
        """Load config/urdf/exo.urdf (path None: the installed exo_config share, else the repository's file),
        set the per-subject link lengths (left, right) [m] and the apparent rotor inertia [kg m^2]."""
        p = Path(path) if path else default_urdf_path()
        try:
            text = p.read_text()
        except OSError as exc:
            raise ModelError(f"cannot read URDF {p}: {exc}") from exc
        return cls(text, thigh_length, shank_length, rotor_inertia, source=str(p))

    # ---------------------------------------------------------------- flight model (9)
    def flight_terms(self, q7, v7) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(9): M_fly (7x7), b_fly (7), g_fly (7) at the flight coordinates q7 and velocities v7."""
        q = np.asarray(q7, dtype=float)
        v = np.asarray(v7, dtype=float)
        m, d = self.model, self.data
        M = pin.crba(m, d, q)
        M = 0.5 * (M + M.T)
        g = pin.computeGeneralizedGravity(m, d, q).copy()
        b = pin.nonLinearEffects(m, d, q, v) - g
        return M, b, g

    def _kin(self, q5, v5) -> _Kinematics:
        """Kinematics at (q5, v5), base at the origin and at rest: ankle Jacobians, positions, drifts (cached).

        The cache holds one configuration: the gait machine, the estimator and the controller of one tick ask for
        the same (q5, v5) and share one pinocchio pass (the key is the bytes of q5 and v5, so any change misses)."""
        if type(q5) is not np.ndarray or q5.dtype != np.float64:
            q5 = np.asarray(q5, dtype=float)
        if type(v5) is not np.ndarray or v5.dtype != np.float64:
            v5 = np.asarray(v5, dtype=float)
        if q5.shape != (5,) or v5.shape != (5,):
            raise ModelError(f"q5 and v5 must have 5 entries [theta0, LH, LK, RH, RK] (got {q5.shape}, {v5.shape})")
        key = (q5.tobytes(), v5.tobytes())
        if key == self._cache_key:
            return self._kin_cache
        m, d = self.model, self._kin_data
        q, v = self._q7, self._v7
        q[2:] = q5
        v[2:] = v5
        # one forward pass (q, v, q-ddot = 0) serves the joint Jacobians and the drifts of both ankles; its own Data,
        # so the dynamics passes on self.data cannot disturb what _Kinematics reads later
        pin.forwardKinematics(m, d, q, v, self._zero7)
        pin.computeJointJacobians(m, d)
        self._kin_cache = _Kinematics(m, d, (self._frame_left, self._frame_right))
        self._cache_key = key
        self._mass_cache = None
        self._dyn_cache = None
        self._bias_left = self._bias_right = None
        return self._kin_cache

    def _mass(self, q5, v5) -> tuple[_Kinematics, np.ndarray]:
        """(kinematics, M_fly) at (q5, v5): one crba per configuration (cached)."""
        k = self._kin(q5, v5)
        M = self._mass_cache
        if M is None:
            # pinocchio's Python crba returns M with the lower triangle copied from the upper: exactly symmetric,
            # so 0.5 (M + M') would be M bit for bit; a copy suffices (data.M is reused by the next call)
            M = self._mass_cache = pin.crba(self.model, self.data, self._q7).copy()
        return k, M

    def _dynamics(self, q5, v5) -> tuple[_Kinematics, np.ndarray, np.ndarray, np.ndarray]:
        """(kinematics, M_fly, b_fly, g_fly) at (q5, v5), one crba/gravity/nle pass per configuration (cached)."""
        k, M = self._mass(q5, v5)
        dyn = self._dyn_cache
        if dyn is None:
            m, d = self.model, self.data
            q = self._q7
            g = pin.computeGeneralizedGravity(m, d, q).copy()
            b = pin.nonLinearEffects(m, d, q, self._v7) - g
            dyn = self._dyn_cache = (b, g)
        return k, M, dyn[0], dyn[1]

    def _pass(self, q5, v5) -> FlightPass:
        k, M, b, g = self._dynamics(q5, v5)
        pl, pr = self._positions(q5)
        return FlightPass(M.copy(), b.copy(), g.copy(), k.J_left.copy(), k.J_right.copy(), k.a_left.copy(),
                          k.a_right.copy(), pl, pr)

    def flight_pass(self, q5, v5) -> FlightPass:
        """All flight-model quantities at (q5, v5) with the base at rest (spec §3.2 steps 2-4)."""
        return self._pass(q5, v5)

    def stance_bias(self, q5, v5, stance: str) -> np.ndarray:
        """b_i + g_i (5) of the ``stance`` model, the fast path of the estimator (15)-(17)."""
        if stance != "left" and stance != "right":
            self._check_leg(stance)
        return self._stance_bias(self._kin(q5, v5), stance == "left").copy()

    def _stance_bias(self, k: _Kinematics, left: bool) -> np.ndarray:
        """b_s + g_s of the cached configuration (read-only, shared by the estimator and the controller).

        One RNEA with the base acceleration that keeps the ankle still at q-ddot = 0 gives
        h = b_fly + g_fly - M_fly[:, :2] a_s, and b_s + g_s = T_s' h (spec §3.2 item 5)."""
        out = self._bias_left if left else self._bias_right
        if out is None:
            J, a = (k.J_left, k.a_left) if left else (k.J_right, k.a_right)
            acc = self._acc7
            acc[:2] = -a
            h = pin.rnea(self.model, self.data, self._q7, self._v7, acc)
            out = h[2:] - np.dot(J.T, h[:2])
            if left:
                self._bias_left = out
            else:
                self._bias_right = out
        return out

    # ---------------------------------------------------------------- stance models (1), (29)-(31)
    @staticmethod
    def _check_leg(stance: str) -> str:
        if stance not in _LEGS:
            raise ModelError(f"stance/leg must be 'left' or 'right' (got {stance!r})")
        return stance

    def _project_mass(self, k: _Kinematics, M_fly: np.ndarray, stance: str) -> np.ndarray:
        # spec §3.2 item 5: T_s = [[-J-hat_s], [I5]]; M_s = T'MT (29), symmetrized against round-off
        if stance == "left":
            J, T = k.J_left, self._T_left
        else:
            J, T = k.J_right, self._T_right
        np.negative(J, out=T[:2, :])
        M = np.dot(np.dot(T.T, M_fly), T)
        return 0.5 * (M + M.T)

    def _project(self, k: _Kinematics, M_fly: np.ndarray, b_fly: np.ndarray, g_fly: np.ndarray, stance: str
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        # spec §3.2 item 5: g_s = T'g (39), b_s = T'(b - M[:, :2] a_s), with T_s as set by _project_mass
        M = self._project_mass(k, M_fly, stance)
        a, T = (k.a_left, self._T_left) if stance == "left" else (k.a_right, self._T_right)
        Tt = T.T
        g = np.dot(Tt, g_fly)
        b = np.dot(Tt, b_fly - np.dot(M_fly[:, :2], a))
        return M, b, g

    def stance_mass_bias(self, q5, v5, stance: str) -> tuple[np.ndarray, np.ndarray]:
        """(M_i, b_i + g_i) of the single-stance model: what the QP (24) needs, without the separate gravity and
        Coriolis passes (b_i + g_i is the estimator's stance_bias of the same configuration, computed once)."""
        if stance != "left" and stance != "right":
            self._check_leg(stance)
        k, M = self._mass(q5, v5)
        return self._project_mass(k, M, stance), self._stance_bias(k, stance == "left").copy()

    def double_stance_mass_bias(self, q5, v5, alpha: float) -> tuple[np.ndarray, np.ndarray]:
        """(M_ds, b_ds + g_ds) (4)-(7), alpha clipped to [0, 1], as stance_mass_bias for double stance."""
        a = float(alpha)
        if not math.isfinite(a):
            raise ModelError(f"alpha = {alpha}: must be finite")
        a = min(max(a, 0.0), 1.0)
        k, M = self._mass(q5, v5)
        c = 1 - a
        return (a * self._project_mass(k, M, "left") + c * self._project_mass(k, M, "right"),
                a * self._stance_bias(k, True) + c * self._stance_bias(k, False))

    def stance_terms(self, q5, v5, stance: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(1), (29)-(31): M_i (5x5), b_i (5), g_i (5) of the single-stance model, the ``stance`` ankle pinned."""
        if stance != "left" and stance != "right":
            self._check_leg(stance)
        return self._project(*self._dynamics(q5, v5), stance)

    def double_stance_terms(self, q5, v5, alpha: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(4)-(7): M_ds, b_ds, g_ds = alpha * X_ls + (1 - alpha) * X_rs; alpha (8) clipped to [0, 1]."""
        a = float(alpha)
        if not math.isfinite(a):
            raise ModelError(f"alpha = {alpha}: must be finite")
        a = min(max(a, 0.0), 1.0)
        dyn = self._dynamics(q5, v5)
        Ml, bl, gl = self._project(*dyn, "left")
        Mr, br, gr = self._project(*dyn, "right")
        c = 1 - a
        return a * Ml + c * Mr, a * bl + c * br, a * gl + c * gr

    def other_ankle_jacobian(self, q5, stance: str) -> np.ndarray:
        """(2), (16), (17): Jacobian (2x5) of the other ankle's position in the ``stance`` model (spec §3.2 item 6):
        J_r^(ls) = J-hat_r - J-hat_l, J_l^(rs) = J-hat_l - J-hat_r."""
        if stance != "left" and stance != "right":
            self._check_leg(stance)
        k = self._kin_at(q5)
        return k.J_right - k.J_left if stance == "left" else k.J_left - k.J_right

    def _kin_at(self, q5) -> _Kinematics:
        """The kinematics of the cached pass when its q5 matches (Jacobians do not depend on v), else a pass at
        rest."""
        if type(q5) is not np.ndarray or q5.dtype != np.float64:
            q5 = np.asarray(q5, dtype=float)
        key = self._cache_key
        if key is not None and key[0] == q5.tobytes():
            return self._kin_cache
        return self._kin(q5, np.zeros(5))

    def ankle_jacobians(self, q5) -> tuple[np.ndarray, np.ndarray]:
        """J-hat_l, J-hat_r (2x5): the theta columns of the flight-model ankle Jacobians (App. D, (39)-(43))."""
        k = self._kin_at(q5)
        return k.J_left.copy(), k.J_right.copy()

    def _positions(self, q5) -> tuple[np.ndarray, np.ndarray]:
        q5 = np.asarray(q5, dtype=float)
        if q5.shape != (5,):
            raise ModelError(f"q5 must have 5 entries [theta0, LH, LK, RH, RK] (got {q5.shape})")
        q = np.zeros(7)
        q[2:] = q5
        d = self._pos_data
        pin.framesForwardKinematics(self.model, d, q)
        return (d.oMf[self._frames["left"]].translation[:2].copy(),
                d.oMf[self._frames["right"]].translation[:2].copy())

    def ankle_positions(self, q5, stance: str) -> tuple[np.ndarray, np.ndarray]:
        """(left, right) ankle positions [x, y] in m with the ``stance`` ankle at the origin (world axes)."""
        self._check_leg(stance)
        pl, pr = self._positions(q5)
        origin = pl if stance == "left" else pr
        return pl - origin, pr - origin

    def hip_position(self, q5, stance: str) -> np.ndarray:
        """Hip-axis (backpack origin) position [x, y] with the ``stance`` ankle at the origin."""
        self._check_leg(stance)
        pl, pr = self._positions(q5)
        return -(pl if stance == "left" else pr)

    # ---------------------------------------------------------------- simplified per-leg models (10), App. C
    def _leg_pass(self, q5, v5, leg: str, leg_in_stance: bool, need_mass: bool):
        """(M, b, g) (or (None, b + g, None)) of one leg's 2R chain, cached per leg for the last (q5, v5, phase):
        the estimate (20) and the simplified controller of one tick share one pinocchio pass per leg."""
        if leg != "left" and leg != "right":
            self._check_leg(leg)
        if type(q5) is not np.ndarray or q5.dtype != np.float64:
            q5 = np.asarray(q5, dtype=float)
        if type(v5) is not np.ndarray or v5.dtype != np.float64:
            v5 = np.asarray(v5, dtype=float)
        if q5.shape != (5,) or v5.shape != (5,):
            raise ModelError("q5 and v5 must have 5 entries [theta0, LH, LK, RH, RK]")
        key = (q5.tobytes(), v5.tobytes(), bool(leg_in_stance))
        cached = self._leg_cache.get(leg)
        if cached is None or cached[0] != key:
            cached = self._leg_bias_pass(q5, v5, leg, bool(leg_in_stance), key)
        if not need_mass:
            return None, cached[1], None
        if cached[3] is None:
            cached = self._leg_mass_pass(q5, leg, cached)
        return cached[3], cached[4], cached[5]

    def _leg_bias_pass(self, q5, v5, leg: str, leg_in_stance: bool, key: tuple) -> tuple:
        i, k = LEG_COORDS[leg]
        stance = leg if leg_in_stance else ("right" if leg == "left" else "left")
        m, d = self._leg_models[leg], self._leg_data[leg]
        q, v, acc = self._leg_q7, self._leg_v7, self._leg_a7
        q[2:] = q5
        v[:] = 0.0
        v[2 + i] = v5[i]  # only the leg's own coordinates move (theta0 as the gravity reference only)
        v[2 + k] = v5[k]
        fid = self._frames[stance]
        idx = self._leg_idx[leg]
        Jc = pin.computeFrameJacobian(m, d, q, fid, pin.LOCAL_WORLD_ALIGNED)[:2, idx]
        pin.forwardKinematics(m, d, q, v, self._zero7)
        acc[:2] = -pin.getFrameClassicalAcceleration(m, d, fid, pin.LOCAL_WORLD_ALIGNED).linear[:2]
        h = pin.rnea(m, d, q, v, acc)  # b + g - M[:, :2] a_s, as in stance_bias
        bg = h[idx] - np.dot(Jc.T, h[:2])
        cached = (key, bg, Jc, None, None, None)
        self._leg_cache[leg] = cached
        return cached

    def _leg_mass_pass(self, q5, leg: str, cached: tuple) -> tuple:
        key, bg, Jc = cached[:3]
        m, d = self._leg_models[leg], self._leg_data[leg]
        q = self._leg_q7
        q[2:] = q5
        idx = self._leg_idx[leg]
        g = pin.computeGeneralizedGravity(m, d, q)
        gs = g[idx] - np.dot(Jc.T, g[:2])
        # crba's Python binding fills the lower triangle from the upper: M is exactly symmetric (no 0.5 (M + M'))
        M = pin.crba(m, d, q)
        Tc = self._leg_T[leg]  # the leg's two columns of T_s = [[-J-hat_s], [I5]] (identity rows fixed)
        np.negative(Jc, out=Tc[:2])
        cached = (key, bg, Jc, np.dot(np.dot(Tc.T, M), Tc), bg - gs, gs)
        self._leg_cache[leg] = cached
        return cached

    def simplified_leg_terms(self, q5, v5, leg: str, leg_in_stance: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """App. C (32)-(34): M (2x2), b (2), g (2) of one leg as its own 2R chain (spec §3.2 item 7).

        Only that leg's links have mass and only its two coordinates move (theta0 enters as the gravity reference).
        Stance leg: its own ankle pinned (inverted 2R chain). Swing leg: the other ankle pinned, so the hip is fixed
        (a pendulum hanging from the hip).
        """
        M, b, g = self._leg_pass(q5, v5, leg, leg_in_stance, True)
        return M.copy(), b.copy(), g.copy()

    def simplified_leg_bias(self, q5, v5, leg: str, leg_in_stance: bool) -> np.ndarray:
        """b + g (2) of simplified_leg_terms, the fast path of the estimate (20)."""
        return self._leg_pass(q5, v5, leg, leg_in_stance, False)[1].copy()

    # ---------------------------------------------------------------- actuation
    def rotor_matrix(self) -> np.ndarray:
        """G on the joint diagonal (5x5, zero for theta0): add to M where tau_motor is the actuation (QP (24), (14))."""
        return np.diag([0.0] + [self.rotor_inertia] * 4)

    def __repr__(self) -> str:
        return (f"ExoModel(source={self.source!r}, thigh={self.thigh_length}, shank={self.shank_length}, "
                f"rotor_inertia={self.rotor_inertia}, mass={self.total_mass:.2f} kg)")
