"""Joint control task of the UB Hand 3 (thesis 2.6): one controller per tendon's motor,
each with its own filters, chosen per actuator.

Measured: each motor's angle theta_m [rad] (potentiometer) and the tendon tension at the
actuator T_in [N] (load cell, 2.5). Reference from the kinematics task: motor angle, its
rate and the tension T_s [N] that holds the joints statically (or the impedance law's
tension, eq. (2.7)). Output: motor torque [N m] for the hardware torque loop.

Kinds:

* ``pid``: the thesis's default, the position PID of eq. (5.26) on theta_m with the
  set-point compensation of eq. (5.39) for the static torque R T_s (K_i = 0), or the
  plain PID (``compensation: none``) with an integral;
* ``friction_compensation``: tension control through the sheath, eq. (3.25)/(3.26):
  tau = R T_s (1 + s (exp(nu sign v) - 1)), s = min(|v| / v_th, 1). The hand measures
  the tension at the actuator only, so the direction the tendon slides, which (3.25)
  reads from the sign of T_s - T_out, is taken from the motor's filtered velocity v
  (winding in: the sheath's friction opposes, T_out = T_in exp(-nu)); the boundary layer
  is on v (``velocity_band`` v_th [m/s] of tendon speed) instead of on the tension error.
"""
from __future__ import annotations

import numpy as np

from .actuator_pid import ActuatorPid, ActuatorReference, PidGains
from .filters import StateVariableFilter

KINDS = ("pid", "friction_compensation")


class TendonActuatorControl:
    """Controllers of ``len(kinds)`` tendon motors.

    Parameters
    ----------
    kinds : sequence of str
        One of :data:`KINDS` per actuator.
    gains : PidGains
        Gains of the ``pid`` actuators (torques in N m, angles in rad).
    pulley_radius : float
        R [m].
    nu : sequence of float
        mu times the sheath's bending angle, per actuator (``friction_compensation``).
    velocity_band : float
        v_th [m/s] of the ``friction_compensation`` boundary layer, > 0.
    """

    def __init__(self, kinds, gains: PidGains, pulley_radius: float, nu, velocity_band: float):
        kinds = list(kinds)
        unknown = sorted(set(kinds) - set(KINDS))
        if unknown:
            raise ValueError(f"actuator controller(s) {unknown} unknown; choose from {KINDS}")
        if not pulley_radius > 0 or not velocity_band > 0:
            raise ValueError("pulley_radius and velocity_band must be > 0")
        self.kinds = kinds
        self.radius = pulley_radius
        self.nu = np.asarray(nu, dtype=float)
        self.velocity_band = velocity_band
        self.limit = gains.torque_limit
        self._pid_index = np.array([i for i, k in enumerate(kinds) if k == "pid"], dtype=int)
        self._tension_index = np.array([i for i, k in enumerate(kinds)
                                        if k == "friction_compensation"], dtype=int)
        self._pid = ActuatorPid(gains, len(self._pid_index))
        self._velocity = StateVariableFilter(1.0 / gains.derivative_time,
                                             len(self._tension_index))

    def reset(self) -> None:
        """Clear every controller's integral and filters."""
        self._pid.reset()
        self._velocity.reset()

    def update(self, angles: np.ndarray, tensions: np.ndarray, reference: ActuatorReference,
               dt: float) -> np.ndarray:
        """Motor torques [N m], shape (n,), for measured motor angles [rad] and actuator
        tensions [N]; ``reference.static_torque`` holds the tensions T_s [N]."""
        torque = np.zeros(len(self.kinds))
        p = self._pid_index
        if len(p):
            torque[p] = self._pid.update(
                angles[p], ActuatorReference(reference.position[p], reference.velocity[p],
                                             self.radius * reference.static_torque[p]), dt)
        t = self._tension_index
        if len(t):
            speed = self.radius * self._velocity.update(angles[t], dt)
            share = np.minimum(np.abs(speed) / self.velocity_band, 1.0)
            full = np.exp(self.nu[t] * np.sign(speed))
            tension = reference.static_torque[t] * (1.0 + share * (full - 1.0))
            torque[t] = np.clip(self.radius * tension, -self.limit, self.limit)
        return torque
