"""Joint control task (1 ms): the controller ``controller`` names, from the registry of
:mod:`..core.controllers` (each kind's parameters under its own group, ``<kind>.<name>``).

Runs once per measurement: each ``motor_states`` sample from the DAQ bridge is answered
with a ``motor_command`` (names = actuators, effort = torque [N m], force [N] or voltage
[V]) carrying the sample's stamp. The set-point is ``actuator_setpoint`` (position,
velocity, effort per actuator) or, for ``dlr_linearization``, the joint set-point
``setpoint`` (theta, stiffness). Until the first set-point arrives a realtime task sends
no command (counted as ``without_setpoint``): the bridge writes its safe state, and the
supervisor, which enables the outputs only once every stream it watches has kept time,
cannot enable a loop that has nothing to follow (in the realtime graph the set-point
crosses processes, and its first delivery may come seconds after the samples'). After a
malformed measurement the command is the controller's held one (zero; the hand holds
its torques); malformed messages are counted, never used. A gap between samples longer than
``max_sample_gap`` restarts the controller. With the multiplexed hand a measurement may
name only some motors: those controllers run, with the interval since their own last
reading, and every command names all motors.

Lockstep: a sample at t is answered once the set-point of t's grid point (``setpoint_period``)
has come, with it: the set-point sources publish on that grid, and so the command for a
sample does not depend on when the set-point reached this process.

Live tuning, as the thesis's xrtailab: the running controller's own parameters (its group,
``<controller>.<name>``: gains, limits, filters) may be set at runtime through the
standard parameter services, checked by the same schema as at start-up; an accepted set
builds the controller anew, which takes over at the next sample. Each controller built
is first rehearsed on a copy (:func:`rehearsed`), so its compiled code is loaded before it
answers a sample. Every other parameter is
read at start-up only and a change is refused with the reason.

Bumpless transfer (``follow_verdicts``): the task follows the supervisor's verdicts on
``supervisor/heartbeat`` (the supervisor whose token it heard first, as the bridge does,
:mod:`node_support.core.verdicts`; others are counted as ``rejected_verdicts``). While
they hold the outputs off, every sample restarts the controller and is answered with the
held command, so nothing integrates against a device that is not driven; the first
sample after an enable starts the controller afresh from the measured state, and the
bridge fades its command in from the safe state. In lockstep a sample is answered once
the verdict on the sample before it has come (the bridge wrote that sample only after
it), so the verdict a command follows does not depend on delivery order either.
"""
from __future__ import annotations

import copy
import time

import numpy as np
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Header

from node_support.core.timing import LoopTiming
from node_support.core.verdicts import SupervisorBinding
from node_support import (ConfigError, JointStateBuffer, StatusReporter, Streams,
                          declare_validated, is_lockstep, node_options, read_joint_state,
                          read_partial_joint_state, run_node, setpoint_qos,
                          stamp_nanoseconds, stamp_seconds, stream_qos)

from ..core.controllers import COMMON_SCHEMA, build, check_group_names, parameter_schema

SCHEMA = parameter_schema()


def rehearsed(controller):
    """``controller``, untouched, once a copy of it has answered a zero measurement of
    its own form against a zero reference: numba loads a compiled kernel at its first call
    (2-10 ms measured in the chain's loop), which would otherwise be the first sample after
    the supervisor enables the outputs (held samples never run the controller), and the
    loop would miss periods the moment it starts driving the device."""
    copied = copy.deepcopy(controller)
    n = len(copied.measured_names)
    zero = JointState(name=list(copied.measured_names),
                      **{field: [0.0] * n for field in copied.measured_fields})
    reference = copied.reference({field: np.zeros(len(copied.reference_names))
                                  for field in copied.reference_fields})
    if copied.partial:
        state, _ = read_partial_joint_state(zero, copied.actuators, copied.measured_fields)
        copied.update(state, reference, np.full(len(copied.actuators), copied.period))
    else:
        values, _ = read_joint_state(zero, copied.measured_names, copied.measured_fields)
        copied.update(values, reference, copied.period)
    return controller


