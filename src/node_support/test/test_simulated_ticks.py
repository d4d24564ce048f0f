"""A lockstep task runs once per grid point of simulated time that /clock reaches."""
import time

import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock

from node_support import SimulatedTicks, stream_qos

MS = 1_000_000


@pytest.fixture
def graph():
    context = Context()
    rclpy.init(context=context)
    task = Node("task", context=context,
                parameter_overrides=[Parameter("use_sim_time", value=True)])
    plant = Node("plant", context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(task)
    executor.add_node(plant)
    try:
        yield task, plant, executor
    finally:
        executor.shutdown()
        task.destroy_node()
        plant.destroy_node()
        rclpy.shutdown(context=context)


def test_each_grid_point_runs_once_and_a_skipped_one_gives_way_to_the_newest(graph):
    task, _, _ = graph
    ticks = []
    simulated = SimulatedTicks(task, 4 * MS, ticks.append)
    for now in (1, 3, 4, 5, 7.999999, 8, 13, 12, 16):
        simulated.reach(round(now * MS))
    # 0 at once (no /clock yet), then 4 and 8 as they are reached; 13 ms passes 12 ms's
    # point; time that repeats or steps back runs nothing again.
    assert ticks == [0, 4 * MS, 8 * MS, 12 * MS, 16 * MS]


def test_the_last_clock_of_a_burst_reaches_the_task(graph):
    """The graph waits on the newest grid point's output: a writer far ahead of the task
    must still get the task to its final tick."""
    task, plant, executor = graph
    ticks = []
    SimulatedTicks(task, 4 * MS, ticks.append)
    clock = plant.create_publisher(Clock, "/clock", stream_qos(True, writer=True))
    deadline = time.monotonic() + 30.0          # bounds on a hang, not rates
    while clock.get_subscription_count() < 1 and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.01)
    for step in range(1, 201):
        msg = Clock()
        msg.clock.sec, msg.clock.nanosec = divmod(step * MS, 1_000_000_000)
        clock.publish(msg)
    while (not ticks or ticks[-1] < 200 * MS) and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.01)
    assert ticks[-1] == 200 * MS
    assert all(t % (4 * MS) == 0 for t in ticks) and ticks == sorted(set(ticks))


def test_a_task_whose_clock_reader_matches_late_still_reaches_the_graphs_time(graph):
    """Discovery matches each pair of endpoints on its own: a task's /clock reader can
    match the plant's writer after the clock has moved on, and the graph then waits on
    the task's output for a grid point it never heard of. It must reach the newest
    grid point of the time published before it matched. The writer's history comes
    sample by sample, so the task may also run points on the way there, each once."""
    task, plant, executor = graph
    clock = plant.create_publisher(Clock, "/clock", stream_qos(True, writer=True))
    for step in range(1, 14):                   # to 13 ms, nobody listening yet
        msg = Clock()
        msg.clock.sec, msg.clock.nanosec = divmod(step * MS, 1_000_000_000)
        clock.publish(msg)
    ticks = []
    SimulatedTicks(task, 4 * MS, ticks.append)
    deadline = time.monotonic() + 30.0          # bounds on a hang, not rates
    while ticks[-1] < 12 * MS and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.01)
    assert ticks[0] == 0 and ticks[-1] == 12 * MS
    assert all(t % (4 * MS) == 0 for t in ticks) and ticks == sorted(set(ticks))


def test_a_period_that_is_no_positive_number_of_nanoseconds_is_refused(graph):
    task, _, _ = graph
    with pytest.raises(ValueError, match="period must be a positive"):
        SimulatedTicks(task, 0, print)
