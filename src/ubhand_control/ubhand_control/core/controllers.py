"""The joint control task's controllers behind one registry (no ROS, no clock).

Each kind is a small adapter around a controller of this package: it is built from the
task's common parameters and its own parameter group, says what it measures and which
set-point it follows, and has ``reset()`` and ``update(measured, reference, dt) ->
command``. The joint control node looks the kind up in :data:`KINDS` and never switches
on it.

Parameters: the common ones (:data:`COMMON_SCHEMA`) by their names, a kind's own under
its name (``actuator_pid.kp``; in a parameters YAML, nested under ``actuator_pid:``), so
that a DLR configuration never meets the pendulum's keys. Groups of kinds that are not
selected are validated too (a typo is caught) but not used.

Commands are torques [N m], forces [N] or voltages [V], shape (n_actuators,); ``dt`` [s].
"""
from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any, ClassVar, Mapping

import numpy as np

from ubhand_description.core.dlr_joint import load_dlr_joint
from ubhand_description.core.ub_hand import load_hand
from ubhand_description.core.validation import ConfigError, Field
from ubhand_description.models import three_mass
from ubhand_description.models.dlr_joint import element_static_torques
from ubhand_description.models.pendulum import PendulumParams, linearized_upright

from .actuator_pid import COMPENSATIONS, ActuatorPid, ActuatorReference, PidGains
from .dlr_inverse import minimum_stiffness
from .dlr_linearization import LAWS, DlrFeedbackLinearization, LinearizationReference
from .filters import ReferenceFilter
from .hand_control import KINDS as TENDON_KINDS
from .hand_control import TendonActuatorControl, TendonReferences
from .pendulum_control import BalanceController, SwingUpController, lqr_gain
from .tension_control import FrictionCompensator, OptimalTensionController

COMMON_SCHEMA = {
    "controller": Field("str", default="actuator_pid",
                        choices=("actuator_pid", "friction_compensation", "optimal_tension",
                                 "hand", "pendulum_balance", "pendulum_swing_up",
                                 "dlr_linearization")),
    "actuators": Field("str_list", default=[""],
                       doc="actuator names; [''] = the device's (alpha, beta; the hand's "
                           "tendons; the pendulum's v)"),
    "description_file": Field("str", default="", doc="device data YAML; '' = packaged"),
    "torque_limit": Field("float", default=-1.0,
                          doc="output limit [N m, N or V]; negative = the device's"),
    "period": Field("float", default=0.001, positive=True,
                    doc="sample period the controllers are discretised for [s]"),
    "max_sample_gap": Field("float", default=0.01, positive=True,
                            doc="restart the controller after a longer gap [s]"),
    "setpoint_period": Field("float", default=0.004, low=0.0,
                             doc="lockstep: the set-points' grid [s]; a sample is answered "
                                 "once the set-point of its grid point has come; 0 = "
                                 "answer at once with the newest"),
    "follow_verdicts": Field("bool", default=True,
                             doc="while the supervisor's verdict holds the outputs off, "
                                 "restart the controller every sample (no integrator "
                                 "winds up) and send the held command; lockstep: a sample "
                                 "is answered once the verdict on the one before has come. "
                                 "false: control whatever (a graph without supervisor)"),
}

_PID_FIELDS = {
    "kp": Field("float", default=20.0, positive=True, doc="K_p [N m/rad]"),
    "ki": Field("float", default=0.0, low=0.0, doc="K_i [N m/(rad s)]"),
    "kd": Field("float", default=0.05, low=0.0, doc="K_d [N m s/rad]"),
    "derivative_time": Field("float", default=0.002, positive=True, doc="N of (5.26) [s]"),
    "compensation": Field("str", default="setpoint", choices=COMPENSATIONS,
                          doc="none, setpoint (5.39) or feedforward (5.36)-(5.37)"),
}
_LQR_FIELDS = {
    "lqr_q": Field("float_list", default=[5.0, 50.0, 0.1, 0.5], length=4, positive=True,
                   doc="Q diagonal on [alpha, theta, alpha', theta']"),
    "lqr_r": Field("float", default=1.0, positive=True, doc="R [1/V^2]"),
}
_LOAD_JOINT = Field("str", default="x_load", doc="the load's name in motor_states")
_JOINT = Field("str", default="theta", doc="the joint's name in motor_states")

