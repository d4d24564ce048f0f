"""Every node refuses bad parameters at start-up with a message naming the parameter."""
import pytest
import rclpy
from rclpy.context import Context
from rclpy.parameter import Parameter

from daq_bridge.nodes.bridge_node import BridgeNode
from node_support import ConfigError
from supervisor.nodes.recorder_node import RecorderNode
from supervisor.nodes.supervisor_node import SupervisorNode
from tendon_sim.nodes.plant_node import PlantNode
from ubhand_control.nodes.element_identification_node import ElementIdentificationNode
from ubhand_control.nodes.joint_control_node import JointControlNode
from ubhand_control.nodes.kinematics_node import KinematicsNode
from ubhand_control.nodes.robot_state_node import RobotStateNode
from ubhand_control.nodes.trajectory_node import TrajectoryNode

from conftest import ROOT

CHANNELS = str(ROOT / "config" / "dlr_joint_channels.yaml")
TRAJECTORY = str(ROOT / "config" / "dlr_trajectory.yaml")
VALID = {
    PlantNode: {"channel_map": CHANNELS},
    BridgeNode: {"channel_map": CHANNELS},
    JointControlNode: {},
    KinematicsNode: {},
    TrajectoryNode: {"trajectory_file": TRAJECTORY},
    SupervisorNode: {},
    RobotStateNode: {"device": "ub_hand"},
    ElementIdentificationNode: {},
}


@pytest.fixture
def context():
    ctx = Context()
    rclpy.init(context=ctx)
    yield ctx
    rclpy.shutdown(context=ctx)


def start(node_class, context, **parameters):
    node = node_class(context=context, parameter_overrides=[
        Parameter(k, value=v) for k, v in parameters.items()])
    node.destroy_node()


@pytest.mark.parametrize("node_class", list(VALID))
def test_valid_parameters_start_the_node(node_class, context):
    start(node_class, context, **VALID[node_class])


@pytest.mark.parametrize("node_class", list(VALID))
def test_an_unknown_parameter_is_refused_by_name(node_class, context):
    with pytest.raises(ConfigError, match="unknown key.*'no_such_parameter'"):
        start(node_class, context, **VALID[node_class], no_such_parameter=1.0)


@pytest.mark.parametrize("node_class, name, value, expected", [
    (JointControlNode, "actuator_pid.kp", "twenty", "'actuator_pid.kp' = 'twenty' has type str"),
    (JointControlNode, "actuator_pid.kp", -1.0, "'actuator_pid.kp' = -1.0 is out of range"),
    (JointControlNode, "actuator_pid.compensation", "magic",
     "'actuator_pid.compensation' = 'magic' is not allowed"),
    # A group's parameter is validated even while its controller is not the one chosen.
    (JointControlNode, "pendulum_balance.lqr_r", -1.0,
     "'pendulum_balance.lqr_r' = -1.0 is out of range"),
    (PlantNode, "substeps", -1, "'substeps' = -1 is out of range"),
    (PlantNode, "initial_positions", [0.0, 0.0], "'initial_positions' has 2 elements"),
    (BridgeNode, "backend", "usb", "'backend' = 'usb' is not allowed"),
    (KinematicsNode, "period", 0.0, "'period' = 0.0 is out of range"),
    (RobotStateNode, "device", "tendon_rig", "'device' = 'tendon_rig' is not allowed"),
    (ElementIdentificationNode, "window", 40, "'window': 40 is even"),
    (ElementIdentificationNode, "initial", [1.0, 2.0], "'initial': 2 values"),
    (ElementIdentificationNode, "forgetting_factor", 1.5, "'forgetting_factor' = 1.5 is out"),
])
def test_a_wrong_value_is_refused_with_what_was_expected(context, node_class, name, value,
                                                          expected):
    with pytest.raises(ConfigError, match=expected.replace("(", r"\(")):
        start(node_class, context, **{**VALID[node_class], name: value})


def test_a_swing_up_that_would_let_go_before_it_catches_is_refused(context):
    with pytest.raises(ConfigError, match="catch_angle < release_angle"):
        start(JointControlNode, context, controller="pendulum_swing_up", actuators=["v"],
              **{"pendulum_swing_up.catch_angle": 0.6,
                 "pendulum_swing_up.release_angle": 0.3})


def test_a_controller_parameter_without_its_group_is_refused_naming_the_group(context):
    with pytest.raises(ConfigError, match="'kp' is a parameter of the controller group.s. "
                                          "actuator_pid, hand.*'actuator_pid.kp'"):
        start(JointControlNode, context, kp=10.0)


def test_only_the_chosen_controllers_group_is_declared(context):
    node = JointControlNode(context=context, parameter_overrides=[
        Parameter("controller", value="pendulum_balance"), Parameter("actuators", value=["v"])])
    names = set(node.get_parameters_by_prefix(""))
    node.destroy_node()
    assert "pendulum_balance.lqr_r" in names
    assert not any(n.startswith(("actuator_pid.", "hand.", "pendulum_swing_up.")) for n in names)


def test_integral_action_with_setpoint_compensation_is_refused(context):
    with pytest.raises(ConfigError, match="assumes ki = 0"):
        start(JointControlNode, context, **{"actuator_pid.ki": 1.0,
                                            "actuator_pid.compensation": "setpoint"})


