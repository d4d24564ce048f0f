"""Lumped-parameter tendon-sheath model with Dahl friction, eq. (3.14)-(3.16), (7.15)-(7.22).

Nodes on one axis, positive towards the actuator: the actuator x_0, the tendon elements
x_1..x_n, the load x_(n+1) held by the environment spring k_env; n + 1 springs k and
dampers c join neighbours (stretched: x_0 > x_1 > ... > x_(n+1)).

State ``[x_0..x_(n+1), v_0..v_(n+1), F_1..F_n]`` (3 n + 4 values: 49 at n = 15, as the
thesis counts); input ``u = [f_act, d]``; outputs (7.22)
``y = [x_0, x_(n+1), k (x_0 - x_1), k (x_n - x_(n+1))]`` (actuator and load positions,
input and output tensions)::

    m_0 v_0'         = f_act - b_0 v_0 - c (v_0 - v_1) - k (x_0 - x_1)                 (7.16)
    m   v_i'         = c (v_(i+1) - 2 v_i + v_(i-1)) + k (x_(i+1) - 2 x_i + x_(i-1)) - F_i  (7.18)
    F_i'             = K_b (v_i - F_i |v_i| / F_ci)                                   (7.19)
    F_ci             = mu gamma k |x_(i-1) - x_(i+1)| / (2 n)     (floored)
    m_(n+1) v_(n+1)' = c (v_n - v_(n+1)) + k (x_n - x_(n+1)) - b_L v_(n+1) - k_env x_(n+1) + d

Derivations and departures from the printed text:

* friction bound: element i spans the angle gamma / n, so it presses on the sheath with
  N = T_i gamma / n, T_i being its mean tension k (x_(i-1) - x_(i+1)) / 2 (eq. (3.8)), and
  Coulomb's bound is mu N. The printed (7.19) divides by mu gamma k (x_(i+1) - x_(i-1)),
  which is negative for a stretched tendon (the friction then grows without bound); the
  magnitude is used, floored at ``friction_floor`` for a slack element. As in the
  three-mass model, F_i acts clipped to [-F_ci, F_ci], where the exact solution stays.
* the load: the printed (7.21) subtracts the tension, which would push the load away from
  a pulling tendon; the tension pulls the load towards the tendon (+).
* b_0, b_L: actuator and load viscous friction, which (7.16)/(7.21) omit; ASSUMED 2 N s/m
  (the three-mass model's b1, b2). m_0 and m_L are not in Table 7.2: ASSUMED 0.1 and
  0.05 kg.
* ``friction="karnopp"``: the Coulomb model smoothed by tanh, eq. (3.11)-(3.13),
  F_i = F_ci tanh(k_v v_i); the F states then stay at zero. ``"none"``: no friction (the
  linear chain).

Defaults: Table 7.2 (c = 0.004 N s/m, k = 6e4 N/m, m = 1e-5 kg, mu = 0.1186,
K_b = 1e3 N/m, gamma = pi/4, n = 15, k_env = 100 N/m).

``advance`` integrates f by a leapfrog (Stormer-Verlet, drift-kick-drift): the springs
conserve energy and are stable up to omega h = 2, with one force evaluation a step
where RK4 needs four and a step of 2.83 / omega at most. The dampers enter the kick by
the trapezoidal rule (a tridiagonal solve, factored once per call), Karnopp friction
linearised into it, the Dahl states by the trapezoidal rule split around the kick
(explicit, then implicit Euler): second order, and no stiff Dahl rate near a slack
element's floored bound can make it unstable.

The integrator is compiled with numba when it is installed; without it the same Python
functions run (same numbers, much slower).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .jit import njit

FRICTION_MODES = {"none": 0, "dahl": 1, "karnopp": 2}
INPUTS = ("f_act", "d")
OUTPUTS = ("x_act", "x_load", "t_in", "t_out")


@dataclass(frozen=True)
class LumpedTendonParams:
    """Parameters of the lumped model; see the module docstring for each symbol."""

    n: int = 15
    m: float = 1e-5
    c: float = 0.004
    k: float = 6e4
    mu: float = 0.1186
    gamma: float = math.pi / 4
    K_b: float = 1e3
    k_env: float = 100.0
    m_act: float = 0.1
    m_load: float = 0.05
    b_act: float = 2.0
    b_load: float = 2.0
    friction: str = "dahl"
    k_v: float = 1e3
    friction_floor: float = 1e-6

    def __post_init__(self):
        if self.friction not in FRICTION_MODES:
            raise ValueError(f"friction {self.friction!r} is not one of {list(FRICTION_MODES)}")
        if self.n < 1:
            raise ValueError(f"the tendon needs n >= 1 elements, got {self.n}")

    @property
    def nu(self) -> float:
        """mu gamma = mu L / R of eq. (3.7)."""
        return self.mu * self.gamma

    @property
    def size(self) -> int:
        """Length of the state vector, 3 n + 4."""
        return 3 * self.n + 4

    @cached_property
    def packed(self) -> np.ndarray:
        """The numbers the compiled kernels take, in their order (read-only; built once:
        building it cost 1.5 us of a 20 us step at n = 15)."""
        packed = np.array([self.m, self.c, self.k, self.mu, self.gamma, self.K_b, self.k_env,
                           self.m_act, self.m_load, self.b_act, self.b_load, self.k_v,
                           self.friction_floor, float(FRICTION_MODES[self.friction])])
        packed.flags.writeable = False
        return packed


@njit(cache=True)
def _rhs(x, u, n, q):
    m, c, k, mu, gamma, K_b, k_env, m_act, m_load, b_act, b_load, k_v, floor, mode = q
    nodes = n + 2
    dx = np.empty_like(x)
    bound_per_stretch = mu * gamma * k / (2.0 * n)
    dahl, karnopp = mode == 1, mode == 2
    for i in range(nodes):
        dx[i] = x[nodes + i]
    v0, v1 = x[nodes], x[nodes + 1]
    dx[nodes] = (u[0] - b_act * v0 - c * (v0 - v1) - k * (x[0] - x[1])) / m_act
    for i in range(1, n + 1):
        bound = max(bound_per_stretch * abs(x[i - 1] - x[i + 1]), floor)
        vel = x[nodes + i]
        if dahl:
            f_i = min(max(x[2 * nodes + i - 1], -bound), bound)
            dx[2 * nodes + i - 1] = K_b * (vel - f_i * abs(vel) / bound)
        else:
            f_i = bound * math.tanh(k_v * vel) if karnopp else 0.0
            dx[2 * nodes + i - 1] = 0.0
        dx[nodes + i] = (c * (x[nodes + i + 1] - 2.0 * vel + x[nodes + i - 1])
                         + k * (x[i + 1] - 2.0 * x[i] + x[i - 1]) - f_i) / m
    vn, vl = x[nodes + n], x[2 * nodes - 1]
    dx[2 * nodes - 1] = (c * (vn - vl) + k * (x[n] - x[n + 1]) - b_load * vl
                         - k_env * x[n + 1] + u[1]) / m_load
    return dx


@njit(cache=True)
def _factor(diagonal, off, pivot_inverse, ratio):
    """LU of the tridiagonal matrix (``diagonal``, ``off`` beside it) into
    ``pivot_inverse`` and ``ratio`` (Thomas' algorithm)."""
    d = diagonal[0]
    pivot_inverse[0] = 1.0 / d
    ratio[0] = off / d
    for i in range(1, diagonal.shape[0]):
        d = diagonal[i] - off * ratio[i - 1]
        pivot_inverse[i] = 1.0 / d
        ratio[i] = off / d


# error_model="numpy": no zero-division checks (every divisor is a positive mass, pivot
# or floored bound), so that LLVM vectorises the element loops; the numbers are the
# interpreted function's.
@njit(cache=True, error_model="numpy")
def _leapfrog_run(x, u, n, q, h, steps):
    m, c, k, mu, gamma, K_b, k_env, m_act, m_load, b_act, b_load, k_v, floor, mode = q
    nodes = n + 2
    pos = x[:nodes].copy()
    vel = x[nodes:2 * nodes].copy()
    dahl_state = x[2 * nodes:].copy()
    dahl, karnopp = mode == 1, mode == 2
    bound_per_stretch = mu * gamma * k / (2.0 * n)
    half = 0.5 * h
    dahl_gain = half * K_b
    # The kick solves (M + h C / 2) v' = M v + h (forces - C v / 2), C the dampers'
    # tridiagonal matrix (Karnopp friction's slope adds to its diagonal).
    diagonal = np.empty(nodes)
    diagonal[0] = m_act + half * (c + b_act)
    diagonal[1:nodes - 1] = m + h * c
    diagonal[nodes - 1] = m_load + half * (c + b_load)
    off = -half * c
    slope = np.zeros(nodes)
    pivot_inverse, ratio, rhs = np.empty(nodes), np.empty(nodes), np.empty(nodes)
    bound, friction = np.empty(n), np.zeros(n)
    _factor(diagonal, off, pivot_inverse, ratio)
    # One step's closing half-drift and the next one's opening half-drift are one drift.
    for i in range(nodes):
        pos[i] += half * vel[i]
    for step in range(steps):
        for j in range(n):
            bound[j] = max(bound_per_stretch * abs(pos[j] - pos[j + 2]), floor)
        if dahl:
            # First half of the trapezoidal rule: explicit Euler over h / 2.
            for j in range(n):
                v = vel[j + 1]
                acting = min(max(dahl_state[j], -bound[j]), bound[j])
                dahl_state[j] += dahl_gain * (v - acting / bound[j] * abs(v))
                friction[j] = min(max(dahl_state[j], -bound[j]), bound[j])
        elif karnopp:
            for j in range(n):
                t = math.tanh(k_v * vel[j + 1])
                friction[j] = bound[j] * t
                slope[j + 1] = half * bound[j] * k_v * (1.0 - t * t)
        for i in range(1, nodes - 1):
            force = k * (pos[i + 1] - 2.0 * pos[i] + pos[i - 1]) - friction[i - 1]
            damping = c * (2.0 * vel[i] - vel[i - 1] - vel[i + 1])
            rhs[i] = m * vel[i] + h * (force - 0.5 * damping) + slope[i] * vel[i]
        v0, vl = vel[0], vel[nodes - 1]
        rhs[0] = m_act * v0 + h * (u[0] - k * (pos[0] - pos[1])
                                   - 0.5 * (c * (v0 - vel[1]) + b_act * v0))
        rhs[nodes - 1] = m_load * vl + h * (k * (pos[n] - pos[n + 1]) - k_env * pos[n + 1]
                                            + u[1] - 0.5 * (c * (vl - vel[n]) + b_load * vl))
        if karnopp:
            _factor(diagonal + slope, off, pivot_inverse, ratio)
        rhs[0] *= pivot_inverse[0]
        for i in range(1, nodes):
            rhs[i] = (rhs[i] - off * rhs[i - 1]) * pivot_inverse[i]
        vel[nodes - 1] = rhs[nodes - 1]
        for i in range(nodes - 2, -1, -1):
            vel[i] = rhs[i] - ratio[i] * vel[i + 1]
        if dahl:
            # Second half: implicit Euler over h / 2 at the new velocity (the bound
            # multiplied through: one division). Beyond the bound the rate is constant.
            for j in range(n):
                v, state, b = vel[j + 1], dahl_state[j], bound[j]
                within = (state * b + dahl_gain * v * b) / (b + dahl_gain * abs(v))
                beyond = state + dahl_gain * (v - math.copysign(abs(v), state))
                dahl_state[j] = within if abs(state) <= b else beyond
        drift = h if step < steps - 1 else half
        for i in range(nodes):
            pos[i] += drift * vel[i]
    return np.concatenate((pos, vel, dahl_state))


def f(t: float, x: np.ndarray, u: np.ndarray, p: LumpedTendonParams) -> np.ndarray:
    """Time derivative of the state, shape (3 n + 4,); see the module docstring."""
    return _rhs(np.asarray(x, dtype=float), np.asarray(u, dtype=float), p.n, p.packed)


def output(x: np.ndarray, p: LumpedTendonParams) -> np.ndarray:
    """``[x_act, x_load, t_in, t_out]`` of eq. (7.22), shape (4,)."""
    n = p.n
    return np.array([x[0], x[n + 1], p.k * (x[0] - x[1]), p.k * (x[n] - x[n + 1])])


def stable_substeps(p: LumpedTendonParams, dt: float) -> int:
    """Sub-steps per ``dt`` for the chain's fastest mode.

    The highest mode of a chain of masses m joined by springs k is below 2 sqrt(k/m);
    the leapfrog is stable for omega h < 2, taken here with a margin (omega h <= 1.8).
    """
    omega = 2.0 * math.sqrt(p.k / p.m)
    return max(1, math.ceil(dt * omega / 1.8))


def advance(x: np.ndarray, u: np.ndarray, p: LumpedTendonParams, dt: float,
            substeps: int | None = None) -> np.ndarray:
    """State after ``dt`` [s] with ``u`` held, shape (3 n + 4,): ``substeps`` leapfrog steps
    (module docstring; ``stable_substeps`` by default)."""
    steps = stable_substeps(p, dt) if substeps is None else substeps
    return _leapfrog_run(np.asarray(x, dtype=float), np.asarray(u, dtype=float), p.n,
                         p.packed, dt / steps, steps)


def equilibrium(tension: float, p: LumpedTendonParams) -> np.ndarray:
    """Rest state with a uniform tension [N] held by the environment spring."""
    n = p.n
    positions = tension / p.k_env + tension / p.k * np.arange(n + 1, -1, -1, dtype=float)
    return np.concatenate([positions, np.zeros(n + 2), np.zeros(n)])
