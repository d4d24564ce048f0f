"""Joint control task of the UB Hand 3 (thesis 2.6): one controller per tendon's motor,
each with its own filters, chosen per actuator.

Measured: each motor's angle theta_m [rad] (potentiometer) and the tendon tension at the
actuator T_in [N] (load cell, 2.5), refreshed once per multiplexer cycle of the motor's
slot; a controller runs only on its own fresh readings, with its own sample interval
(4 ms on the hand's board), and its torque holds in between. Reference from the
kinematics task: motor angle, its rate and the tension T_s [N] that holds the joints
(or the impedance law's tension, eq. (2.7)). Output: motor torque [N m] for the hardware
torque loop.

Kinds:

* ``pid``: the thesis's default, the position PID of eq. (5.26) on theta_m with the
  set-point compensation of eq. (5.39) for the static torque R T_s (K_i = 0), or the
  plain PID (``compensation: none``) with an integral;
* ``friction_compensation``: tension control through the sheath, eq. (3.25)/(3.26):
  tau = R T_s (1 + s (exp(nu sign v) - 1)), s = min(|v| / v_th, 1). The hand measures
  the tension at the actuator only, so the direction the tendon slides, which (3.25)
  reads from the sign of T_s - T_out, is taken from the motor's filtered velocity v
  (winding in: the sheath's friction opposes, T_out = T_in exp(-nu)); the boundary layer
  is on v (``velocity_band`` v_th [m/s] of tendon speed) instead of on the tension error;
* ``optimal_tension``: the observer + LQR of 3.6.2 (:class:`OptimalTensionController`)
  on the tendon's own three-mass model (:func:`tendon_linear_model`), observing from the
  two signals the hand measures, y = [x1 = R theta_m, T_in] (the linear model is
  observable from them, 3.5.2), discretised for the motor's refresh interval, and
  gain-scheduled over the hinge's range (the hinge is the tendon's nonlinear load).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ubhand_description.models import three_mass
from ubhand_description.core.ub_hand import (HandDescription, moment_arm, tendon_bending_angle,
                                             tendon_displacement)

from .actuator_pid import ActuatorPid, PidGains
from .filters import StateVariableFilter
from .tension_control import OptimalTensionController

KINDS = ("pid", "friction_compensation", "optimal_tension")
SCHEDULE_POINTS = 7          # optimal_tension: operating points over a tendon's bending range


def tendon_bending_range(hand: HandDescription, tendon: str) -> tuple[float, float]:
    """The bending angles phi [rad] the tendon spans over its joints' ranges."""
    spec = {t.name: t for t in hand.tendons}[tendon]
    joints = {j.name: j for j in hand.joints}
    lower = sum(w * (joints[j].lower if w > 0 else joints[j].upper) for j, w in spec.weights)
    upper = sum(w * (joints[j].upper if w > 0 else joints[j].lower) for j, w in spec.weights)
    return lower, upper


def tendon_linear_model(hand: HandDescription, tendon: str,
                        phi: float) -> three_mass.LinearThreeMass:
    """Eq. (3.21)-(3.22) for one tendon of the hand at bending angle ``phi`` [rad], with
    measurements [x1, T_in] and the sheath friction F_f as the one disturbance.

    The load is the hinge the tendon bends, seen at the tendon through its moment arm
    rho(phi): mass I / rho^2, damping D / rho^2 and, as the environment spring, the
    secant stiffness K phi / (rho(phi) h(phi)) of the hinge's tension-displacement law
    T_out = K phi / rho(phi), x2 = h(phi) (eq. (2.1), (2.5)), which the linear model, a
    spring through the origin, then matches exactly at phi (K / rho(0)^2 at phi = 0).
    For a tendon on the thumb's 2-d.o.f. hinge, the hinge's data along its weights. The
    actuator is the motor's reflected mass and damping.
    """
    spec = {t.name: t for t in hand.tendons}[tendon]
    joints = {j.name: j for j in hand.joints}
    weights = dict(spec.weights)
    geometry = (spec.r, spec.d, spec.theta0)
    rho = float(moment_arm(phi, *geometry))
    h = float(tendon_displacement(phi, *geometry, spec.h0))
    folded = {key: 0.0 for key in ("inertia", "stiffness", "damping")}
    coupled = [j for j in hand.joints if j.coupled_to in weights]
    for name, weight in weights.items():
        for joint in [joints[name]] + [j for j in coupled if j.coupled_to == name]:
            scale = (weight * (joint.ratio if joint.coupled_to else 1.0)) ** 2
            for key in folded:
                folded[key] += scale * getattr(joint, key)
    secant = (folded["stiffness"] * phi / (rho * h) if abs(phi) > 1e-3
              else folded["stiffness"] / rho ** 2)
    actuation, t = hand.actuation, hand.tendon
    params = three_mass.ThreeMassParams(
        m1=actuation["motor_mass"], m2=folded["inertia"] / rho ** 2, m3=t["mass"],
        b1=actuation["motor_damping"], b2=folded["damping"] / rho ** 2, b3=t["damping"],
        k=t["stiffness"], mu=t["friction"], gamma=spec.sheath_angle,
        sigma=t["bristle_stiffness"], k_env=secant)
    full = three_mass.linear_model(params, with_environment=True)
    # From [x1, T_in] alone the two disturbances of the rig (F_env, F_f) trade off at
    # rest (one equation for two unknowns), so only the sheath friction F_f is kept: the
    # hinge spring is the modelled environment.
    return three_mass.LinearThreeMass(A=full.A, B=full.B, H=full.H[:, [1]], C=full.C[[0, 2]],
                                      E=full.E)


