"""The UB Hand 3 as validated data, and the geometry every user of it shares.

The numbers live in ``ubhand_description/data/ub_hand3.yaml`` (layout and frames are
documented there). :func:`load_hand` turns a file into a :class:`HandDescription`,
refusing unknown keys, wrong types, non-physical values and inconsistent wiring (a tendon
on a locked joint, an actuated joint without tendon, a coupling to a missing joint, a
thumb hinge its tendons cannot bend both ways).

Geometry (no ROS, SI units). The hand has ``J`` independent joints (A and A3), ``M``
joints in all (independent, coupled, locked) and ``T`` tendons, one motor each:

* ``q_all = C @ q`` (C: (M, J)): coupled joints follow their medial joint, locked ones
  stay at 0;
* each tendon bends by ``phi = N @ q`` (N: (T, J), the tendons' weights) and its
  displacement at the hinge is eq. (2.1); eq. (2.2) inverts it (re-derived below);
* the moment arm ``rho = dh/dphi``; joint torques ``tau = N.T @ (rho * f)`` for tendon
  tensions f (virtual work), which is eq. (2.7)'s ``F_h = J_t^T tau`` read backwards,
  with ``J_t = dq/dh``;
* fingertips from the Denavit-Hartenberg chains, with their position Jacobians.

Eq. (2.2) as printed, theta = -theta0 + arccos[((h0 - h)^2 - r^2 - d^2) / (2 r d)], is not
the inverse of (2.1): from (2.1), (h0 - h)^2 = r^2 + d^2 - 2 r d cos(theta0 - theta), so
``theta = theta0 - arccos[(r^2 + d^2 - (h0 - h)^2) / (2 r d)]`` on theta0 - theta in
(0, pi), where (2.1) is monotonic. The printed form equals it only for theta0 = pi/2.

The functions on arrays below use only what numba compiles, so the plant compiles the same
code (``ubhand_description.models.hand``) that the kinematics task runs in numpy.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from .validation import ConfigError, Field, file_identity, load_yaml_file, validate

MOBILITIES = ("A", "L", "C", "A3")
FINGER_JOINTS = 4
TOP_KEYS = ("name", "actuation", "tendon", "hinge_defaults", "tendon_defaults", "fingers")
_POS = dict(kind="float", positive=True)
ACTUATION_SCHEMA = {
    "pulley_radius": Field(**_POS, doc="R of h = R theta_m [m]"),
    "tendon_force_max": Field(**_POS, doc="largest tendon tension [N]"),
    "closing_time": Field(**_POS, doc="time to close a finger joint through 90 degrees [s]"),
    "motor_stall_force": Field(**_POS, doc="motor stall torque / R [N]"),
    "motor_no_load_speed": Field(**_POS, doc="motor no-load speed * R [m/s]"),
    "motor_mass": Field(**_POS, doc="motor inertia / R^2 [kg]"),
    "motor_damping": Field("float", low=0.0, doc="[N s/m]"),
}
TENDON_SCHEMA = {
    "stiffness": Field(**_POS, doc="each half of the tendon [N/m]"),
    "mass": Field(**_POS, doc="tendon macro element [kg]"),
    "damping": Field("float", low=0.0, doc="tendon-sheath viscous friction [N s/m]"),
    "friction": Field("float", low=0.0, doc="tendon-sheath Coulomb coefficient mu"),
    "bristle_stiffness": Field(**_POS, doc="Dahl sigma [N/m]"),
}
HINGE_SCHEMA = {
    "stiffness": Field(**_POS, doc="hinge spring K_e [N m/rad]"),
    "damping": Field("float", low=0.0, doc="hinge damping [N m s/rad]"),
    "inertia": Field(**_POS, doc="phalanx inertia about the hinge [kg m^2]"),
    "limit_stiffness": Field(**_POS, doc="stop beyond the range [N m/rad]"),
}
ROUTING_SCHEMA = {
    "r": Field(**_POS, doc="hinge geometry r of eq. (2.1) [m]"),
    "d": Field(**_POS, doc="hinge geometry d of eq. (2.1) [m]"),
    "theta0": Field("float", low=0.0, high=math.pi, doc="theta_0 of eq. (2.1) [rad]"),
    "h0": Field("float", low=0.0, doc="h_0 of eq. (2.1) [m]"),
    "sheath_angle": Field("float", low=0.0, doc="total bending of the sheath [rad]"),
}
FINGER_KEYS = ("base", "joints", "tendons")
BASE_SCHEMA = {
    "xyz": Field("float_list", length=3, doc="finger base position in the hand frame [m]"),
    "rpy": Field("float_list", length=3, doc="finger base orientation [rad]"),
}
JOINT_SCHEMA = {
    "mobility": Field("str", choices=MOBILITIES, doc="Table 2.1"),
    "dh": Field("float_list", length=4, doc="[a, alpha, d, theta] [m, rad, m, rad]"),
    "range": Field("float_list", length=2, doc="[lower, upper] [rad]"),
    "coupled_to": Field("str", default="", doc="C joints: the joint it follows"),
    "ratio": Field("float", default=1.0, doc="C joints: q = ratio * q_coupled_to"),
    **{key: Field(spec.kind, default=None, low=spec.low, positive=spec.positive, doc=spec.doc)
       for key, spec in HINGE_SCHEMA.items()},
}
TENDON_ENTRY_SCHEMA = {     # besides 'weights', checked by hand (a mapping)
    **{key: Field(spec.kind, default=None, low=spec.low, high=spec.high,
                  positive=spec.positive, doc=spec.doc) for key, spec in ROUTING_SCHEMA.items()},
}


@dataclass(frozen=True)
class HandJoint:
    """One joint of a finger.

    Attributes
    ----------
    name : str
        ``<prefix><finger>_<joint>``.
    finger : str
        The finger's name (with prefix).
    mobility : str
        ``A``, ``L``, ``C`` or ``A3`` (Table 2.1).
    dh : tuple of 4 floats
        a [m], alpha [rad], d [m], theta offset [rad].
    lower, upper : float
        Range [rad].
    coupled_to : str
        Full name of the joint a C joint follows ('' otherwise).
    ratio : float
        q = ratio * q_coupled_to for a C joint.
    stiffness, damping, inertia, limit_stiffness : float
        Hinge spring [N m/rad], damping [N m s/rad], inertia [kg m^2], stop [N m/rad].
    """

    name: str
    finger: str
    mobility: str
    dh: tuple[float, float, float, float]
    lower: float
    upper: float
    coupled_to: str
    ratio: float
    stiffness: float
    damping: float
    inertia: float
    limit_stiffness: float

    @property
    def independent(self) -> bool:
        """Moved by its own tendon(s): A or A3."""
        return self.mobility in ("A", "A3")


@dataclass(frozen=True)
class HandTendon:
    """One tendon and its motor (the actuator of the same name).

    Attributes
    ----------
    name : str
        ``<prefix><finger>_<tendon>_tendon``; also the name of its motor (the actuator).
    finger : str
        The finger's name (with prefix).
    weights : tuple of (joint name, weight)
        phi = sum(weight * q_joint) over the independent joints it bends.
    r, d, theta0, h0 : float
        Eq. (2.1) [m, m, rad, m].
    sheath_angle : float
        Total bending of its sheath [rad].
    """

    name: str
    finger: str
    weights: tuple[tuple[str, float], ...]
    r: float
    d: float
    theta0: float
    h0: float
    sheath_angle: float


@dataclass(frozen=True)
class Finger:
    """A finger: base frame, its joints in chain order, its tendons."""

    name: str
    base: np.ndarray              # (4, 4) homogeneous transform, hand frame <- finger base
    joints: tuple[HandJoint, ...]
    tendons: tuple[HandTendon, ...]

    @property
    def dh(self) -> np.ndarray:
        """The chain's Denavit-Hartenberg rows [a, alpha, d, theta], shape (n, 4)."""
        return np.array([j.dh for j in self.joints], dtype=float)


