"""Online identification of a DLR joint element while the graph runs (thesis 5.6.2).

Reads the board's ``motor_states`` (``theta`` and the element's motor angle [rad]), the
torques the joint control task commanded (``motor_command`` effort of that motor [N m],
stamped with the sample each answers and applied until the next) and the supervisor's
``enable``; publishes ``element_estimate`` (sensor_msgs/JointState, names ``k``,
``b``, ``gamma``, ``eps_0``, position = the estimates [N, N s/m, 1/m, -], stamped with
the newest sample they include, ``window`` samples behind the readings) every ``publish_period`` of the readings' stamps once the
estimation has started.

The element's force is read at its motor and smoothed, the estimator (``method``:
``two_stage``, the thesis's pair of recursive least squares, eq. (5.118)-(5.130);
``gauss_newton``, all four parameters at once) fits it through the same filter:
:class:`..core.identification.StreamingIdentification`. It learns only while the
outputs are enabled (the safe state's torques are not the commands), from ``start``
seconds after each enable, as the thesis does after the pretension is set up. A
reading or command that cannot be used (missing name, non-finite value) is refused and
counted, and the samples in flight are dropped; so is a reading whose command has not
come within ``command_wait`` samples.
"""
from __future__ import annotations

from collections import deque

from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool

from node_support import (ConfigError, Field, StatusReporter, declare_validated,
                          is_lockstep, joint_state, latched_qos, node_options,
                          read_partial_joint_state, run_node, stamp_from_nanoseconds,
                          stamp_nanoseconds, stream_qos)
from ubhand_description.core.dlr_joint import load_dlr_joint

from ..core.identification import ESTIMATORS, ElementEstimate, StreamingIdentification

ESTIMATE_NAMES = ("k", "b", "gamma", "eps_0")

SCHEMA = {
    "description_file": Field("str", default="",
                              doc="DLR joint description YAML; '' = the packaged one"),
    "element": Field("str", default="alpha", choices=("alpha", "beta"),
                     doc="the element (and its motor) identified"),
    "method": Field("str", default="two_stage", choices=tuple(ESTIMATORS),
                    doc="two_stage: eq. (5.118)-(5.130); gauss_newton: the four at once"),
    "initial": Field("float_list", default=[], doc="k [N], b [N s/m], gamma [1/m] to start "
                                                  "from; [] = the description's offline "
                                                  "values (Table 5.2)"),
    "window": Field("int", default=41, low=3, high=1001,
                    doc="samples of the force's smoothing filter (odd)"),
    "start": Field("float", default=1.0, low=0.0,
                   doc="seconds after each enable before the estimator learns [s]"),
    "forgetting_factor": Field("float", default=0.9999, positive=True, high=1.0,
                               doc="rho of eq. (5.129)-(5.130); 0.9999 remembers some 10 s"),
    "loaded": Field("float", default=0.5, low=0.0,
                    doc="least element force for a sample to be used [N]"),
    "sample_period": Field("float", default=0.001, positive=True,
                           doc="the board's sample period [s]"),
    "publish_period": Field("float", default=0.01, positive=True,
                            doc="least time between two estimates, in the readings' stamps [s]"),
    "command_wait": Field("int", default=20, positive=True,
                          doc="samples a reading waits for its period's command"),
}


