"""Robot state: the device as robot_state_publisher, rviz and Foxglove expect it.

Publishes ``robot_description`` (std_msgs/String, reliable, transient-local: a late
reader gets it) once, the URDF generated from the same description the plant and the
controllers load, and ``joint_states`` (sensor_msgs/JointState) named by that URDF's
joints, from the board's readings on ``motor_states``:

* ``ub_hand``: the hand's independent joints [rad] estimated from the motor angles and
  the tensions at the actuators (eq. (2.2), the tendon's stretch removed), as the
  kinematics task estimates them; once every motor has been read, at most every
  ``period`` of the readings' stamps. Coupled joints are the URDF's ``mimic`` joints,
  which robot_state_publisher fills in; motors of another hand are ignored.
* ``dlr_joint``: ``theta`` and the motor angles ``alpha``, ``beta`` [rad] (position, and
  velocity where the board gives one), every ``period``.

``joint_states`` is stamped with the reading it comes from, so a lockstep run's is the
same whatever the load. It is for looking at the robot, not for control: nothing in the
1 ms chain reads it.
"""
from __future__ import annotations

import numpy as np
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from node_support import (LOCKSTEP_WRITER_DEPTH, ConfigError, Field, StatusReporter,
                          Streams, declare_validated, is_lockstep, joint_state, latched_qos,
                          node_options, read_partial_joint_state, run_node,
                          stamp_nanoseconds, stream_qos)
from ubhand_description.core.dlr_joint import load_dlr_joint
from ubhand_description.core.dlr_joint_urdf import JOINT_NAMES as DLR_JOINTS, dlr_joint_urdf
from ubhand_description.core.ub_hand import load_hand
from ubhand_description.core.ub_hand_urdf import hand_urdf

from ..core.hand_kinematics import HandModel

SCHEMA = {
    "device": Field("str", default="dlr_joint", choices=("dlr_joint", "ub_hand"),
                    doc="the device whose URDF and joints are published"),
    "description_file": Field("str", default="",
                              doc="device description YAML; '' = the packaged one"),
    "hand_prefix": Field("str", default="", doc="ub_hand: the hand's name prefix"),
    "period": Field("float", default=0.004, positive=True,
                    doc="least time between two joint_states, in the readings' stamps [s]"),
}


class RobotStateNode(Node):
    def __init__(self, **kwargs):
        super().__init__("robot_state", **node_options(), **kwargs)
        c = self.config = declare_validated(self, SCHEMA)
        try:
            if c["device"] == "ub_hand":
                description = load_hand(c["description_file"] or None, c["hand_prefix"])
                urdf = hand_urdf(description)
                self._hand = HandModel(description)
                self.joint_names = list(self._hand.joint_names)
                motors = len(self._hand.actuator_names)
                self._angles, self._tensions = np.zeros(motors), np.zeros(motors)
                self._read = np.zeros(motors, dtype=bool)
                self._slot_cache: dict[tuple, np.ndarray] = {}
            else:
                urdf = dlr_joint_urdf(load_dlr_joint(c["description_file"] or None))
                self._hand = None
                self.joint_names = list(DLR_JOINTS)
        except ValueError as error:
            raise ConfigError(f"node '{self.get_name()}' parameters: {error}") from None
        self._period_ns = round(c["period"] * 1e9)
        self._next_ns = None
        description_pub = self.create_publisher(String, "robot_description", latched_qos())
        description_pub.publish(String(data=urdf))
        lockstep = is_lockstep(self)
        self._pub = self.create_publisher(JointState, "joint_states", stream_qos(lockstep, True))
        readings = stream_qos(lockstep)
        if lockstep:
            # Every reading, as many as the writer keeps: nothing waits for this node, so
            # the plant runs ahead of it, and a reader of depth 1 that fell behind would
            # restart its grid at whatever reading came next (measured: 0-20 ms, then
            # 161, 165, ... ms), not the same whatever the load.
            readings.depth = LOCKSTEP_WRITER_DEPTH
        self.streams = Streams(self)
        self.streams.reader(JointState, "motor_states", self._on_reading, readings)
        self.status = StatusReporter(self, "robot_state", {"readings": 0, "published": 0,
                                                           "rejected_readings": 0})

    def _refuse(self, reason: str) -> None:
        self.status.counters["rejected_readings"] += 1
        self.status.message = f"refused a reading on motor_states: {reason}"

    def _on_reading(self, msg: JointState) -> None:
        self.status.counters["readings"] += 1
        if self._hand is None:
            self._on_dlr_reading(msg)
        else:
            self._on_hand_reading(msg)

    def _due(self, msg: JointState) -> bool:
        return self._next_ns is None or stamp_nanoseconds(msg.header.stamp) >= self._next_ns

    def _published_at(self, msg: JointState) -> None:
        # Half a sample of slack: stamps from a board's clock are not exact multiples.
        self._next_ns = stamp_nanoseconds(msg.header.stamp) + self._period_ns - 500_000

    def _on_dlr_reading(self, msg: JointState) -> None:
        if not self._due(msg):          # decimated: a reading between two is not read
            return
        state, reason = read_partial_joint_state(msg, DLR_JOINTS, ("position", "velocity"),
                                                 optional=("velocity",))
        if state is not None and not state.present.all():
            state, reason = None, (f"names {list(msg.name)}; expected {list(DLR_JOINTS)}")
        if state is None:
            self._refuse(reason)
            return
        self._publish(msg, state.values["position"],
                      state.values["velocity"] if len(msg.velocity) else None)

    def _slots(self, names: tuple) -> np.ndarray | None:
        """Indices into the hand's motors of the names a multiplexer slot reads (-1: not
        this hand's), or None when a name repeats."""
        slots = self._slot_cache.get(names)
        if slots is None and len(set(names)) == len(names):
            index = {name: i for i, name in enumerate(self._hand.actuator_names)}
            slots = self._slot_cache[names] = np.array([index.get(n, -1) for n in names],
                                                       dtype=int)
        return slots

    def _on_hand_reading(self, msg: JointState) -> None:
        # A multiplexed board's cycle names only some motors: keep each motor's latest
        # reading; the joints are estimated once every motor has been read.
        names = tuple(msg.name)
        slots = self._slots(names)
        if slots is None:
            self._refuse(f"names {list(names)} repeat")
            return
        position, effort = np.asarray(msg.position), np.asarray(msg.effort)
        if len(position) != len(names) or len(effort) != len(names):
            self._refuse(f"{len(position)} positions and {len(effort)} efforts for "
                         f"{len(names)} names")
            return
        mine = slots >= 0
        if not (np.all(np.isfinite(position[mine])) and np.all(np.isfinite(effort[mine]))):
            self._refuse("a non-finite position or effort")
            return
        self._angles[slots[mine]] = position[mine]
        self._tensions[slots[mine]] = effort[mine]
        self._read[slots[mine]] = True
        if not (self._due(msg) and self._read.all()):
            return
        with np.errstate(over="ignore", invalid="ignore"):      # checked just below
            q = self._hand.joints_from_motors(self._angles, self._tensions)
        if not np.all(np.isfinite(q)):
            self._refuse(f"the motor angles {self._angles.tolist()} give no joint estimate")
            return
        self._publish(msg, q, None)

    def _publish(self, reading: JointState, position, velocity) -> None:
        self._pub.publish(joint_state(self, self.joint_names, position=position,
                                      velocity=velocity, stamp=reading.header.stamp))
        self._published_at(reading)
        self.status.counters["published"] += 1


def main(args=None):
    run_node(RobotStateNode, args)
