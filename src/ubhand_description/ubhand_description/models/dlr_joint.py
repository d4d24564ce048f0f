"""Dynamic model of the DLR antagonistic joint, eq. (5.40)-(5.42) with eq. (5.2).

State ``x = [theta, theta', alpha, alpha', beta, beta']`` (eq. (5.44)) [rad, rad/s],
input ``u = [tau_alpha, tau_beta]`` [N m], outputs ``y = [theta, alpha, beta]`` (5.43).

Equations, with the compressions of eq. (5.3)-(5.4)::

    eps_a = r_m alpha + r_j theta,          eps_b = r_m beta - r_j theta
    F(eps, eps') = max(0, k (exp(gamma eps) - 1) + b eps' exp(gamma eps))  for eps >= 0
                 = 0                                                       for eps < 0
    J_j theta'' = -b_j theta' - r_j (F_a - F_b) + T_g(theta)
    J_m alpha'' = tau_alpha - b_m alpha' - c r_m F_a
    J_m beta''  = tau_beta  - b_m beta'  - c r_m F_b

with c = ``backdrive``: 1 for the direct drives of the DLR test bed, eq. (5.41)-(5.42);
0 for non-backdrivable actuators, whose gear takes the element's torque, eq. (5.24)-(5.25).
This is eq. (5.40)-(5.42): r_j (F_a - F_b) is the elastic torque phi of eq. (5.7) plus the
Hunt-Crossley damping term r_j b (eps_a' e^(gamma eps_a) - eps_b' e^(gamma eps_b)).
Assumptions: the elements are unilateral (eq. (5.2)); a tendon cannot push, so the total
element force is clipped at zero also while the damping term would make it negative
(fast release). ``T_g = -m_j g l_c sin(theta)`` is gravity on the link with theta = 0
hanging down (g = 0 by default: the link moves in a horizontal plane). Transmission
inertia and Coulomb friction are neglected, as in the thesis.

The right-hand side and its RK4 loop are compiled (:mod:`.jit`); :func:`f` and
:func:`advance` take the parameter dataclass as every model does.
"""
from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from ubhand_description.core.dlr_joint import DlrJointParams, compressions

from .jit import njit

STATES = ("theta", "theta_dot", "alpha", "alpha_dot", "beta", "beta_dot")
INPUTS = ("tau_alpha", "tau_beta")
ACTUATORS = ("alpha", "beta")   # the motors whose torques the inputs are
OUTPUTS = ("theta", "alpha", "beta")
# exp() overflows near 709; a compression this far beyond the working range is already
# a failed simulation, so the exponent is capped to keep the numbers finite.
_MAX_EXPONENT = 60.0


@njit(cache=True)
def _element(eps, eps_dot, k, b, gamma):
    if eps < 0.0:
        return 0.0
    e = math.exp(min(gamma * eps, _MAX_EXPONENT))
    return max(0.0, k * (e - 1.0) + b * eps_dot * e)


def element_force(eps: float, eps_dot: float, p: DlrJointParams) -> float:
    """Force of one unilateral visco-elastic element, eq. (5.2) [N].

    Parameters
    ----------
    eps : float
        Compression [m].
    eps_dot : float
        Compression rate [m/s].
    """
    return _element(float(eps), float(eps_dot), p.k, p.b, p.gamma)


@lru_cache(maxsize=32)
def _packed(p: DlrJointParams) -> np.ndarray:
    return np.array([p.J_j, p.b_j, p.r_j, p.m_j, p.l_c, p.g, p.J_m, p.b_m, p.r_m, p.k, p.b,
                     p.gamma, p.backdrive])


@njit(cache=True)
def _rhs_forced(x, u, tau, q):
    J_j, b_j, r_j, m_j, l_c, g, J_m, b_m, r_m, k, b, gamma, backdrive = (
        q[0], q[1], q[2], q[3], q[4], q[5], q[6], q[7], q[8], q[9], q[10], q[11], q[12])
    theta, dtheta, alpha, dalpha, beta, dbeta = x[0], x[1], x[2], x[3], x[4], x[5]
    force_a = _element(r_m * alpha + r_j * theta, r_m * dalpha + r_j * dtheta, k, b, gamma)
    force_b = _element(r_m * beta - r_j * theta, r_m * dbeta - r_j * dtheta, k, b, gamma)
    gravity = -m_j * g * l_c * math.sin(theta)
    dx = np.empty(6)
    dx[0] = dtheta
    dx[1] = (-b_j * dtheta - r_j * (force_a - force_b) + gravity + tau[0]) / J_j
    dx[2] = dalpha
    dx[3] = (u[0] - b_m * dalpha - backdrive * r_m * force_a + tau[1]) / J_m
    dx[4] = dbeta
    dx[5] = (u[1] - b_m * dbeta - backdrive * r_m * force_b + tau[2]) / J_m
    return dx


