"""Balance controller of the rotary inverted pendulum (thesis 7.4.3): LQR at the top.

State feedback v = -K (x - x_ref) on [alpha, theta, alpha', theta'], K from the
continuous algebraic Riccati equation (scipy) on the upright linearization, the
velocities from the state-variable filter of eq. (6.6)-(6.9) on the measured angles, the
voltage clipped to the amplifier's range.
"""
from __future__ import annotations

import numpy as np
from scipy.linalg import solve_continuous_are

from .filters import StateVariableFilter


def lqr_gain(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray) -> np.ndarray:
    """K (m, n) minimising the integral of x^T Q x + u^T R u for x' = A x + B u."""
    P = solve_continuous_are(A, B, Q, R)
    return np.linalg.solve(R, B.T @ P)


class BalanceController:
    """LQR balance at theta = 0.

    Parameters
    ----------
    K : ndarray, shape (1, 4)
        State feedback gain.
    velocity_bandwidth : float
        d of the state-variable filter [rad/s].
    voltage_limit : float
        |v| limit [V].
    """

    def __init__(self, K: np.ndarray, velocity_bandwidth: float = 150.0,
                 voltage_limit: float = 10.0):
        self.K = np.asarray(K, dtype=float).reshape(1, 4)
        self.voltage_limit = voltage_limit
        self._filter = StateVariableFilter(velocity_bandwidth, 2)

    def reset(self) -> None:
        self._filter.reset()

    def update(self, measured: np.ndarray, reference: float, dt: float) -> float:
        """Voltage [V] for measured [alpha, theta] [rad] and an arm angle reference [rad]."""
        rates = self._filter.update(measured, dt)
        state = np.array([measured[0] - reference, measured[1], rates[0], rates[1]])
        return float(np.clip(-(self.K @ state)[0], -self.voltage_limit, self.voltage_limit))
