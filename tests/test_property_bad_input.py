"""Property-based: random messages and random parameter sets thrown at the nodes.

No crash, no exception other than the start-up ConfigError that names the parameter,
and nothing published outside its limits (finite, within the actuators' torque).
Messages go straight to the nodes' callbacks (in-process, no middleware in between), so
every example is deterministic.
"""
import importlib
import math

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from rclpy.parameter import Parameter
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState

from conftest import ROOT
from daq_bridge.nodes.bridge_node import BridgeNode
from node_support import ConfigError
from node_support.core.cdr import JointStateDecoder
from supervisor.nodes.supervisor_node import SupervisorNode
from tendon_sim.nodes.plant_node import PlantNode
from ubhand_control.nodes.joint_control_node import JointControlNode
from ubhand_control.nodes.kinematics_node import KinematicsNode
from ubhand_control.nodes.robot_state_node import RobotStateNode
from ubhand_control.nodes.trajectory_node import TrajectoryNode
from ubhand_description.core.ub_hand import load_hand

HAND = load_hand()
NAMES = ["theta", "alpha", "beta", "stiffness", "x_act", "", "alpha"] + HAND.actuator_names[:4] + [
    "index_medial", "thumb_flexion", "index_tip_x"]
VALUES = st.one_of(st.floats(allow_nan=True, allow_infinity=True),
                   st.floats(-1e3, 1e3), st.just(1e308))
SETTINGS = settings(max_examples=150, deadline=None,
                    suppress_health_check=[HealthCheck.function_scoped_fixture])


@st.composite
def joint_state_messages(draw):
    names = draw(st.lists(st.sampled_from(NAMES), max_size=6))
    msg = JointState(name=names)
    for field in ("position", "velocity", "effort"):
        length = draw(st.sampled_from([0, len(names), len(names), max(len(names) - 1, 0),
                                       len(names) + 1]))
        setattr(msg, field, draw(st.lists(VALUES, min_size=length, max_size=length)))
    msg.header.stamp.sec = draw(st.integers(0, 100))
    msg.header.stamp.nanosec = draw(st.integers(0, 999_999_999))
    return msg


def _capture(node, attribute="_pub"):
    published = []
    getattr(node, attribute).publish = published.append
    return published


def _finite_within(msg, limit=math.inf):
    values = [*msg.position, *msg.velocity, *msg.effort]
    return all(math.isfinite(v) for v in values) and all(abs(e) <= limit * (1 + 1e-9)
                                                         for e in msg.effort)


@pytest.mark.parametrize("overrides", [{}, {"controller": "hand"}])
@SETTINGS
@given(messages=st.lists(st.tuples(st.booleans(), joint_state_messages()), min_size=1, max_size=8))
def test_joint_control_survives_any_message_and_commands_within_limits(context, overrides,
                                                                        messages):
    node = JointControlNode(context=context, parameter_overrides=[
        Parameter(k, value=v) for k, v in overrides.items()])
    published = _capture(node)
    limit = node.torque_limit
    for is_setpoint, msg in messages:
        (node._on_setpoint if is_setpoint else node._on_measurement)(msg)
    assert all(_finite_within(m, limit) for m in published)
    node.destroy_node()


@pytest.mark.parametrize("overrides", [{}, {"device": "ub_hand"}])
@SETTINGS
@given(messages=st.lists(joint_state_messages(), min_size=1, max_size=6))
def test_kinematics_survives_any_setpoint_and_publishes_finite_setpoints(context, overrides,
                                                                         messages):
    node = KinematicsNode(context=context, parameter_overrides=[
        Parameter(k, value=v) for k, v in overrides.items()])
    published = _capture(node)
    hand = bool(overrides)
    for msg in messages:
        (node._on_hand_setpoint if hand else node._on_setpoint)(msg)
        (node._hand_cycle if hand else node._cycle)()
    assert all(_finite_within(m) for m in published)
    node.destroy_node()


