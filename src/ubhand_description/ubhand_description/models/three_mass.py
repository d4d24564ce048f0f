"""Three-mass model of a tendon-sheath transmission, eq. (3.17)-(3.22).

Masses on one axis, positive towards the actuator: actuator m1 at x1, the tendon as one
macro element m3 at x3, load m2 at x2; the tendon is the two springs k between them
(stretched: x1 > x3 > x2). The load is held by the environment spring k_env (the
laboratory rig of Fig. 3.13); ``f_env`` is any other force on it (the disturbance d).

State ``x = [x1, x1', x2, x2', x3, x3', F_f]`` [m, m/s, N]; input ``u = [f_act, d]`` [N];
outputs ``y = [x1, x2, T_in, T_out]`` (eq. (3.22)) with the tensions positive when the
tendon is stretched::

    T_in  = k (x1 - x3),   T_out = k (x3 - x2)
    m1 x1'' = f_act - b1 x1' - T_in                                  (3.17)
    m2 x2'' = T_out - b2 x2' - k_env x2 + d                          (3.18)
    m3 x3'' = T_in - T_out - b3 x3' - F_f                            (3.19)
    F_f'    = sigma (x3' - F_f |x3'| / F_c),  F_c = mu gamma (T_in + T_out) / 2   (3.20)

Derivation of the friction bound: the macro element presses on the sheath with
N = T gamma (eq. (3.8) over the whole arc), T being its mean tension (T_in + T_out)/2, so
Coulomb's bound is mu N. The printed (3.20), mu gamma k (x2 - x1), has the opposite sign
in this convention (the printed C matrix counts tension negative) and lacks the 1/2; with
the 1/2 the sliding balance T_in - T_out = F_c gives T_out/T_in = (1 - nu/2)/(1 + nu/2),
the (1,1) Pade approximant of exp(-nu) of eq. (3.7), nu = mu gamma (error nu^3/12). The
bound's tension is taken by magnitude with a small floor, so a slack tendon keeps a
finite, tiny friction instead of a division by zero. The exact Dahl solution never leaves
[-F_c, F_c]; the model uses F_f clipped to that interval, so a bound that shrinks fast
(the tendon going slack) cannot make the friction state stiff enough to blow up RK4.

Defaults: derived from Table 7.2 (n = 15 elements of k = 6e4 N/m in series: total
stiffness 3750 N/m, so the two half-springs are k = 7500 N/m; m3 = 15 x 1e-5 kg; sigma =
15 x K_b so that the sum of the elements' bristles is kept) with gamma = pi/2 and the
ASSUMED rig masses and dampings of :class:`ThreeMassParams`.

The right-hand side and its RK4 loop are compiled (:mod:`.jit`); :func:`f` and
:func:`advance` take the parameter dataclass.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from .jit import njit

STATES = ("x1", "v1", "x2", "v2", "x3", "v3", "F_f")
INPUTS = ("f_act", "d")
OUTPUTS = ("x_act", "x_load", "t_in", "t_out")


@dataclass(frozen=True)
class ThreeMassParams:
    """Parameters of the three-mass model, SI units.

    Attributes
    ----------
    m1, m2, m3 : float
        Actuator [kg] (ASSUMED 0.1), load [kg] (ASSUMED 0.05), tendon (1.5e-4, Table 7.2).
    b1, b2, b3 : float
        Viscous friction of actuator, load (ASSUMED 2 N s/m each) and tendon-sheath
        (ASSUMED 0.05 N s/m) [N s/m].
    k : float
        Each half of the tendon [N/m].
    mu : float
        Coulomb coefficient tendon-sheath (Table 7.2).
    gamma : float
        Total bending angle of the sheath [rad].
    sigma : float
        Dahl bristle stiffness [N/m].
    k_env : float
        Environment spring on the load [N/m] (Table 7.2).
    friction_floor : float
        Smallest Coulomb bound [N], for a slack tendon.
    c_t : float
        Damping of the tendon's elasticity [N s/m] (0: the thesis's purely elastic tendon).
    unilateral, slack : float
        With ``unilateral`` 1 the tendon cannot push and is slack until stretched by
        ``slack`` [m]: T = max(0, k (stretch - slack) + c_t stretch'); 0 (the thesis's
        linear model) lets it carry compression.
    sheath_compliance : float
        Compliance of the sheath in series with the tendon [m/N]: each half-spring's
        stiffness becomes k / (1 + k sheath_compliance).
    """

    m1: float = 0.1
    m2: float = 0.05
    m3: float = 1.5e-4
    b1: float = 2.0
    b2: float = 2.0
    b3: float = 0.05
    k: float = 7500.0
    mu: float = 0.1186
    gamma: float = math.pi / 2
    sigma: float = 1.5e4
    k_env: float = 100.0
    friction_floor: float = 1e-6
    c_t: float = 0.0
    unilateral: float = 0.0
    slack: float = 0.0
    sheath_compliance: float = 0.0

    @property
    def nu(self) -> float:
        """mu gamma = mu L / R of eq. (3.7)."""
        return self.mu * self.gamma


@njit(cache=True)
def _tension(stretch, rate, k, c_t, unilateral, slack):
    if unilateral > 0.0:
        if stretch <= slack:
            return 0.0
        return max(0.0, k * (stretch - slack) + c_t * rate)
    return k * stretch + c_t * rate


def tensions(x: np.ndarray, p: ThreeMassParams) -> tuple[float, float]:
    """(T_in, T_out) [N] of state ``x``."""
    k = p.k / (1.0 + p.k * p.sheath_compliance)
    return (_tension(x[0] - x[4], x[1] - x[5], k, p.c_t, p.unilateral, p.slack),
            _tension(x[4] - x[2], x[5] - x[3], k, p.c_t, p.unilateral, p.slack))


@lru_cache(maxsize=32)
def _packed(p: ThreeMassParams) -> np.ndarray:
    return np.array([p.m1, p.m2, p.m3, p.b1, p.b2, p.b3, p.k / (1.0 + p.k * p.sheath_compliance),
                     p.mu * p.gamma, p.sigma, p.k_env, p.friction_floor, p.c_t, p.unilateral,
                     p.slack])


@njit(cache=True)
def _rhs_forced(x, u, tau, q):
    m1, m2, m3, b1, b2, b3, k, nu, sigma, k_env, floor, c_t, unilateral, slack = (
        q[0], q[1], q[2], q[3], q[4], q[5], q[6], q[7], q[8], q[9], q[10], q[11], q[12], q[13])
    x1, v1, x2, v2, x3, v3, friction = x[0], x[1], x[2], x[3], x[4], x[5], x[6]
    t_in = _tension(x1 - x3, v1 - v3, k, c_t, unilateral, slack)
    t_out = _tension(x3 - x2, v3 - v2, k, c_t, unilateral, slack)
    bound = max(nu * abs(t_in + t_out) / 2.0, floor)
    friction = min(max(friction, -bound), bound)
    dx = np.empty(7)
    dx[0] = v1
    dx[1] = (u[0] - b1 * v1 - t_in + tau[0]) / m1
    dx[2] = v2
    dx[3] = (t_out - b2 * v2 - k_env * x2 + u[1] + tau[1]) / m2
    dx[4] = v3
    dx[5] = (t_in - t_out - b3 * v3 - friction) / m3
    dx[6] = sigma * (v3 - friction * abs(v3) / bound)
    return dx


_NO_FORCE = np.zeros(2)


@njit(cache=True)
def _rhs(x, u, q):
    return _rhs_forced(x, u, _NO_FORCE, q)


@njit(cache=True)
def _outputs(x, q):
    k, c_t, unilateral, slack = q[6], q[11], q[12], q[13]
    return np.array([x[0], x[2], _tension(x[0] - x[4], x[1] - x[5], k, c_t, unilateral, slack),
                     _tension(x[4] - x[2], x[5] - x[3], k, c_t, unilateral, slack)])


@njit(cache=True)
def _rk4_run(x, u, q, h, steps):
    for _ in range(steps):
        k1 = _rhs(x, u, q)
        k2 = _rhs(x + 0.5 * h * k1, u, q)
        k3 = _rhs(x + 0.5 * h * k2, u, q)
        k4 = _rhs(x + h * k3, u, q)
        x = x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return x


def f(t: float, x: np.ndarray, u: np.ndarray, p: ThreeMassParams) -> np.ndarray:
    """Time derivative of the state; see the module docstring."""
    return _rhs(np.asarray(x, dtype=float), np.asarray(u, dtype=float), _packed(p))


def advance(x: np.ndarray, u: np.ndarray, p: ThreeMassParams, dt: float,
            substeps: int) -> np.ndarray:
    """The state after ``dt`` [s] with ``u`` held, by ``substeps`` RK4 steps."""
    return _rk4_run(np.asarray(x, dtype=float), np.asarray(u, dtype=float), _packed(p),
                    dt / substeps, substeps)


def output(x: np.ndarray, p: ThreeMassParams) -> np.ndarray:
    """``[x_act, x_load, t_in, t_out]``, shape (4,)."""
    t_in, t_out = tensions(x, p)
    return np.array([x[0], x[2], t_in, t_out])


def equilibrium(tension: float, p: ThreeMassParams) -> np.ndarray:
    """Rest state with a uniform tendon tension [N] held by the environment spring."""
    x2 = tension / p.k_env
    x3 = x2 + tension / p.k
    return np.array([x3 + tension / p.k, 0.0, x2, 0.0, x3, 0.0, 0.0])


@dataclass(frozen=True)
class LinearThreeMass:
    """Eq. (3.21)-(3.22): x' = A x + B u + H d, y = C x, w = E x.

    State ``[x1, x1', x2, x2', x3, x3']``, u = f_act, d = [F_env, F_f],
    y = [x1, x2, T_in, T_out], w = T_out. ``with_environment`` folds the environment
    spring into A (then F_env is only the extra force d), which is the rig the tension
    controllers run on; without it, A is exactly (3.21) and has an eigenvalue at 0.
    """

    A: np.ndarray
    B: np.ndarray
    H: np.ndarray
    C: np.ndarray
    E: np.ndarray


def linear_model(p: ThreeMassParams, with_environment: bool = False) -> LinearThreeMass:
    """The matrices of eq. (3.21)-(3.22) (tensions positive when stretched)."""
    k = p.k
    k_env = p.k_env if with_environment else 0.0
    A = np.array([
        [0, 1, 0, 0, 0, 0],
        [-k / p.m1, -p.b1 / p.m1, 0, 0, k / p.m1, 0],
        [0, 0, 0, 1, 0, 0],
        [0, 0, -(k + k_env) / p.m2, -p.b2 / p.m2, k / p.m2, 0],
        [0, 0, 0, 0, 0, 1],
        [k / p.m3, 0, k / p.m3, 0, -2 * k / p.m3, -p.b3 / p.m3],
    ], dtype=float)
    B = np.array([[0], [1 / p.m1], [0], [0], [0], [0]], dtype=float)
    H = np.array([[0, 0], [0, 0], [0, 0], [1 / p.m2, 0], [0, 0], [0, -1 / p.m3]], dtype=float)
    C = np.array([[1, 0, 0, 0, 0, 0],
                  [0, 0, 1, 0, 0, 0],
                  [k, 0, 0, 0, -k, 0],
                  [0, 0, -k, 0, k, 0]], dtype=float)
    return LinearThreeMass(A=A, B=B, H=H, C=C, E=C[3:4].copy())
