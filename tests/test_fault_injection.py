"""Faults injected into the running graphs (in-process, lockstep): each reaches the
device's safe state within 3 ms of the moment it is detectable, and latches.

DLR joint: the safe state holds the least pretension (see test_supervisor_faults.py);
UB Hand: zero torque on every motor. A fault whose detection needs a timeout (a
publisher that dies) is detectable when the timeout runs out; the others at the first
message that shows them.
"""
import math

import numpy as np
import pytest
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Header

from conftest import ROOT
from graph_helpers import PERIOD, record
from node_support import (joint_state, setpoint_qos, stamp_from_seconds,
                                     stream_qos)
from ubhand_description.models import hand as hand_plant
from test_supervisor_faults import AT_REST, HOLD, first_safe_time, stays_safe

HAND_CONFIG = ROOT / "config" / "ub_hand.yaml"
HAND_HOLD = """
initial: {index_proximal: 0.6, index_medial: 0.6, index_distal: 0.4}
segments:
  - duration: 5.0
"""
SAFE_WITHIN = 3e-3 + 1e-9
ZERO = 1.3e-4          # [N m]: one DAC code on the hand's amplifier is 0.12 mN m


def _injector(graph):
    """A node in the graph's context that the graph destroys when it closes: a latched
    message it sent must not outlive the test (graphs of one session share a domain)."""
    node = Node("fault_injector", context=graph.context)
    graph.executor.add_node(node)
    graph.nodes["fault_injector"] = node
    return node


def _inject(graph, message) -> float:
    """Publish a forged sensor message in the bridge's place (through its motor_states
    writer, which hands it to the joint control task too), stamped with the sample the
    bridge would publish next, and return that time [s]. The bridge is held for that
    sample (in lockstep, time waits), since a 1 ms stream keeps only its newest message
    and the bridge's next one would replace the forged one unread."""
    watchdog = graph.nodes["supervisor"].watchdog
    stream = watchdog.streams["motor_states"]
    bridge = graph.nodes["daq_bridge"]
    graph.remove("daq_bridge")
    # The executor may still serve a sample that reached the bridge before it was
    # removed: let it land, then forge the one after it.
    for _ in range(20):
        graph.executor.spin_once(timeout_sec=0.005)
    injected_at = bridge.guard.sample_time + PERIOD
    message.header.stamp = stamp_from_seconds(injected_at)
    heard = stream.count
    bridge.streams.writers["motor_states"].publish(message)
    assert graph.spin_until(lambda: stream.count > heard, 2.0)
    graph.resume("daq_bridge")
    return injected_at


@pytest.mark.parametrize("message, reason", [
    (JointState(name=["theta", "stiffness"], position=[0.1], velocity=[0.0, 0.0]),
     "'position' has 1 values"),
    (JointState(name=["theta", "stiffness"], position=[0.1, 500.0], velocity=[0.0, 0.0]),
     "stiffness set-point"),
    (JointState(name=["theta", "stiffness"], position=[2.0, 100.0], velocity=[0.0, 0.0]),
     "beyond"),
])
def test_a_malformed_or_out_of_range_setpoint_reaches_the_safe_state(make_graph, message,
                                                                    reason):
    graph = make_graph(HOLD, overrides=AT_REST)
    record(graph, 0.3)
    publisher = _injector(graph).create_publisher(JointState, "setpoint", setpoint_qos(True))
    injected_at = graph.board.time
    publisher.publish(message)
    run = record(graph, 0.32)
    fault = graph.nodes["supervisor"].watchdog.fault
    assert fault is not None and fault.source == "setpoint" and reason in fault.reason
    assert first_safe_time(run, injected_at) - injected_at <= SAFE_WITHIN
    assert stays_safe(run)


def test_a_publisher_that_dies_is_caught_by_its_timeout(make_graph):
    graph = make_graph(HOLD, overrides=AT_REST)
    record(graph, 0.3)
    graph.remove("trajectory")
    trajectory_last = graph.nodes["supervisor"].watchdog.streams["setpoint"].last
    run = record(graph, 0.35)
    watchdog = graph.nodes["supervisor"].watchdog
    assert watchdog.fault is not None and watchdog.fault.source == "setpoint"
    detectable = trajectory_last + watchdog.streams["setpoint"].timeout
    assert first_safe_time(run, detectable) - detectable <= SAFE_WITHIN
    assert stays_safe(run)