@dataclass(frozen=True)
class HandDescription:
    """One hand: its fingers and its actuation data, and the arrays derived from them.

    Attributes
    ----------
    name : str
        The hand's name (with prefix).
    fingers : tuple of Finger
    actuation, tendon : dict
        The validated ``actuation`` and ``tendon`` sections.
    source : str
        The file it came from.
    """

    name: str
    fingers: tuple[Finger, ...]
    actuation: dict
    tendon: dict
    source: str

    # -- names -------------------------------------------------------------------------
    @property
    def joints(self) -> list[HandJoint]:
        return [j for f in self.fingers for j in f.joints]

    @property
    def joint_names(self) -> list[str]:
        """All M joints, finger by finger in chain order."""
        return [j.name for j in self.joints]

    @property
    def independent_joints(self) -> list[HandJoint]:
        return [j for j in self.joints if j.independent]

    @property
    def independent_names(self) -> list[str]:
        """The J independent joints (A and A3): the joint-space set-points."""
        return [j.name for j in self.independent_joints]

    @property
    def tendons(self) -> list[HandTendon]:
        return [t for f in self.fingers for t in f.tendons]

    @property
    def actuator_names(self) -> list[str]:
        """The T tendons' motors."""
        return [t.name for t in self.tendons]

    # -- arrays ------------------------------------------------------------------------
    @property
    def coupling(self) -> np.ndarray:
        """C of q_all = C @ q, shape (M, J)."""
        index = {name: i for i, name in enumerate(self.independent_names)}
        C = np.zeros((len(self.joints), len(index)))
        for row, joint in enumerate(self.joints):
            if joint.independent:
                C[row, index[joint.name]] = 1.0
            elif joint.mobility == "C":
                C[row, index[joint.coupled_to]] = joint.ratio
        return C

    @property
    def tendon_weights(self) -> np.ndarray:
        """N of phi = N @ q, shape (T, J)."""
        index = {name: i for i, name in enumerate(self.independent_names)}
        N = np.zeros((len(self.tendons), len(index)))
        for row, tendon in enumerate(self.tendons):
            for joint, weight in tendon.weights:
                N[row, index[joint]] = weight
        return N

    def routing(self) -> dict[str, np.ndarray]:
        """Eq. (2.1) per tendon: arrays ``r``, ``d``, ``theta0``, ``h0``, ``sheath_angle``,
        each shape (T,)."""
        return {key: np.array([getattr(t, key) for t in self.tendons], dtype=float)
                for key in ("r", "d", "theta0", "h0", "sheath_angle")}

    def hinges(self, joints=None) -> dict[str, np.ndarray]:
        """Hinge data of ``joints`` (default: all): ``stiffness``, ``damping``,
        ``inertia``, ``limit_stiffness``, ``lower``, ``upper``, each shape (len,)."""
        joints = self.joints if joints is None else joints
        return {key: np.array([getattr(j, key) for j in joints], dtype=float)
                for key in ("stiffness", "damping", "inertia", "limit_stiffness", "lower",
                            "upper")}

    def independent_range(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper limits of the independent joints [rad], each shape (J,)."""
        h = self.hinges(self.independent_joints)
        return h["lower"], h["upper"]

    def finger_rows(self, finger: Finger) -> np.ndarray:
        """Rows of q_all (and of C) that belong to ``finger``, chain order."""
        names = self.joint_names
        return np.array([names.index(j.name) for j in finger.joints])

    def finger(self, name: str) -> Finger:
        for finger in self.fingers:
            if finger.name == name:
                return finger
        raise KeyError(f"{self.name} has no finger {name!r}; fingers: "
                       f"{[f.name for f in self.fingers]}")


# -- eq. (2.1), (2.2) and the moment arm, on arrays ---------------------------------------
def tendon_displacement(phi, r, d, theta0, h0):
    """Eq. (2.1): tendon displacement h [m] at bending angle ``phi`` [rad] (arrays)."""
    return h0 - np.sqrt(r * r + d * d - 2.0 * r * d * np.cos(theta0 - phi))


def tendon_bending_angle(h, r, d, theta0, h0):
    """Eq. (2.2), re-derived (module docstring): the bending angle [rad] for displacement
    ``h`` [m] (arrays); clipped to the geometry's reach."""
    chord = h0 - h
    cosine = (r * r + d * d - chord * chord) / (2.0 * r * d)
    return theta0 - np.arccos(np.minimum(np.maximum(cosine, -1.0), 1.0))


def moment_arm(phi, r, d, theta0):
    """rho = dh/dphi [m] of eq. (2.1) (arrays): r d sin(theta0 - phi) / chord."""
    chord = np.sqrt(r * r + d * d - 2.0 * r * d * np.cos(theta0 - phi))
    return r * d * np.sin(theta0 - phi) / chord


# -- Denavit-Hartenberg chains -------------------------------------------------------------
def dh_transform(a, alpha, d, theta):
    """A = Rz(theta) Tz(d) Tx(a) Rx(alpha), shape (4, 4)."""
    ct, st, ca, sa = math.cos(theta), math.sin(theta), math.cos(alpha), math.sin(alpha)
    A = np.empty((4, 4))
    A[0, 0], A[0, 1], A[0, 2], A[0, 3] = ct, -st * ca, st * sa, a * ct
    A[1, 0], A[1, 1], A[1, 2], A[1, 3] = st, ct * ca, -ct * sa, a * st
    A[2, 0], A[2, 1], A[2, 2], A[2, 3] = 0.0, sa, ca, d
    A[3, 0], A[3, 1], A[3, 2], A[3, 3] = 0.0, 0.0, 0.0, 1.0
    return A


def chain_tip(q, dh, base):
    """Fingertip position and its position Jacobian for one chain.

    Parameters
    ----------
    q : ndarray, shape (n,)
        Joint angles of the chain [rad].
    dh : ndarray, shape (n, 4)
        [a, alpha, d, theta offset] per joint.
    base : ndarray, shape (4, 4)
        Hand frame <- chain base.

    Returns
    -------
    p : ndarray, shape (3,)
        Fingertip in the hand frame [m].
    jacobian : ndarray, shape (3, n)
        dp/dq [m/rad]: z_i x (p - o_i) for each revolute joint i.
    """
    # Written out with scalar loops (no call to dh_transform, no temporaries in the
    # loop) so that numba compiles this function on its own into allocation-light code:
    # the hand plant evaluates it for every fingertip in every RK4 stage.
    n = q.shape[0]
    origins = np.empty((n, 3))
    axes = np.empty((n, 3))
    T = base.copy()
    A = np.zeros((4, 4))
    A[3, 3] = 1.0
    product = np.empty((4, 4))
    for i in range(n):
        for k in range(3):
            origins[i, k] = T[k, 3]
            axes[i, k] = T[k, 2]
        a, alpha, d, theta = dh[i, 0], dh[i, 1], dh[i, 2], q[i] + dh[i, 3]
        ct, st, ca, sa = math.cos(theta), math.sin(theta), math.cos(alpha), math.sin(alpha)
        A[0, 0], A[0, 1], A[0, 2], A[0, 3] = ct, -st * ca, st * sa, a * ct
        A[1, 0], A[1, 1], A[1, 2], A[1, 3] = st, ct * ca, -ct * sa, a * st
        A[2, 1], A[2, 2], A[2, 3] = sa, ca, d
        for row in range(4):
            for col in range(4):
                total = 0.0
                for k in range(4):
                    total += T[row, k] * A[k, col]
                product[row, col] = total
        T[:, :] = product
    p = np.empty(3)
    for k in range(3):
        p[k] = T[k, 3]
    jacobian = np.empty((3, n))
    for i in range(n):
        rx, ry, rz = p[0] - origins[i, 0], p[1] - origins[i, 1], p[2] - origins[i, 2]
        zx, zy, zz = axes[i, 0], axes[i, 1], axes[i, 2]
        jacobian[0, i] = zy * rz - zz * ry
        jacobian[1, i] = zz * rx - zx * rz
        jacobian[2, i] = zx * ry - zy * rx
    return p, jacobian


def rpy_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """Rotation Rz(yaw) Ry(pitch) Rx(roll) (URDF's rpy), shape (3, 3)."""
    cr, sr, cp, sp, cy, sy = (math.cos(roll), math.sin(roll), math.cos(pitch),
                              math.sin(pitch), math.cos(yaw), math.sin(yaw))
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


# -- loading -------------------------------------------------------------------------------
def default_hand_file() -> Path:
    """Path of the packaged UB Hand 3 data file."""
    return Path(str(resources.files("ubhand_description") / "data" / "ub_hand3.yaml"))


def _merged(source: str, entry, schema, defaults: dict, default_keys) -> dict:
    values = validate(source, entry, schema)
    for key in default_keys:
        if values[key] is None:
            values[key] = defaults[key]
    return values


def _load_finger(path, prefix: str, name: str, data, hinge_defaults, routing_defaults):
    where = f"{path} [fingers.{name}]"
    if not isinstance(data, dict) or sorted(data) != sorted(FINGER_KEYS):
        raise ConfigError(f"{where}: expected exactly the keys {', '.join(FINGER_KEYS)}.")
    base_values = validate(f"{where} [base]", data["base"], BASE_SCHEMA)
    base = np.eye(4)
    base[:3, :3] = rpy_matrix(*base_values["rpy"])
    base[:3, 3] = base_values["xyz"]
    base.flags.writeable = False           # a loaded description is shared (load_hand)
    raw_joints = data["joints"]
    if not isinstance(raw_joints, dict) or len(raw_joints) != FINGER_JOINTS:
        raise ConfigError(f"{where} [joints]: a finger has {FINGER_JOINTS} joints in chain "
                          f"order (Table 2.1: yaw, proximal, medial, distal). Fix: give all 4.")
    full = f"{prefix}{name}"
    joints = []
    for joint_name, entry in raw_joints.items():
        v = _merged(f"{where} [joints.{joint_name}]", entry, JOINT_SCHEMA, hinge_defaults,
                    HINGE_SCHEMA)
        lower, upper = v["range"]
        if lower > upper or (v["mobility"] == "L" and lower != upper):
            raise ConfigError(f"{where} [joints.{joint_name}]: range {v['range']} must be "
                              f"[lower, upper] with lower <= upper (equal for a locked joint).")
        if v["mobility"] == "C":
            if v["coupled_to"] not in raw_joints or v["coupled_to"] == joint_name:
                raise ConfigError(f"{where} [joints.{joint_name}]: a coupled joint needs "
                                  f"'coupled_to' naming another joint of {name} "
                                  f"({list(raw_joints)}).")
        elif v["coupled_to"]:
            raise ConfigError(f"{where} [joints.{joint_name}]: 'coupled_to' is only for "
                              f"mobility C. Fix: remove it or set mobility: C.")
        coupled = f"{full}_{v['coupled_to']}" if v["coupled_to"] else ""
        joints.append(HandJoint(
            name=f"{full}_{joint_name}", finger=full, mobility=v["mobility"],
            dh=tuple(v["dh"]), lower=lower, upper=upper, coupled_to=coupled,
            ratio=v["ratio"], **{key: v[key] for key in HINGE_SCHEMA}))
    by_name = {j.name: j for j in joints}
    for joint in joints:
        if joint.mobility == "C" and not by_name[joint.coupled_to].independent:
            raise ConfigError(f"{where}: {joint.name} follows {joint.coupled_to}, which is not "
                              f"actuated. Fix: couple it to an A joint.")
    tendons = []
    raw_tendons = data["tendons"]
    if not isinstance(raw_tendons, dict) or not raw_tendons:
        raise ConfigError(f"{where} [tendons]: map each tendon name to its weights.")
    for tendon_name, entry in raw_tendons.items():
        tendon_where = f"{where} [tendons.{tendon_name}]"
        weights = entry.get("weights") if isinstance(entry, dict) else None
        if not isinstance(weights, dict) or not weights:
            raise ConfigError(f"{tendon_where}: 'weights' must map joint names to the weight "
                              f"of each in the tendon's bending angle, e.g. {{medial: 1.0}}.")
        pairs = []
        for joint_name, weight in weights.items():
            joint = by_name.get(f"{full}_{joint_name}")
            if joint is None or not joint.independent:
                raise ConfigError(f"{tendon_where}: joint {joint_name!r} is not an actuated "
                                  f"(A or A3) joint of {name}. Fix: name one of "
                                  f"{[j.name[len(full) + 1:] for j in joints if j.independent]}.")
            pairs.append((joint.name, float(weight)))
        v = _merged(tendon_where, {k: x for k, x in entry.items() if k != "weights"},
                    TENDON_ENTRY_SCHEMA, routing_defaults, ROUTING_SCHEMA)
        tendons.append(HandTendon(name=f"{full}_{tendon_name}_tendon", finger=full,
                                  weights=tuple(pairs),
                                  **{key: v[key] for key in ROUTING_SCHEMA}))
    finger = Finger(name=full, base=base, joints=tuple(joints), tendons=tuple(tendons))
    _check_actuation(where, finger)
    return finger


def _check_actuation(where: str, finger: Finger) -> None:
    """Every actuated joint is pulled by a tendon; an A joint by exactly one of its own;
    the A3 tendons can bend their hinge in every direction (their weight vectors,
    scaled by any positive moment arms, have a positive combination that is zero)."""
    for joint in finger.joints:
        pulling = [t for t in finger.tendons if any(j == joint.name for j, _ in t.weights)]
        if joint.mobility == "A" and (len(pulling) != 1 or len(pulling[0].weights) != 1):
            raise ConfigError(f"{where}: actuated joint {joint.name} needs exactly one tendon "
                              f"of its own (has {[t.name for t in pulling]}).")
        if joint.mobility == "A3" and len(pulling) != 3:
            raise ConfigError(f"{where}: the 2-d.o.f. hinge joint {joint.name} is driven by 3 "
                              f"tendons (Table 2.1, A^3); it has {[t.name for t in pulling]}.")
    hinge = [j.name for j in finger.joints if j.mobility == "A3"]
    if not hinge:
        return
    if len(hinge) != 2:
        raise ConfigError(f"{where}: A3 marks the two axes of the thumb's hinge; found {hinge}.")
    group = [t for t in finger.tendons if any(j in hinge for j, _ in t.weights)]
    W = np.array([[dict(t.weights).get(j, 0.0) for j in hinge] for t in group])
    # Positive spanning of the plane by 3 vectors: the origin lies strictly inside their
    # triangle, i.e. every 2 x 2 minor of consecutive pairs has the same sign.
    minors = [W[i, 0] * W[(i + 1) % 3, 1] - W[i, 1] * W[(i + 1) % 3, 0] for i in range(3)]
    if not (all(m > 0 for m in minors) or all(m < 0 for m in minors)):
        raise ConfigError(f"{where}: the weights of {[t.name for t in group]} on {hinge} do "
                          f"not surround the origin, so some bending directions cannot be "
                          f"pulled. Fix: place the 3 tendons around the hinge (e.g. at 30, "
                          f"150 and 270 degrees).")


def load_hand(path: str | Path | None = None, prefix: str = "") -> HandDescription:
    """Load and validate a hand description; an unchanged file gives the same (immutable)
    object again without reading it, so that a controller rebuilt at runtime (a live
    retune, between two 1 ms periods) does not parse YAML.

    Parameters
    ----------
    path : str or Path, optional
        A YAML file laid out like the packaged ``ub_hand3.yaml``; default: that file.
    prefix : str
        Prepended to every finger, joint and tendon name (several hands in one graph).

    Raises
    ------
    ConfigError
        On a missing file, unknown keys, wrong types, out-of-range values or
        inconsistent actuation.
    """
    path = Path(path) if path is not None else default_hand_file()
    identity = file_identity(path)
    if identity is None:
        return _read_hand(path, prefix)        # refused: no such file
    return _cached_hand(identity, path, prefix)


@functools.lru_cache(maxsize=16)
def _cached_hand(identity: tuple, path: Path, prefix: str) -> HandDescription:
    return _read_hand(path, prefix)


def _read_hand(path: Path, prefix: str) -> HandDescription:
    data = load_yaml_file(path, "hand description file",
                          f"give the path of a file laid out like {default_hand_file()}.")
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected the keys {', '.join(TOP_KEYS)}.")
    unknown = sorted(set(data) - set(TOP_KEYS))
    missing = [key for key in TOP_KEYS if key not in data]
    if unknown or missing:
        raise ConfigError(f"{path}: unknown key(s) {unknown}, missing {missing}; the keys are "
                          f"{', '.join(TOP_KEYS)}.")
    if not isinstance(data["name"], str) or not isinstance(data["fingers"], dict) or not (
            data["fingers"]):
        raise ConfigError(f"{path}: 'name' must be a string and 'fingers' a mapping of "
                          f"finger names to fingers.")
    actuation = validate(f"{path} [actuation]", data["actuation"], ACTUATION_SCHEMA)
    tendon = validate(f"{path} [tendon]", data["tendon"], TENDON_SCHEMA)
    hinge_defaults = validate(f"{path} [hinge_defaults]", data["hinge_defaults"], HINGE_SCHEMA)
    routing_defaults = validate(f"{path} [tendon_defaults]", data["tendon_defaults"],
                                ROUTING_SCHEMA)
    fingers = tuple(_load_finger(path, prefix, str(name), entry, hinge_defaults,
                                 routing_defaults) for name, entry in data["fingers"].items())
    hand = HandDescription(name=f"{prefix}{data['name']}", fingers=fingers,
                           actuation=actuation, tendon=tendon, source=str(path))
    _check_routing(path, hand)
    return hand


def _check_routing(path, hand: HandDescription) -> None:
    """Eq. (2.1) must be monotonic over each tendon's reach: 0 < theta0 - phi < pi."""
    lower, upper = hand.independent_range()
    N = hand.tendon_weights
    phi_min = np.minimum(N * lower, N * upper).sum(axis=1)
    phi_max = np.maximum(N * lower, N * upper).sum(axis=1)
    for tendon, low, high in zip(hand.tendons, phi_min, phi_max):
        if not (0.0 < tendon.theta0 - high and tendon.theta0 - low < math.pi):
            raise ConfigError(f"{path}: tendon {tendon.name} bends over [{low:.3f}, {high:.3f}] "
                              f"rad, but eq. (2.1) with theta0 = {tendon.theta0} is monotonic "
                              f"only for theta0 - pi < phi < theta0. Fix: adjust theta0 or the "
                              f"joint ranges.")