class ElementIdentificationNode(Node):
    def __init__(self, **kwargs):
        super().__init__("element_identification", **node_options(), **kwargs)
        c = self.config = declare_validated(self, SCHEMA)
        description = load_dlr_joint(c["description_file"] or None)
        if c["window"] % 2 == 0:
            raise ConfigError(f"node '{self.get_name()}' parameter 'window': {c['window']} is "
                              f"even; expected an odd number of samples. Fix: e.g. 41.")
        if c["initial"] and len(c["initial"]) != 3:
            raise ConfigError(f"node '{self.get_name()}' parameter 'initial': "
                              f"{len(c['initial'])} values; expected [] or [k, b, gamma]. "
                              f"Fix: give three values or none.")
        offline = description.params_offline
        k, b, gamma = c["initial"] or (offline.k, offline.b, offline.gamma)
        if min(k, b, gamma) <= 0.0:
            raise ConfigError(f"node '{self.get_name()}' parameter 'initial': {c['initial']}; "
                              f"expected positive k, b, gamma. Fix: give positive values.")
        self.identification = StreamingIdentification(
            description.params, c["element"], c["method"],
            ElementEstimate(k, b, gamma, 0.0, float("nan")), window=c["window"],
            dt=c["sample_period"], start=c["start"], rho=c["forgetting_factor"],
            loaded=c["loaded"])
        self._motor = c["element"]
        self._period_ns = round(c["sample_period"] * 1e9)
        self._publish_ns = round(c["publish_period"] * 1e9)
        self._next_publish_ns = None
        self._enabled_ns = None          # stamp of the first reading since the last enable
        self._enabled = False
        self._readings: deque = deque()  # (stamp ns, theta, motor angle) awaiting a command
        self._commands: dict[int, float] = {}
        lockstep = is_lockstep(self)
        self._pub = self.create_publisher(JointState, "element_estimate",
                                          stream_qos(lockstep, True))
        self.create_subscription(JointState, "motor_states", self._on_reading,
                                 stream_qos(lockstep))
        self.create_subscription(JointState, "motor_command", self._on_command,
                                 stream_qos(lockstep))
        self.create_subscription(Bool, "enable", self._on_enable, latched_qos())
        self.status = StatusReporter(self, "element_identification", {
            "readings": 0, "samples_used": 0, "estimates": 0, "rejected_readings": 0,
            "rejected_commands": 0, "dropped": 0})

    def _refuse(self, counter: str, topic: str, reason: str) -> None:
        self.status.counters[counter] += 1
        self.status.message = f"refused a message on {topic}: {reason}"
        self._drop_in_flight()

    def _drop_in_flight(self) -> None:
        self._readings.clear()
        self.identification.reset()

    def _on_enable(self, msg: Bool) -> None:
        if msg.data and not self._enabled:
            self._enabled_ns = None
        if not msg.data:
            self._drop_in_flight()
        self._enabled = msg.data

    def _on_command(self, msg: JointState) -> None:
        command, reason = read_partial_joint_state(msg, (self._motor,), ("effort",))
        if command is None or not command.present[0]:
            self._refuse("rejected_commands", "motor_command",
                         reason or f"names {list(msg.name)} lack '{self._motor}'")
            return
        self._commands[stamp_nanoseconds(msg.header.stamp)] = float(command.values["effort"][0])
        self._take_ready()

    def _on_reading(self, msg: JointState) -> None:
        self.status.counters["readings"] += 1
        if not self._enabled:
            return
        reading, reason = read_partial_joint_state(msg, ("theta", self._motor), ("position",))
        if reading is None or not reading.present.all():
            self._refuse("rejected_readings", "motor_states",
                         reason or f"names {list(msg.name)}; expected theta and "
                                   f"{self._motor}")
            return
        stamp = stamp_nanoseconds(msg.header.stamp)
        if self._enabled_ns is None:
            self._enabled_ns = stamp
        theta, angle = reading.values["position"]
        self._readings.append((stamp, float(theta), float(angle)))
        self._take_ready()

    def _take_ready(self) -> None:
        """Feed every reading whose period's torque is known, oldest first: the command
        answering the previous sample (half a period of slack on the stamps)."""
        while self._readings:
            stamp, theta, angle = self._readings[0]
            torque = self._command_before(stamp)
            if torque is None:
                newest = self._readings[-1][0]
                if newest - stamp <= self.config["command_wait"] * self._period_ns:
                    return
                self.status.counters["dropped"] += 1
                self._drop_in_flight()
                return
            self._readings.popleft()
            t = (stamp - self._enabled_ns) * 1e-9
            if self.identification.update(t, theta, angle, torque):
                self.status.counters["samples_used"] += 1
                self._publish_if_due(stamp)

    def _command_before(self, stamp: int) -> float | None:
        previous = stamp - self._period_ns
        for key in [k for k in self._commands if k < previous - self._period_ns // 2]:
            del self._commands[key]      # answered samples before the previous one
        for key, torque in self._commands.items():
            if abs(key - previous) <= self._period_ns // 2:
                return torque
        return None

    def _publish_if_due(self, stamp: int) -> None:
        if self._next_publish_ns is not None and stamp < self._next_publish_ns:
            return
        estimate = self.identification.estimate
        self._pub.publish(joint_state(
            self, ESTIMATE_NAMES, position=(estimate.k, estimate.b, estimate.gamma,
                                            estimate.eps_0),
            stamp=stamp_from_nanoseconds(stamp - self.identification.lag * self._period_ns)))
        self._next_publish_ns = stamp + self._publish_ns - self._period_ns // 2
        self.status.counters["estimates"] += 1


def main(args=None):
    run_node(ElementIdentificationNode, args)
