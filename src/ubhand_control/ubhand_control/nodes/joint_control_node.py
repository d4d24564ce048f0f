"""Joint control task (1 ms): one controller per actuator, chosen by ``controller``.

Runs once per measurement: each ``joint_states`` sample from the DAQ bridge is answered
with a ``motor_command`` (names = actuators, effort = torque [N m] or force [N]) carrying
the sample's stamp. Until the first actuator set-point arrives, and after a malformed
measurement, the command is zero; malformed messages are counted, never used.

Controllers:

* ``actuator_pid`` (DLR joint): the actuator PID of eq. (5.26), plain (``compensation:
  none``), with the set-point compensation of eq. (5.39) (``setpoint``), or with the
  feedforward of eq. (5.36)-(5.37) (``feedforward``: the element torques from the
  measured joint and motor positions); references from ``actuator_setpoint`` (position,
  velocity, effort = static element torque);
* ``friction_compensation`` (tendon rig): eq. (3.25), or (3.26) with ``boundary_layer``;
  reference T_s = the actuator set-point's effort, measured T_out = the load joint's
  effort;
* ``optimal_tension`` (tendon rig): observer + LQR of 3.6.2 on the rig's three-mass
  model; measures [x_act, x_load] positions and their efforts (T_in, T_out);
* ``pendulum_balance`` (rotary pendulum, 7.4.3): the LQR of
  :class:`..core.pendulum_control.BalanceController` on the upright linearization
  (weights ``lqr_q``, ``lqr_r``), velocities from the state-variable filter; measures
  ``alpha``, ``theta``; reference: the set-point's position = the arm angle; output: the
  motor voltage ``v`` [V] within ``torque_limit`` (default 10 V);
* ``pendulum_swing_up`` (rotary pendulum, 7.4.3): swing-up from the bottom by energy
  pumping through the arm, then the same LQR
  (:class:`..core.pendulum_control.SwingUpController`: ``pump_acceleration``,
  ``energy_margin``, ``arm_gains``, ``catch_angle``, ``release_angle``,
  ``arm_return_rate``); measures, references and outputs as ``pendulum_balance``;
  ``catches`` on ``diagnostics`` counts its hand-overs to the balance;
* ``dlr_linearization`` (DLR joint, 5.5): feedback linearization of position and
  stiffness together, ``law`` ``static`` (5.85)-(5.97), ``dynamic`` (5.98)-(5.115) or
  ``elastic`` (b -> 0, (5.112)), :mod:`..core.dlr_linearization`; measures ``theta``,
  ``alpha``, ``beta`` (velocities from the state-variable filter, ``velocity_bandwidth``);
  reference: the joint set-point ``setpoint`` (theta, stiffness), not the actuator
  set-point, shaped by :class:`..core.filters.ReferenceFilter` (``reference_bandwidth``;
  orders 6 and 4: every derivative the laws use is continuous, and the 4 ms
  staircase's ripple in the 4th derivative stays well below a 1 Hz motion's) and the
  stiffness floored at the slack-free minimum of eq. (5.31);
* ``hand`` (UB Hand 3): one controller per tendon motor, ``actuator_controllers`` naming
  ``pid`` (default), ``friction_compensation`` or ``optimal_tension`` for each
  (:mod:`..core.hand_control`); measures each motor's angle (position) and actuator
  tension (effort). A ``joint_states`` message may name only some motors (the
  multiplexed board's cycle): those controllers run, with the interval since their own
  last reading, and the others hold their torque; every command names all motors. The
  set-point's effort is the tendon tension [N]. ``actuators`` defaults to the
  description's tendons.
"""
from __future__ import annotations

import time

import numpy as np
from rclpy.node import Node
from sensor_msgs.msg import JointState

from supervisor.core.timing import LoopTiming
from supervisor.node_support import (ConfigError, Field, StatusReporter, declare_validated,
                                     is_lockstep, joint_state, node_options, read_joint_state,
                                     read_partial_joint_state, run_node, setpoint_qos,
                                     stamp_seconds, stream_qos)
