"""Joint control task (1 ms): one actuator PID per motor, eq. (5.26) + (5.39).

Runs once per measurement: each ``joint_states`` sample from the DAQ bridge is answered
with a ``motor_command`` (names = actuators, effort = torque [N m]) carrying the sample's
stamp. Until the first actuator set-point arrives, and after a malformed measurement,
the command is zero torque; malformed messages are counted, never used.
"""
from __future__ import annotations

import numpy as np
from rclpy.node import Node
from sensor_msgs.msg import JointState

from supervisor.node_support import (ConfigError, Field, declare_validated, is_lockstep, joint_state,
                                     node_options, read_joint_state, run_node, setpoint_qos,
                                     stamp_seconds, stream_qos)
from ubhand_description.core.dlr_joint import load_dlr_joint

from ..core.actuator_pid import COMPENSATIONS, ActuatorPid, ActuatorReference, PidGains
from .common import StatusReporter

SCHEMA = {
    "actuators": Field("str_list", default=["alpha", "beta"], doc="joint_states names"),
    "description_file": Field("str", default="", doc="device data YAML; '' = packaged"),
    "kp": Field("float", default=20.0, positive=True, doc="K_p [N m/rad]"),
    "ki": Field("float", default=0.0, low=0.0, doc="K_i [N m/(rad s)]"),
    "kd": Field("float", default=0.05, low=0.0, doc="K_d [N m s/rad]"),
    "derivative_time": Field("float", default=0.002, positive=True, doc="N of (5.26) [s]"),
    "torque_limit": Field("float", default=-1.0, doc="[N m]; negative = the description's"),
    "compensation": Field("str", default="setpoint", choices=COMPENSATIONS),
    "max_sample_gap": Field("float", default=0.01, positive=True,
                            doc="restart the filters after a longer gap [s]"),
}


class JointControlNode(Node):
    def __init__(self, **kwargs):
        super().__init__("joint_control", **node_options(), **kwargs)
        self.config = c = declare_validated(self, SCHEMA)
        limits = load_dlr_joint(c["description_file"] or None).limits
        limit = c["torque_limit"] if c["torque_limit"] > 0 else limits.motor_torque_max
        try:
            gains = PidGains(c["kp"], c["ki"], c["kd"], c["derivative_time"], limit,
                             c["compensation"])
        except ValueError as error:
            raise ConfigError(f"node '{self.get_name()}' parameters: {error}") from None
        self.actuators = c["actuators"]
        self.controller = ActuatorPid(gains, len(self.actuators))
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

    def _on_setpoint(self, msg: JointState) -> None:
        values, reason = read_joint_state(msg, self.actuators, ("position", "velocity", "effort"))
        if values is None:
            self.status.counters["rejected_setpoints"] += 1
            self.status.message = f"refused an actuator set-point: {reason}"
            return
        self._reference = ActuatorReference(values["position"], values["velocity"],
                                            values["effort"])

    def _on_measurement(self, msg: JointState) -> None:
        values, reason = read_joint_state(msg, self.actuators, ("position",))
        torque = np.zeros(len(self.actuators))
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
                dt = 0.0
            torque = self.controller.update(values["position"], self._reference, dt)
            self._last_time = now
        self.status.counters["cycles"] += 1
        self._pub.publish(joint_state(self, self.actuators, effort=torque, stamp=msg.header.stamp))


def main(args=None):
    run_node(JointControlNode, args)
