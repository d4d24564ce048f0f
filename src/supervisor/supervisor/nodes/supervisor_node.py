"""Supervisor node: watches every task and signal, gates the outputs through ``enable``.

Streams (default: ``joint_states``, ``motor_command`` at 1 ms, ``actuator_setpoint``,
``setpoint`` at 4 ms) each have a timeout (in lockstep judged against the newest stamp
heard on any stream less ``reorder_tolerance``, with /clock as a backstop
``clock_allowance`` later); their contents are checked by the ``device``'s limits
(:mod:`..core.limits`: lengths, finite values, joint range, motor torque, stiffness,
tension, slack elements and tendons, stuck encoders). In realtime a stream whose
messages come ``late_count`` times in a row more than ``late_tolerance`` after their
sample (arrival minus stamp) or after their period (stamp minus the previous stamp
minus ``periods``) is late: a task that runs late. In lockstep, simulated time that
jumps back, or forward by more than ``clock_jump_limit``, is a fault too. A fault
publishes ``enable = false`` at once (the bridge then writes zero torque on the next sample), is latched, and is
reported on ``diagnostics``; ``supervisor/reset`` (std_msgs/Empty) clears it unless the
condition persists. An ERROR on ``diagnostics`` from a node in ``fault_reporters`` (the
DAQ bridge's board errors) is a fault too, and in realtime so is a report from a node in
``timing_reporters`` (the DAQ bridge: a sample's reading to its command's DAC write)
whose ``late_share`` exceeds ``late_share_limit``.

Every ``heartbeat_period`` the supervisor publishes ``supervisor/heartbeat``
(std_msgs/Header, stamped with its clock): the bridge writes the safe state when it stops
while the outputs are enabled (a supervisor that dies leaves ``enable = true`` latched).
"""
from __future__ import annotations

import math

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.exceptions import InvalidTopicNameException
from rclpy.node import Node
from rclpy.validate_topic_name import validate_topic_name
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, Empty, Header

from rclpy.clock import JumpThreshold
from rclpy.duration import Duration

from ubhand_description.core.dlr_joint import load_dlr_joint
from ubhand_description.core.ub_hand import load_hand

from ..core.limits import DlrLimits, HandLimits, Message, PendulumLimits, StuckReadings
from ..core.watchdog import Lateness, LockstepTolerance, Watchdog
from node_support import (ConfigError, Field, declare_validated, is_lockstep, latched_qos,
                            node_options, run_node, setpoint_qos, stamp_seconds,
                            stream_qos)

SETPOINT_STREAMS = ("setpoint", "actuator_setpoint")
SCHEMA = {
    "device": Field("str", default="dlr_joint", choices=("dlr_joint", "ub_hand", "pendulum"),
                    doc="whose limits the streams are checked against"),
    "description_file": Field("str", default="", doc="device data YAML; '' = packaged"),
    "slack_tension": Field("float", default=0.1, positive=True,
                           doc="ub_hand: a taut tendon below this is slack [N]"),
    "slack_time": Field("float", default=0.1, positive=True,
                        doc="how long a tendon or element must stay slack to be a fault [s]"),
    "arm_range": Field("float", default=5.0, positive=True,
                       doc="pendulum: |alpha| limit [rad] (the swing-up takes the arm "
                           "3.9 rad out)"),
    "pendulum_range": Field("float", default=0.0, low=0.0,
                            doc="pendulum: |theta| limit [rad]; 0 = any angle"),
    "angle_margin": Field("float", default=0.3, positive=True,
                          doc="ub_hand: motor angle beyond the joints' range [rad]"),
    "clock_jump_limit": Field("float", default=0.005, positive=True,
                              doc="lockstep: largest forward step of simulated time [s]"),
    "streams": Field("str_list", default=["joint_states", "motor_command", "actuator_setpoint",
                                          "setpoint"], doc="JointState topics to watch"),
    "timeouts": Field("float_list", default=[0.0015, 0.0015, 0.0105, 0.0105], positive=True,
                      doc="longest silence per stream [s]"),
    "periods": Field("float_list", default=[0.001, 0.001, 0.004, 0.004], positive=True,
                     doc="nominal period per stream [s]"),
    "late_tolerance": Field("float", default=0.001, positive=True,
                            doc="realtime: how far behind its sample or its period a "
                                "message may arrive [s]"),
    "late_count": Field("int", default=10, positive=True,
                        doc="realtime: late messages in a row that make a stream late"),
    "stuck_time": Field("float", default=0.1, positive=True,
                        doc="how long a motor encoder may keep one value while its "
                            "command swings [s]"),
    "stuck_effort": Field("float", default=-1.0,
                          doc="command swing that must move a motor [N m]; negative = "
                              "10 % of effort_limit"),
    "check_period": Field("float", default=0.001, positive=True, doc="[s]"),
    "heartbeat_period": Field("float", default=0.01, positive=True,
                              doc="interval of supervisor/heartbeat, which the bridge watches "
                                  "[s]"),
    "fault_reporters": Field("str_list", default=["daq_bridge"],
                             doc="nodes whose ERROR on diagnostics disables the outputs"),
    "timing_reporters": Field("str_list", default=["daq_bridge"],
                              doc="realtime: nodes whose reported late_share (cycles past "
                                  "their deadline, of the last 1000) is checked"),
    "late_share_limit": Field("float", default=0.05, low=0.0, high=1.0,
                              doc="realtime: the largest late_share a timing reporter may "
                                  "report"),
    "reorder_tolerance": Field("float", default=0.001, low=0.0,
                               doc="lockstep: how far one stream's newest message may trail "
                                   "another's in this process [s]"),
    "clock_allowance": Field("float", default=0.005, low=0.0,
                             doc="lockstep: how far /clock may run ahead of every stream's "
                                 "newest stamp before silence is judged at /clock [s]"),
    "effort_limit": Field("float", default=-1.0,
                          doc="largest motor_command effort [N m or N]; negative = the "
                              "device's (DLR: its motor torque limit; hand: 70 N times R; "
                              "pendulum: 10 V)"),
}