def test_a_supervisor_that_stops_leaves_the_outputs_safe_not_enabled(make_graph):
    """The supervisor taken out while the outputs are enabled (its enable = true stays
    latched): the bridge sees its heartbeat silent for heartbeat_timeout and writes the
    safe state, and a stale enable does not bring the outputs back."""
    graph = make_graph(HOLD, overrides={**AT_REST, "daq_bridge": {"verdict_timeout": 0.3}})
    record(graph, 0.3)
    supervisor = graph.nodes["supervisor"]
    bridge = graph.nodes["daq_bridge"]
    assert supervisor.watchdog.enabled and bridge.guard.enabled
    graph.remove("supervisor")
    last_beat = bridge.guard.heartbeat_time
    run = record(graph, 0.45)
    assert bridge.counters["heartbeat_timeouts"] == 1 and not bridge.guard.enabled
    # ERROR, and it stays so: the safe state written on every sample since is no
    # "recovery" (it once reset the status to OK on the next good write).
    assert bridge.status.error and "supervisor" in bridge.status.message, bridge.status.message
    detectable = last_beat + bridge.config["heartbeat_timeout"]
    assert first_safe_time(run, detectable) - detectable <= SAFE_WITHIN
    assert stays_safe(run)


def test_a_stuck_encoder_that_shows_a_slack_element_zeroes_both_motors(make_graph):
    """beta's encoder sticks at 0 rad: the measured beta element has no compression
    (eq. (5.3)-(5.4): eps_b = r_m beta - r_j theta < 0 at theta = 0.05 rad). After the
    supervisor's slack_time the outputs go to the safe state, which for a slack element
    is zero on both motors."""
    graph = make_graph(HOLD, overrides=AT_REST)
    record(graph, 0.3)
    graph.board.stick("beta", 0.0)
    stuck_at = graph.board.time
    run = record(graph, 0.45)
    supervisor = graph.nodes["supervisor"]
    fault = supervisor.watchdog.fault
    assert fault is not None and "element beta slack" in fault.reason
    assert fault.time <= stuck_at + supervisor.config["slack_time"] + 2e-3
    zero = [t - PERIOD for t, u in zip(run["t"], run["applied"])
            if t - PERIOD >= fault.time - 1e-9 and np.all(np.abs(u) < 1.3e-4)]
    assert zero and zero[0] - fault.time <= SAFE_WITHIN
    assert np.all(np.abs(run["applied"][-5:]) < 1.3e-4)


MOVE = """
initial: {theta: 0.05, stiffness: 100.0}
segments:
  - duration: 0.3
  - duration: 1.0
    theta: {shape: min_jerk, to: 0.25}
"""


def test_an_encoder_stuck_at_a_plausible_value_is_caught_when_its_motor_is_asked_to_move(
        make_graph):
    """alpha's encoder sticks at the motor's true angle just as a move begins: nothing
    is out of range, but the position controller's command swings (it sees no motion)
    while the reading keeps one count. stuck_time (0.1 s) after the swing passed
    stuck_effort (0.1 N m) the outputs go to the safe state."""
    graph = make_graph(MOVE, overrides=AT_REST)
    record(graph, 0.3)
    supervisor = graph.nodes["supervisor"]
    assert supervisor.watchdog.enabled
    graph.board.stick("alpha", graph.board.outputs()["alpha"])
    stuck_at = graph.board.time
    run = record(graph, 0.6)
    fault = supervisor.watchdog.fault
    assert fault is not None and "alpha encoder stuck" in fault.reason
    # The swing: alpha's torque (as commanded, until the fault) since the encoder stuck.
    torque = run["applied"][:, 0]
    swung = run["t"][np.argmax(np.abs(torque - torque[0]) > 0.1)] - PERIOD
    assert stuck_at < swung < fault.time
    assert fault.time - swung <= supervisor.config["stuck_time"] + 2e-3
    assert first_safe_time(run, fault.time) - fault.time <= SAFE_WITHIN
    assert stays_safe(run)


def test_simulated_time_that_jumps_back_reaches_the_safe_state(make_graph):
    graph = make_graph(HOLD, overrides=AT_REST)
    record(graph, 0.3)
    clock = _injector(graph).create_publisher(Clock, "/clock", 10)
    injected_at = graph.board.time
    clock.publish(Clock(clock=stamp_from_seconds(0.1)))
    run = record(graph, 0.32)
    fault = graph.nodes["supervisor"].watchdog.fault
    assert fault is not None and fault.source == "clock" and "back" in fault.reason
    assert first_safe_time(run, injected_at) - injected_at <= SAFE_WITHIN


def _hand_run(graph, until):
    """Per step: time and the torques the hand plant applied over it."""
    times, applied = [], []
    board = graph.board
    while board.time < until - 1e-9:
        graph.run_until(board.time + PERIOD, wall_timeout=60.0)
        times.append(board.time)
        applied.append(board.applied.copy())
    return np.array(times), np.array(applied)


def _first_zero(times, applied, after):
    for t, torque in zip(times, applied):
        if t - PERIOD >= after - 1e-9 and np.all(np.abs(torque) < ZERO):
            return t - PERIOD
    return math.inf


