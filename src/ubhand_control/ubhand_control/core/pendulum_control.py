"""Controllers of the rotary inverted pendulum (thesis 7.4.3): LQR balance at the top, and
swing-up from the bottom followed by the same balance.

Balance: state feedback v = -K (x - x_ref) on [alpha, theta, alpha', theta'], K from the
continuous algebraic Riccati equation (scipy) on the upright linearization, the
velocities from the state-variable filter of eq. (6.6)-(6.9) on the measured angles, the
voltage clipped to the amplifier's range.

Swing-up (:class:`SwingUpController`). The thesis's is "an unstable pendulum position
control with limitation on the arm angle", switching to the LQR "when the pendulum is
sufficiently near to the vertical upward position"; its gains are not printed. This one
pumps energy (Astrom and Furuta, Automatica 36, 2000) through the arm's acceleration. With
theta from upright, the pendulum's own energy E = I2 theta'^2 / 2 + m2 g l2 (cos theta - 1)
(0 at rest upright) changes, by the second row of eq. (7.5), as::

    E' = theta' (m2 l1 l2 cos(theta) alpha'' + m2 l2^2 sin(theta) cos(theta) alpha'^2
                 - d_theta theta')

so an arm acceleration of sign(theta' cos theta) feeds it. The arm is commanded an
acceleration ``a = a_pump sign(theta' cos theta) - k_a (alpha - alpha_ref) - d_a alpha'``
while E is below ``energy_margin`` (``a_pump`` = 0 above it), realised by the collocated
partial feedback linearization of the model (:func:`arm_voltage_for_acceleration`: the
voltage whose torque gives the arm that acceleration given the pendulum's reaction), the
centring terms being the "limitation on the arm angle". Why these choices, on Table 7.1's
pendulum: its friction d_theta dissipates some 0.7 J of the 1.18 J it needs on each
swing near the top, so pumping must go on until the end (a margin above E = 0); and the
arm may not spin fast, because the centrifugal term m2 l2^2 sin cos alpha'^2 (0.41 N m at
alpha' = 4 rad/s against the 0.59 N m of gravity) holds the pendulum below the top, which
is what a bang-bang voltage (the textbook form) does here. Once |theta| is within
``catch_angle`` the LQR takes over, holding the arm where it caught and moving its
reference to ``alpha_ref`` at ``arm_return_rate``; beyond ``release_angle`` the swing-up
starts again.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.linalg import solve_continuous_are

from ubhand_description.models.pendulum import PendulumParams, coriolis, mass_matrix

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


def arm_voltage_for_acceleration(state: np.ndarray, acceleration: float,
                                 p: PendulumParams) -> float:
    """The motor voltage [V] that gives the arm ``acceleration`` [rad/s^2] in ``state``.

    ``state`` = [alpha, theta, alpha', theta'] (shape (4,), rad and rad/s). Eq. (7.5)'s
    second row gives theta'' for the commanded alpha''; its first row then the motor
    torque, and eq. (7.9) the voltage (back-EMF added). Unclipped.
    """
    theta, alpha_dot, theta_dot = state[1], state[2], state[3]
    M = mass_matrix(theta, p)
    h = coriolis(theta, alpha_dot, theta_dot, p)
    gravity = p.m2 * p.l2 * p.g * math.sin(theta)
    theta_ddot = (gravity - h[1] - p.d_theta * theta_dot - M[1, 0] * acceleration) / M[1, 1]
    torque = M[0, 0] * acceleration + M[0, 1] * theta_ddot + h[0] + p.d_alpha * alpha_dot
    return (torque + p.K_alpha * alpha_dot) / p.K_v


def pendulum_energy(theta: float, theta_dot: float, p: PendulumParams) -> float:
    """The pendulum's own energy [J], zero at rest upright (module docstring)."""
    return 0.5 * p.I2 * theta_dot ** 2 + p.m2 * p.g * p.l2 * (math.cos(theta) - 1.0)


