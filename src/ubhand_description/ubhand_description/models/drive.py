"""One rigid axis driven through a gain: ``J q'' = k_u u - F_v q' - m_g sin(q) + tau``.

State ``x = [q, q']`` [rad, rad/s] (or [m, m/s] for a linear axis, m_g = 0), input
``u = [u]`` in the drive's own unit (k_u converts it to torque), output ``[q]``; ``tau``
is an external generalized force at the joint [N m] (zero in the nominal model; the gap
diagnosis puts unmodelled friction there). Gravity ``m_g sin(q)`` with q = 0 hanging
down: a pendulum on a motor shaft.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from .jit import njit

STATES = ("q", "q_dot")
INPUTS = ("u",)
OUTPUTS = ("q",)


@dataclass(frozen=True)
class DriveParams:
    """Inertia J [kg m^2], input gain k_u [N m per unit], viscous friction F_v
    [N m s/rad], gravity torque amplitude m_g [N m] (0 for a linear axis)."""

    J: float = 1.0
    k_u: float = 1.0
    F_v: float = 0.0
    m_g: float = 0.0


@lru_cache(maxsize=32)
def _packed(p: DriveParams) -> np.ndarray:
    return np.array([p.J, p.k_u, p.F_v, p.m_g])


@njit(cache=True)
def _rhs_forced(x, u, tau, q):
    dx = np.empty(2)
    dx[0] = x[1]
    dx[1] = (q[1] * u[0] - q[2] * x[1] - q[3] * math.sin(x[0]) + tau[0]) / q[0]
    return dx


@njit(cache=True)
def _outputs(x, q):
    return np.array([x[0]])