ACTUATOR_SETPOINT = ("actuator_setpoint", ("position", "velocity", "effort"))


class JointController(ABC):
    """One kind of the joint control task.

    Attributes set by the constructor: ``actuators`` (names, the command's order),
    ``torque_limit`` [N m, N or V], ``measured_names`` and ``measured_fields`` (what
    ``update`` reads of ``motor_states``), ``reference_names``. Class attributes:
    ``schema`` (the kind's parameter group), ``reference_topic`` and
    ``reference_fields`` (the set-point it follows), ``partial`` (a measurement may
    name only some actuators: the multiplexed hand).
    """

    schema: ClassVar[Mapping[str, Field]] = {}
    reference_topic: ClassVar[str] = ACTUATOR_SETPOINT[0]
    reference_fields: ClassVar[tuple[str, ...]] = ACTUATOR_SETPOINT[1]
    partial: ClassVar[bool] = False
    default_actuators: ClassVar[list[str]] = ["alpha", "beta"]

    def __init__(self, common: dict, group: dict):
        self.actuators = [a for a in common["actuators"] if a] or list(self.default_actuators)
        limit = common["torque_limit"]
        self.torque_limit = limit if limit > 0 else self.default_limit(common)
        self.period = common["period"]
        self.reference_names = list(self.actuators)
        self.measured_fields: tuple[str, ...] = ("position",)
        self.measured_names = list(self.actuators)

    def default_limit(self, common: dict) -> float:
        """The output limit when ``torque_limit`` is negative: the DLR motors'."""
        return load_dlr_joint(common["description_file"] or None).limits.motor_torque_max

    @abstractmethod
    def reset(self) -> None:
        """Forget every state: the next update starts as the first."""

    @abstractmethod
    def update(self, measured: dict, reference: Any, dt: float) -> np.ndarray:
        """The command, shape (n_actuators,), for ``measured`` (field -> array ordered as
        ``measured_names``) and ``reference`` (what :meth:`reference` made)."""

    def reference(self, values: dict) -> Any:
        """The reference object for a set-point's ``reference_fields`` (arrays ordered as
        ``reference_names``)."""
        return ActuatorReference(values["position"], values["velocity"], values["effort"])

    def held(self) -> np.ndarray:
        """The command while there is no reference or no valid measurement."""
        return np.zeros(len(self.actuators))

    def counters(self) -> dict:
        """The kind's own figures for ``diagnostics``."""
        return {}


class ActuatorPidKind(JointController):
    """DLR joint: the actuator PID of eq. (5.26), plain (``compensation: none``), with the
    set-point compensation of (5.39), or with the feedforward of (5.36)-(5.37) (the
    element torques from the measured joint and motor positions)."""

    schema = {**_PID_FIELDS, "joint": _JOINT}

    def __init__(self, common, group):
        super().__init__(common, group)
        gains = PidGains(group["kp"], group["ki"], group["kd"], group["derivative_time"],
                         self.torque_limit, group["compensation"])
        self.controller = ActuatorPid(gains, len(self.actuators))
        self.feedforward = group["compensation"] == "feedforward"
        if self.feedforward:
            self.measured_names = [group["joint"]] + self.actuators
            self._params = load_dlr_joint(common["description_file"] or None).params

    def reset(self):
        self.controller.reset()

    def update(self, measured, reference, dt):
        positions = measured["position"]
        if not self.feedforward:
            return self.controller.update(positions, reference, dt)
        return self.controller.update(positions[1:], reference, dt,
                                      element_static_torques(*positions, self._params))


class _TensionKind(JointController):
    """Tendon rig: one actuator, measured with the load (positions and their efforts
    T_in, T_out); the reference T_s is the actuator set-point's effort."""

    def __init__(self, common, group):
        super().__init__(common, group)
        if len(self.actuators) != 1:
            raise ValueError(f"a tension controller drives one actuator, got {self.actuators}")
        self.measured_names = [self.actuators[0], group["load_joint"]]
        self.measured_fields = ("position", "effort")
        self.rig = three_mass.ThreeMassParams()

    def reference(self, values):
        return float(values["effort"][0])

    def reset(self):
        self.controller.reset()


