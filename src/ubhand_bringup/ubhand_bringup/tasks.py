"""The 4 ms tasks in one process: the trajectory (the set-point source) and the kinematics
task, run as one loop on absolute deadlines below the 1 ms chain's priority.

    tasks --ros-args --params-file config/ub_hand.yaml

Each node is the one ``ros2 run`` starts, with its own parameters (the file's
``trajectory`` and ``kinematics`` sections), diagnostics and outside topics. Each period
the trajectory publishes its set-point, which the kinematics task takes at once
(:func:`node_support.connect_streams`), and the kinematics task publishes the actuator
set-point. ``setpoint``, ``actuator_setpoint`` and the kinematics task's status reports
are published by the relay process of the chain's streams (:mod:`node_support.relay`,
node ``relay``): the loop never waits on DDS, and each message carries the stamp
of the period that made it, however late the relay hands it on.

Why one loop and not two nodes on rclpy timers (measured on the realtime hand graph,
docs/benchmarks.md): on a 2-core machine kept at 1.7-1.9 cores, a process at the normal
priority sleeping to 1 ms deadlines woke more than 11 ms late at its 99.9th percentile,
the rclpy timer of the kinematics task went 21 ms without firing (its events executor
needs several passes of the process's queue per tick), and its ``publish`` took a quarter
of its samples (a reliable writer waiting on the readers' shared memory): the supervisor
saw the 4 ms streams silent for 11-14 ms within seconds of every enable. The loop's
thread asks for SCHED_FIFO at ``TASK_PRIORITY`` (rate-monotonic: below the chain's
``LOOP_PRIORITY``, above everything at the normal priority) and says on stderr when the
system refuses it; callbacks (parameters, the impedance mode's ``motor_states``) are
served as they come between deadlines.

Realtime only, like the chain: in lockstep each node already runs on the set-points'
stamps. With a data glove as the set-point source, run ``kinematics`` by itself instead.
"""
from __future__ import annotations

from typing import Mapping

from rclpy.parameter import Parameter

from node_support import ConfigError, DeadlineTask, connect_streams, run_nodes
from node_support.relay import StreamRelay
from ubhand_control.nodes.kinematics_node import KinematicsNode
from ubhand_control.nodes.trajectory_node import TrajectoryNode

from .chain import LOOP_PRIORITY, REALTIME, relay_streams

TASK_PRIORITY = LOOP_PRIORITY - 10


def build_tasks(overrides: Mapping[str, Mapping] | None = None, **node_kwargs) -> list:
    """The 4 ms tasks' nodes, connected: ``[trajectory, kinematics]``; the kinematics node
    carries the loop's ``deadline_task`` (both cycles, the trajectory's first). The
    outside streams go through a relay process started here, which ends when the nodes'
    context shuts down.

    ``overrides``: node name -> {parameter: value}, replacing the parameters file's;
    ``node_kwargs`` go to every node (a ``context``, ``cli_args``).

    Raises
    ------
    ConfigError
        When the two nodes' ``period`` differ (one loop serves both).
    """
    overrides = overrides or {}

    def parameters(name: str):
        return [Parameter(k, value=v) for k, v in overrides.get(name, {}).items()] + REALTIME

    trajectory = TrajectoryNode(parameter_overrides=parameters("trajectory"), **node_kwargs)
    kinematics = KinematicsNode(parameter_overrides=parameters("kinematics"), **node_kwargs)
    period = kinematics.config["period"]
    if abs(trajectory.config["period"] - period) > 1e-9:
        raise ConfigError(f"tasks: trajectory 'period' {trajectory.config['period']} s and "
                          f"kinematics 'period' {period} s differ; one loop runs both. Fix: "
                          f"give both the same period, or run the two nodes by themselves.")
    connect_streams(trajectory.streams, kinematics.streams, "setpoint")
    trajectory.cycle_timer.cancel()

    def cycle(_deadline: float) -> None:
        trajectory.cycle()
        kinematics.cycle()

    kinematics.deadline_task = DeadlineTask(period, cycle, kinematics.cycle_timer,
                                            serve_between=True, priority=TASK_PRIORITY)
    return relay_streams(StreamRelay("tasks"), [trajectory, kinematics],
                         [trajectory.streams.writers["setpoint"],
                          kinematics.streams.writers["actuator_setpoint"]])


def main(args=None):
    run_nodes(build_tasks, args)
