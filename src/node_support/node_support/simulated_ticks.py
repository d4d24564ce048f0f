"""Lockstep: a task that runs on the grid points of simulated time, driven by /clock."""
from __future__ import annotations

from typing import Callable

from rclpy.node import Node
from rosgraph_msgs.msg import Clock

from .qos import stream_qos

# Reliable: the graph waits on what a task publishes for a grid point, so the clock
# sample that reaches it must not be lost. rclpy's own TimeSource takes /clock
# best-effort, and a ROS-time timer fires on what it delivers: beside busy processes
# the DLR graph's trajectory once skipped t = 84 ms (no set-point so stamped in the
# bag), and the graph waited on it until the supervisor's stall guard tripped.
# Transient-local, as the lockstep streams are: discovery matches each pair of
# endpoints on its own, as slowly as the machine's load makes it. Once a trajectory's
# /clock reader matched the plant's writer only after t = 1-4 ms had been published
# (its bag: the set-point stamped 4 ms came after /clock had reached 5 ms, which the
# graph reached only once the supervisor's stall guard had tripped on that set-point
# 2 s later), while its set-point writer had matched in time: the graph ran to 4 ms
# and waited there on a task that never heard of 4 ms. A late reader now gets the
# writer's newest time as they match. So the /clock writers (the plant's, the lockstep
# graph's clock driver) are reliable and transient-local too.
CLOCK_QOS = stream_qos(lockstep=True)


class SimulatedTicks:
    """Calls ``run(tick)`` once for each grid point ``tick`` = k ``period`` [ns] of
    simulated time that /clock reaches; when the clock passes several at once (a task
    that fell behind), only for the newest. The first call is made at once, for the grid
    point the node's clock is at (0 before any /clock has come).

    Parameters
    ----------
    node : rclpy.node.Node
        The task's node; the /clock subscription is its own (``subscription``).
    period : int
        Grid spacing [ns], > 0.
    run : callable
        ``run(tick: int)``, tick in [ns] of simulated time.
    """

    def __init__(self, node: Node, period: int, run: Callable[[int], None]):
        if period <= 0:
            raise ValueError(f"period must be a positive number of nanoseconds, got {period}")
        self.period = period
        self.run = run
        self.last_tick: int | None = None
        self.subscription = node.create_subscription(Clock, "/clock", self._on_clock,
                                                     CLOCK_QOS)
        self.reach(node.get_clock().now().nanoseconds)

    def _on_clock(self, msg: Clock) -> None:
        self.reach(msg.clock.sec * 1_000_000_000 + msg.clock.nanosec)

    def reach(self, now: int) -> None:
        """Simulated time is at ``now`` [ns]: run the newest grid point not yet run."""
        tick = now // self.period * self.period
        if self.last_tick is not None and tick <= self.last_tick:
            return
        self.last_tick = tick
        self.run(tick)
