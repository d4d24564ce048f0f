"""Quanser rotary inverted pendulum, thesis 7.4, eq. (7.5)-(7.14), Table 7.1.

Generalized coordinates q = [alpha, theta]: the arm angle and the pendulum angle from the
upward vertical (theta = 0 upright). State ``x = [alpha, theta, alpha', theta']``,
input ``u = [v]`` (motor voltage [V]), outputs ``[alpha, theta]`` [rad]::

    M(q) q'' + h(q, q') + D q' + g(q) = [tau_m, 0]                       (7.5)
    M = [[I1 + m2 (l1^2 + l2^2 sin^2 theta), -m2 l1 l2 cos theta],
         [-m2 l1 l2 cos theta,                I2]]                         (7.6)
    h = [ m2 l2^2 sin(2 theta) alpha' theta' + m2 l1 l2 sin(theta) theta'^2,
         -m2 l2^2 sin(theta) cos(theta) alpha'^2 ]
    D = diag(d_alpha, d_theta),  g = [0, -m2 l2 g sin theta]               (7.8)
    tau_m = (K_m G_r / R_m) v - (K_m^2 G_r^2 / R_m) alpha'                  (7.9)

Derivation: h = C(q, q') q' is built from the Christoffel symbols of M (the Lagrangian of
(7.6) with the potential m2 g l2 cos theta), which is what makes the energy
E = 1/2 q'^T M q' + m2 g l2 cos(theta) constant without input and friction. The printed
(7.7) has the opposite sign (a test shows its energy drift).

Sensors (7.14): the arm potentiometer gives alpha / P_s volts (P_s = 1.637 rad/V); the
pendulum encoder counts theta E_r (E_r = 651.9 counts/rad, printed as "rad step^-1": a
4096-count encoder, 4096 / 2 pi = 651.9).

The right-hand side (M solved in closed form) and its RK4 loop are compiled
(:mod:`.jit`); :func:`f` and :func:`advance` take the parameter dataclass.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from .jit import njit

STATES = ("alpha", "theta", "alpha_dot", "theta_dot")
INPUTS = ("v",)
OUTPUTS = ("alpha", "theta")


@dataclass(frozen=True)
class PendulumParams:
    """Table 7.1, SI units (gravity g added)."""

    Km: float = 0.00767
    Rm: float = 2.6
    Gr: float = 60.5
    l1: float = 0.2
    m1: float = 0.128
    I1: float = 0.0044
    d_alpha: float = 0.0001
    l2: float = 0.43
    m2: float = 0.14
    I2: float = 0.019
    d_theta: float = 0.0152
    P_s: float = 1.637
    E_r: float = 651.9
    g: float = 9.81

    @property
    def K_v(self) -> float:
        """Torque per volt, K_m G_r / R_m [N m/V]."""
        return self.Km * self.Gr / self.Rm

    @property
    def K_alpha(self) -> float:
        """Back-EMF damping, K_m^2 G_r^2 / R_m [N m s/rad]."""
        return self.Km ** 2 * self.Gr ** 2 / self.Rm


def mass_matrix(theta: float, p: PendulumParams) -> np.ndarray:
    """M(q) of eq. (7.6), shape (2, 2)."""
    c, s = math.cos(theta), math.sin(theta)
    m12 = -p.m2 * p.l1 * p.l2 * c
    return np.array([[p.I1 + p.m2 * (p.l1 ** 2 + p.l2 ** 2 * s * s), m12], [m12, p.I2]])


def coriolis(theta: float, alpha_dot: float, theta_dot: float, p: PendulumParams) -> np.ndarray:
    """h = C(q, q') q' from the Christoffel symbols of M, shape (2,)."""
    s, c = math.sin(theta), math.cos(theta)
    return np.array([2 * p.m2 * p.l2 ** 2 * s * c * alpha_dot * theta_dot
                     + p.m2 * p.l1 * p.l2 * s * theta_dot ** 2,
                     -p.m2 * p.l2 ** 2 * s * c * alpha_dot ** 2])


@lru_cache(maxsize=32)
def _packed(p: PendulumParams) -> np.ndarray:
    return np.array([p.I1, p.I2, p.m2, p.l1, p.l2, p.g, p.d_alpha, p.d_theta, p.K_v,
                     p.K_alpha])


@njit(cache=True)
def _rhs_forced(x, u, tau, q):
    I1, I2, m2, l1, l2, g, d_alpha, d_theta, K_v, K_alpha = (
        q[0], q[1], q[2], q[3], q[4], q[5], q[6], q[7], q[8], q[9])
    theta, alpha_dot, theta_dot = x[1], x[2], x[3]
    s, c = math.sin(theta), math.cos(theta)
    m11 = I1 + m2 * (l1 * l1 + l2 * l2 * s * s)
    m12 = -m2 * l1 * l2 * c
    r1 = (K_v * u[0] - K_alpha * alpha_dot
          - (2.0 * m2 * l2 * l2 * s * c * alpha_dot * theta_dot + m2 * l1 * l2 * s * theta_dot ** 2)
          - d_alpha * alpha_dot + tau[0])
    r2 = m2 * l2 * g * s + m2 * l2 * l2 * s * c * alpha_dot ** 2 - d_theta * theta_dot + tau[1]
    det = m11 * I2 - m12 * m12
    dx = np.empty(4)
    dx[0] = alpha_dot
    dx[1] = theta_dot
    dx[2] = (I2 * r1 - m12 * r2) / det
    dx[3] = (m11 * r2 - m12 * r1) / det
    return dx


_NO_FORCE = np.zeros(2)


@njit(cache=True)
def _rhs(x, u, q):
    return _rhs_forced(x, u, _NO_FORCE, q)


@njit(cache=True)
def _outputs(x, q):
    return np.array([x[0], x[1]])


@njit(cache=True)
def _rk4_run(x, u, q, h, steps):
    for _ in range(steps):
        k1 = _rhs(x, u, q)
        k2 = _rhs(x + 0.5 * h * k1, u, q)
        k3 = _rhs(x + 0.5 * h * k2, u, q)
        k4 = _rhs(x + h * k3, u, q)
        x = x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return x


def f(t: float, x: np.ndarray, u: np.ndarray, p: PendulumParams) -> np.ndarray:
    """Time derivative of the state; see the module docstring (M q'' = [tau, m2 l2 g sin
    theta] - h - D q', with h the Christoffel term of :func:`coriolis`)."""
    return _rhs(np.asarray(x, dtype=float), np.asarray(u, dtype=float), _packed(p))


def advance(x: np.ndarray, u: np.ndarray, p: PendulumParams, dt: float,
            substeps: int) -> np.ndarray:
    """The state after ``dt`` [s] with ``u`` held, by ``substeps`` RK4 steps."""
    return _rk4_run(np.asarray(x, dtype=float), np.asarray(u, dtype=float), _packed(p),
                    dt / substeps, substeps)


def output(x: np.ndarray) -> np.ndarray:
    """``[alpha, theta]`` [rad], shape (2,)."""
    return x[:2].copy()


def energy(x: np.ndarray, p: PendulumParams) -> float:
    """Kinetic plus potential energy [J] (zero potential at theta = pi/2)."""
    qd = x[2:]
    return 0.5 * qd @ mass_matrix(x[1], p) @ qd + p.m2 * p.g * p.l2 * math.cos(x[1])


def linearized_upright(p: PendulumParams) -> tuple[np.ndarray, np.ndarray]:
    """A (4, 4) and B (4, 1) of the model linearized at the upright equilibrium x = 0::

        M0 q'' = -(D + diag(K_alpha, 0)) q' + [0, m2 l2 g] theta + [K_v, 0] v
    """
    M0 = mass_matrix(0.0, p)
    Minv = np.linalg.inv(M0)
    damping = np.diag([p.d_alpha + p.K_alpha, p.d_theta])
    stiffness = np.array([[0.0, 0.0], [0.0, -p.m2 * p.l2 * p.g]])
    A = np.zeros((4, 4))
    A[:2, 2:] = np.eye(2)
    A[2:, :2] = -Minv @ stiffness
    A[2:, 2:] = -Minv @ damping
    B = np.zeros((4, 1))
    B[2:, 0] = Minv @ np.array([p.K_v, 0.0])
    return A, B