@dataclass(frozen=True)
class TendonReference:
    """One tendon's reference: motor angle [rad], its rate [rad/s], tension T_s [N]."""

    angle: float
    rate: float
    tension: float


@dataclass(frozen=True)
class TendonReferences:
    """The references of ``n`` tendons, each an array of shape (n,): motor angle [rad],
    its rate [rad/s], tension T_s [N]; ``references[i]`` is tendon i's."""

    angle: np.ndarray
    rate: np.ndarray
    tension: np.ndarray

    @classmethod
    def of(cls, references) -> "TendonReferences":
        """From a sequence of :class:`TendonReference`."""
        return cls(*(np.array(column, dtype=float) for column in
                     zip(*((r.angle, r.rate, r.tension) for r in references))))

    def __getitem__(self, i: int) -> TendonReference:
        return TendonReference(float(self.angle[i]), float(self.rate[i]),
                               float(self.tension[i]))


class _FrictionTendon:
    def __init__(self, nu: float, radius: float, band: float, derivative_time: float,
                 limit: float):
        self._velocity = StateVariableFilter(1.0 / derivative_time, 1)
        self._nu, self._radius, self._band, self._limit = nu, radius, band, limit

    def reset(self) -> None:
        self._velocity.reset()

    def update(self, angle, tension, ref: TendonReference, dt) -> float:
        speed = self._radius * float(self._velocity.update(np.array([angle]), dt)[0])
        share = min(abs(speed) / self._band, 1.0)
        full = math.exp(self._nu * math.copysign(1.0, speed)) if speed != 0.0 else 1.0
        torque = self._radius * ref.tension * (1.0 + share * (full - 1.0))
        return min(max(torque, -self._limit), self._limit)