@pytest.mark.parametrize("node_class, name", [
    (PlantNode, "channel_map"), (BridgeNode, "channel_map"), (TrajectoryNode, "trajectory_file"),
])
def test_a_missing_file_is_refused_with_its_path(context, node_class, name):
    with pytest.raises(ConfigError, match="not found"):
        start(node_class, context, **{name: "/nonexistent/file.yaml"})


def test_recorder_refuses_a_missing_metadata_file(context, tmp_path):
    with pytest.raises(ConfigError, match="metadata_file"):
        start(RecorderNode, context, output=str(tmp_path / "x.mcap"),
              metadata_file="/nonexistent.yaml")


def test_a_node_started_from_the_command_line_exits_2_with_one_line(tmp_path):
    import os
    import subprocess
    import sys

    result = subprocess.run(
        [sys.executable, "-c", "from ubhand_control.nodes.joint_control_node import main; main()",
         "--ros-args", "-p", "actuator_pid.kp:=-3.0"], capture_output=True, text=True, timeout=60,
        env=os.environ.copy())
    assert result.returncode == 2
    assert "'actuator_pid.kp' = -3.0 is out of range" in result.stderr
    assert "Traceback" not in result.stderr


def test_a_supervisor_stream_that_is_not_a_topic_name_is_refused(context):
    """Found by the property test: empty stream names reached create_subscription."""
    with pytest.raises(ConfigError, match="'streams' entry '' is not a topic name"):
        start(SupervisorNode, context, streams=["", "", "", ""])


@pytest.mark.parametrize("node_class", list(VALID))
def test_a_runtime_change_is_refused_with_the_reason_not_accepted_and_ignored(node_class,
                                                                               context):
    node = node_class(context=context, parameter_overrides=[
        Parameter(k, value=v) for k, v in VALID[node_class].items()])
    try:
        name = "period" if node.has_parameter("period") else next(
            n for n in sorted(node.get_parameters_by_prefix(""))
            if n not in ("use_sim_time", "start_type_description_service")
            and not n.startswith("qos_overrides"))
        before = node.get_parameter(name).value
        changed = not before if isinstance(before, bool) else (
            before * 2 if isinstance(before, (int, float)) else before)
        assert node.describe_parameter(name).read_only      # what tools show
        (result,) = node.set_parameters([Parameter(name, value=changed)])
        assert not result.successful
        assert name in result.reason and "read-only" in result.reason
        assert node.get_parameter(name).value == before
        (sim_time,) = node.set_parameters([Parameter("use_sim_time", value=False)])
        assert sim_time.successful                 # rclpy's own parameter stays settable
    finally:
        node.destroy_node()


def test_kp_set_at_runtime_drives_the_next_commands_and_a_bad_one_is_refused(make_graph):
    """Live tuning through the standard SetParameters service on a running lockstep DLR
    graph. With K_i = K_d = 0 the actuator PID with the set-point compensation (5.39) is
    tau = K_p (alpha_d - alpha) + tau_static (below the 1 N m clip): every command before
    the change satisfies it with K_p = 20, every command after it with K_p = 40."""
    import numpy as np
    from rclpy.node import Node
    from rclpy.parameter_client import AsyncParameterClient
    from sensor_msgs.msg import JointState

    from graph_helpers import record
    from node_support import stream_qos
    from test_supervisor_faults import HOLD

    graph = make_graph(HOLD, overrides={"joint_control": {"actuator_pid.kd": 0.0}})
    observer = Node("tuner", context=graph.context)
    graph.executor.add_node(observer)
    positions, efforts = {}, {}

    def stamp(msg):
        return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec

    observer.create_subscription(
        JointState, "motor_states",
        lambda m: positions.__setitem__(stamp(m), dict(zip(m.name, m.position))),
        stream_qos(True))
    observer.create_subscription(JointState, "motor_command",
                                 lambda m: efforts.__setitem__(stamp(m), list(m.effort)),
                                 stream_qos(True))
    joint_control = graph.nodes["joint_control"]
    described = joint_control.describe_parameter("actuator_pid.kp")
    assert not described.read_only and described.description     # live, and documented
    assert joint_control.describe_parameter("controller").read_only
    client = AsyncParameterClient(observer, "joint_control")

    def set_kp(value):
        assert client.wait_for_services(timeout_sec=10.0)
        future = client.set_parameters([Parameter("actuator_pid.kp", value=value)])
        for _ in range(2000):
            if future.done():
                break
            graph.executor.spin_once(timeout_sec=0.01)
        (result,) = future.result().results
        return result

    def kp_in_commands(after_ns):
        reference = joint_control._reference
        ratios = []
        for t, tau in efforts.items():
            if t <= after_ns or t not in positions:
                continue
            q = np.array([positions[t]["alpha"], positions[t]["beta"]])
            error = reference.position - q
            if np.all(np.abs(error) > 1e-6) and np.all(np.abs(tau) < 1.0):
                ratios.append((np.array(tau) - reference.static_torque) / error)
        return np.array(ratios)

    record(graph, 0.3)
    refused = set_kp(-100.0)
    assert not refused.successful and "'actuator_pid.kp' = -100.0 is out of range" in refused.reason
    changed_at = round(graph.board.time * 1e9)
    before = kp_in_commands(round(0.2e9))
    assert len(before) > 10 and np.allclose(before, 20.0, rtol=1e-6)
    assert set_kp(40.0).successful
    assert joint_control.get_parameter("actuator_pid.kp").value == 40.0
    record(graph, 0.4)
    after = kp_in_commands(changed_at)
    assert len(after) > 10 and np.allclose(after, 40.0, rtol=1e-6)
    observer.destroy_node()
