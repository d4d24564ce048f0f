"""Kinematics task (4 ms): task set-points -> actuator set-points.

``dlr_joint``: the static inverse model of eq. (5.9)/(5.29)-(5.31). Input ``setpoint``
(names ``theta``, ``stiffness``; position = value, velocity = rate); output
``actuator_setpoint`` (names ``alpha``, ``beta``; position [rad], velocity [rad/s], effort
= static element torque on the motor [N m]). A set-point below the slack-free minimum
of eq. (5.11) is raised and counted.

``tendon_rig``: one tendon whose output tension is the task: ``setpoint`` name
``tension`` (position = T_s [N]) becomes ``actuator_setpoint`` name ``x_act`` with
effort = T_s (the tension the tension controller must produce at the load).

A malformed set-point is refused and counted, and the last good one is kept.
"""
from __future__ import annotations

from rclpy.node import Node
from sensor_msgs.msg import JointState

from supervisor.node_support import (Field, StatusReporter, declare_validated, is_lockstep,
                                     joint_state, node_options, read_joint_state, run_node,
                                     setpoint_qos)
from ubhand_description.core.dlr_joint import load_dlr_joint

from ..core.dlr_inverse import inverse_model


SETPOINT_NAMES = {"dlr_joint": ("theta", "stiffness"), "tendon_rig": ("tension",)}
ACTUATOR_NAMES = {"dlr_joint": ("alpha", "beta"), "tendon_rig": ("x_act",)}

SCHEMA = {
    "device": Field("str", default="dlr_joint", choices=tuple(SETPOINT_NAMES)),
    "description_file": Field("str", default="", doc="device data YAML; '' = packaged"),
    "period": Field("float", default=0.004, positive=True, doc="task period [s]"),
    "load_torque": Field("float", default=0.0, doc="known load torque T_l [N m]"),
    "stiffness_threshold": Field("float", default=-1.0,
                                 doc="S_T [N m/rad]; negative = the description's"),
}


class KinematicsNode(Node):
    def __init__(self, **kwargs):
        super().__init__("kinematics", **node_options(), **kwargs)
        self.config = declare_validated(self, SCHEMA)
        description = load_dlr_joint(self.config["description_file"] or None)
        self.params = description.params
        self.threshold = (self.config["stiffness_threshold"]
                          if self.config["stiffness_threshold"] >= 0
                          else description.limits.stiffness_threshold)
        qos = setpoint_qos(is_lockstep(self))
        self._pub = self.create_publisher(JointState, "actuator_setpoint", qos)
        self.create_subscription(JointState, "setpoint", self._on_setpoint, qos)
        self.status = StatusReporter(self, "kinematics", {"cycles": 0, "setpoints": 0,
                                                         "rejected_setpoints": 0, "raised": 0})
        self._setpoint = None
        self.create_timer(self.config["period"], self._cycle)

    def _on_setpoint(self, msg: JointState) -> None:
        values, reason = read_joint_state(msg, SETPOINT_NAMES[self.config["device"]],
                                          ("position", "velocity"))
        if values is None:
            self.status.counters["rejected_setpoints"] += 1
            self.status.message = f"refused a set-point: {reason}"
            return
        self.status.counters["setpoints"] += 1
        self._setpoint = values

    def _cycle(self) -> None:
        if self._setpoint is None:
            return
        self.status.counters["cycles"] += 1
        if self.config["device"] == "tendon_rig":
            self._pub.publish(joint_state(self, ACTUATOR_NAMES["tendon_rig"], position=[0.0],
                                          velocity=[0.0], effort=self._setpoint["position"]))
            return
        (theta, stiffness), (theta_dot, stiffness_dot) = (self._setpoint["position"],
                                                          self._setpoint["velocity"])
        result = inverse_model(theta, stiffness, self.params, self.threshold,
                               self.config["load_torque"], theta_dot, stiffness_dot)
        self.status.counters["raised"] += int(result.raised)
        self._pub.publish(joint_state(
            self, ACTUATOR_NAMES["dlr_joint"], position=(result.alpha, result.beta),
            velocity=(result.alpha_dot, result.beta_dot),
            effort=(result.static_torque_alpha, result.static_torque_beta)))


def main(args=None):
    run_node(KinematicsNode, args)
