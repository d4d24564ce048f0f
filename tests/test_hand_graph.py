"""The UB Hand 3 graph in one process, lockstep: a finger closes within the thesis's
0.36 s, the multiplexed board updates each motor once per 4 ms, the whole hand follows
the grasp sequence, and one kinematics task serves two hands of different sizes.

Tracking bounds for the grasp sequence (config/ub_hand_grasp.yaml): the joint follows
its set-point through the motor PD with the static tension fed forward, each motor
refreshed every 4 ms; the sheath's friction (nu = mu gamma = 0.19-0.24) is not
compensated, and at rest it can hold the tension at the joint anywhere within
exp(-+nu) of the actuator's, about 2 degrees of joint angle on a closed finger (measured
1.8 degrees, a single finger closed through 90 degrees). Asserted: RMS < 2 deg, max < 8 deg
(moving at up to 2.2 rad/s behind a 4 ms update), every tension below the 70 N the
actuators can pull.
"""
import math

import numpy as np
import pytest
import rclpy
import yaml
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState

from node_support import joint_state, setpoint_qos
from ubhand_control.core.hand_kinematics import HandModel
from ubhand_bringup.hand_demo import hand_tracking_summary
from ubhand_control.nodes.kinematics_node import KinematicsNode
from ubhand_description.core.ub_hand import default_hand_file, load_hand

from conftest import ROOT

HAND_CONFIG = ROOT / "config" / "ub_hand.yaml"
DESCRIPTION = load_hand()
FORCE_MAX = DESCRIPTION.actuation["tendon_force_max"]
CLOSE = """
initial: {index_proximal: 0.0, index_medial: 0.0, index_distal: 0.0}
segments:
  - duration: 0.1
  - duration: 0.6
    index_proximal: {shape: step, to: 1.5708, tau: 0.002}
    index_medial: {shape: step, to: 1.5708, tau: 0.002}
    index_distal: {shape: step, to: 1.5708, tau: 0.002}
"""


def test_a_finger_closes_through_90_degrees_within_0_36_s_and_70_n(make_graph):
    graph = make_graph(CLOSE, config=HAND_CONFIG)
    board = graph.board
    joints = ["index_proximal", "index_medial", "index_distal"]
    tensions = [f"{t}_tension" for t in DESCRIPTION.actuator_names]
    times, angles, largest, latched = [], [], 0.0, []
    while board.time < 0.7 - 1e-9:
        graph.run_until(board.time + 1e-3, wall_timeout=60.0)
        out = board.outputs()
        times.append(board.time)
        angles.append([out[j] for j in joints])
        largest = max(largest, max(out[t] for t in tensions))
        latched.append(board.latched_at.copy())
    times, angles = np.array(times), np.array(angles)
    closed = np.all(np.abs(angles - math.pi / 2) < math.radians(3.0), axis=1)
    assert closed.any()
    closing_time = times[np.argmax(closed)] - 0.1
    assert closing_time <= DESCRIPTION.actuation["closing_time"], closing_time
    assert largest <= FORCE_MAX
    assert graph.nodes["supervisor"].watchdog.enabled
    # The multiplexer: every motor takes a new torque exactly every 4th sample once the
    # outputs are enabled (until then the safe state, zero, goes to every slot at once).
    latched = np.array(latched)
    enabled_tick = 20
    for column in latched[enabled_tick:].T:
        ticks = np.unique(column)
        assert len(ticks) > 100 and np.all(np.diff(ticks) == 4)


def test_the_hand_follows_the_grasp_sequence(make_graph, tmp_path):
    grasp = (ROOT / "config" / "ub_hand_grasp.yaml").read_text()
    graph = make_graph(grasp, config=HAND_CONFIG)
    graph.run_until(6.0)
    recording = graph.nodes["recorder"].path
    enabled = graph.nodes["supervisor"].watchdog.enabled
    graph.close()
    assert enabled
    summary = hand_tracking_summary(recording, DESCRIPTION)
    assert summary["duration"] > 5.9 and summary["gaps"] == 0
    assert summary["rms"] < math.radians(2.0), math.degrees(summary["rms"])
    assert summary["max"] < math.radians(8.0), math.degrees(summary["max"])
    assert summary["tension_max"] < FORCE_MAX


