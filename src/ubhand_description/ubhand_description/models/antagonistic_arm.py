"""Two-link planar arm with antagonistic joints (thesis chapter 4, 4.6), eq. (4.1)-(4.3).

State x = [theta (2), theta' (2), alpha (2), alpha' (2), beta (2), beta' (2)] [rad,
rad/s]; input u = [tau_alpha (2), tau_beta (2)] [N m]. Per joint i two exponential
elements (4.45), F(eps) = k (exp(gamma eps) - 1) while compressed (0 when slack), with
eps_a = r_m alpha_i + r_j theta_i and eps_b = r_m beta_i - r_j theta_i (4.35)-(4.36)::

    M(theta) theta'' + C(theta, theta') theta' + b_j theta' + g(theta) + phi = 0
    J_m alpha'' + b_m alpha' + r_m F(eps_a) = tau_alpha
    J_m beta''  + b_m beta'  + r_m F(eps_b) = tau_beta

with phi_i = r_j (F(eps_a,i) - F(eps_b,i)) (4.37), (4.48). The links are those of
Table 6.1 (:mod:`.two_link`), the elements and motors the DLR joint's (Tables 5.1 and
5.3), the elements purely elastic as chapter 4 has them.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ubhand_description.core.dlr_joint import load_dlr_joint

from .integrators import rk4
from .two_link import TwoLinkParams, dynamics_terms


def _dlr():
    return load_dlr_joint().params


@dataclass(frozen=True)
class AntagonisticArmParams:
    """The arm's links, and its joints' elements, pulleys and motors (SI units)."""

    arm: TwoLinkParams = field(default_factory=TwoLinkParams)
    k: float = field(default_factory=lambda: _dlr().k)          # [N]
    gamma: float = field(default_factory=lambda: _dlr().gamma)  # [1/m]
    r_m: float = field(default_factory=lambda: _dlr().r_m)      # [m]
    r_j: float = field(default_factory=lambda: _dlr().r_j)      # [m]
    J_m: float = field(default_factory=lambda: _dlr().J_m)      # [kg m^2]
    b_m: float = field(default_factory=lambda: _dlr().b_m)      # [N m s/rad]


def element_force(eps, p: AntagonisticArmParams, exp=np.exp):
    """F(eps) of an engaged element [N] (``exp`` lets sympy build the same formula)."""
    return p.k * (exp(p.gamma * eps) - 1)


def rhs_terms(x, u, p: AntagonisticArmParams, cos=np.cos, sin=np.sin, exp=np.exp,
              solve=None):
    """The right-hand side as plain arithmetic on x, u (engaged elements): a list of 12.
    ``solve(M, r)`` solves M a = r (default: numpy)."""
    theta, dtheta = x[0:2], x[2:4]
    alpha, dalpha, beta, dbeta = x[4:6], x[6:8], x[8:10], x[10:12]
    m, c, g = dynamics_terms(theta, dtheta, p.arm, cos, sin)
    force_a = [element_force(p.r_m * alpha[i] + p.r_j * theta[i], p, exp) for i in range(2)]
    force_b = [element_force(p.r_m * beta[i] - p.r_j * theta[i], p, exp) for i in range(2)]
    rhs = [-(c[i][0] * dtheta[0] + c[i][1] * dtheta[1]) - p.arm.b_j * dtheta[i] - g[i]
           - p.r_j * (force_a[i] - force_b[i]) for i in range(2)]
    ddtheta = solve(m, rhs)
    ddalpha = [(u[i] - p.b_m * dalpha[i] - p.r_m * force_a[i]) / p.J_m for i in range(2)]
    ddbeta = [(u[2 + i] - p.b_m * dbeta[i] - p.r_m * force_b[i]) / p.J_m for i in range(2)]
    return [*dtheta, *ddtheta, *dalpha, *ddalpha, *dbeta, *ddbeta]


def f(t: float, x: np.ndarray, u: np.ndarray, p: AntagonisticArmParams) -> np.ndarray:
    """State derivative, shape (12,); a slack element (eps < 0) pulls nothing."""
    return np.array(rhs_terms(np.asarray(x, dtype=float), u, p, exp=_unilateral_exp,
                              solve=lambda m, r: np.linalg.solve(np.array(m), np.array(r))))


def _unilateral_exp(z):
    # exp(gamma eps) with eps < 0 counted as eps = 0: F = k (1 - 1) = 0 when slack.
    return np.exp(np.maximum(z, 0.0))


def step(t: float, x: np.ndarray, u: np.ndarray, dt: float, p: AntagonisticArmParams,
         substeps: int = 8) -> np.ndarray:
    """Advance ``dt`` [s] with the torques held (RK4)."""
    return rk4(f, t, x, u, p, dt, substeps)


def stiffness(theta, alpha, beta, p: AntagonisticArmParams, exp=np.exp):
    """S of one joint, eq. (4.49) [N m/rad], engaged elements (``exp`` as in
    :func:`element_force`; arrays broadcast)."""
    return p.k * p.gamma * p.r_j ** 2 * (exp(p.gamma * (p.r_m * alpha + p.r_j * theta))
                                         + exp(p.gamma * (p.r_m * beta - p.r_j * theta)))


def joint_stiffness(x: np.ndarray, p: AntagonisticArmParams) -> np.ndarray:
    """S_i of eq. (4.49) for both joints, shape (2,) [N m/rad]."""
    return stiffness(x[0:2], x[4:6], x[8:10], p)
