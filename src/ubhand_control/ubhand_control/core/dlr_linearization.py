"""Feedback linearization of the DLR joint (thesis 5.5), derived by computer algebra.

The model is the plant's, eq. (5.40)-(5.42) with the visco-elastic elements of (5.2)
while both are compressed (:mod:`ubhand_description.models.dlr_joint`, a test checks that the two
agree), written as ``x' = f(x) + G u`` with x = [theta, theta', alpha, alpha', beta,
beta'] (5.44) and u = [tau_alpha, tau_beta]. The outputs are theta and the stiffness of
eq. (5.46), ``S = gamma r_j^2 (k (e_a + e_b) + b (eps_a' e_a + eps_b' e_b))`` with
e = exp(gamma eps). The Lie derivatives are taken by sympy from that model once per
parameter set and compiled to numpy functions, instead of transcribing the printed
(5.80)-(5.81), (5.102)-(5.104), whose indices are garbled in places.

Three laws, all ending in a linear, decoupled error dynamics whose poles are all at
``-position_bandwidth`` (theta) and ``-stiffness_bandwidth`` (S):

* ``static`` (5.85)-(5.97): theta has relative degree 3 and S degree 1 (b > 0 carries u
  into theta''' and S'), so ``u = Q^-1 (v - [L_f^3 theta, L_f S])`` with Q of (5.83) and
  ``theta''' = v_theta``, ``S' = v_S``. Q is proportional to b: the law is
  ill-conditioned as b -> 0. The two remaining states are the zero dynamics, and the
  printed (5.79) is not it: it drops the input, which on the zero-dynamics manifold is
  not zero. There theta' = theta'' = 0 forces F_a = F_b, and S = gamma r_j^2 (F_a + F_b
  + 2 k) constant fixes both forces at F*; each element then obeys
  ``k (e^(gamma eps) - 1) + b eps' e^(gamma eps) = F*``, which linearized is
  ``eps' = -(k gamma / b) (eps - eps*)``: two poles at -k gamma / b (-179 1/s for Table
  5.3), the element's own relaxation, whatever the motors' friction b_m (tested on the
  closed loop's Jacobian). As b -> 0 they run off to infinity, the same singularity.
* ``dynamic`` (5.98)-(5.111): u becomes the controller's state and u' its output, so that
  theta'''' = v_theta and S'' = v_S (relative degrees 4 and 2, no zero dynamics left in
  the plant). Derived here from the extended system [x, u], so every term quadratic in u
  is kept.
* ``elastic``, the limit b -> 0 of (5.112): with purely elastic elements (5.1) theta has
  degree 4 and S degree 2 in u itself, and ``u = R^-1 (v - [L_f^4 theta, L_f^2 S])``: the
  static law of chapter 4, eq. (4.22), for one joint.

Each needs the full state: the controller estimates the three velocities with the
state-variable filter of eq. (6.6)-(6.9) from the measured positions.
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from functools import lru_cache
from math import comb

import numpy as np
import sympy as sp

from ubhand_description.core.dlr_joint import DlrJointParams

from .filters import StateVariableFilter

LAWS = ("static", "dynamic", "elastic")


def _model(p: DlrJointParams, b: float):
    """Symbols x, u and the model's f(x), G, S(x) (sympy), for damping ``b``."""
    x = sp.symbols("theta dtheta alpha dalpha beta dbeta", real=True)
    u = sp.symbols("tau_alpha tau_beta", real=True)
    theta, dtheta, alpha, dalpha, beta, dbeta = x
    eps_a, eps_b = p.r_m * alpha + p.r_j * theta, p.r_m * beta - p.r_j * theta
    deps_a, deps_b = p.r_m * dalpha + p.r_j * dtheta, p.r_m * dbeta - p.r_j * dtheta
    e_a, e_b = sp.exp(p.gamma * eps_a), sp.exp(p.gamma * eps_b)
    force_a = p.k * (e_a - 1) + b * deps_a * e_a
    force_b = p.k * (e_b - 1) + b * deps_b * e_b
    gravity = -p.m_j * p.g * p.l_c * sp.sin(theta)
    f = sp.Matrix([dtheta, (-p.b_j * dtheta - p.r_j * (force_a - force_b) + gravity) / p.J_j,
                   dalpha, (-p.b_m * dalpha - p.backdrive * p.r_m * force_a) / p.J_m,
                   dbeta, (-p.b_m * dbeta - p.backdrive * p.r_m * force_b) / p.J_m])
    g = sp.Matrix([[0, 0], [0, 0], [0, 0], [1 / p.J_m, 0], [0, 0], [0, 1 / p.J_m]])
    stiffness = p.gamma * p.r_j ** 2 * (p.k * (e_a + e_b) + b * (deps_a * e_a + deps_b * e_b))
    return sp.Matrix(x), sp.Matrix(u), f, g, stiffness