class _OptimalTendon:
    """3.6.2 gain-scheduled over the tendon's bending range: one observer + LQR per
    operating point, the one nearest the reference's bending angle in use, the state
    estimate handed over on a switch (the state is the same physical one)."""

    def __init__(self, points, controllers, spec, radius: float, tendon_stiffness: float):
        self._points, self._controllers = np.asarray(points), controllers
        self._active = controllers[len(controllers) // 2]
        self._spec, self._radius, self._stiffness = spec, radius, tendon_stiffness

    def reset(self) -> None:
        for controller in self._controllers:
            controller.reset()

    def _bending(self, ref: TendonReference) -> float:
        s = self._spec
        h = self._radius * ref.angle - ref.tension / self._stiffness
        return float(tendon_bending_angle(h, s.r, s.d, s.theta0, s.h0))

    def update(self, angle, tension, ref: TendonReference, dt) -> float:
        chosen = self._controllers[int(np.argmin(np.abs(self._points - self._bending(ref))))]
        if chosen is not self._active:
            chosen.take_over(self._active)
            self._active = chosen
        # The observer is discretised for one refresh interval: another interval (a gap
        # in the samples) restarts it from the measurement instead of mispredicting.
        if abs(dt - chosen.dt) > 1e-6:
            chosen.reset()
        force = chosen.update(np.array([self._radius * angle, tension]), ref.tension, chosen.dt)
        return self._radius * force


class TendonActuatorControl:
    """Controllers of the tendon motors listed in ``actuators``.

    Parameters
    ----------
    hand : HandDescription
        Gives R, each sheath's nu = mu gamma and each tendon's model.
    actuators : sequence of str
        The tendons driven, in command order.
    kinds : sequence of str
        One of :data:`KINDS` per actuator.
    gains : PidGains
        Gains of the ``pid`` actuators (torques in N m, angles in rad); its
        ``derivative_time`` also sets the velocity filter of ``friction_compensation``.
    velocity_band : float
        v_th [m/s] of the ``friction_compensation`` boundary layer, > 0.
    control_weight : float
        D2 of (3.31) for ``optimal_tension``, > 0.
    refresh_period : float
        Interval between one motor's fresh readings [s] (``optimal_tension`` is
        discretised for it).
    """

    def __init__(self, hand: HandDescription, actuators, kinds, gains: PidGains,
                 velocity_band: float, control_weight: float, refresh_period: float):
        actuators, kinds = list(actuators), list(kinds)
        unknown = sorted(set(kinds) - set(KINDS))
        if unknown:
            raise ValueError(f"actuator controller(s) {unknown} unknown; choose from {KINDS}")
        if len(kinds) != len(actuators):
            raise ValueError(f"{len(kinds)} controller kinds for {len(actuators)} actuators; "
                             f"give one per actuator")
        tendons = {t.name: t for t in hand.tendons}
        missing = [a for a in actuators if a not in tendons]
        if missing:
            raise ValueError(f"actuators {missing} are no tendons of {hand.source}")
        if not velocity_band > 0 or not control_weight > 0 or not refresh_period > 0:
            raise ValueError("velocity_band, control_weight and refresh_period must be > 0")
        radius = hand.actuation["pulley_radius"]
        limit = gains.torque_limit
        self.kinds = kinds
        if gains.compensation == "feedforward":
            raise ValueError("the hand's pid tendons take compensation 'setpoint' or 'none': "
                             "'feedforward' needs an element torque the hand does not "
                             "measure")
        self._radius = radius
        # Every pid tendon in one compiled call a sample, on its own readings and interval.
        pid_indices = np.flatnonzero([kind == "pid" for kind in kinds])
        self._pid = ActuatorPid(gains, len(pid_indices), pid_indices)
        # (index, controller) of every actuator that is not a pid one.
        self._others = []
        for i, (name, kind) in enumerate(zip(actuators, kinds)):
            if kind == "pid":
                continue
            if kind == "friction_compensation":
                nu = hand.tendon["friction"] * tendons[name].sheath_angle
                self._others.append((i, _FrictionTendon(nu, radius, velocity_band,
                                                        gains.derivative_time, limit)))
            else:
                points = np.linspace(*tendon_bending_range(hand, name), SCHEDULE_POINTS)
                controllers = []
                for phi in points:
                    lin = tendon_linear_model(hand, name, phi)
                    controllers.append(OptimalTensionController(
                        lin.A, lin.B, lin.H, lin.C, lin.E, control_weight,
                        measurement_weights=[1e-8, 1e-2], disturbance_weights=[1.0],
                        dt=refresh_period, force_limit=limit / radius))
                self._others.append((i, _OptimalTendon(points, controllers, tendons[name],
                                                       radius, hand.tendon["stiffness"] / 2)))
        self.torques = np.zeros(len(actuators))

    def reset(self) -> None:
        """Clear every controller's state; commands restart at zero."""
        self.restart(np.ones(len(self.torques), dtype=bool))
        self.torques[:] = 0.0

    def restart(self, which: np.ndarray) -> None:
        """Clear the state of the controllers ``which`` (bool, shape (n,)); their next
        reading starts them afresh (their torque holds until then)."""
        self._pid.reset(which)
        for i, controller in self._others:
            if which[i]:
                controller.reset()

    def update(self, fresh: np.ndarray, angles: np.ndarray, tensions: np.ndarray,
               references: TendonReferences, dt: np.ndarray) -> np.ndarray:
        """Motor torques [N m], shape (n,): the controllers of the ``fresh`` actuators
        (bool, shape (n,)) run on their readings (angles [rad], tensions [N]) with their
        own intervals ``dt`` [s]; the others hold their last torque."""
        # The static torque of eq. (5.39) is R T_s.
        self._pid.step(np.asarray(fresh, dtype=np.bool_), np.asarray(angles, dtype=float),
                       np.asarray(dt, dtype=float), references.angle, references.rate,
                       references.tension, self.torques, static_scale=self._radius)
        for i, controller in self._others:
            if fresh[i]:
                self.torques[i] = controller.update(float(angles[i]), float(tensions[i]),
                                                    references[i], float(dt[i]))
        return self.torques.copy()