_NO_FORCE = np.zeros(3)


@njit(cache=True)
def _rhs(x, u, q):
    return _rhs_forced(x, u, _NO_FORCE, q)


@njit(cache=True)
def _outputs(x, q):
    return np.array([x[0], x[2], x[4]])


@njit(cache=True)
def _rk4_run(x, u, q, h, steps):
    for _ in range(steps):
        k1 = _rhs(x, u, q)
        k2 = _rhs(x + 0.5 * h * k1, u, q)
        k3 = _rhs(x + 0.5 * h * k2, u, q)
        k4 = _rhs(x + h * k3, u, q)
        x = x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return x


def f(t: float, x: np.ndarray, u: np.ndarray, p: DlrJointParams) -> np.ndarray:
    """Time derivative of the state, eq. (5.40)-(5.42); see the module docstring."""
    return _rhs(np.asarray(x, dtype=float), np.asarray(u, dtype=float), _packed(p))


def advance(x: np.ndarray, u: np.ndarray, p: DlrJointParams, dt: float,
            substeps: int) -> np.ndarray:
    """The state after ``dt`` [s] with ``u`` held, by ``substeps`` RK4 steps."""
    return _rk4_run(np.asarray(x, dtype=float), np.asarray(u, dtype=float), _packed(p),
                    dt / substeps, substeps)


# [rad/s]: the link's Coulomb friction changes sign over this speed (far below the
# demo's link speeds, smooth enough for RK4 at a 0.25 ms sub-step).
LINK_FRICTION_SMOOTHING = 0.01


@njit(cache=True)
def _rk4_run_link_friction(x, u, q, h, steps, friction):
    tau = np.zeros(3)
    for _ in range(steps):
        tau[0] = -friction * math.tanh(x[1] / LINK_FRICTION_SMOOTHING)
        k1 = _rhs_forced(x, u, tau, q)
        x2 = x + 0.5 * h * k1
        tau[0] = -friction * math.tanh(x2[1] / LINK_FRICTION_SMOOTHING)
        k2 = _rhs_forced(x2, u, tau, q)
        x3 = x + 0.5 * h * k2
        tau[0] = -friction * math.tanh(x3[1] / LINK_FRICTION_SMOOTHING)
        k3 = _rhs_forced(x3, u, tau, q)
        x4 = x + h * k3
        tau[0] = -friction * math.tanh(x4[1] / LINK_FRICTION_SMOOTHING)
        k4 = _rhs_forced(x4, u, tau, q)
        x = x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return x


def advance_with_link_friction(x: np.ndarray, u: np.ndarray, p: DlrJointParams, dt: float,
                               substeps: int, friction: float) -> np.ndarray:
    """:func:`advance` with a Coulomb friction torque of ``friction`` [N m] on the link,
    an effect the thesis's model neglects (the plant's "reality" profile)."""
    return _rk4_run_link_friction(np.asarray(x, dtype=float), np.asarray(u, dtype=float),
                                  _packed(p), dt / substeps, substeps, float(friction))


def element_static_torques(theta: float, alpha: float, beta: float,
                           p: DlrJointParams) -> np.ndarray:
    """Torques of the two elements on their motors at rest, eq. (5.5)-(5.6) [N m], shape (2,)."""
    return np.array([p.r_m * element_force(eps, 0.0, p)
                     for eps in compressions(theta, alpha, beta, p)])


def output(x: np.ndarray) -> np.ndarray:
    """Measured positions ``[theta, alpha, beta]`` [rad], shape (3,)."""
    return x[[0, 2, 4]]


def stiffness(theta: float, alpha: float, beta: float, p: DlrJointParams) -> float:
    """Static joint stiffness of eq. (5.8), each element counted only while compressed [N m/rad]."""
    total = 0.0
    for eps in compressions(theta, alpha, beta, p):
        if eps >= 0.0:
            total += math.exp(min(p.gamma * eps, _MAX_EXPONENT))
    return p.k * p.gamma * p.r_j ** 2 * total


def rest_state(theta: float, alpha: float, beta: float) -> np.ndarray:
    """State at rest at the given positions, shape (6,)."""
    return np.array([theta, 0.0, alpha, 0.0, beta, 0.0])