def _lie(expr, f, x):
    return (sp.Matrix([expr]).jacobian(x) * f)[0, 0]


@lru_cache(maxsize=8)
def _compiled(p: DlrJointParams, law: str):
    """numpy functions of (x) or (x, u) for ``law`` (module docstring)."""
    x, u, f, g, stiffness = _model(p, 0.0 if law == "elastic" else p.b)
    theta = x[0]
    ddtheta = _lie(_lie(theta, f, x), f, x)
    if law == "static":
        # theta''' = a_theta + Q_theta u,  S' = a_S + Q_S u
        grad_dd = sp.Matrix([ddtheta]).jacobian(x)
        grad_s = sp.Matrix([stiffness]).jacobian(x)
        a = sp.Matrix([(grad_dd * f)[0], (grad_s * f)[0]])
        q = sp.Matrix.vstack(grad_dd * g, grad_s * g)
        outputs = (ddtheta, stiffness, a, q)
        return sp.lambdify([x], outputs, "numpy")
    if law == "elastic":
        d3 = _lie(ddtheta, f, x)
        ds = _lie(stiffness, f, x)
        grad_d3 = sp.Matrix([d3]).jacobian(x)
        grad_ds = sp.Matrix([ds]).jacobian(x)
        a = sp.Matrix([(grad_d3 * f)[0], (grad_ds * f)[0]])
        r = sp.Matrix.vstack(grad_d3 * g, grad_ds * g)
        # With b = 0 the input reaches neither theta''' nor S': degrees 4 and 2.
        assert (sp.Matrix([ddtheta]).jacobian(x) * g).is_zero_matrix
        outputs = (ddtheta, d3, stiffness, ds, a, r)
        return sp.lambdify([x], outputs, "numpy")
    # dynamic: on the extended system [x, u] with input u'
    grad_dd = sp.Matrix([ddtheta]).jacobian(x)
    grad_s = sp.Matrix([stiffness]).jacobian(x)
    d3 = (grad_dd * (f + g * u))[0]                   # theta''' (depends on u)
    ds = (grad_s * (f + g * u))[0]                    # S'
    closed = f + g * u
    a = sp.Matrix([(sp.Matrix([d3]).jacobian(x) * closed)[0],
                   (sp.Matrix([ds]).jacobian(x) * closed)[0]])
    q = sp.Matrix([[sp.diff(d3, u[0]), sp.diff(d3, u[1])],
                   [sp.diff(ds, u[0]), sp.diff(ds, u[1])]])
    # Torques that keep both motors unaccelerated: the controller's state starts there.
    holding = -(f[[3, 5], 0] * p.J_m)
    outputs = (ddtheta, d3, stiffness, ds, a, q)
    return sp.lambdify([x, u], outputs, "numpy"), sp.lambdify([x], holding, "numpy")


def binomial_gains(order: int, bandwidth: float) -> np.ndarray:
    """K_0..K_(order-1) placing every pole of the order-``order`` error chain at
    -bandwidth: (s + w)^n = s^n + sum K_i s^i."""
    return np.array([comb(order, i) * bandwidth ** (order - i) for i in range(order)])


