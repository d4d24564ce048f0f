"""What rviz and robot_state_publisher get from a running graph: ``robot_description``
(latched, a URDF that urdf_parser_py reads) and ``joint_states`` named by that URDF's
joints, measured where the device measures them and estimated where it does not.

The hand measures motor angles and tensions, not joint angles. Its joints come from
eq. (2.2) with the tendon's stretch removed; the readings are multiplexed, each motor
read once every 4 ms, so a moving finger's estimate may lag by up to one 4 ms cycle:
|error| <= 4 ms x |joint rate| + the at-rest error. At rest the error is the sensors':
one encoder count on the 6 mm pulley over the hinge radius, and the sheath, which holds
up to exp(-+nu) of the actuator's tension at the joint (the stretch it leaves
unmodelled: T (1 - exp(-nu)) / k of tendon length) -- both well under 0.5 degree here.
"""
import math

import numpy as np
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from urdf_parser_py.urdf import URDF

from node_support import latched_qos, stamp_nanoseconds, stream_qos
from ubhand_bringup.lockstep_graph import configured_nodes
from ubhand_description.core.dlr_joint import load_dlr_joint

from conftest import ROOT
from test_hand_graph import CLOSE              # the index closes through 90 degrees

HAND_CONFIG = ROOT / "config" / "ub_hand.yaml"
DLR_STEP = """
initial: {theta: 0.0, stiffness: 20.0}
segments:
  - duration: 0.3
    theta: {shape: step, to: 0.3, tau: 0.02}
"""
MS = 1_000_000
AT_REST = math.radians(0.5)


def _run_watching(graph, until: float):
    """Run ``graph`` to ``until`` [s] with a reader of ``joint_states`` and
    ``motor_states``, keeping the plant's true outputs of each ms; then read
    ``robot_description`` as a reader that joins late does."""
    probe = Node("probe", context=graph.context)
    states, readings, truth, described = [], {}, {}, []
    probe.create_subscription(
        JointState, "joint_states",
        lambda m: states.append((stamp_nanoseconds(m.header.stamp), list(m.name),
                                 np.array(m.position))), stream_qos(True))
    probe.create_subscription(
        JointState, "motor_states",
        lambda m: readings.setdefault(stamp_nanoseconds(m.header.stamp),
                                      dict(zip(m.name, m.position))), stream_qos(True))
    graph.executor.add_node(probe)
    board = graph.board
    while board.time < until - 1e-9:
        graph.run_until(board.time + 1e-3, wall_timeout=60.0)
        truth[round(board.time * 1e3) * MS] = board.outputs()
    graph.spin_until(lambda: states and states[-1][0] >= (until - 0.004) * 1e9, 10.0)
    probe.create_subscription(String, "robot_description",
                              lambda m: described.append(m.data), latched_qos())
    assert graph.spin_until(lambda: described, 10.0), "no robot_description for a late reader"
    # The plant may have stepped on while the probe waited: judge only what was watched.
    watched = [s for s in states if s[0] in truth]
    return watched, readings, truth, URDF.from_xml_string(described[0])


def _moving_joints(robot: URDF) -> set:
    return {j.name for j in robot.joints if j.type in ("revolute", "continuous")
            and j.mimic is None}


def test_the_hand_s_joint_states_are_its_urdf_joints_estimated_from_the_motors(make_graph):
    graph = make_graph(CLOSE, config=HAND_CONFIG, nodes=configured_nodes(HAND_CONFIG))
    states, _, truth, robot = _run_watching(graph, 0.7)
    assert robot.name == "ub_hand3"
    names = states[0][1]
    assert set(names) == _moving_joints(robot)      # the mimic joints are the URDF's work
    stamps = np.array([s for s, _, _ in states])
    assert np.all(np.diff(stamps) == 4 * MS)         # config: every 4 ms of readings
    true = np.array([[truth[s][n] for n in names] for s in stamps])
    estimated = np.array([p for _, _, p in states])
    rate = np.abs(np.gradient(true, stamps * 1e-9, axis=0))
    error = np.abs(estimated - true)
    assert np.all(error <= 0.004 * rate + AT_REST), np.max(error - 0.004 * rate)
    index = names.index("index_proximal")
    assert true[-1, index] > math.radians(80)         # the finger did close
    assert error[-1, index] < AT_REST


def test_the_dlr_joint_s_joint_states_are_its_readings_every_4_ms(make_graph):
    graph = make_graph(DLR_STEP, nodes=configured_nodes(ROOT / "config" / "dlr_joint.yaml"))
    states, readings, _, robot = _run_watching(graph, 0.3)
    assert _moving_joints(robot) == {"theta", "alpha", "beta"}
    theta = next(j for j in robot.joints if j.name == "theta")
    limit = load_dlr_joint().limits.theta_max
    assert (theta.limit.lower, theta.limit.upper) == (-limit, limit)
    stamps = [s for s, _, _ in states]
    assert np.all(np.diff(stamps) == 4 * MS)
    for stamp, names, position in states:
        reading = readings[stamp]
        assert list(position) == [reading[n] for n in names]
    assert states[-1][2][0] > 0.25                    # theta followed its 0.3 rad step
