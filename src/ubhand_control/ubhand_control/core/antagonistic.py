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
