"""The DLR antagonistic joint as validated data (thesis chapter 5, Tables 5.1-5.3).

The numbers live in ``ubhand_description/data/dlr_joint.yaml``; this module loads them
into frozen dataclasses, refusing unknown keys, wrong types and non-physical values.
"""
from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any, Mapping

from .validation import ConfigError, Field, file_identity, load_yaml_file, validate

_POS = dict(kind="float", positive=True)
_NONNEG = dict(kind="float", low=0.0)


@dataclass(frozen=True)
class DlrJointParams:
    """Physical parameters of the DLR joint, SI units (Table 5.1 and Table 5.3).

    The values come from the data file (:func:`load_dlr_joint`), the one source of truth.

    Attributes
    ----------
    J_j, b_j, r_j : float
        Joint inertia [kg m^2], joint viscous friction [N m s/rad], joint pulley radius [m].
    m_j, l_c, l, g : float
        Link mass [kg], centre-of-mass distance [m], length [m], gravity [m/s^2].
    J_m, b_m, r_m, K_m : float
        Motor inertia [kg m^2], motor viscous friction [N m s/rad], motor pulley radius [m],
        torque constant [N m/A].
    backdrive : float
        Share of the element's torque that reaches the motor: 1 for the direct drives
        of the DLR test bed (5.4.2, eq. (5.33)-(5.34)), 0 for a self-locking gear that
        takes it (5.4.1, eq. (5.24)-(5.25)).
    k, b, gamma : float
        Elastic element of eq. (5.2): F = k (exp(gamma eps) - 1) + b eps' exp(gamma eps)
        for eps >= 0; k [N], b [N s/m], gamma [1/m].
    """

    J_j: float
    b_j: float
    r_j: float
    m_j: float
    l_c: float
    l: float
    J_m: float
    b_m: float
    r_m: float
    K_m: float
    g: float
    backdrive: float
    k: float
    b: float
    gamma: float

    @property
    def S0(self) -> float:
        """Minimum joint stiffness S0 = 2 gamma r_j^2 k, eq. (5.10) [N m/rad]."""
        return 2.0 * self.gamma * self.r_j ** 2 * self.k

    def replace(self, **changes: float) -> "DlrJointParams":
        """Return a copy with some parameters changed (validated like a loaded file)."""
        return dlr_params_from_mapping({**dataclasses.asdict(self), **changes}, "replace()")


@dataclass(frozen=True)
class DlrJointLimits:
    """Operating limits (assumptions documented in the data file).

    Attributes
    ----------
    theta_max : float
        Joint range +-theta_max [rad].
    motor_torque_max : float
        Motor torque limit [N m].
    stiffness_max : float
        Highest commanded joint stiffness [N m/rad].
    stiffness_threshold : float
        S_T of eq. (5.31) [N m/rad].
    """

    theta_max: float
    motor_torque_max: float
    stiffness_max: float
    stiffness_threshold: float


@dataclass(frozen=True)
class DlrJointDescription:
    """Everything the project knows about one DLR joint."""

    params: DlrJointParams
    params_offline: DlrJointParams
    limits: DlrJointLimits


MECHANICS_SCHEMA = {
    "J_j": Field(**_POS, doc="joint inertia [kg m^2]"),
    "b_j": Field(**_NONNEG, doc="joint viscous friction [N m s/rad]"),
    "r_j": Field(**_POS, doc="joint pulley radius [m]"),
    "m_j": Field(**_NONNEG, doc="link mass [kg]"),
    "l_c": Field(**_NONNEG, doc="link centre of mass [m]"),
    "l": Field(**_POS, doc="link length [m]"),
    "J_m": Field(**_POS, doc="motor inertia [kg m^2]"),
    "b_m": Field(**_NONNEG, doc="motor viscous friction [N m s/rad]"),
    "r_m": Field(**_POS, doc="motor pulley radius [m]"),
    "K_m": Field(**_POS, doc="motor torque constant [N m/A]"),
    "g": Field(**_NONNEG, doc="gravity [m/s^2]"),
    "backdrive": Field("float", low=0.0, high=1.0,
                       doc="share of the element torque the motor feels (1: backdrivable)"),
}
ELASTIC_SCHEMA = {
    "k": Field(**_POS, doc="element stiffness coefficient [N]"),
    "b": Field(**_NONNEG, doc="element damping coefficient [N s/m]"),
    "gamma": Field(**_POS, doc="element exponential factor [1/m]"),
}
LIMITS_SCHEMA = {
    "theta_max": Field(**_POS, doc="joint range [rad]"),
    "motor_torque_max": Field(**_POS, doc="motor torque limit [N m]"),
    "stiffness_max": Field(**_POS, doc="highest commanded stiffness [N m/rad]"),
    "stiffness_threshold": Field(**_NONNEG, doc="S_T of eq. (5.31) [N m/rad]"),
}
SECTIONS = ("mechanics", "elastic", "elastic_offline", "limits")