class FrictionCompensationKind(_TensionKind):
    """Eq. (3.25), or (3.26) with ``boundary_layer``."""

    schema = {
        "friction_overestimate": Field("float", default=1.2, positive=True,
                                       doc="nu = this times mu gamma (3.6.1)"),
        "boundary_layer": Field("float", default=0.0, low=0.0, doc="e_th of (3.26) [N]"),
        "load_joint": _LOAD_JOINT,
    }

    def __init__(self, common, group):
        super().__init__(common, group)
        self.controller = FrictionCompensator(group["friction_overestimate"] * self.rig.nu,
                                              group["boundary_layer"],
                                              force_limit=self.torque_limit)

    def update(self, measured, reference, dt):
        return np.array([self.controller.update(measured["effort"][1], reference, dt)])


class OptimalTensionKind(_TensionKind):
    """Observer + LQR of 3.6.2 on the rig's three-mass model, discretised for
    ``period``; measures [x_act, x_load] and [T_in, T_out]."""

    schema = {
        "control_weight": Field("float", default=0.2, positive=True, doc="D2 of (3.31)"),
        "load_joint": _LOAD_JOINT,
    }

    def __init__(self, common, group):
        super().__init__(common, group)
        lin = three_mass.linear_model(self.rig, with_environment=True)
        self.controller = OptimalTensionController(
            lin.A, lin.B, lin.H, lin.C, lin.E, group["control_weight"],
            measurement_weights=[1e-8, 1e-8, 1e-2, 1e-2], disturbance_weights=[1.0, 1.0],
            dt=self.period, force_limit=self.torque_limit)

    def update(self, measured, reference, dt):
        state = np.r_[measured["position"], measured["effort"]]     # x1, x2, T_in, T_out
        return np.array([self.controller.update(state, reference, self.period)])


class _PendulumKind(JointController):
    """Rotary pendulum (7.4.3): measures ``alpha``, ``theta``; the reference is the
    set-point's position (the arm angle); the output the motor voltage ``v`` [V]."""

    default_actuators = ["v"]

    def __init__(self, common, group):
        super().__init__(common, group)
        if self.actuators != ["v"]:
            raise ValueError(f"the pendulum has one actuator, v; got {self.actuators}")
        self.measured_names = ["alpha", "theta"]
        self.params = PendulumParams()
        A, B = linearized_upright(self.params)
        self.gain = lqr_gain(A, B, np.diag(group["lqr_q"]), np.array([[group["lqr_r"]]]))

    def default_limit(self, common):
        return 10.0                      # the amplifier's +-10 V

    def reference(self, values):
        return float(values["position"][0])

    def reset(self):
        self.controller.reset()

    def update(self, measured, reference, dt):
        return np.array([self.controller.update(measured["position"], reference, dt)])


class PendulumBalanceKind(_PendulumKind):
    """The LQR on the upright linearization, velocities from the state-variable filter."""

    schema = dict(_LQR_FIELDS)

    def __init__(self, common, group):
        super().__init__(common, group)
        self.controller = BalanceController(self.gain, voltage_limit=self.torque_limit)


class PendulumSwingUpKind(_PendulumKind):
    """Energy pumping through the arm from the bottom, then the balance's LQR
    (:class:`.pendulum_control.SwingUpController`); ``catches`` counts its hand-overs."""

    schema = {
        **_LQR_FIELDS,
        "pump_acceleration": Field("float", default=30.0, positive=True,
                                   doc="the arm's pumping acceleration [rad/s^2]"),
        "energy_margin": Field("float", default=0.15, low=0.0,
                               doc="energy above the upright's up to which it pumps [J]"),
        "arm_gains": Field("float_list", default=[6.0, 2.5], length=2, low=0.0,
                           doc="the arm's centring k_a [1/s^2], d_a [1/s]"),
        "catch_angle": Field("float", default=0.25, positive=True,
                             doc="|theta| where the balance takes over [rad]"),
        "release_angle": Field("float", default=0.6, positive=True,
                               doc="|theta| where it swings up again [rad]"),
        "arm_return_rate": Field("float", default=0.5, positive=True,
                                 doc="the caught arm's way back to its reference [rad/s]"),
    }

    def __init__(self, common, group):
        super().__init__(common, group)
        self.controller = SwingUpController(
            self.params, self.gain, group["pump_acceleration"], group["energy_margin"],
            *group["arm_gains"], group["catch_angle"], group["release_angle"],
            group["arm_return_rate"], voltage_limit=self.torque_limit)

    def counters(self):
        return {"catches": self.controller.catches}