def wrap_angle(angle: float) -> float:
    """``angle`` [rad] in [-pi, pi)."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


class SwingUpController:
    """Swing-up from anywhere, then LQR balance (module docstring).

    Parameters
    ----------
    params : PendulumParams
        The model the arm's acceleration is realised with.
    K : ndarray, shape (1, 4)
        The balance's state feedback gain.
    pump_acceleration : float
        a_pump [rad/s^2].
    energy_margin : float
        Pendulum energy above the upright's up to which it pumps [J].
    arm_stiffness, arm_damping : float
        k_a [1/s^2] and d_a [1/s] of the arm's centring.
    catch_angle, release_angle : float
        |theta| [rad] below which the balance takes over and above which it lets go.
    arm_return_rate : float
        Speed at which the balanced arm's reference goes back to ``alpha_ref`` [rad/s].
    velocity_bandwidth : float
        d of the state-variable filter [rad/s].
    voltage_limit : float
        |v| limit [V].
    """

    def __init__(self, params: PendulumParams, K: np.ndarray, pump_acceleration: float = 30.0,
                 energy_margin: float = 0.15, arm_stiffness: float = 6.0,
                 arm_damping: float = 2.5, catch_angle: float = 0.25,
                 release_angle: float = 0.6, arm_return_rate: float = 0.5,
                 velocity_bandwidth: float = 150.0, voltage_limit: float = 10.0):
        if not 0.0 < catch_angle < release_angle <= math.pi:
            raise ValueError(f"need 0 < catch_angle < release_angle <= pi rad, got "
                             f"{catch_angle} and {release_angle}")
        self.params = params
        self.K = np.asarray(K, dtype=float).reshape(1, 4)
        self.pump_acceleration = pump_acceleration
        self.energy_margin = energy_margin
        self.arm_stiffness = arm_stiffness
        self.arm_damping = arm_damping
        self.catch_angle = catch_angle
        self.release_angle = release_angle
        self.arm_return_rate = arm_return_rate
        self.voltage_limit = voltage_limit
        self._filter = StateVariableFilter(velocity_bandwidth, 2)
        self.catches = 0        # hand-overs to the balance since construction
        self.reset()

    def reset(self) -> None:
        """Forget the velocities and the mode: the next sample starts swinging up (or is
        caught, if near the top)."""
        self._filter.reset()
        self.balancing = False
        self._arm_reference = 0.0
        self._turns = 0.0

    def update(self, measured: np.ndarray, reference: float, dt: float) -> float:
        """Voltage [V] for measured [alpha, theta] [rad] (theta from upright, any number
        of turns) and the arm angle reference [rad]."""
        alpha, theta = float(measured[0]), float(measured[1])
        alpha_dot, theta_dot = self._filter.update(measured, dt)
        upright = wrap_angle(theta)
        if self.balancing and abs(upright) > self.release_angle:
            self.balancing = False
        if not self.balancing and abs(upright) < self.catch_angle:
            self.balancing = True
            self.catches += 1
            self._arm_reference = alpha
            self._turns = theta - upright
        if self.balancing:
            step = self.arm_return_rate * dt
            self._arm_reference += float(np.clip(reference - self._arm_reference, -step, step))
            state = np.array([alpha - self._arm_reference, theta - self._turns, alpha_dot,
                              theta_dot])
            volts = -(self.K @ state)[0]
        else:
            pumping = pendulum_energy(upright, theta_dot, self.params) < self.energy_margin
            push = math.copysign(self.pump_acceleration, theta_dot * math.cos(upright))
            acceleration = ((push if pumping else 0.0)
                            - self.arm_stiffness * (alpha - reference)
                            - self.arm_damping * alpha_dot)
            volts = arm_voltage_for_acceleration(
                np.array([alpha, upright, alpha_dot, theta_dot]), acceleration, self.params)
        return float(np.clip(volts, -self.voltage_limit, self.voltage_limit))