def test_fingertips_follow_a_cartesian_manipulation_sequence(make_graph):
    """config/ub_hand_fingertip.yaml through the kinematics task's inverse kinematics:
    bounds, as for the joints, for a fingertip 4 ms behind its target moving at up to
    0.1 m/s: RMS < 5 mm, and back at rest within 2 mm."""
    path = ROOT / "config" / "ub_hand_fingertip.yaml"
    graph = make_graph(path.read_text(), config=HAND_CONFIG,
                       overrides={"kinematics": {"mode": "fingertip"},
                                  "trajectory": {"frame_id": "ub_hand3_palm"}})
    graph.run_until(3.75)
    recording, enabled = graph.nodes["recorder"].path, graph.nodes["supervisor"].watchdog.enabled
    unreachable = graph.nodes["kinematics"].status.counters["unreachable_targets"]
    graph.close()
    assert enabled and unreachable == 0
    summary = hand_tracking_summary(recording, DESCRIPTION)
    assert summary["space"] == "fingertip" and summary["count"] == 2
    assert summary["rms"] < 5e-3 and summary["final"] < 2e-3, summary
    assert summary["tension_max"] < FORCE_MAX


def test_each_tendon_runs_the_controller_its_parameters_name(make_graph):
    """Index tendons on the optimal tension controller, the middle finger's on the
    friction compensator, the rest on the PID, through the first half of the grasp."""
    kinds = ["optimal_tension" if a.startswith("index") else "friction_compensation"
             if a.startswith("middle") else "pid" for a in DESCRIPTION.actuator_names]
    grasp = (ROOT / "config" / "ub_hand_grasp.yaml").read_text()
    graph = make_graph(grasp, config=HAND_CONFIG,
                       overrides={"joint_control": {"hand.actuator_controllers": kinds}})
    graph.run_until(2.5)
    control = graph.nodes["joint_control"]
    assert control.controller.controller.kinds == kinds
    recording, enabled = graph.nodes["recorder"].path, graph.nodes["supervisor"].watchdog.enabled
    graph.close()
    assert enabled
    summary = hand_tracking_summary(recording, DESCRIPTION)
    assert summary["tension_max"] < FORCE_MAX
    assert summary["rms"] < math.radians(5.0), math.degrees(summary["rms"])


def test_one_kinematics_task_drives_two_hands_of_different_sizes(tmp_path):
    data = yaml.safe_load(default_hand_file().read_text())
    for finger in data["fingers"].values():
        for joint in finger["joints"].values():
            joint["dh"][0] *= 0.8
    small = tmp_path / "small_hand.yaml"
    small.write_text(yaml.safe_dump(data, sort_keys=False))
    hands = {"right_": HandModel(load_hand(prefix="right_")),
             "left_": HandModel(load_hand(small, prefix="left_"))}
    target = [0.1346, 0.0317, 0.0499]                  # reachable by both index fingers
    context = Context()
    rclpy.init(context=context)
    try:
        node = KinematicsNode(context=context, parameter_overrides=[
            Parameter("device", value="ub_hand"), Parameter("mode", value="fingertip"),
            Parameter("hand_files", value=["", str(small)]),
            Parameter("hand_prefixes", value=["right_", "left_"])])
        helper = rclpy.create_node("hand_helper", context=context)
        received = []
        helper.create_subscription(JointState, "actuator_setpoint", received.append,
                                   setpoint_qos(False))
        publisher = helper.create_publisher(JointState, "setpoint", setpoint_qos(False))
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        executor.add_node(helper)
        names = [f"{prefix}index_tip_{axis}" for prefix in hands for axis in "xyz"]
        for _ in range(500):
            if received:
                break
            publisher.publish(joint_state(helper, names, position=target * 2,
                                          velocity=[0.0] * 6))
            executor.spin_once(timeout_sec=0.01)
        assert received, "no actuator set-point"
        msg = received[-1]
        assert len(msg.name) == 32
        values = dict(zip(msg.name, zip(msg.position, msg.effort)))
        reached = []
        for prefix, model in hands.items():
            angle = np.array([values[a][0] for a in model.actuator_names])
            tension = np.array([values[a][1] for a in model.actuator_names])
            q = model.joints_from_motors(angle, tension)
            tip, _ = model.fingertip(f"{prefix}index", q)
            assert np.allclose(tip, target, atol=1e-4)
            reached.append(angle)
        assert not np.allclose(reached[0], reached[1], atol=1e-3)   # sizes differ
        assert node.status.counters["rejected_setpoints"] == 0
        executor.shutdown()
        node.destroy_node()
        helper.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)