class DlrLinearizationKind(JointController):
    """DLR joint (5.5): feedback linearization of position and stiffness together, law
    ``static`` (5.85)-(5.97), ``dynamic`` (5.98)-(5.115) or ``elastic`` (b -> 0,
    (5.112)); measures ``theta``, ``alpha``, ``beta``. The reference is the joint
    set-point (theta, stiffness), shaped by reference filters of orders 6 and 4 (every
    derivative the laws use is continuous, and the 4 ms staircase's ripple in the 4th
    derivative stays well below a 1 Hz motion's), the stiffness floored at the
    slack-free minimum of eq. (5.31)."""

    schema = {
        "law": Field("str", default="static", choices=LAWS,
                     doc="static (5.85), dynamic (5.107) or elastic (5.112)"),
        "position_bandwidth": Field("float", default=30.0, positive=True,
                                    doc="every pole of theta's error [rad/s]"),
        "stiffness_bandwidth": Field("float", default=30.0, positive=True,
                                     doc="every pole of S's error [rad/s]"),
        "velocity_bandwidth": Field("float", default=200.0, positive=True,
                                    doc="d of the velocity filters [rad/s]"),
        "reference_bandwidth": Field("float", default=40.0, positive=True,
                                     doc="w of the set-point filters [rad/s]"),
        "stiffness_threshold": Field("float", default=5.0, positive=True,
                                     doc="S_T of eq. (5.31) [N m/rad]"),
        "joint": _JOINT,
    }
    reference_topic = "setpoint"
    reference_fields = ("position",)

    def __init__(self, common, group):
        super().__init__(common, group)
        if self.actuators != ["alpha", "beta"]:
            raise ValueError(f"the DLR joint's motors are alpha and beta; got "
                             f"{self.actuators}")
        params = load_dlr_joint(common["description_file"] or None).params
        self.measured_names = [group["joint"]] + self.actuators
        self.reference_names = [group["joint"], "stiffness"]
        self.controller = DlrFeedbackLinearization(
            params, group["law"], group["position_bandwidth"], group["stiffness_bandwidth"],
            group["velocity_bandwidth"], self.torque_limit)
        self._stiffness_floor = minimum_stiffness(params, group["stiffness_threshold"])
        self._shapers = (ReferenceFilter(6, group["reference_bandwidth"]),
                         ReferenceFilter(4, group["reference_bandwidth"]))

    def reference(self, values):
        return values["position"]

    def reset(self):
        self.controller.reset()
        for shaper in self._shapers:
            shaper.reset()

    def update(self, measured, reference, dt):
        theta_d, stiffness_d = reference
        shaped = LinearizationReference(
            tuple(self._shapers[0].update(theta_d, dt)[:5]),
            tuple(self._shapers[1].update(max(stiffness_d, self._stiffness_floor), dt)[:3]))
        return self.controller.update(measured["position"], shaped, dt)


