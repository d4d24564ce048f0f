"""Rigid two-link planar arm with revolute joints, eq. (6.1):
``M(q) q'' + C(q, q') q' + g(q) = tau - b_j q'``.

The arm of the thesis's case study, Table 6.1: two equal links (those of the DLR
joint's test bed, m = 0.541 kg, centre of mass at a_c = 0.085 m, I = 1.15e-4 kg m^2
about it, first link a_1 = 0.3 m long) and viscous joint friction b_j. Joint angles are
relative (q_2 from link 1), q = 0 along x; gravity acts along -y with ``g`` (the thesis
gives none: 0 by default, a horizontal arm; a controller that compensates g(q) from the
measured q is unaffected by it).

With h(q) = m_2 a_1 a_c2 sin q_2::

    M = [[I_1 + m_1 a_c1^2 + I_2 + m_2 (a_1^2 + a_c2^2 + 2 a_1 a_c2 cos q_2),
          I_2 + m_2 (a_c2^2 + a_1 a_c2 cos q_2)],
         [M_12, I_2 + m_2 a_c2^2]]
    C(q, x) = [[-h x_2, -h (x_1 + x_2)],
               [ h x_1,  0]]

C is the Christoffel form, so M' - 2 C(q, q') is skew-symmetric, and C(q, x) y is the
bilinear map of Property 1, eq. (6.41).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .integrators import rk4


@dataclass(frozen=True)
class TwoLinkParams:
    """Table 6.1 (SI units; I about each link's centre of mass)."""

    m1: float = 0.541       # [kg]
    m2: float = 0.541
    a1: float = 0.3         # [m]  length of link 1
    ac1: float = 0.085      # [m]  joint to centre of mass
    ac2: float = 0.085
    I1: float = 1.15e-4     # [kg m^2]
    I2: float = 1.15e-4
    b_j: float = 0.001      # [N m s/rad] viscous friction at each joint
    g: float = 0.0          # [m/s^2]


def dynamics_terms(q, x, p: TwoLinkParams, cos=np.cos, sin=np.sin):
    """M(q), C(q, x) and g(q) as nested lists of plain arithmetic on ``q``, ``x`` (so that
    the same formulas serve numpy here and sympy in the controllers that cancel them)."""
    c2 = cos(q[1])
    m22 = p.I2 + p.m2 * p.ac2 ** 2
    m12 = m22 + p.m2 * p.a1 * p.ac2 * c2
    m11 = p.I1 + p.m1 * p.ac1 ** 2 + m22 + p.m2 * (p.a1 ** 2 + 2.0 * p.a1 * p.ac2 * c2)
    h = p.m2 * p.a1 * p.ac2 * sin(q[1])
    c12 = cos(q[0] + q[1])
    return ([[m11, m12], [m12, m22]],
            [[-h * x[1], -h * (x[0] + x[1])], [h * x[0], 0.0 * x[0]]],
            [p.g * ((p.m1 * p.ac1 + p.m2 * p.a1) * cos(q[0]) + p.m2 * p.ac2 * c12),
             p.g * p.m2 * p.ac2 * c12])


def mass_matrix(q: np.ndarray, p: TwoLinkParams) -> np.ndarray:
    """M(q), shape (2, 2) [kg m^2], for joint angles ``q`` shape (2,) [rad]."""
    return np.array(dynamics_terms(q, (0.0, 0.0), p)[0], dtype=float)


def coriolis(q: np.ndarray, x: np.ndarray, p: TwoLinkParams) -> np.ndarray:
    """C(q, x), shape (2, 2) [kg m^2/s], for ``x`` a joint velocity, shape (2,) [rad/s]."""
    return np.array(dynamics_terms(q, x, p)[1], dtype=float)


def gravity(q: np.ndarray, p: TwoLinkParams) -> np.ndarray:
    """g(q), shape (2,) [N m]."""
    return np.array(dynamics_terms(q, (0.0, 0.0), p)[2], dtype=float)


def f(t: float, x: np.ndarray, u: np.ndarray, p: TwoLinkParams) -> np.ndarray:
    """State derivative for x = [q_1, q_2, q_1', q_2'] and joint torques u, shape (2,) [N m]."""
    q, dq = x[:2], x[2:]
    rhs = u - coriolis(q, dq, p) @ dq - gravity(q, p) - p.b_j * dq
    return np.concatenate([dq, np.linalg.solve(mass_matrix(q, p), rhs)])


def energy(x: np.ndarray, p: TwoLinkParams) -> float:
    """Kinetic plus potential energy [J] (zero potential at y = 0)."""
    q, dq = x[:2], x[2:]
    kinetic = 0.5 * dq @ mass_matrix(q, p) @ dq
    height = (p.m1 * p.ac1 + p.m2 * p.a1) * np.sin(q[0]) + p.m2 * p.ac2 * np.sin(q[0] + q[1])
    return float(kinetic + p.g * height)


def step(t: float, x: np.ndarray, u: np.ndarray, dt: float, p: TwoLinkParams,
         substeps: int = 4) -> np.ndarray:
    """Advance ``dt`` [s] with the torques held (RK4, ``substeps`` steps)."""
    return rk4(f, t, x, u, p, dt, substeps)
