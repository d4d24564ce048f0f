"""Feedback linearization with velocities estimated from positions (thesis chapter 6).

The velocity estimate is the filtered derivative of eq. (6.6)-(6.7),
``xi' = -D xi - D^2 q``, ``zeta = xi + D q`` (zeta = d s/(s + d) q per joint), and the
controller is eq. (6.11)-(6.12): ``u = q_d'' + K_p (q_d - q) + K_v (q_d' - zeta)``,
``tau = M(q) u + C(q, zeta) zeta + g(q)``: the Coriolis term is cancelled with the
estimate, not the true velocity, and the mismatch alpha of eq. (6.14) is what can
destabilize the arm.

:func:`stability_conditions` evaluates Theorem 1's sufficient conditions (6.30)-(6.32)
(V positive definite) and (6.49)-(6.50) (V' negative in the ball of eq. (6.46)) for
given gains: the largest eta for which (6.49)-(6.50) hold is

    eta_max = min(l_m{K_v} - l_M{D} / (2 l_m{K_p}),
                  l_m{D} / l_M{K_p} - 1 / l_m{K_v} - l_M{D} / (2 l_m{K_p}))

and with k_m = k_C1 / l_m{M} (eq. (6.42), :func:`coriolis_bound`) the ball is the set
of states with ``||q'|| + ||zeta|| / l_m{K_p} + ||q_d - q|| / l_m{K_v} < eta_max / k_m``.
Linearized about a set-point the loop is always stable (per joint the characteristic
polynomial s^3 + d s^2 + (K_v d + K_p) s + K_p d passes Routh's test for any d > 0): it
is the Coriolis mismatch at speed that a slow filter (small D) cannot keep in check.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize

from ubhand_description.models.two_link import TwoLinkParams, coriolis, gravity, mass_matrix

from .filters import StateVariableFilter


def _eig(matrix: np.ndarray) -> tuple[float, float]:
    values = np.linalg.eigvalsh(np.asarray(matrix, dtype=float))
    return float(values[0]), float(values[-1])


@dataclass(frozen=True)
class StabilityConditions:
    """Theorem 1's conditions for one choice of gains: each margin is the left side minus
    the right side of its inequality (the condition holds when it is > 0); those of
    (6.49)-(6.50) are at eta = 0 (each falls by eta)."""

    margin_6_30: float
    margin_6_31: float
    margin_6_32: float
    margin_6_49: float
    margin_6_50: float
    k_m: float               # k_C1 / l_m{M}, eq. (6.42) [1/rad]

    @property
    def eta_max(self) -> float:
        """Largest eta with (6.49) and (6.50) both holding."""
        return min(self.margin_6_49, self.margin_6_50)

    @property
    def lyapunov_positive(self) -> bool:
        """(6.30)-(6.32): P_l, hence V, positive definite."""
        return min(self.margin_6_30, self.margin_6_31, self.margin_6_32) > 0.0

    @property
    def holds(self) -> bool:
        """All of Theorem 1: a stability ball of non-zero size exists."""
        return self.lyapunov_positive and self.eta_max > 0.0

    def ball_radius(self) -> float:
        """Bound on ``||q'|| + ||zeta|| / l_m{K_p} + ||q~|| / l_m{K_v}`` inside which V'
        is negative (0 when there is no ball)."""
        return max(self.eta_max, 0.0) / self.k_m


def coriolis_bound(p: TwoLinkParams, grid: int = 73) -> tuple[float, float]:
    """k_C1 of Property 1, eq. (6.41), and the smallest eigenvalue of M(q) over all q.

    k_C1 = max over q and unit x, y of ||C(q, x) y||: C is linear in x and h(q) = m_2 a_1
    a_c2 sin q_2 factors out, so k_C1 = m_2 a_1 a_c2 times the bound of the unit map,
    found by maximising over the two angles of x and y. M depends on q_2 only.
    """
    unit = TwoLinkParams(m1=p.m1, m2=1.0, a1=1.0, ac1=p.ac1, ac2=1.0, I1=p.I1, I2=p.I2)
    q = np.array([0.0, math.pi / 2])            # sin q_2 = 1

    def negative_norm(angles):
        x = np.array([math.cos(angles[0]), math.sin(angles[0])])
        y = np.array([math.cos(angles[1]), math.sin(angles[1])])
        return -float(np.linalg.norm(coriolis(q, x, unit) @ y))

    starts = np.linspace(0.0, math.pi, 7)
    best = min(minimize(negative_norm, [a, b], method="Nelder-Mead",
                        options={"xatol": 1e-10, "fatol": 1e-12}).fun
               for a in starts for b in starts)
    k_c1 = -best * p.m2 * p.a1 * p.ac2
    lowest = min(_eig(mass_matrix(np.array([0.0, q2]), p))[0]
                 for q2 in np.linspace(0.0, 2 * math.pi, grid))
    return k_c1, lowest


def stability_conditions(k_p: np.ndarray, k_v: np.ndarray, d: np.ndarray,
                         p: TwoLinkParams) -> StabilityConditions:
    """Theorem 1 for gains ``k_p``, ``k_v`` (the K_d of (6.5), K_v in (6.13)) and filter
    ``d``, each a symmetric positive definite matrix, shape (n, n); ``p`` gives k_m."""
    kp_m, kp_M = _eig(k_p)
    kv_m, kv_M = _eig(k_v)
    d_m, d_M = _eig(d)
    if min(kp_m, kv_m, d_m) <= 0.0:
        raise ValueError("K_p, K_v and D must be positive definite "
                         f"(smallest eigenvalues {kp_m}, {kv_m}, {d_m})")
    k_c1, m_low = coriolis_bound(p)
    cross = 0.5 * d_M / kp_m
    return StabilityConditions(margin_6_30=kv_m / d_M - 1.0 / kp_m,
                               margin_6_31=kp_m - 1.0 / kv_m,
                               margin_6_32=1.0 - 1.0 / kp_m - 1.0 / kv_m,
                               margin_6_49=kv_m - cross,
                               margin_6_50=d_m / kp_M - 1.0 / kv_m - cross,
                               k_m=k_c1 / m_low)


def lyapunov(zeta: np.ndarray, q_error: np.ndarray, dq: np.ndarray, k_p: np.ndarray,
             k_v: np.ndarray, d: np.ndarray) -> float:
    """V of eq. (6.22) for a constant set-point (q_error = q_d - q)."""
    return float(0.5 * zeta @ k_v @ np.linalg.inv(d) @ zeta + 0.5 * dq @ dq
                 + 0.5 * q_error @ k_p @ q_error - dq @ np.linalg.inv(k_v) @ q_error
                 - dq @ np.linalg.inv(k_p) @ zeta)


class FilteredFeedbackLinearization:
    """Eq. (6.6)-(6.7), (6.11)-(6.12) on a two-link arm, from joint positions only.

    Parameters
    ----------
    k_p, k_v, d : ndarray, shape (2,)
        Diagonals of K_p [1/s^2], K_v [1/s] and D [1/s].
    p : TwoLinkParams
        The model the controller cancels (the plant's, or a wrong one).

    The velocity estimate is the state-variable filter of :mod:`.filters` (6.6)-(6.9),
    one per joint, at rest on the first sample after :meth:`reset`.
    """

    def __init__(self, k_p, k_v, d, p: TwoLinkParams):
        self.k_p, self.k_v, self.d = (np.asarray(v, dtype=float) for v in (k_p, k_v, d))
        self.p = p
        self._filters = [StateVariableFilter(float(bandwidth), 1) for bandwidth in self.d]
        self.reset()

    def reset(self) -> None:
        for velocity_filter in self._filters:
            velocity_filter.reset()
        self.zeta = np.zeros(len(self._filters))

    def update(self, measured: np.ndarray, reference: tuple, dt: float) -> np.ndarray:
        """Joint torques [N m], shape (2,), for measured joint angles [rad] and the
        reference (q_d, q_d', q_d''), each shape (2,)."""
        q = np.asarray(measured, dtype=float)
        q_d, dq_d, ddq_d = (np.asarray(r, dtype=float) for r in reference)
        self.zeta = np.array([f.update(q[i:i + 1], dt)[0] for i, f in enumerate(self._filters)])
        u = ddq_d + self.k_p * (q_d - q) + self.k_v * (dq_d - self.zeta)
        return (mass_matrix(q, self.p) @ u + coriolis(q, self.zeta, self.p) @ self.zeta
                + gravity(q, self.p))