def compressions(theta: float, alpha: float, beta: float, p: DlrJointParams):
    """Element compressions (eps_alpha, eps_beta) of eq. (5.3)-(5.4) [m] for the joint
    angle and motor angles [rad]: eps_a = r_m alpha + r_j theta, eps_b = r_m beta - r_j
    theta (positive: compressed)."""
    return p.r_m * alpha + p.r_j * theta, p.r_m * beta - p.r_j * theta


def dlr_params_from_mapping(values: Mapping[str, Any], source: str) -> DlrJointParams:
    """Build :class:`DlrJointParams` from a flat mapping of the thesis's symbols.

    Raises
    ------
    ConfigError
        On an unknown symbol or a non-physical value.
    """
    schema = {**MECHANICS_SCHEMA, **ELASTIC_SCHEMA}
    return DlrJointParams(**validate(source, values, schema))


def default_data_file() -> Path:
    """Path of the packaged DLR joint data file."""
    return Path(str(resources.files("ubhand_description") / "data" / "dlr_joint.yaml"))


def load_dlr_joint(path: str | Path | None = None) -> DlrJointDescription:
    """Load and validate a DLR joint description; an unchanged file gives the same
    (immutable) object again without reading it (see :func:`.ub_hand.load_hand`).

    Parameters
    ----------
    path : str or Path, optional
        A YAML file in the layout of the packaged ``dlr_joint.yaml``; default: that file.

    Raises
    ------
    ConfigError
        On a missing file, an unknown key, a wrong type or an out-of-range value.
    """
    path = Path(path) if path is not None else default_data_file()
    identity = file_identity(path)
    if identity is None:
        return _read_dlr_joint(path)           # refused: no such file
    return _cached_dlr_joint(identity, path)


@functools.lru_cache(maxsize=16)
def _cached_dlr_joint(identity: tuple, path: Path) -> DlrJointDescription:
    return _read_dlr_joint(path)


def _read_dlr_joint(path: Path) -> DlrJointDescription:
    data = load_yaml_file(path, "DLR joint description file",
                          f"give the path of a file laid out like {default_data_file()}.")
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected the sections {', '.join(SECTIONS)}.")
    unknown = sorted(set(data) - set(SECTIONS))
    if unknown:
        raise ConfigError(f"{path}: unknown section(s) {unknown}; allowed: "
                          f"{', '.join(SECTIONS)}. Fix: remove or rename them.")
    for section in SECTIONS:
        if section not in data:
            raise ConfigError(f"{path}: section '{section}' is missing. Fix: add it.")
    mechanics = validate(f"{path} [mechanics]", data["mechanics"], MECHANICS_SCHEMA)
    elastic = validate(f"{path} [elastic]", data["elastic"], ELASTIC_SCHEMA)
    offline = validate(f"{path} [elastic_offline]", data["elastic_offline"], ELASTIC_SCHEMA)
    return DlrJointDescription(
        params=DlrJointParams(**mechanics, **elastic),
        params_offline=DlrJointParams(**mechanics, **offline),
        limits=DlrJointLimits(**validate(f"{path} [limits]", data["limits"], LIMITS_SCHEMA)),
    )