from tendon_sim.core import three_mass
from tendon_sim.core.pendulum import PendulumParams, linearized_upright
from tendon_sim.core.dlr_joint import element_static_torques
from ubhand_description.core.dlr_joint import load_dlr_joint
from ubhand_description.core.ub_hand import load_hand

from ..core.actuator_pid import COMPENSATIONS, ActuatorPid, ActuatorReference, PidGains
from ..core.dlr_inverse import minimum_stiffness
from ..core.dlr_linearization import LAWS, DlrFeedbackLinearization, LinearizationReference
from ..core.filters import ReferenceFilter
from ..core.hand_control import KINDS as HAND_KINDS
from ..core.hand_control import TendonActuatorControl, TendonReference
from ..core.pendulum_control import BalanceController, SwingUpController, lqr_gain
from ..core.tension_control import FrictionCompensator, OptimalTensionController


CONTROLLERS = ("actuator_pid", "friction_compensation", "optimal_tension", "hand",
               "pendulum_balance", "pendulum_swing_up", "dlr_linearization")
PENDULUM = ("pendulum_balance", "pendulum_swing_up")
SCHEMA = {
    "controller": Field("str", default="actuator_pid", choices=CONTROLLERS),
    "actuators": Field("str_list", default=[""],
                       doc="actuator names; [''] = the device's (alpha, beta; the hand's tendons)"),
    "actuator_controllers": Field("str_list", default=[""], choices=HAND_KINDS + ("",),
                                  doc="hand: one kind per actuator; [''] = all pid"),
    "refresh_period": Field("float", default=0.001, positive=True,
                            doc="hand: interval between one motor's readings [s] (4 ms on "
                                "the multiplexed board)"),
    "lqr_q": Field("float_list", default=[5.0, 50.0, 0.1, 0.5], length=4, positive=True,
                   doc="pendulum_balance: Q diagonal on [alpha, theta, alpha', theta']"),
    "lqr_r": Field("float", default=1.0, positive=True, doc="pendulum_balance: R [1/V^2]"),
    "pump_acceleration": Field("float", default=30.0, positive=True,
                               doc="pendulum_swing_up: the arm's pumping acceleration "
                                   "[rad/s^2]"),
    "energy_margin": Field("float", default=0.15, low=0.0,
                           doc="pendulum_swing_up: energy above the upright's up to which "
                               "it pumps [J]"),
    "arm_gains": Field("float_list", default=[6.0, 2.5], length=2, low=0.0,
                       doc="pendulum_swing_up: the arm's centring k_a [1/s^2], d_a [1/s]"),
    "catch_angle": Field("float", default=0.25, positive=True,
                         doc="pendulum_swing_up: |theta| where the balance takes over [rad]"),
    "release_angle": Field("float", default=0.6, positive=True,
                           doc="pendulum_swing_up: |theta| where it swings up again [rad]"),
    "arm_return_rate": Field("float", default=0.5, positive=True,
                             doc="pendulum_swing_up: the caught arm's way back to its "
                                 "reference [rad/s]"),
    "velocity_band": Field("float", default=0.002, positive=True,
                           doc="hand friction_compensation: v_th [m/s]"),
    "law": Field("str", default="static", choices=LAWS,
                 doc="dlr_linearization: static (5.85), dynamic (5.107) or elastic (5.112)"),
    "position_bandwidth": Field("float", default=30.0, positive=True,
                                doc="dlr_linearization: every pole of theta's error [rad/s]"),
    "stiffness_bandwidth": Field("float", default=30.0, positive=True,
                                 doc="dlr_linearization: every pole of S's error [rad/s]"),
    "velocity_bandwidth": Field("float", default=200.0, positive=True,
                                doc="dlr_linearization: d of the velocity filters [rad/s]"),
    "reference_bandwidth": Field("float", default=40.0, positive=True,
                                 doc="dlr_linearization: w of the set-point filters [rad/s]"),
    "stiffness_threshold": Field("float", default=5.0, positive=True,
                                 doc="dlr_linearization: S_T of eq. (5.31) [N m/rad]"),
    "description_file": Field("str", default="", doc="device data YAML; '' = packaged"),
    "kp": Field("float", default=20.0, positive=True, doc="K_p [N m/rad]"),
    "ki": Field("float", default=0.0, low=0.0, doc="K_i [N m/(rad s)]"),
    "kd": Field("float", default=0.05, low=0.0, doc="K_d [N m s/rad]"),
    "derivative_time": Field("float", default=0.002, positive=True, doc="N of (5.26) [s]"),
    "torque_limit": Field("float", default=-1.0,
                          doc="output limit [N m or N]; negative = the DLR description's"),
    "compensation": Field("str", default="setpoint", choices=COMPENSATIONS),
    "joint": Field("str", default="theta", doc="actuator_pid feedforward: the joint's name"),
    "load_joint": Field("str", default="x_load", doc="tension controllers: the load's name"),
    "friction_overestimate": Field("float", default=1.2, positive=True,
                                   doc="compensator nu = this times mu gamma (3.6.1)"),
    "boundary_layer": Field("float", default=0.0, low=0.0, doc="e_th of (3.26) [N]"),
    "control_weight": Field("float", default=0.2, positive=True, doc="D2 of (3.31)"),
    "period": Field("float", default=0.001, positive=True,
                    doc="sample period the optimal controller is discretised for [s]"),
    "max_sample_gap": Field("float", default=0.01, positive=True,
                            doc="restart the filters after a longer gap [s]"),
}


