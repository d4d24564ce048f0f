"""Actuator position PID of eq. (5.26) with the compensations of eq. (5.36)-(5.39).

For each actuator, with set-point alpha_d, its rate alpha_d' and the static element
torque tau_s on the motor at the set-point equilibrium (from the inverse model)::

    alpha_d2 = alpha_d + tau_s / K_p                  (5.39, compensation "setpoint")
    e        = alpha_d2 - alpha                       (alpha_d2 = alpha_d otherwise)
    tau      = K_p e + K_i integral(e) + K_d (alpha_d' - zeta)
             + r_m k (exp(gamma eps) - 1)             (5.36)-(5.37), compensation "feedforward"

``"none"`` is the plain PD(ID) of eq. (5.26): on backdrivable motors it leaves the
steady-state error e = tau_s / K_p of eq. (5.35), hence a stiffness error (Fig. 5.5).
``"feedforward"`` adds the element torque the motor feels now, computed by the caller
from the measured compressions (Fig. 5.6).

zeta is the state-variable filter of eq. (6.6)-(6.9) with d = 1/N, so the derivative
term is eq. (5.26)'s K_d s/(1 + N s) applied to the error, with the set-point's rate
taken from the trajectory instead of differentiating a 4 ms staircase. The output is
clipped to +-torque_limit and the integral stops growing while the output saturates.

Why eq. (5.39) wants K_i = 0: at equilibrium a backdrivable motor holds tau_s, so a PD
leaves e = tau_s/K_p (5.35); the compensation shifts the set-point by exactly that. An
integral would drive e to zero and overshoot by the same amount, so the combination is
refused.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ubhand_description.models.jit import njit

COMPENSATIONS = ("none", "setpoint", "feedforward")


@dataclass(frozen=True)
class PidGains:
    """Gains of eq. (5.26), the same for each actuator.

    Attributes
    ----------
    kp : float
        Proportional gain [N m/rad], > 0.
    ki : float
        Integral gain [N m/(rad s)], >= 0.
    kd : float
        Derivative gain [N m s/rad], >= 0.
    derivative_time : float
        N of eq. (5.26) [s], > 0: the derivative filter's time constant.
    torque_limit : float
        Output saturation [N m], > 0.
    compensation : str
        ``"none"`` or ``"setpoint"`` (eq. (5.39)).
    """

    kp: float
    ki: float
    kd: float
    derivative_time: float
    torque_limit: float
    compensation: str = "setpoint"

    def __post_init__(self):
        if not self.kp > 0 or self.ki < 0 or self.kd < 0:
            raise ValueError(f"PID gains need kp > 0, ki >= 0, kd >= 0; got kp={self.kp}, "
                             f"ki={self.ki}, kd={self.kd}")
        if not self.derivative_time > 0 or not self.torque_limit > 0:
            raise ValueError("PID derivative_time and torque_limit must be > 0")
        if self.compensation not in COMPENSATIONS:
            raise ValueError(f"compensation {self.compensation!r} is not one of {COMPENSATIONS}")
        if self.compensation == "setpoint" and self.ki != 0.0:
            raise ValueError("set-point compensation (5.39) assumes ki = 0: an integral would "
                             "remove the offset it adds. Set ki: 0.0 or compensation: none.")


@dataclass(frozen=True)
class ActuatorReference:
    """Per-actuator references, each an array of shape (n,).

    Attributes
    ----------
    position : ndarray
        alpha_d [rad].
    velocity : ndarray
        alpha_d' [rad/s].
    static_torque : ndarray
        Element torque on the motor at the set-point equilibrium [N m].
    """

    position: np.ndarray
    velocity: np.ndarray
    static_torque: np.ndarray


@njit(cache=True)
def _sign(x: float) -> int:
    """np.sign's -1, 0 or 1 of a scalar."""
    return 1 if x > 0.0 else (-1 if x < 0.0 else 0)


@njit(cache=True)
def _pid_kernel(fresh, measured, dt, position, rate_ref, static, static_scale, feedforward,
                indices, zeta, previous, primed, integral, kp, ki, kd, bandwidth, limit,
                setpoint, out):
    for j in range(indices.shape[0]):
        i = indices[j]
        if not fresh[i]:
            continue
        q, interval = measured[i], dt[i]
        # The state-variable filter of eq. (6.6)-(6.9), first-order hold (filters.py).
        if not primed[j] or interval <= 0.0:
            rate = 0.0
        else:
            decay = math.exp(-bandwidth * interval)
            rate = decay * zeta[j] + (1.0 - decay) * (q - previous[j]) / interval
        zeta[j], previous[j], primed[j] = rate, q, True
        target = position[i]
        if setpoint:
            target = target + static_scale * static[i] / kp
        error = target - q
        unclipped = kp * error + ki * (integral[j] + error * interval) + kd * (rate_ref[i] - rate)
        if feedforward.shape[0] > 0:
            unclipped = unclipped + feedforward[i]
        command = min(max(unclipped, -limit), limit)
        # Conditional integration: the integral grows only while it does not push
        # further into saturation.
        if not (command != unclipped and _sign(error) == _sign(unclipped)):
            integral[j] = integral[j] + error * interval
        out[i] = command


