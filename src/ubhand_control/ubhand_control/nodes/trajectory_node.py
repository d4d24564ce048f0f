"""Trajectory source (4 ms): publishes ``setpoint`` from a trajectory YAML file.

Names are the trajectory's channels (for the DLR joint ``theta`` [rad] and ``stiffness``
[N m/rad]); position = value, velocity = rate. After the end the final values hold.

Realtime: time starts at the node's first cycle, each set-point stamped with the node's
clock (``cycle``: on its timer, ``cycle_timer``, when it runs alone; ``tasks`` runs it on
absolute deadlines, :mod:`ubhand_bringup.tasks`). Lockstep: set-points lie on the grid
k ``period`` of simulated time, from 0 (the first at once, for the grid point the clock
is at), each the trajectory at its stamp, published as /clock reaches it
(:class:`node_support.SimulatedTicks`; no timer): a node that falls behind the clock
publishes the newest grid point when it catches up, with the same values it would have
had on time. Every set-point carries ``frame_id``.
"""
from __future__ import annotations

from rclpy.node import Node
from sensor_msgs.msg import JointState

from node_support import (Field, SimulatedTicks, Streams, declare_validated, is_lockstep,
                          joint_state, node_options, run_node, setpoint_qos,
                          stamp_from_nanoseconds)

from ..core.trajectory import load_trajectory

SCHEMA = {
    "trajectory_file": Field("str", doc="trajectory YAML (see ubhand_control.core.trajectory)"),
    "channels": Field("str_list", default=["theta", "stiffness"],
                      doc="channel names the file must have; [''] = whatever it has"),
    "period": Field("float", default=0.004, positive=True, doc="task period [s]"),
    "frame_id": Field("str", default="",
                      doc="header.frame_id of every set-point: the frame Cartesian channels "
                          "are in (the hand's fingertips: ub_hand3_palm); '' for joint space"),
}


class TrajectoryNode(Node):
    def __init__(self, **kwargs):
        super().__init__("trajectory", **node_options(), **kwargs)
        self.config = declare_validated(self, SCHEMA)
        channels = [c for c in self.config["channels"] if c] or None
        self.trajectory = load_trajectory(self.config["trajectory_file"], channels)
        self._lockstep = is_lockstep(self)
        self.streams = Streams(self)
        self._pub = self.streams.writer(JointState, "setpoint", setpoint_qos(self._lockstep))
        self._start = None
        self.cycle = self._cycle
        if self._lockstep:
            self.cycle_timer = None
            self.ticks = SimulatedTicks(self, round(self.config["period"] * 1e9), self._tick)
        else:
            self.cycle_timer = self.create_timer(self.config["period"], self._cycle)

    def _tick(self, tick: int) -> None:
        values, rates = self.trajectory.sample(tick * 1e-9)
        self._publish(values, rates, stamp_from_nanoseconds(tick))

    def _cycle(self) -> None:
        now = self.get_clock().now()
        if self._start is None:
            self._start = now
        t = (now - self._start).nanoseconds * 1e-9
        values, rates = self.trajectory.sample(t)
        self._publish(values, rates, now.to_msg())

    def _publish(self, values, rates, stamp) -> None:
        msg = joint_state(self, self.trajectory.channels, position=values, velocity=rates,
                          stamp=stamp)
        msg.header.frame_id = self.config["frame_id"]
        self._pub.publish(msg)


def main(args=None):
    run_node(TrajectoryNode, args)