def test_a_hand_tendon_beyond_70_n_reaches_zero_torque(make_graph):
    graph = make_graph(HAND_HOLD, config=HAND_CONFIG)
    _hand_run(graph, 0.4)
    assert graph.nodes["supervisor"].watchdog.enabled
    injected_at = _inject(graph, joint_state(graph.nodes["supervisor"], ["index_medial_tendon"],
                                             position=[1.0], effort=[80.0]))
    times, applied = _hand_run(graph, 0.42)
    fault = graph.nodes["supervisor"].watchdog.fault
    assert fault is not None and "80.0 N beyond 70 N" in fault.reason
    assert _first_zero(times, applied, injected_at) - injected_at <= SAFE_WITHIN
    assert np.all(np.abs(applied[-5:]) < ZERO)


def test_a_broken_hand_tendon_is_caught_as_slack_and_zeroes_the_hand(make_graph):
    """The plant's index medial tendon snaps while the kinematics task asks it to hold
    the joint (about 7 N): its tension stays at 0, and after the supervisor's
    slack_time (0.1 s) the whole hand goes to zero torque."""
    graph = make_graph(HAND_HOLD, config=HAND_CONFIG)
    _hand_run(graph, 0.5)
    assert graph.nodes["supervisor"].watchdog.enabled
    hand_plant.break_tendon(graph.board.model.params, "index_medial_tendon")
    broken_at = graph.board.time
    times, applied = _hand_run(graph, 0.65)
    supervisor = graph.nodes["supervisor"]
    fault = supervisor.watchdog.fault
    assert fault is not None and "index_medial_tendon slack" in fault.reason
    # Detectable once the tension has stayed below 0.1 N for slack_time.
    detectable = broken_at + supervisor.config["slack_time"]
    assert fault.time <= detectable + 4e-3 + 1e-9          # one 4 ms refresh of the sensor
    assert _first_zero(times, applied, fault.time) - fault.time <= SAFE_WITHIN
    assert np.all(np.abs(applied[-5:]) < ZERO)


def test_a_bridge_that_stops_is_caught_by_the_streams_it_feeds(make_graph):
    """The DAQ bridge (sensor messages and motor writes) stops: motor_states and, with
    it, motor_command fall silent against the streams that go on (the set-points), and
    the supervisor latches the fault. Nothing in the graph can then drive the DAC:
    a real board needs its amplifiers' own watchdog for this case."""
    graph = make_graph(HOLD, overrides=AT_REST)
    record(graph, 0.3)
    # The wall-clock guards made short only now: set so from the start, a machine that is
    # busy stalls the running graph for longer than them (the plant stepped on its own).
    graph.plant.config["lockstep_timeout"] = 0.02
    graph.nodes["supervisor"].config["stall_timeout"] = 0.2
    graph.remove("daq_bridge")
    # The bridge's own last sample, not the supervisor's newest judged one: how far the
    # supervisor has caught up when the bridge stops depends on the machine's load.
    stopped_at = graph.nodes["daq_bridge"].guard.sample_time
    graph.spin_until(lambda: graph.nodes["supervisor"].watchdog.fault is not None, 10.0)
    fault = graph.nodes["supervisor"].watchdog.fault
    assert fault is not None and fault.source in ("motor_states", "motor_command")
    # Judged at the first sample it no longer delivered (its command may have been in
    # flight when it stopped), once a set-point has shown that the graph went on.
    assert fault.time - stopped_at <= 2e-3 + 1e-9 and "stalled" in fault.reason


def test_a_sample_stamped_1000_s_ahead_is_its_own_fault_not_another_streams_silence(
        make_graph):
    """Judged as a sample, a motor_states stamped 1000 s ahead made every other stream
    look silent for 1000 s, and the fault blamed motor_command. It is refused, counted and
    blamed on itself, and the outputs reach the safe state."""
    graph = make_graph(HOLD, overrides=AT_REST)
    record(graph, 0.3)
    supervisor = graph.nodes["supervisor"]
    publisher = _injector(graph).create_publisher(JointState, "motor_states",
                                                  stream_qos(True, writer=True))
    assert graph.spin_until(lambda: publisher.get_subscription_count() >= 2, 5.0)
    injected_at = graph.board.time
    publisher.publish(JointState(
        header=Header(stamp=stamp_from_seconds(injected_at + 1000.0)),
        name=["theta", "alpha", "beta"], position=[0.05, 0.0, 0.0]))
    assert graph.spin_until(lambda: supervisor.future_stamps == 1, 5.0)
    run = record(graph, 0.32)
    fault = supervisor.watchdog.fault
    assert fault.source == "motor_states" and "1000.0" in fault.reason and "ahead" in fault.reason
    assert first_safe_time(run, injected_at) - injected_at <= SAFE_WITHIN
    assert stays_safe(run)