_NO_FEEDFORWARD = np.zeros(0)


class ActuatorPid:
    """PID position control of ``n`` actuators, eq. (5.26) + (5.39), compiled
    (:func:`_pid_kernel`): all sampled together (:meth:`update`), or each on its own fresh
    readings and interval (:meth:`step`).

    Parameters
    ----------
    gains : PidGains
        The same for each actuator.
    n : int
        Number of actuators.
    indices : ndarray of int, optional
        Where the actuators sit in the arrays :meth:`step` and :meth:`reset` take (a
        task whose other actuators run other controllers); default ``0 .. n - 1``.
    """

    def __init__(self, gains: PidGains, n: int, indices: np.ndarray | None = None):
        self.gains = gains
        self._indices = np.arange(n) if indices is None else np.asarray(indices, dtype=np.int64)
        if len(self._indices) != n:
            raise ValueError(f"{len(self._indices)} indices for {n} actuators")
        self._all = np.ones(n, dtype=np.bool_)
        self._zeta = np.zeros(n)              # filtered rate [rad/s]
        self._previous = np.zeros(n)          # the angle of the last reading [rad]
        self._primed = np.zeros(n, dtype=np.bool_)
        self._integral = np.zeros(n)          # [rad s]
        self._dt = np.zeros(n)

    def reset(self, which: np.ndarray | None = None) -> None:
        """Clear the integral and the velocity filter of every actuator, or of those
        ``which`` marks (bool, indexed like :meth:`step`'s arrays)."""
        restarted = slice(None) if which is None else which[self._indices]
        self._primed[restarted] = False
        self._integral[restarted] = 0.0

    def step(self, fresh: np.ndarray, measured: np.ndarray, dt: np.ndarray,
             position: np.ndarray, rate: np.ndarray, static: np.ndarray, out: np.ndarray,
             static_scale: float = 1.0, feedforward: np.ndarray | None = None) -> None:
        """Eq. (5.26) + (5.39) for the actuators that are ``fresh``, in place:
        ``out[i]`` [N m] from the measured angle [rad], the interval ``dt[i]`` [s] since
        that actuator's previous reading, the set-point ``position[i]`` [rad], its
        ``rate[i]`` [rad/s] and static torque ``static_scale * static[i]`` [N m], plus
        ``feedforward[i]`` [N m] (None: none). Float arrays, ``fresh`` bool, indexed
        through ``indices``. An actuator not primed, or with dt <= 0, starts its filter
        at rest."""
        g = self.gains
        _pid_kernel(fresh, measured, dt, position, rate, static, static_scale,
                    _NO_FEEDFORWARD if feedforward is None else feedforward, self._indices,
                    self._zeta, self._previous, self._primed, self._integral, g.kp, g.ki,
                    g.kd, 1.0 / g.derivative_time, g.torque_limit,
                    g.compensation == "setpoint", out)

    def update(self, measured: np.ndarray, reference: ActuatorReference, dt: float,
               element_torque: np.ndarray | None = None) -> np.ndarray:
        """Motor torques [N m], shape (n,), for measured positions [rad], shape (n,),
        ``dt`` [s] after the previous sample (the first after :meth:`reset`, or dt <= 0,
        starts the derivative filter at rest).

        ``element_torque`` [N m], shape (n,): the elements' present torque on each motor,
        required by the ``"feedforward"`` compensation and ignored by the others.
        """
        feedforward = None
        if self.gains.compensation == "feedforward":
            if element_torque is None:
                raise ValueError("the feedforward compensation needs the measured element torque")
            feedforward = np.asarray(element_torque, dtype=float)
        self._dt[:] = dt
        command = np.empty(len(self._all))
        self.step(self._all, np.asarray(measured, dtype=float), self._dt,
                  np.asarray(reference.position, dtype=float),
                  np.asarray(reference.velocity, dtype=float),
                  np.asarray(reference.static_torque, dtype=float), command,
                  feedforward=feedforward)
        return command