class JointControlNode(Node):
    def __init__(self, **kwargs):
        super().__init__("joint_control", **node_options(), **kwargs)
        self.config = c = declare_validated(self, SCHEMA)
        limit = c["torque_limit"]
        self.kind = c["controller"]
        self.actuators = [a for a in c["actuators"] if a]
        if self.kind == "hand":
            self.hand = load_hand(c["description_file"] or None)
            self.actuators = self.actuators or self.hand.actuator_names
            if limit <= 0:          # the motor torque that pulls the largest tension
                limit = (self.hand.actuation["tendon_force_max"]
                         * self.hand.actuation["pulley_radius"])
        elif self.kind in PENDULUM and limit <= 0:
            limit = 10.0                     # the amplifier's +-10 V
        elif limit <= 0:
            limit = load_dlr_joint(c["description_file"] or None).limits.motor_torque_max
        self.actuators = self.actuators or ["alpha", "beta"]
        self.torque_limit = limit
        try:
            self.controller = self._build(c, limit)
        except ValueError as error:
            raise ConfigError(f"node '{self.get_name()}' parameters: {error}") from None
        self._feedforward = self.kind == "actuator_pid" and c["compensation"] == "feedforward"
        if self.kind == "actuator_pid":
            self._measured_names = ([c["joint"]] if self._feedforward else []) + self.actuators
            self._measured_fields = ("position",)
            self._params = load_dlr_joint(c["description_file"] or None).params
        elif self.kind in PENDULUM:
            self._measured_names = ["alpha", "theta"]
            self._measured_fields = ("position",)
        elif self.kind == "dlr_linearization":
            self._measured_names = [c["joint"]] + self.actuators
            self._measured_fields = ("position",)
            params = load_dlr_joint(c["description_file"] or None).params
            self._stiffness_floor = minimum_stiffness(params, c["stiffness_threshold"])
            # Orders 6 and 4: the 4 ms set-points arrive as a staircase, and each order
            # above a derivative's own attenuates what the steps put into it.
            self._shapers = (ReferenceFilter(6, c["reference_bandwidth"]),
                             ReferenceFilter(4, c["reference_bandwidth"]))
        elif self.kind != "hand":
            self._measured_names = [self.actuators[0], c["load_joint"]]
            self._measured_fields = ("position", "effort")
        lockstep = is_lockstep(self)
        self._pub = self.create_publisher(JointState, "motor_command",
                                          stream_qos(lockstep, writer=True))
        self.create_subscription(JointState, "joint_states", self._on_measurement,
                                 stream_qos(lockstep))
        if self.kind == "dlr_linearization":
            self.create_subscription(JointState, "setpoint", self._on_joint_setpoint,
                                     setpoint_qos(lockstep))
        else:
            self.create_subscription(JointState, "actuator_setpoint", self._on_setpoint,
                                     setpoint_qos(lockstep))
        # Each cycle's computation, from the measurement taken in to its command sent.
        self.timing = LoopTiming(c["period"])
        counters = {"cycles": 0, "rejected_measurements": 0, "rejected_setpoints": 0,
                    "restarts": 0}
        if self.kind == "pendulum_swing_up":
            counters["catches"] = 0
        self.status = StatusReporter(self, "joint control", counters, timing=self.timing)
        self._reference: ActuatorReference | None = None
        self._last_time: float | None = None
        self._fresh_times = np.full(len(self.actuators), np.nan)   # hand: per motor

    def _build(self, c: dict, limit: float):
        if c["controller"] == "hand":
            kinds = [k for k in c["actuator_controllers"] if k] or ["pid"] * len(self.actuators)
            gains = PidGains(c["kp"], c["ki"], c["kd"], c["derivative_time"], limit,
                             c["compensation"])
            return TendonActuatorControl(self.hand, self.actuators, kinds, gains,
                                         c["velocity_band"], c["control_weight"],
                                         c["refresh_period"])
        if c["controller"] in PENDULUM:
            if self.actuators != ["v"]:
                raise ValueError(f"the pendulum has one actuator, v; got {self.actuators}")
            params = PendulumParams()
            A, B = linearized_upright(params)
            K = lqr_gain(A, B, np.diag(c["lqr_q"]), np.array([[c["lqr_r"]]]))
            if c["controller"] == "pendulum_balance":
                return BalanceController(K, voltage_limit=limit)
            return SwingUpController(params, K, c["pump_acceleration"], c["energy_margin"],
                                     *c["arm_gains"], c["catch_angle"], c["release_angle"],
                                     c["arm_return_rate"], voltage_limit=limit)
        if c["controller"] == "dlr_linearization":
            if self.actuators != ["alpha", "beta"]:
                raise ValueError(f"the DLR joint's motors are alpha and beta; got "
                                 f"{self.actuators}")
            return DlrFeedbackLinearization(
                load_dlr_joint(c["description_file"] or None).params, c["law"],
                c["position_bandwidth"], c["stiffness_bandwidth"], c["velocity_bandwidth"],
                limit)
        if c["controller"] == "actuator_pid":
            gains = PidGains(c["kp"], c["ki"], c["kd"], c["derivative_time"], limit,
                             c["compensation"])
            return ActuatorPid(gains, len(self.actuators))
        if len(self.actuators) != 1:
            raise ValueError(f"a tension controller drives one actuator, got {self.actuators}")
        rig = three_mass.ThreeMassParams()
        if c["controller"] == "friction_compensation":
            return FrictionCompensator(c["friction_overestimate"] * rig.nu, c["boundary_layer"],
                                       force_limit=limit)
        lin = three_mass.linear_model(rig, with_environment=True)
        return OptimalTensionController(lin.A, lin.B, lin.H, lin.C, lin.E, c["control_weight"],
                                        measurement_weights=[1e-8, 1e-8, 1e-2, 1e-2],
                                        disturbance_weights=[1.0, 1.0], dt=c["period"],
                                        force_limit=limit)

    def _on_setpoint(self, msg: JointState) -> None:
        values, reason = read_joint_state(msg, self.actuators, ("position", "velocity", "effort"))
        if values is None:
            self.status.counters["rejected_setpoints"] += 1
            self.status.message = f"refused an actuator set-point: {reason}"
            return
        self._reference = ActuatorReference(values["position"], values["velocity"],
                                            values["effort"])
        if self.kind == "hand":
            self._tendon_references = [TendonReference(*v) for v in zip(
                values["position"], values["velocity"], values["effort"])]

    def _on_joint_setpoint(self, msg: JointState) -> None:
        values, reason = read_joint_state(msg, [self.config["joint"], "stiffness"],
                                          ("position",))
        if values is None:
            self.status.counters["rejected_setpoints"] += 1
            self.status.message = f"refused a joint set-point: {reason}"
            return
        self._reference = values["position"]

    def _command(self, values: dict, dt: float) -> np.ndarray:
        if self.kind == "dlr_linearization":
            theta_d, stiffness_d = self._reference
            reference = LinearizationReference(
                tuple(self._shapers[0].update(theta_d, dt)[:5]),
                tuple(self._shapers[1].update(max(stiffness_d, self._stiffness_floor), dt)[:3]))
            return self.controller.update(values["position"], reference, dt)
        if self.kind in PENDULUM:
            command = np.array([self.controller.update(values["position"],
                                                       float(self._reference.position[0]), dt)])
            if self.kind == "pendulum_swing_up":
                self.status.counters["catches"] = self.controller.catches
            return command
        if self.kind == "actuator_pid":
            positions = values["position"]
            if not self._feedforward:
                return self.controller.update(positions, self._reference, dt)
            return self.controller.update(positions[1:], self._reference, dt,
                                          element_static_torques(*positions, self._params))
        target = float(self._reference.static_torque[0])
        if self.kind == "friction_compensation":
            return np.array([self.controller.update(values["effort"][1], target, dt)])
        measured = np.r_[values["position"], values["effort"]]        # x1, x2, T_in, T_out
        return np.array([self.controller.update(measured, target, self.config["period"])])

    def _on_hand_measurement(self, msg: JointState) -> None:
        state, reason = read_partial_joint_state(msg, self.actuators, ("position", "effort"))
        if state is not None and not state.present.any():
            reason = f"names {list(msg.name)} include none of the motors"
        self.status.counters["cycles"] += 1
        if reason:
            self.status.counters["rejected_measurements"] += 1
            self.status.message = f"refused a measurement: {reason}"
            self.controller.reset()
            self._fresh_times[:] = np.nan
        elif self._reference is not None:
            now = stamp_seconds(msg.header.stamp)
            fresh = state.present
            dt = now - self._fresh_times
            restart = fresh & ~((dt > 0.0) & (dt <= self.config["max_sample_gap"]))
            for i in np.flatnonzero(restart):
                self.controller.controllers[i].reset()
            self.status.counters["restarts"] += int(restart.sum())
            dt[restart] = self.config["refresh_period"]
            self._fresh_times[fresh] = now
            self.controller.update(fresh, state.values["position"], state.values["effort"],
                                   self._tendon_references, dt)
        self._pub.publish(joint_state(self, self.actuators, effort=self.controller.torques,
                                      stamp=msg.header.stamp))

    def _on_measurement(self, msg: JointState) -> None:
        taken = time.monotonic()
        self._answer(msg)
        self.timing.cycle(time.monotonic(), taken)

    def _answer(self, msg: JointState) -> None:
        if self.kind == "hand":
            self._on_hand_measurement(msg)
            return
        values, reason = read_joint_state(msg, self._measured_names, self._measured_fields)
        command = np.zeros(len(self.actuators))
        if values is None:
            self.status.counters["rejected_measurements"] += 1
            self.status.message = f"refused a measurement: {reason}"
            self._last_time = None
        elif self._reference is not None:
            now = stamp_seconds(msg.header.stamp)
            dt = None if self._last_time is None else now - self._last_time
            if dt is None or not 0.0 < dt <= self.config["max_sample_gap"]:
                self.controller.reset()
                if self.kind == "dlr_linearization":
                    for shaper in self._shapers:
                        shaper.reset()
                self.status.counters["restarts"] += 1
                dt = self.config["period"]
            command = self._command(values, dt)
            self._last_time = now
        self.status.counters["cycles"] += 1
        self._pub.publish(joint_state(self, self.actuators, effort=command, stamp=msg.header.stamp))


def main(args=None):
    run_node(JointControlNode, args)
