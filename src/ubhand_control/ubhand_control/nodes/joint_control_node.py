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
* ``hand`` (UB Hand 3): one controller per tendon motor, ``actuator_controllers`` naming
  ``pid`` (default) or ``friction_compensation`` for each (:mod:`..core.hand_control`);
  measures each motor's angle (position) and actuator tension (effort); the set-point's
  effort is the tendon tension [N]. ``actuators`` defaults to the description's tendons.
"""
from __future__ import annotations

import numpy as np
from rclpy.node import Node
from sensor_msgs.msg import JointState

from supervisor.node_support import (ConfigError, Field, StatusReporter, declare_validated,
                                     is_lockstep, joint_state, node_options, read_joint_state,
                                     run_node, setpoint_qos, stamp_seconds, stream_qos)
from tendon_sim.core import three_mass
from tendon_sim.core.dlr_joint import element_static_torques
from ubhand_description.core.dlr_joint import load_dlr_joint
from ubhand_description.core.ub_hand import load_hand

from ..core.actuator_pid import COMPENSATIONS, ActuatorPid, ActuatorReference, PidGains
from ..core.hand_control import KINDS as HAND_KINDS
from ..core.hand_control import TendonActuatorControl
from ..core.tension_control import FrictionCompensator, OptimalTensionController


CONTROLLERS = ("actuator_pid", "friction_compensation", "optimal_tension", "hand")
SCHEMA = {
    "controller": Field("str", default="actuator_pid", choices=CONTROLLERS),
    "actuators": Field("str_list", default=[""],
                       doc="actuator names; [''] = the device's (alpha, beta; the hand's tendons)"),
    "actuator_controllers": Field("str_list", default=[""], choices=HAND_KINDS + ("",),
                                  doc="hand: one kind per actuator; [''] = all pid"),
    "velocity_band": Field("float", default=0.002, positive=True,
                           doc="hand friction_compensation: v_th [m/s]"),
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
        elif limit <= 0:
            limit = load_dlr_joint(c["description_file"] or None).limits.motor_torque_max
        self.actuators = self.actuators or ["alpha", "beta"]
        try:
            self.controller = self._build(c, limit)
        except ValueError as error:
            raise ConfigError(f"node '{self.get_name()}' parameters: {error}") from None
        self._feedforward = self.kind == "actuator_pid" and c["compensation"] == "feedforward"
        if self.kind == "actuator_pid":
            self._measured_names = ([c["joint"]] if self._feedforward else []) + self.actuators
            self._measured_fields = ("position",)
            self._params = load_dlr_joint(c["description_file"] or None).params
        elif self.kind == "hand":
            self._measured_names = self.actuators
            self._measured_fields = ("position", "effort")
        else:
            self._measured_names = [self.actuators[0], c["load_joint"]]
            self._measured_fields = ("position", "effort")
        lockstep = is_lockstep(self)
        self._pub = self.create_publisher(JointState, "motor_command", stream_qos(lockstep))
        self.create_subscription(JointState, "joint_states", self._on_measurement,
                                 stream_qos(lockstep))
        self.create_subscription(JointState, "actuator_setpoint", self._on_setpoint,
                                 setpoint_qos(lockstep))
        self.status = StatusReporter(self, "joint control", {
            "cycles": 0, "rejected_measurements": 0, "rejected_setpoints": 0, "restarts": 0})
        self._reference: ActuatorReference | None = None
        self._last_time: float | None = None

    def _build(self, c: dict, limit: float):
        if c["controller"] == "hand":
            kinds = [k for k in c["actuator_controllers"] if k] or ["pid"] * len(self.actuators)
            if len(kinds) != len(self.actuators):
                raise ValueError(f"'actuator_controllers' has {len(kinds)} entries for "
                                 f"{len(self.actuators)} actuators; give one per actuator")
            tendons = {t.name: t for t in self.hand.tendons}
            unknown = [a for a in self.actuators if a not in tendons]
            if unknown:
                raise ValueError(f"actuators {unknown} are no tendons of {self.hand.source}")
            nu = [self.hand.tendon["friction"] * tendons[a].sheath_angle for a in self.actuators]
            gains = PidGains(c["kp"], c["ki"], c["kd"], c["derivative_time"], limit,
                             c["compensation"])
            return TendonActuatorControl(kinds, gains, self.hand.actuation["pulley_radius"],
                                         nu, c["velocity_band"])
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

    def _command(self, values: dict, dt: float) -> np.ndarray:
        if self.kind == "hand":
            return self.controller.update(values["position"], values["effort"],
                                          self._reference, dt)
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

    def _on_measurement(self, msg: JointState) -> None:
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
                self.status.counters["restarts"] += 1
                dt = self.config["period"]
            command = self._command(values, dt)
            self._last_time = now
        self.status.counters["cycles"] += 1
        self._pub.publish(joint_state(self, self.actuators, effort=command, stamp=msg.header.stamp))


def main(args=None):
    run_node(JointControlNode, args)