def test_a_fingertip_target_in_another_frame_is_refused_and_counted():
    context = Context()
    rclpy.init(context=context)
    try:
        node = KinematicsNode(context=context, parameter_overrides=[
            Parameter("device", value="ub_hand"), Parameter("mode", value="fingertip")])
        names = [f"index_tip_{axis}" for axis in "xyz"]
        for frame in ("ub_hand3_palm", "", "world"):
            msg = joint_state(node, names, position=[0.1346, 0.0317, 0.0499])
            msg.header.frame_id = frame
            node._on_hand_setpoint(msg)
        assert node.status.counters["setpoints"] == 2
        assert node.status.counters["rejected_setpoints"] == 1
        assert "frame_id 'world'" in node.status.message
        assert "ub_hand3_palm" in node.status.message
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)


@pytest.mark.parametrize("overrides, words", [
    ({"hand_files": ["", ""], "hand_prefixes": [""]}, ["hand_files", "prefix"]),
    ({"hand_files": ["", ""], "hand_prefixes": ["", ""]}, ["prefix"]),
    ({"hand_files": ["no_such_hand.yaml"]}, ["not found"]),
])
def test_bad_hand_parameters_are_refused_by_name(overrides, words):
    from node_support import ConfigError

    context = Context()
    rclpy.init(context=context)
    try:
        with pytest.raises(ConfigError) as error:
            KinematicsNode(context=context, parameter_overrides=[
                Parameter("device", value="ub_hand"),
                *[Parameter(k, value=v) for k, v in overrides.items()]])
        for word in words:
            assert word in str(error.value)
    finally:
        rclpy.try_shutdown(context=context)


def test_after_a_reset_the_hand_starts_without_a_kick_and_within_70_n(make_graph):
    """The index finger's set-point steps to 90 degrees while a fault holds the outputs
    off; after the reset, within 20 ms no tendon torque changes by more than 5 % of its
    range (2 x 70 N x R) from one step to the next, and no tension reaches 70 N."""
    from rclpy.node import Node
    from std_srvs.srv import Trigger

    from test_supervisor_faults import _steps_after_enables

    graph = make_graph(CLOSE, config=HAND_CONFIG)
    supervisor, board = graph.nodes["supervisor"], graph.board
    injector = Node("fault_injector", context=graph.context)
    graph.executor.add_node(injector)
    setpoints = injector.create_publisher(JointState, "setpoint", setpoint_qos(True))

    def inject():
        setpoints.publish(JointState(name=["index_proximal"], position=[math.nan],
                                     velocity=[0.0]))

    def reset():
        answer = supervisor._on_reset(Trigger.Request(), Trigger.Response())
        assert answer.success, answer.message

    tensions = [f"{t}_tension" for t in DESCRIPTION.actuator_names]
    largest = _steps_after_enables(graph, 0.16, {0.06: inject, 0.13: reset})
    highest = 0.0
    while board.time < 0.3 - 1e-9:
        graph.run_until(board.time + 1e-3, wall_timeout=60.0)
        highest = max(highest, max(board.outputs()[t] for t in tensions))
    torque_range = 2 * FORCE_MAX * DESCRIPTION.actuation["pulley_radius"]
    assert len(largest) == 2, largest                 # the start-up and the reset
    assert max(largest) <= 0.05 * torque_range, largest
    assert highest < FORCE_MAX
    injector.destroy_node()
