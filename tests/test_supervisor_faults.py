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
from std_srvs.srv import Trigger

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


def test_a_supervisor_kept_from_running_does_not_take_its_wait_for_a_stopped_task(
        make_graph):
    """Lockstep: held up five times its stall timeout (the machine kept this process from
    running), it finds what the tasks sent meanwhile in its readers, and nothing trips."""
    graph = make_graph(HOLD, overrides=FAST_TIMEOUT)
    record(graph, 0.4)
    supervisor = graph.nodes["supervisor"]
    assert supervisor.watchdog.enabled
    graph.remove("supervisor")
    graph.spin_until(lambda: False, 5 * FAST_TIMEOUT["supervisor"]["stall_timeout"])
    graph.resume("supervisor")
    record(graph, 0.45)
    assert supervisor.watchdog.fault is None, supervisor.watchdog.fault
    assert supervisor.watchdog.enabled


def test_a_plant_kept_from_running_does_not_step_on_its_timeout(make_graph):
    """Lockstep: the plant held up five times its lockstep_timeout finds the bridge's DAC
    write in its reader and steps on it, not on the held codes, also when its watchdog's
    tick is served before the write."""
    timeout = 0.2
    graph = make_graph(HOLD, overrides={"plant": {"lockstep_timeout": timeout,
                                                  **AT_REST["plant"]},
                                        "supervisor": {"stall_timeout": 60.0}})
    record(graph, 0.4)
    plant = graph.plant
    graph.remove("plant")
    graph.spin_until(lambda: False, 5 * timeout)
    plant._watchdog()
    graph.resume("plant")
    record(graph, 0.45)
    assert plant.late_commands == 0 and not plant.status.error, plant.status.message
    assert graph.nodes["supervisor"].watchdog.enabled


def test_fault_latches_and_reset_is_refused_while_the_task_is_still_down(make_graph):
    graph = make_graph(HOLD, overrides=FAST_TIMEOUT)
    record(graph, 0.4)
    graph.remove("joint_control")
    record(graph, 0.41)
    supervisor_node = graph.nodes["supervisor"]
    answer = supervisor_node._on_reset(Trigger.Request(), Trigger.Response())
    assert not answer.success and "refused" in answer.message
    assert "motor_command" in answer.message
    assert not supervisor_node.watchdog.enabled
    graph.resume("joint_control")
    record(graph, 0.45)
    assert not supervisor_node.watchdog.enabled          # latched though the task is back
    answer = supervisor_node._on_reset(Trigger.Request(), Trigger.Response())
    assert answer.success and answer.message == "reset accepted"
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
    # The message carries no stamp (0): the fault is dated when it was seen, not at 0 s.
    assert abs(supervisor.fault.time - injected_at) <= 3e-3 + 1e-9, supervisor.fault
    assert first_safe_time(run, injected_at) - injected_at <= 3e-3 + 1e-9
    assert graph.nodes["kinematics"].status.counters["rejected_setpoints"] == 1
    assert stays_safe(run)
    injector.destroy_node()