class SupervisorNode(Node):
    def __init__(self, **kwargs):
        super().__init__("supervisor", **node_options(), **kwargs)
        self.config = c = declare_validated(self, SCHEMA)
        for name in c["streams"]:
            try:
                validate_topic_name(name)
            except InvalidTopicNameException as error:
                why = str(error).splitlines()[0].rstrip(":")
                raise ConfigError(f"node '{self.get_name()}' parameters: 'streams' entry "
                                  f"{name!r} is not a topic name ({why}). Fix: give relative "
                                  f"topic names such as joint_states.") from None
        for key in ("timeouts", "periods"):
            if len(c[key]) != len(c["streams"]):
                raise ConfigError(f"node '{self.get_name()}' parameters: '{key}' has "
                                  f"{len(c[key])} values for {len(c['streams'])} streams. "
                                  f"Fix: give one value per stream.")
        if c["device"] == "ub_hand":
            hand = load_hand(c["description_file"] or None)
            limit = c["effort_limit"] if c["effort_limit"] > 0 else (
                hand.actuation["tendon_force_max"] * hand.actuation["pulley_radius"])
        elif c["device"] == "pendulum":
            limit = c["effort_limit"] if c["effort_limit"] > 0 else 10.0    # the amplifier's
        else:
            description = load_dlr_joint(c["description_file"] or None)
            limit = (c["effort_limit"] if c["effort_limit"] > 0
                     else description.limits.motor_torque_max)
        stuck = StuckReadings(c["stuck_time"], c["stuck_effort"] if c["stuck_effort"] > 0
                              else 0.1 * limit)
        if c["device"] == "pendulum":
            self.limits = PendulumLimits(limit, c["arm_range"], c["pendulum_range"])
        elif c["device"] == "ub_hand":
            self.limits = HandLimits(hand, limit, c["slack_tension"], c["slack_time"],
                                     c["angle_margin"], stuck)
        else:
            self.limits = DlrLimits(description, limit, c["slack_time"], stuck)
        lockstep = is_lockstep(self)
        self.watchdog = Watchdog(dict(zip(c["streams"], c["timeouts"])),
                                 dict(zip(c["streams"], c["periods"])),
                                 None if lockstep else Lateness(c["late_tolerance"],
                                                                c["late_count"]))
        self._lockstep = lockstep
        self._allowance = (LockstepTolerance(c["reorder_tolerance"], c["clock_allowance"])
                           if lockstep else None)
        for name in c["streams"]:
            qos = setpoint_qos(lockstep) if name in SETPOINT_STREAMS else stream_qos(lockstep)
            self.create_subscription(JointState, name,
                                     lambda msg, name=name: self._on_stream(name, msg), qos)
        self.create_subscription(Empty, "supervisor/reset", self._on_reset, 10)
        self.create_subscription(DiagnosticArray, "diagnostics", self._on_diagnostics, 100)
        self._enable_pub = self.create_publisher(Bool, "enable", latched_qos())
        self._diag_pub = self.create_publisher(DiagnosticArray, "diagnostics", 10)
        self._published_enable: bool | None = None
        self.last_reset_answer = ""
        if lockstep:
            # Kept: the clock calls back only while the handle lives.
            self._jump_handle = self.get_clock().create_jump_callback(
                JumpThreshold(min_forward=Duration(seconds=c["clock_jump_limit"]),
                              min_backward=Duration(nanoseconds=-1), on_clock_change=False),
                post_callback=self._on_clock_jump)
        self.create_timer(c["check_period"], self._check)
        self._heartbeat_pub = self.create_publisher(Header, "supervisor/heartbeat", 10)
        self.create_timer(c["heartbeat_period"], self._beat)
        self.create_timer(1.0, self._publish_diagnostics)
        self._publish_enable()

    def _beat(self) -> None:
        self._heartbeat_pub.publish(Header(stamp=self.get_clock().now().to_msg()))

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _limit_violation(self, name: str, msg: JointState) -> str:
        """Why ``msg`` on stream ``name`` is unacceptable ('' when it is fine)."""
        return self.limits.violation(name, Message(tuple(msg.name), tuple(msg.position),
                                                   tuple(msg.velocity), tuple(msg.effort)),
                                     stamp_seconds(msg.header.stamp),
                                     driving=self.watchdog.enabled)

    def _on_clock_jump(self, jump) -> None:
        if not self.watchdog.armed:
            # Before arming the clock is still catching up with a graph that started
            # first (a supervisor that joins late sees time leap to the present).
            return
        delta = jump.delta.nanoseconds * 1e-9
        direction = "back" if delta < 0 else "forward"
        # The jump is a condition of an instant: latch it, nothing persists to clear.
        self.watchdog.signal("clock", False, f"simulated time jumped {direction} by "
                                             f"{1e3 * abs(delta):.1f} ms", self._now())
        self.watchdog.signal("clock", True, "", self._now())
        self._publish_enable()

    def _on_stream(self, name: str, msg: JointState) -> None:
        # A stream is heard at its own stamp (the sample time it carries), not at the
        # moment this process got to it: a supervisor that starts late, or lags behind
        # /clock for a while, must not mistake its own delay for a silent task.
        self.watchdog.heard(name, stamp_seconds(msg.header.stamp),
                            None if self._lockstep else self._now())
        reason = self._limit_violation(name, msg)
        self.watchdog.signal(name, not reason, reason, self._now())
        # At once, not at the next check: in lockstep a new stamp moves the frontier,
        # in realtime this message may be the one that makes its stream late.
        self.watchdog.check(self._now(), self._allowance)
        self._publish_enable()

    def _on_diagnostics(self, msg: DiagnosticArray) -> None:
        """An ERROR from a fault reporter (a board read/write error) is a fault; its next
        OK or WARN clears the condition (the latch still waits for a reset)."""
        for status in msg.status:
            reporter = status.name.split(":", 1)[0]
            if reporter in self.config["fault_reporters"]:
                failed = status.level == DiagnosticStatus.ERROR
                self.watchdog.signal(reporter, not failed, status.message, self._now())
            if not self._lockstep and reporter in self.config["timing_reporters"]:
                self._check_timing(reporter, status)
        self._publish_enable()

    def _check_timing(self, reporter: str, status: DiagnosticStatus) -> None:
        values = {kv.key: kv.value for kv in status.values}
        try:
            share = float(values["late_share"])
        except (KeyError, ValueError):
            return              # a report without timing (or not a number): nothing to judge
        limit = self.config["late_share_limit"]
        self.watchdog.signal(f"{reporter} timing", share <= limit,
                             f"{100 * share:.1f} % of its last cycles past their deadline "
                             f"(limit {100 * limit:.1f} %)", self._now())

    def _check(self) -> None:
        self.watchdog.check(self._now(), self._allowance)
        self._publish_enable()

    def _on_reset(self, _msg: Empty) -> None:
        _, self.last_reset_answer = self.watchdog.reset(self._now(), self._allowance)
        self.get_logger().info(self.last_reset_answer)
        self._publish_enable()
        self._publish_diagnostics()

    def _publish_enable(self) -> None:
        enabled = self.watchdog.enabled
        if enabled == self._published_enable:
            return
        self._published_enable = enabled
        self._enable_pub.publish(Bool(data=enabled))
        fault = self.watchdog.fault
        if fault is not None:
            self.get_logger().error(f"outputs disabled at t = {fault.time:.3f} s: "
                                    f"{fault.source}: {fault.reason}")
        self._publish_diagnostics()

    def _publish_diagnostics(self) -> None:
        fault = self.watchdog.fault
        if fault is not None:
            level, message = DiagnosticStatus.ERROR, f"{fault.source}: {fault.reason}"
        elif not self.watchdog.armed:
            level, message = DiagnosticStatus.WARN, "waiting for every stream"
        else:
            level, message = DiagnosticStatus.OK, "outputs enabled"
        status = DiagnosticStatus(level=level, name=f"{self.get_name()}: watchdog",
                                  message=message)
        values = [("enabled", self.watchdog.enabled)]
        if fault is not None:
            values += [("fault_time", f"{fault.time:.6f}"), ("fault_source", fault.source)]
        values += [(f"{s.name}.count", s.count) for s in self.watchdog.streams.values()]
        if self.last_reset_answer:
            values.append(("last_reset", self.last_reset_answer))
        status.values = [KeyValue(key=k, value=str(v)) for k, v in values]
        array = DiagnosticArray(status=[status])
        array.header.stamp = self.get_clock().now().to_msg()
        self._diag_pub.publish(array)


def main(args=None):
    run_node(SupervisorNode, args)
