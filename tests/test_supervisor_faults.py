"""The supervisor disables the outputs within 3 ms of a fault, and the fault latches.

"Disabled" is observed at the plant: the DAC codes it applies command zero torque (the
nearest code to 0 V, 0.6 mV off, i.e. < 0.1 mN m after the amplifier).
"""
import math

import numpy as np
import pytest
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Empty

from graph_helpers import PERIOD, record
from supervisor.node_support import setpoint_qos

HOLD = """
initial: {theta: 0.05, stiffness: 100.0}
segments:
  - duration: 5.0
"""
ZERO_TORQUE = 1e-4     # [N m]: one DAC code is 0.13 mN m
FAST_TIMEOUT = {"plant": {"lockstep_timeout": 0.02}}


def first_zero_time(run, after):
    """Start time of the first step after ``after`` whose applied torques are zero."""
    for t, torque in zip(run["t"], run["applied"]):
        start = t - PERIOD
        if start >= after - 1e-9 and np.all(np.abs(torque) < ZERO_TORQUE):
            return start
    return math.inf


def test_stalled_joint_control_task_disables_outputs_within_3ms(make_graph):
    graph = make_graph(HOLD, overrides=FAST_TIMEOUT)
    record(graph, 0.5)
    supervisor = graph.nodes["supervisor"].watchdog
    assert supervisor.enabled
    assert np.any(np.abs(graph.plant.board.applied) > 10 * ZERO_TORQUE)   # holding pretension
    graph.remove("joint_control")
    last_command = graph.nodes["daq_bridge"]._last_command_time
    run = record(graph, 0.52)
    assert first_zero_time(run, last_command) - last_command <= 3e-3 + 1e-9
    assert not supervisor.enabled
    assert supervisor.fault.source == "motor_command"
    assert np.all(np.abs(run["applied"][-5:]) < ZERO_TORQUE)         # and it stays zero


def test_fault_latches_and_reset_is_refused_while_the_task_is_still_down(make_graph):
    graph = make_graph(HOLD, overrides=FAST_TIMEOUT)
    record(graph, 0.4)
    graph.remove("joint_control")
    record(graph, 0.41)
    supervisor_node = graph.nodes["supervisor"]
    supervisor_node._on_reset(Empty())
    assert "refused" in supervisor_node.last_reset_answer
    assert "motor_command" in supervisor_node.last_reset_answer
    assert not supervisor_node.watchdog.enabled
    graph.executor.add_node(graph.nodes["joint_control"])
    record(graph, 0.45)
    assert not supervisor_node.watchdog.enabled          # latched though the task is back
    supervisor_node._on_reset(Empty())
    assert supervisor_node.last_reset_answer == "reset accepted"
    record(graph, 0.5)
    assert supervisor_node.watchdog.enabled
    assert np.any(np.abs(graph.plant.board.applied) > 10 * ZERO_TORQUE)


@pytest.mark.parametrize("bad_value", [math.nan, math.inf])
def test_non_finite_setpoint_disables_outputs_within_3ms(make_graph, bad_value):
    graph = make_graph(HOLD)
    record(graph, 0.3)
    injector = Node("fault_injector", context=graph.context)
    graph.executor.add_node(injector)
    publisher = injector.create_publisher(JointState, "setpoint", setpoint_qos(True))
    msg = JointState(name=["theta", "stiffness"], position=[bad_value, 100.0],
                     velocity=[0.0, 0.0])
    injected_at = graph.plant.board.time
    publisher.publish(msg)
    run = record(graph, 0.32)
    supervisor = graph.nodes["supervisor"].watchdog
    assert supervisor.fault is not None and supervisor.fault.source == "setpoint"
    assert first_zero_time(run, injected_at) - injected_at <= 3e-3 + 1e-9
    assert graph.nodes["kinematics"].status.counters["rejected_setpoints"] == 1
    assert np.all(np.abs(run["applied"][-5:]) < ZERO_TORQUE)
    injector.destroy_node()
