"""State-variable velocity filter of eq. (6.6)-(6.9).

Continuous form, per channel with bandwidth d [rad/s]::

    xi'  = -d xi - d^2 q          (6.6)
    zeta = xi + d q               (6.7)   =>   zeta(s)/q(s) = d s / (s + d)   (6.9)

Discretised exactly for q held over each sample (zero-order hold), so the filter is
stable and exact for any d T; ``zeta`` estimates q'. The PID derivative term of eq. (5.26),
K_d s / (1 + N s), is K_d times this filter with d = 1/N.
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
        self._xi = np.zeros(n)
        self._q_previous = np.zeros(n)
        self._primed = False

    def reset(self) -> None:
        """Forget the history; the next sample starts the filter at rest."""
        self._primed = False

    def update(self, q: np.ndarray, dt: float) -> np.ndarray:
        """Take the sample ``q`` (shape (n,)) taken ``dt`` seconds after the last one.

        Returns the velocity estimate zeta at this sample, shape (n,) [units of q per s].
        """
        q = np.asarray(q, dtype=float)
        d = self.bandwidth
        if not self._primed:
            # At rest: zeta = 0 means xi = -d q.
            self._xi = -d * q
            self._primed = True
        else:
            decay = math.exp(-d * dt)
            # Exact ZOH update: over the past interval the input was the previous sample.
            self._xi = decay * self._xi - (1.0 - decay) * d * self._q_previous
        self._q_previous = q
        return self._xi + d * q