class JointControlNode(Node):
    def __init__(self, **kwargs):
        super().__init__("joint_control", **node_options(), **kwargs)
        source = f"node '{self.get_name()}' parameters"
        check_group_names(source, self.get_parameters_by_prefix(""))
        self.config = c = declare_validated(
            self, SCHEMA, declare=lambda name, values: name in COMMON_SCHEMA
            or name.startswith(values["controller"] + "."),
            live=lambda name, values: name.startswith(values["controller"] + "."),
            retune=self._retune)
        self.kind = c["controller"]
        try:
            self.controller = rehearsed(build(c))
        except ValueError as error:
            raise ConfigError(f"{source}: {error}") from None
        self._retuned = None              # built from a runtime change, for the next sample
        self.actuators = self.controller.actuators
        self.torque_limit = self.controller.torque_limit
        lockstep = is_lockstep(self)
        self.streams = Streams(self)
        self._pub = self.streams.writer(JointState, "motor_command",
                                        stream_qos(lockstep, writer=True))
        self._command_msg = JointStateBuffer()
        self.streams.reader(JointState, "motor_states", self._on_measurement,
                            stream_qos(lockstep))
        self.create_subscription(JointState, self.controller.reference_topic,
                                 self._on_setpoint, setpoint_qos(lockstep))
        # Each cycle's computation, from the measurement taken in to its command sent.
        self.timing = LoopTiming(c["period"])
        counters = {"cycles": 0, "rejected_measurements": 0, "rejected_setpoints": 0,
                    "rejected_verdicts": 0, "restarts": 0, "held_while_disabled": 0,
                    "without_setpoint": 0,
                    **self.controller.counters()}
        self.status = StatusReporter(self, "joint control", counters, timing=self.timing)
        self._reference = None
        self._reference_stamp: int | None = None        # [ns]
        self._grid = round(c["setpoint_period"] * 1e9) if lockstep else 0
        self._waiting: JointState | None = None
        self._last_time: float | None = None
        self._fresh_times = np.full(len(self.actuators), np.nan)   # partial: per actuator
        self._lockstep = lockstep
        self._follow = c["follow_verdicts"]
        self.outputs_enabled = not self._follow
        self._verdict_stamp: int | None = None          # [ns] the newest verdict's sample
        self._answered: int | None = None               # [ns] the newest sample answered
        if self._follow:
            # Another supervisor is obeyed once the bound one has been silent as long as
            # the bridge waits for it (its verdict_timeout, wall; realtime its heartbeat
            # timeout).
            self.binding = SupervisorBinding(3.0 if lockstep else 0.05)
            self.create_subscription(Header, "supervisor/heartbeat", self._on_verdict,
                                     stream_qos(True, writer=True) if lockstep else 10)

    def _retune(self, values: dict) -> None:
        """A runtime change of the controller's parameters, validated: built here, in
        the parameter service's callback, and swapped in at the next sample."""
        try:
            controller = rehearsed(build(values))
        except ValueError as error:
            raise ConfigError(f"node '{self.get_name()}' parameters: {error}") from None
        self._retuned = (controller, values)

    def _on_verdict(self, msg: Header) -> None:
        heard = self.binding.hear(msg.frame_id, time.monotonic())
        if not heard.accepted:
            self.status.counters["rejected_verdicts"] = self.binding.refused
            self.status.message = f"refused a verdict on supervisor/heartbeat: {heard.reason}"
            return
        self.outputs_enabled = heard.enabled
        self._verdict_stamp = stamp_nanoseconds(msg.stamp)
        if self._waiting is not None and self._ready(self._waiting):
            waiting, self._waiting = self._waiting, None
            self._on_measurement(waiting)

    def _ready(self, msg: JointState) -> bool:
        return self._has_setpoint_for(msg) and self._has_verdict_for(msg)

    def _has_verdict_for(self, msg: JointState) -> bool:
        """Lockstep: the verdict on the sample answered before this one has come."""
        if not (self._follow and self._lockstep) or self._answered is None:
            return True
        return self._verdict_stamp is not None and self._verdict_stamp >= self._answered

    def _on_setpoint(self, msg: JointState) -> None:
        values, reason = read_joint_state(msg, self.controller.reference_names,
                                          self.controller.reference_fields)
        if values is None:
            self.status.counters["rejected_setpoints"] += 1
            self.status.message = (f"refused a set-point on {self.controller.reference_topic}: "
                                   f"{reason}")
            return
        self._reference = self.controller.reference(values)
        self._reference_stamp = stamp_nanoseconds(msg.header.stamp)
        if self._waiting is not None and self._ready(self._waiting):
            waiting, self._waiting = self._waiting, None
            self._on_measurement(waiting)

    def _has_setpoint_for(self, msg: JointState) -> bool:
        if not self._grid:
            return True
        sample = stamp_nanoseconds(msg.header.stamp)
        return (self._reference_stamp is not None
                and self._reference_stamp >= sample // self._grid * self._grid)

    def _refuse(self, reason: str) -> None:
        self.status.counters["rejected_measurements"] += 1
        self.status.message = f"refused a measurement: {reason}"

    def _on_partial_measurement(self, msg: JointState) -> np.ndarray:
        state, reason = read_partial_joint_state(msg, self.actuators,
                                                 self.controller.measured_fields)
        if state is not None and not state.present.any():
            reason = f"names {list(msg.name)} include none of the actuators"
        if reason:
            self._refuse(reason)
            self.controller.reset()
            self._fresh_times[:] = np.nan
            return self.controller.held()
        if self._reference is None:
            return self.controller.held()
        now = stamp_seconds(msg.header.stamp)
        fresh = state.present
        dt = now - self._fresh_times
        restart = fresh & ~((dt > 0.0) & (dt <= self.config["max_sample_gap"]))
        self.status.counters["restarts"] += int(restart.sum())
        dt[restart] = np.nan
        self._fresh_times[fresh] = now
        return self.controller.update(state, self._reference, dt)

    def _on_full_measurement(self, msg: JointState) -> np.ndarray:
        values, reason = read_joint_state(msg, self.controller.measured_names,
                                          self.controller.measured_fields)
        if values is None:
            self._refuse(reason)
            self._last_time = None
            return self.controller.held()
        if self._reference is None:
            return self.controller.held()
        now = stamp_seconds(msg.header.stamp)
        dt = None if self._last_time is None else now - self._last_time
        if dt is None or not 0.0 < dt <= self.config["max_sample_gap"]:
            self.controller.reset()
            self.status.counters["restarts"] += 1
            dt = self.config["period"]
        self._last_time = now
        return self.controller.update(values, self._reference, dt)

    def _hold_while_disabled(self) -> np.ndarray:
        """The outputs are off: the controller restarts from the next sample on."""
        self.controller.reset()
        self._last_time = None
        self._fresh_times[:] = np.nan
        self.status.counters["held_while_disabled"] += 1
        return self.controller.held()

    def _on_measurement(self, msg: JointState) -> None:
        if not self._ready(msg):
            self._waiting = msg            # answered when its set-point and verdict come
            return
        if self._reference is None and not self._lockstep:
            self.status.counters["without_setpoint"] += 1
            return
        taken = time.monotonic()
        if self._retuned is not None:
            (self.controller, self.config), self._retuned = self._retuned, None
        if not self.outputs_enabled:
            command = self._hold_while_disabled()
        else:
            command = (self._on_partial_measurement(msg) if self.controller.partial
                       else self._on_full_measurement(msg))
        self._answered = stamp_nanoseconds(msg.header.stamp)
        self.status.counters["cycles"] += 1
        self.status.counters.update(self.controller.counters())
        self._pub.publish(self._command_msg.fill(self.actuators, msg.header.stamp,
                                                 effort=command))
        self.timing.cycle(time.monotonic(), taken)


def main(args=None):
    run_node(JointControlNode, args)
