"""Dynamic model of the DLR antagonistic joint, eq. (5.40)-(5.42) with eq. (5.2).

State ``x = [theta, theta', alpha, alpha', beta, beta']`` (eq. (5.44)) [rad, rad/s],
input ``u = [tau_alpha, tau_beta]`` [N m], outputs ``y = [theta, alpha, beta]`` (5.43).

Equations, with the compressions of eq. (5.3)-(5.4)::

    eps_a = r_m alpha + r_j theta,          eps_b = r_m beta - r_j theta
    F(eps, eps') = max(0, k (exp(gamma eps) - 1) + b eps' exp(gamma eps))  for eps >= 0
                 = 0                                                       for eps < 0
    J_j theta'' = -b_j theta' - r_j (F_a - F_b) + T_g(theta)
    J_m alpha'' = tau_alpha - b_m alpha' - r_m F_a
    J_m beta''  = tau_beta  - b_m beta'  - r_m F_b

This is eq. (5.40)-(5.42): r_j (F_a - F_b) is the elastic torque phi of eq. (5.7) plus the
Hunt-Crossley damping term r_j b (eps_a' e^(gamma eps_a) - eps_b' e^(gamma eps_b)).
Assumptions: the elements are unilateral (eq. (5.2)); a tendon cannot push, so the total
element force is clipped at zero also while the damping term would make it negative
(fast release). ``T_g = -m_j g l_c sin(theta)`` is gravity on the link with theta = 0
hanging down (g = 0 by default: the link moves in a horizontal plane). Transmission
inertia and Coulomb friction are neglected, as in the thesis.
"""
from __future__ import annotations

import math

import numpy as np

from ubhand_description.core.dlr_joint import DlrJointParams, compressions

STATES = ("theta", "theta_dot", "alpha", "alpha_dot", "beta", "beta_dot")
INPUTS = ("tau_alpha", "tau_beta")
ACTUATORS = ("alpha", "beta")   # the motors whose torques the inputs are
OUTPUTS = ("theta", "alpha", "beta")
# exp() overflows near 709; a compression this far beyond the working range is already
# a failed simulation, so the exponent is capped to keep the numbers finite.
_MAX_EXPONENT = 60.0


def element_force(eps: float, eps_dot: float, p: DlrJointParams) -> float:
    """Force of one unilateral visco-elastic element, eq. (5.2) [N].

    Parameters
    ----------
    eps : float
        Compression [m].
    eps_dot : float
        Compression rate [m/s].
    """
    if eps < 0.0:
        return 0.0
    e = math.exp(min(p.gamma * eps, _MAX_EXPONENT))
    return max(0.0, p.k * (e - 1.0) + p.b * eps_dot * e)


def f(t: float, x: np.ndarray, u: np.ndarray, p: DlrJointParams) -> np.ndarray:
    """Time derivative of the state, eq. (5.40)-(5.42); see the module docstring."""
    theta, dtheta, alpha, dalpha, beta, dbeta = x
    eps_a, eps_b = compressions(theta, alpha, beta, p)
    force_a = element_force(eps_a, p.r_m * dalpha + p.r_j * dtheta, p)
    force_b = element_force(eps_b, p.r_m * dbeta - p.r_j * dtheta, p)
    gravity = -p.m_j * p.g * p.l_c * math.sin(theta)
    return np.array([
        dtheta,
        (-p.b_j * dtheta - p.r_j * (force_a - force_b) + gravity) / p.J_j,
        dalpha,
        (u[0] - p.b_m * dalpha - p.r_m * force_a) / p.J_m,
        dbeta,
        (u[1] - p.b_m * dbeta - p.r_m * force_b) / p.J_m,
    ])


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
