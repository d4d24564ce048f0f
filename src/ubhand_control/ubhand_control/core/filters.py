"""State-variable velocity filter of eq. (6.6)-(6.9).

Continuous form, per channel with bandwidth d [rad/s]::

    xi'  = -d xi - d^2 q          (6.6)
    zeta = xi + d q               (6.7)   =>   zeta(s)/q(s) = d s / (s + d)   (6.9)

so zeta' = -d zeta + d q'. Discretised exactly for q varying linearly between samples
(first-order hold)::

    zeta_k = a zeta_(k-1) + (1 - a) (q_k - q_(k-1)) / T,    a = exp(-d T)

which is stable for any d T and unbiased on ramps. (Holding q constant between samples
instead would read a ramp's staircase as steps and overestimate its slope by
d T / (1 - exp(-d T)): +27 % at d = 500 rad/s, T = 1 ms.) ``zeta`` estimates q'. The PID
derivative term of eq. (5.26), K_d s / (1 + N s), is K_d times this filter with d = 1/N.
"""
from __future__ import annotations

import math

import numpy as np


class StateVariableFilter:
    """Filtered derivative of ``n`` channels.

    Parameters
    ----------
    bandwidth : float
        d [rad/s], > 0.
    n : int
        Number of channels.
    """

    def __init__(self, bandwidth: float, n: int):
        if not bandwidth > 0.0:
            raise ValueError(f"state-variable filter bandwidth must be > 0 rad/s, got {bandwidth}")
        self.bandwidth = bandwidth
        self._zeta = np.zeros(n)
        self._q_previous = np.zeros(n)
        self._primed = False

    def reset(self) -> None:
        """Forget the history; the next sample starts the filter at rest."""
        self._primed = False

    def update(self, q: np.ndarray, dt: float) -> np.ndarray:
        """Take the sample ``q`` (shape (n,)) taken ``dt`` seconds after the last one.

        Returns the velocity estimate zeta at this sample, shape (n,) [units of q per s].
        The first sample after construction or :meth:`reset` (or with ``dt <= 0``)
        starts the filter at rest.
        """
        q = np.asarray(q, dtype=float)
        if not self._primed or dt <= 0.0:
            self._zeta = np.zeros_like(q)
            self._primed = True
        else:
            decay = math.exp(-self.bandwidth * dt)
            self._zeta = decay * self._zeta + (1.0 - decay) * (q - self._q_previous) / dt
        self._q_previous = q
        return self._zeta.copy()


class ReferenceFilter:
    """A set-point shaped into a smooth trajectory with its derivatives: the linear
    filter ``(s + w)^n y = w^n r``, all poles at -w (critically damped: no overshoot on
    a step), sampled with the set-point held over each period (exact zero-order hold).

    ``update`` returns y and its derivatives up to the n-th, shape (n + 1,): the first
    n - 1 are continuous for any set-point, the n-th jumps with a step of r. A
    controller whose error chain has degree m needs derivatives up to m: use n >= m + 1
    for all of them continuous (the thesis, 4.6: "trajectories generated through filters
    of appropriate order").

    Parameters
    ----------
    order : int
        n >= 1.
    bandwidth : float
        w [rad/s], > 0.
    """

    def __init__(self, order: int, bandwidth: float):
        if order < 1 or not bandwidth > 0.0:
            raise ValueError(f"reference filter: order must be >= 1 and bandwidth > 0 rad/s, "
                             f"got {order}, {bandwidth}")
        from math import comb

        self.order = order
        self._coefficients = np.array([comb(order, i) * bandwidth ** (order - i)
                                       for i in range(order)])          # of y, y', ...
        a = np.zeros((order, order))
        a[:-1, 1:] = np.eye(order - 1)
        a[-1, :] = -self._coefficients
        self._a = a
        self._gain = bandwidth ** order
        self._discrete: dict[float, tuple[np.ndarray, np.ndarray]] = {}
        self._state: np.ndarray | None = None

    def reset(self) -> None:
        """The next set-point starts the filter at rest on it."""
        self._state = None

    def _matrices(self, dt: float):
        if dt not in self._discrete:
            from scipy.linalg import expm

            n = self.order
            block = np.zeros((n + 1, n + 1))
            block[:n, :n] = self._a
            block[n - 1, n] = self._gain
            exponential = expm(block * dt)
            self._discrete[dt] = (exponential[:n, :n], exponential[:n, n])
        return self._discrete[dt]

    def update(self, setpoint: float, dt: float) -> np.ndarray:
        """Advance ``dt`` [s] towards ``setpoint`` (held over it)."""
        if self._state is None:
            self._state = np.zeros(self.order)
            self._state[0] = setpoint
        elif dt > 0.0:
            phi, gamma = self._matrices(dt)
            self._state = phi @ self._state + gamma * setpoint
        highest = self._gain * setpoint - self._coefficients @ self._state
        return np.append(self._state, highest)