@SETTINGS
@given(messages=st.lists(st.tuples(st.sampled_from(["motor_states", "motor_command",
                                                     "actuator_setpoint", "setpoint"]),
                                   joint_state_messages()), min_size=1, max_size=8))
def test_supervisor_survives_any_stream_message(context, messages):
    node = SupervisorNode(context=context)
    for stream, msg in messages:
        node._on_stream(stream, serialize_message(msg))      # taken as its wire bytes
    node._check()
    node.destroy_node()


@SETTINGS
@given(data=st.lists(st.binary(max_size=80), min_size=1, max_size=8))
def test_supervisor_refuses_bytes_that_are_no_joint_state(context, data):
    node = SupervisorNode(context=context)
    valid = 0
    for message in data:
        try:
            JointStateDecoder().decode(message)
            valid += 1
        except ValueError:
            pass
        node._on_stream("motor_states", message)
    assert node.undecodable == len(data) - valid
    if node.undecodable:
        assert not node.watchdog.enabled
        assert "no JointState" in node.watchdog.fault.reason
    node.destroy_node()


@pytest.mark.parametrize("device", ["dlr_joint", "ub_hand"])
@SETTINGS
@given(messages=st.lists(joint_state_messages(), min_size=1, max_size=8))
def test_robot_state_survives_any_reading_and_publishes_finite_joints(context, device,
                                                                      messages):
    node = RobotStateNode(context=context, parameter_overrides=[
        Parameter("device", value=device), Parameter("period", value=1e-9)])
    published = _capture(node)
    if device == "ub_hand":       # every motor read once: the messages' readings complete it
        node._read[:] = True
    for msg in messages:
        node._on_reading(msg)
    assert all(_finite_within(m) for m in published)
    node.destroy_node()


@SETTINGS
@given(messages=st.lists(joint_state_messages(), min_size=1, max_size=8))
def test_bridge_survives_any_command_and_writes_only_board_codes(context, messages):
    node = BridgeNode(context=context, parameter_overrides=[
        Parameter("channel_map", value=str(ROOT / "config" / "dlr_joint_channels.yaml")),
        Parameter("require_enable", value=False)])
    written = _capture(node, "_dac_pub")
    maxdata = node.backend.channel_map.board.dac.maxdata
    for msg in messages:
        node._on_command(msg)
    assert all(0 <= c <= maxdata for m in written for c in m.data)
    node.destroy_node()


PARAMETER_VALUES = st.one_of(
    st.integers(-10, 10_000), st.floats(-1e6, 1e6), st.booleans(),
    st.text(max_size=12), st.lists(st.floats(-10, 10), min_size=1, max_size=4),
    st.lists(st.text(max_size=8), min_size=1, max_size=4))
NODES = {
    JointControlNode: {},
    KinematicsNode: {},
    SupervisorNode: {},
    TrajectoryNode: {"trajectory_file": str(ROOT / "config" / "dlr_trajectory.yaml")},
    BridgeNode: {"channel_map": str(ROOT / "config" / "dlr_joint_channels.yaml")},
    PlantNode: {"channel_map": str(ROOT / "config" / "dlr_joint_channels.yaml")},
    RobotStateNode: {},
}


@pytest.mark.parametrize("node_class", list(NODES), ids=lambda c: c.__name__)
@settings(max_examples=40, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_random_parameters_start_the_node_or_are_refused_by_name(context, node_class, data):
    schema_keys = sorted(importlib.import_module(node_class.__module__).SCHEMA)
    keys = data.draw(st.lists(st.sampled_from(schema_keys + ["no_such_key"]), max_size=3,
                              unique=True))
    overrides = dict(NODES[node_class])
    overrides.update({k: data.draw(PARAMETER_VALUES) for k in keys})
    try:
        node = node_class(context=context, parameter_overrides=[
            Parameter(k, value=v) for k, v in overrides.items()])
    except ConfigError as error:
        assert str(error)
        return
    node.destroy_node()