def test_a_foreign_enable_or_verdict_leaves_the_outputs_safe(make_graph):
    """With the outputs held off by a latched fault, a careless node publishes ``enable:
    true`` and a verdict "enabled" with a token of its own: every later step applies the
    safe state, the supervisor says ``false`` again, and the bridge reports the forgery."""
    from std_msgs.msg import Bool, Header

    from node_support import latched_qos, stamp_from_seconds, stream_qos
    from node_support.core.verdicts import new_token, verdict_frame

    graph = make_graph(HOLD, overrides=AT_REST)
    record(graph, 0.3)
    injector = Node("careless_user", context=graph.context)
    graph.executor.add_node(injector)
    setpoints = injector.create_publisher(JointState, "setpoint", setpoint_qos(True))
    setpoints.publish(JointState(name=["theta", "stiffness"], position=[math.nan, 100.0],
                                 velocity=[0.0, 0.0]))
    record(graph, 0.31)
    supervisor, bridge = graph.nodes["supervisor"], graph.nodes["daq_bridge"]
    assert supervisor.watchdog.fault.source == "setpoint"
    enable = injector.create_publisher(Bool, "enable", latched_qos())
    verdicts = injector.create_publisher(Header, "supervisor/heartbeat",
                                         stream_qos(True, writer=True))
    announced = []
    injector.create_subscription(Bool, "enable", lambda m: announced.append(m.data),
                                 latched_qos(depth=10))
    enable.publish(Bool(data=True))
    for k in range(311, 340):
        # Stamped with the sample the bridge waits on, as the supervisor's would be.
        verdicts.publish(Header(stamp=stamp_from_seconds(graph.board.time),
                                frame_id=verdict_frame(True, new_token())))
        run = record(graph, k * 1e-3 + 1e-3)
        assert all(is_safe(x, u) for x, u in zip(run["x"], run["applied"])), k
    run = record(graph, 0.4)
    assert all(is_safe(x, u) for x, u in zip(run["x"], run["applied"]))
    assert supervisor.foreign_enables == 1 and not supervisor.watchdog.enabled
    assert announced[-1] is False                  # said again after the foreign true
    assert bridge.counters["refused_verdicts"] >= 29
    assert bridge.status.error and "refused a verdict" in bridge.status.message
    injector.destroy_node()


STEP_WHILE_OFF = """
initial: {theta: 0.05, stiffness: 100.0}
segments:
  - duration: 0.33
  - duration: 2.0
    theta: {shape: step, to: 0.3, tau: 0.005}
"""


def _steps_after_enables(graph, until, actions):
    """Step to ``until`` [s]; ``actions``: {time: callable} run once that time is reached.
    The largest change of an applied torque from one step to the next within 20 ms of
    each enable (the bridge's outputs switching on) [N m], one per enable."""
    board, bridge = graph.board, graph.nodes["daq_bridge"]
    previous, was_enabled, enabled_at, largest = board.applied.copy(), False, None, []
    pending = dict(actions)
    while board.time < until - 1e-9:
        for at in [t for t in pending if board.time >= t - 1e-9]:
            pending.pop(at)()
        graph.run_until(board.time + PERIOD, wall_timeout=60.0)
        if bridge.guard.enabled and not was_enabled:
            enabled_at = board.time
            largest.append(0.0)
        was_enabled = bridge.guard.enabled
        if enabled_at is not None and board.time - enabled_at <= 0.020 + 1e-9:
            largest[-1] = max(largest[-1], float(np.max(np.abs(board.applied - previous))))
        previous = board.applied.copy()
    return largest


def test_each_enable_starts_the_dlr_motors_without_a_kick(make_graph):
    """At start-up and after a reset, with the set-point moved 0.25 rad while the outputs
    were off: within 20 ms of each enable no motor torque changes by more than 5 % of
    its range (2 x 1 N m) from one 1 ms step to the next. Without the bumpless transfer
    the first step after the reset jumps to the 1 N m clip."""
    graph = make_graph(STEP_WHILE_OFF, overrides=AT_REST)
    supervisor = graph.nodes["supervisor"]
    injector = Node("fault_injector", context=graph.context)
    graph.executor.add_node(injector)
    setpoints = injector.create_publisher(JointState, "setpoint", setpoint_qos(True))

    def inject():
        setpoints.publish(JointState(name=["theta", "stiffness"], position=[math.nan, 100.0],
                                     velocity=[0.0, 0.0]))

    def reset():
        answer = supervisor._on_reset(Trigger.Request(), Trigger.Response())
        assert answer.success, answer.message

    largest = _steps_after_enables(graph, 0.6, {0.31: inject, 0.45: reset})
    torque_range = 2 * DLR.limits.motor_torque_max
    assert len(largest) == 2, largest                 # the start-up and the reset
    assert max(largest) <= 0.05 * torque_range, largest
    # The motors do move after the reset: toward the new set-point, not held.
    assert supervisor.watchdog.enabled and not is_safe(graph.board.x, graph.board.applied)
    injector.destroy_node()