class HandKind(JointController):
    """UB Hand 3: one controller per tendon motor, ``actuator_controllers`` naming
    ``pid`` (default), ``friction_compensation`` or ``optimal_tension`` for each
    (:mod:`.hand_control`); measures each motor's angle (position) and actuator tension
    (effort); the set-point's effort is the tendon tension [N].

    ``partial``: a measurement may name only some motors (the multiplexed board's cycle).
    ``update(measured, reference, dt)`` takes a partial reading (``present``: bool per
    actuator; ``values``: field -> array per actuator) and ``dt`` per motor, NaN where
    that motor's controller restarts (its first reading, or after a gap); the motors
    not present hold their torque.
    """

    schema = {
        "actuator_controllers": Field("str_list", default=[""], choices=TENDON_KINDS + ("",),
                                      doc="one kind per actuator; [''] = all pid"),
        "refresh_period": Field("float", default=0.001, positive=True,
                                doc="interval between one motor's readings [s] (4 ms on "
                                    "the multiplexed board)"),
        **_PID_FIELDS,
        "velocity_band": Field("float", default=0.002, positive=True,
                               doc="friction_compensation: v_th [m/s]"),
        "control_weight": Field("float", default=0.2, positive=True,
                                doc="optimal_tension: D2 of (3.31)"),
    }
    partial = True

    def __init__(self, common, group):
        self._hand = load_hand(common["description_file"] or None)
        self.default_actuators = self._hand.actuator_names
        super().__init__(common, group)
        self.measured_fields = ("position", "effort")
        kinds = [k for k in group["actuator_controllers"] if k] or ["pid"] * len(self.actuators)
        gains = PidGains(group["kp"], group["ki"], group["kd"], group["derivative_time"],
                         self.torque_limit, group["compensation"])
        self.refresh_period = group["refresh_period"]
        self.controller = TendonActuatorControl(self._hand, self.actuators, kinds, gains,
                                                group["velocity_band"],
                                                group["control_weight"], self.refresh_period)

    def default_limit(self, common):
        # The motor torque that pulls the largest tension.
        return self._hand.actuation["tendon_force_max"] * self._hand.actuation["pulley_radius"]

    def reference(self, values):
        return TendonReferences(*(np.array(values[field], dtype=float)
                                  for field in ("position", "velocity", "effort")))

    def reset(self):
        self.controller.reset()

    def held(self):
        return self.controller.torques.copy()

    def update(self, measured, reference, dt):
        dt = np.array(dt, dtype=float)
        self.controller.restart(np.isnan(dt) & measured.present)
        dt[np.isnan(dt)] = self.refresh_period
        return self.controller.update(measured.present, measured.values["position"],
                                      measured.values["effort"], reference, dt)


KINDS: dict[str, type[JointController]] = {
    "actuator_pid": ActuatorPidKind,
    "friction_compensation": FrictionCompensationKind,
    "optimal_tension": OptimalTensionKind,
    "hand": HandKind,
    "pendulum_balance": PendulumBalanceKind,
    "pendulum_swing_up": PendulumSwingUpKind,
    "dlr_linearization": DlrLinearizationKind,
}
assert set(KINDS) == set(COMMON_SCHEMA["controller"].choices)


def parameter_schema() -> dict[str, Field]:
    """Every parameter of the joint control task: the common ones, then each kind's group
    as ``<kind>.<name>``."""
    schema = dict(COMMON_SCHEMA)
    for kind, cls in KINDS.items():
        schema.update({f"{kind}.{name}": spec for name, spec in cls.schema.items()})
    return schema


def flat_parameters(parameters: Mapping[str, Any]) -> dict[str, Any]:
    """A parameters YAML's nested groups (``actuator_pid: {kp: ...}``) under the names the
    node declares (``actuator_pid.kp``); the common ones as they are."""
    flat = {}
    for key, value in parameters.items():
        if isinstance(value, Mapping):
            flat.update({f"{key}.{name}": v for name, v in value.items()})
        else:
            flat[key] = value
    return flat


def check_group_names(source: str, names) -> None:
    """Refuse a kind's parameter given without its group, naming the groups it is in.

    Raises
    ------
    ConfigError
        For the first such name.
    """
    for name in names:
        if "." in name or name in COMMON_SCHEMA:
            continue
        groups = [kind for kind, cls in KINDS.items() if name in cls.schema]
        if groups:
            raise ConfigError(
                f"{source}: '{name}' is a parameter of the controller group(s) "
                f"{', '.join(groups)}, not of every controller. Fix: write it as "
                f"'{groups[0]}.{name}' (in a parameters YAML, nested under "
                f"'{groups[0]}:').")


def build(values: dict) -> JointController:
    """The controller ``values['controller']`` names, from validated parameters (common
    names plain, groups as ``<kind>.<name>``).

    Raises
    ------
    ValueError
        When the kind cannot be built for these actuators.
    """
    kind = values["controller"]
    cls = KINDS[kind]
    common = {name: values[name] for name in COMMON_SCHEMA}
    group = {name: values[f"{kind}.{name}"] for name in cls.schema}
    return cls(common, group)
