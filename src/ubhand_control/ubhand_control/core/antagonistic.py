"""Arms with antagonistic joints (thesis chapter 4): transmission elements, joint
stiffness and the decoupling matrix of the static feedback linearization.

Each joint i has two elements, compressed by eq. (4.35)-(4.36),
``eps_a = r_m alpha_i + r_j theta_i`` and ``eps_b = r_m beta_i - r_j theta_i``. An element
pushes with F(eps); the joint torque is phi_i = r_j (F(eps_a) - F(eps_b)) (4.37), the
joint stiffness S_i = d phi_i / d theta_i = r_j^2 (F'(eps_a) + F'(eps_b)) (4.42), (4.49).

The decoupling matrix (4.20) is Q = B_d(theta) G with B_d = blockdiag(-J^-1 M^-1, J^-1)
(4.21), nonsingular for any arm, and

    G = [[d phi / d alpha, d phi / d beta],
         [d S / d alpha,   d S / d beta]]

which is block-diagonal over the joints: joint i's block is
``r_j r_m [[F'(eps_a), -F'(eps_b)], [r_j F''(eps_a), r_j F''(eps_b)]]``. (The printed
(4.43) and (4.50) carry the opposite sign on the first row; it changes no determinant.)
Its determinant is ``r_j^3 r_m^2 (F'(eps_a) F''(eps_b) + F'(eps_b) F''(eps_a))``:

* quadratic elements, F = k_2 eps^2 + k_1 eps + k_0 (4.38): the determinant is
  ``2 k_2 r_j^3 r_m^2 (2 k_2 (eps_a + eps_b) + 2 k_1) = 2 k_2 r_j S_i r_m^2``, zero
  exactly when k_2 = 0 (linear elements: the stiffness cannot be set) or S_i = 0, i.e.
  alpha_i + beta_i = -k_1 / (k_2 r_m), eq. (4.44). With k_1 = 0 that is
  eps_a + eps_b = 0: both elements at zero compression. (The text says "eps_a = 0 or
  eps_b = 0"; the determinant says both, one alone leaves it non-zero.)
* exponential elements, F = k (exp(gamma eps) - 1) (4.45): the determinant is
  ``2 k^2 gamma^3 r_j^3 r_m^2 exp(gamma (eps_a + eps_b))``, never zero (4.50).
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np


@dataclass(frozen=True)
class QuadraticElement:
    """F = k_2 eps^2 + k_1 eps + k_0, eq. (4.38) [N, eps in m]."""

    k2: float
    k1: float
    k0: float = 0.0

    def force(self, eps):
        return self.k2 * eps ** 2 + self.k1 * eps + self.k0

    def slope(self, eps):
        return 2.0 * self.k2 * eps + self.k1

    def curvature(self, eps):
        return 2.0 * self.k2 * np.ones_like(np.asarray(eps, dtype=float))


@dataclass(frozen=True)
class ExponentialElement:
    """F = k (exp(gamma eps) - 1), eq. (4.45) [N, eps in m]."""

    k: float
    gamma: float

    def force(self, eps):
        return self.k * np.expm1(self.gamma * eps)

    def slope(self, eps):
        return self.k * self.gamma * np.exp(self.gamma * eps)

    def curvature(self, eps):
        return self.k * self.gamma ** 2 * np.exp(self.gamma * eps)


@dataclass(frozen=True)
class AntagonisticJoints:
    """N joints, each driven by two equal elements through pulleys r_m (motor) and
    r_j (joint) [m]."""

    element: QuadraticElement | ExponentialElement
    r_m: float
    r_j: float

    def compressions(self, theta, alpha, beta):
        """eps_a, eps_b of eq. (4.35)-(4.36), each shape (N,) [m]."""
        theta, alpha, beta = (np.asarray(v, dtype=float) for v in (theta, alpha, beta))
        return self.r_m * alpha + self.r_j * theta, self.r_m * beta - self.r_j * theta

    def joint_torque(self, theta, alpha, beta):
        """phi of eq. (4.37), (4.41), (4.48), shape (N,) [N m]."""
        eps_a, eps_b = self.compressions(theta, alpha, beta)
        return self.r_j * (self.element.force(eps_a) - self.element.force(eps_b))

    def motor_torques(self, theta, alpha, beta):
        """phi_alpha, psi_beta of eq. (4.39)-(4.40), (4.46)-(4.47), each shape (N,) [N m]."""
        eps_a, eps_b = self.compressions(theta, alpha, beta)
        return self.r_m * self.element.force(eps_a), self.r_m * self.element.force(eps_b)

    def stiffness(self, theta, alpha, beta):
        """S of eq. (4.42), (4.49), shape (N,) [N m/rad]."""
        eps_a, eps_b = self.compressions(theta, alpha, beta)
        return self.r_j ** 2 * (self.element.slope(eps_a) + self.element.slope(eps_b))

    def coupling_jacobian(self, theta, alpha, beta) -> np.ndarray:
        """G of the module docstring: rows (phi, S), columns (alpha, beta); shape (2N, 2N)."""
        eps_a, eps_b = self.compressions(theta, alpha, beta)
        e = self.element
        n = eps_a.size
        g = np.zeros((2 * n, 2 * n))
        index = np.arange(n)
        g[index, index] = self.r_j * self.r_m * e.slope(eps_a)
        g[index, n + index] = -self.r_j * self.r_m * e.slope(eps_b)
        g[n + index, index] = self.r_j ** 2 * self.r_m * e.curvature(eps_a)
        g[n + index, n + index] = self.r_j ** 2 * self.r_m * e.curvature(eps_b)
        return g

    def decoupling_matrix(self, theta, alpha, beta, mass_matrix: np.ndarray,
                          motor_inertia: float) -> np.ndarray:
        """Q(x) of eq. (4.20)-(4.21) for the arm's inertia matrix M(theta), shape (N, N),
        and each motor's inertia J [kg m^2]; shape (2N, 2N)."""
        n = mass_matrix.shape[0]
        b_d = np.zeros((2 * n, 2 * n))
        b_d[:n, :n] = -np.linalg.inv(mass_matrix) / motor_inertia
        b_d[n:, n:] = np.eye(n) / motor_inertia
        return b_d @ self.coupling_jacobian(theta, alpha, beta)