@dataclass(frozen=True)
class LinearizationReference:
    """theta_d and its derivatives up to the 4th [rad, rad/s^i]; S_d and its first two
    [N m/rad, per s^i]. A law uses the ones its degrees need."""

    theta: tuple[float, float, float, float, float]
    stiffness: tuple[float, float, float]


class DlrFeedbackLinearization:
    """Joint position and stiffness control of the DLR joint by feedback linearization.

    Parameters
    ----------
    p : DlrJointParams
        The model the law cancels.
    law : {"static", "dynamic", "elastic"}
        Module docstring.
    position_bandwidth, stiffness_bandwidth : float
        Where the error poles go [rad/s].
    velocity_bandwidth : float
        d of the state-variable filters that estimate theta', alpha', beta' [rad/s].
    torque_limit : float
        Output saturation [N m].
    """

    def __init__(self, p: DlrJointParams, law: str, position_bandwidth: float,
                 stiffness_bandwidth: float, velocity_bandwidth: float,
                 torque_limit: float):
        if law not in LAWS:
            raise ValueError(f"law {law!r} is not one of {LAWS}")
        self.p = p
        self.law = law
        compiled = _compiled(p if law != "elastic" else replace(p, b=0.0), law)
        self._functions, self._holding = compiled if law == "dynamic" else (compiled, None)
        degrees = (3, 1) if law == "static" else (4, 2)
        self.k_theta = binomial_gains(degrees[0], position_bandwidth)
        self.k_stiffness = binomial_gains(degrees[1], stiffness_bandwidth)
        self.torque_limit = torque_limit
        self._filter = StateVariableFilter(velocity_bandwidth, 3)
        self.reset()

    def reset(self) -> None:
        self._filter.reset()
        self.u = np.zeros(2)
        self.state = None
        self._u_started = False

    def update(self, measured: np.ndarray, reference: LinearizationReference, dt: float,
               velocities: np.ndarray | None = None) -> np.ndarray:
        """Motor torques [tau_alpha, tau_beta] [N m] for measured [theta, alpha, beta]
        [rad]; ``velocities`` (their rates) replace the filter's estimates when given."""
        positions = np.asarray(measured, dtype=float)
        rates = self._filter.update(positions, dt) if velocities is None else np.asarray(
            velocities, dtype=float)
        x = np.array([positions[0], rates[0], positions[1], rates[1], positions[2], rates[2]])
        self.state = x
        theta_d, s_d = np.asarray(reference.theta), np.asarray(reference.stiffness)
        if self.law == "static":
            ddtheta, stiffness, a, q = self._functions(x)
            chain = np.array([x[0], x[1], ddtheta])
            v = np.array([theta_d[3] + self.k_theta @ (theta_d[:3] - chain),
                          s_d[1] + self.k_stiffness @ (s_d[:1] - [stiffness])])
            u = np.linalg.solve(np.asarray(q, dtype=float), v - np.ravel(a))
        elif self.law == "elastic":
            ddtheta, d3, stiffness, ds, a, r = self._functions(x)
            v = self._outer(x, ddtheta, d3, stiffness, ds, theta_d, s_d)
            u = np.linalg.solve(np.asarray(r, dtype=float), v - np.ravel(a))
        else:
            if self._u_started is False:
                self.u = np.ravel(self._holding(x)).astype(float)
                self._u_started = True
            ddtheta, d3, stiffness, ds, a, q = self._functions(x, self.u)
            v = self._outer(x, ddtheta, d3, stiffness, ds, theta_d, s_d)
            u_rate = np.linalg.solve(np.asarray(q, dtype=float), v - np.ravel(a))
            u = self.u + dt * u_rate
        self.u = np.clip(u, -self.torque_limit, self.torque_limit)
        return self.u.copy()

    def _outer(self, x, ddtheta, d3, stiffness, ds, theta_d, s_d) -> np.ndarray:
        """v of eq. (5.113)-(5.115): feedforward plus the error chain's feedback."""
        chain = np.array([x[0], x[1], ddtheta, d3])
        return np.array([theta_d[4] + self.k_theta @ (theta_d[:4] - chain),
                         s_d[2] + self.k_stiffness @ (s_d[:2] - np.array([stiffness, ds]))])
