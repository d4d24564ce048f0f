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