class ArmLinearization:
    """Full static feedback linearization of the two-link antagonistic arm, eq.
    (4.22)-(4.34), derived by sympy from the plant's own model
    (:mod:`ubhand_description.models.antagonistic_arm`).

    Each theta_i has relative degree 4 and each S_i degree 2 (4 + 4 + 2 + 2 = 12, the
    state's size: no zero dynamics), so ``u = Q^-1 (v - [L_f^4 theta; L_f^2 S])`` with
    Q of (4.20), and per joint ``theta'''' = v_theta``, ``S'' = v_S`` (4.27). The outer
    loop (4.28)-(4.29) puts every error pole at ``-position_bandwidth`` or
    ``-stiffness_bandwidth`` (binomial gains). The state is taken as known.
    """

    def __init__(self, p, position_bandwidth: float, stiffness_bandwidth: float):
        from .dlr_linearization import binomial_gains

        self.p = p
        self._functions = _arm_functions(p)
        self.k_theta = binomial_gains(4, position_bandwidth)
        self.k_stiffness = binomial_gains(2, stiffness_bandwidth)

    def update(self, x: np.ndarray, theta_d: np.ndarray, stiffness_d: np.ndarray) -> np.ndarray:
        """Motor torques [tau_alpha (2), tau_beta (2)] [N m] for the state ``x`` (12,),
        theta_d shape (5, 2) (the set-point and its first four derivatives per joint) and
        stiffness_d shape (3, 2) (S_d, S_d', S_d'')."""
        chain, stiffness, a, q = self._functions(np.asarray(x, dtype=float))
        chain = np.asarray(chain, dtype=float).reshape(4, 2)
        stiffness = np.asarray(stiffness, dtype=float).reshape(2, 2)
        theta_d, stiffness_d = np.asarray(theta_d), np.asarray(stiffness_d)
        v = np.concatenate([theta_d[4] + self.k_theta @ (theta_d[:4] - chain),
                            stiffness_d[2] + self.k_stiffness @ (stiffness_d[:2] - stiffness)])
        return np.linalg.solve(np.asarray(q, dtype=float), v - np.ravel(a))


@lru_cache(maxsize=4)
def _arm_functions(p):
    """numpy function of x: (theta chain (4, 2), S chain (2, 2), a (4,), Q (4, 4))."""
    import sympy as sp

    from ubhand_description.models.antagonistic_arm import rhs_terms
    from ubhand_description.models.antagonistic_arm import stiffness as joint_stiffness

    x = sp.Matrix(sp.symbols("x0:12", real=True))
    u = sp.Matrix(sp.symbols("u0:4", real=True))

    def solve(m, r):
        det = m[0][0] * m[1][1] - m[0][1] * m[1][0]
        return [(m[1][1] * r[0] - m[0][1] * r[1]) / det,
                (-m[1][0] * r[0] + m[0][0] * r[1]) / det]

    rhs = sp.Matrix(rhs_terms(list(x), list(u), p, cos=sp.cos, sin=sp.sin, exp=sp.exp,
                              solve=solve))
    f0 = rhs.subs({ui: 0 for ui in u})
    g = rhs.jacobian(u)
    theta, alpha, beta = x[0:2, 0], x[4:6, 0], x[8:10, 0]
    stiffness = [joint_stiffness(theta[i], alpha[i], beta[i], p, exp=sp.exp) for i in range(2)]
    lie = lambda e: (sp.Matrix([e]).jacobian(x) * f0)[0, 0]  # noqa: E731
    d2 = [f0[2 + i] for i in range(2)]
    d3 = [lie(e) for e in d2]
    ds = [lie(e) for e in stiffness]
    top = d3 + ds
    a = sp.Matrix([lie(e) for e in top])
    q = sp.Matrix.vstack(*[sp.Matrix([e]).jacobian(x) * g for e in top])
    chain = [theta[0], theta[1], x[2], x[3], d2[0], d2[1], d3[0], d3[1]]
    stiffness_chain = [stiffness[0], stiffness[1], ds[0], ds[1]]
    return sp.lambdify([x], (chain, stiffness_chain, a, q), "numpy", cse=True)
