"""The supervisor disables the outputs within 3 ms of a fault, and the fault latches.

"Disabled" is observed at the plant: the torques it applies are the DLR joint's safe
state (daq_bridge.core.safe_state: each motor holds r_m F_pre = 12.4 mN m, the least
pretension S_T, while its element is compressed), within one DAC code (0.13 mN m).
"""
import math

import numpy as np
import pytest
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Empty

from daq_bridge.core.safe_state import dlr_safe_torques, pretension_torque
from graph_helpers import PERIOD, record
from node_support import setpoint_qos
from ubhand_control.core.dlr_inverse import inverse_model
from ubhand_description.core.dlr_joint import load_dlr_joint

HOLD = """
initial: {theta: 0.05, stiffness: 100.0}
segments:
  - duration: 5.0
"""
DAC_CODE = 1.3e-4      # [N m]: one DAC code after the amplifier
DLR = load_dlr_joint()
# The graph starts at rest at the hold point (the inverse model's motor angles for theta
# = 0.05 rad, S = 100 N m/rad), so no start-up transient is mistaken for a fault.
_REST = inverse_model(0.05, 100.0, DLR.params, DLR.limits.stiffness_threshold)
AT_REST = {"plant": {"initial_positions": [0.05, _REST.alpha, _REST.beta]}}
# A stopped task is told from a slow one on the wall clock only: short guards here, the
# supervisor's shortest, so that it (not the plant's last-resort step) acts first.
FAST_TIMEOUT = {"plant": {"lockstep_timeout": 1.0, **AT_REST["plant"]},
                "supervisor": {"stall_timeout": 0.2}}


def is_safe(state, torque) -> bool:
    """The applied torques are the safe state for the true positions."""
    positions = dict(zip(("theta", "alpha", "beta"), state[[0, 2, 4]]))
    return bool(np.all(np.abs(torque - dlr_safe_torques(positions, DLR)) < DAC_CODE))


def first_safe_time(run, after):
    """Start time of the first step after ``after`` whose applied torques are safe."""
    for t, state, torque in zip(run["t"], run["x"], run["applied"]):
        start = t - PERIOD
        if start >= after - 1e-9 and is_safe(state, torque):
            return start
    return math.inf


def stays_safe(run, steps=5) -> bool:
    return all(is_safe(x, u) for x, u in zip(run["x"][-steps:], run["applied"][-steps:]))


def test_the_dlr_safe_state_holds_the_least_pretension():
    # S = 2 gamma r_j^2 (k + F) per pair (eq. (5.8)): the F that adds S_T to S_0.
    p, limits = DLR.params, DLR.limits
    force = limits.stiffness_threshold / (2 * p.gamma * p.r_j ** 2)
    assert pretension_torque(DLR) == pytest.approx(p.r_m * force)
    assert 2 * p.gamma * p.r_j ** 2 * (p.k + force) == pytest.approx(p.S0 + limits.stiffness_threshold)
    slack = dlr_safe_torques({"theta": 0.1, "alpha": 0.0, "beta": 0.0}, DLR)
    assert np.all(slack == 0.0)                        # eps_b = -r_j theta < 0: slack


def test_stalled_joint_control_task_disables_outputs_within_3ms(make_graph):
    graph = make_graph(HOLD, overrides=FAST_TIMEOUT)
    record(graph, 0.5)
    supervisor = graph.nodes["supervisor"].watchdog
    assert supervisor.enabled
    assert not is_safe(graph.board.x, graph.board.applied)      # controlling, not holding
    graph.remove("joint_control")
    last_command = graph.nodes["daq_bridge"].guard.last_command_time
    run = record(graph, 0.52)
    assert first_safe_time(run, last_command) - last_command <= 3e-3 + 1e-9
    assert not supervisor.enabled
    assert supervisor.fault.source == "motor_command"
    assert stays_safe(run)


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
    assert not is_safe(graph.board.x, graph.board.applied)


@pytest.mark.parametrize("bad_value", [math.nan, math.inf])
def test_non_finite_setpoint_disables_outputs_within_3ms(make_graph, bad_value):
    graph = make_graph(HOLD, overrides=AT_REST)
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
    assert first_safe_time(run, injected_at) - injected_at <= 3e-3 + 1e-9
    assert graph.nodes["kinematics"].status.counters["rejected_setpoints"] == 1
    assert stays_safe(run)
    injector.destroy_node()
