"""The 4 ms tasks as one loop (ubhand_bringup.tasks): trajectory and kinematics in one
process, each period's set-point handed to the kinematics task in the same call, both
streams published for the readers outside by the tasks' relay process.

The loop's deadlines are not waited for here: each test runs the period's work
directly, so nothing asserted depends on the wall clock."""
import numpy as np
import pytest
import rclpy
from sensor_msgs.msg import JointState

from conftest import CONFIG, ROOT
from graph_helpers import InProcessNodes, spin_until
from node_support import ConfigError, setpoint_qos
from ubhand_bringup.chain import LOOP_PRIORITY
from ubhand_bringup.tasks import build_tasks

HAND_CONFIG = ROOT / "config" / "ub_hand.yaml"


@pytest.fixture
def tasks(context, monkeypatch):
    """The tasks' nodes built as the ``tasks`` executable builds them, plus an outside
    node (the supervisor's view) in the same executor; stopped whatever happens."""
    monkeypatch.chdir(ROOT)
    graph = InProcessNodes(context)
    executor = graph.executor

    def build(config=CONFIG, overrides=None):
        nodes = build_tasks(overrides, context=context,
                            cli_args=["--ros-args", "--params-file", str(config)])
        # The deadline loop cancels the kinematics task's own timer; here the test is the
        # loop.
        nodes[1].deadline_task.timer.cancel()
        outside = rclpy.create_node("outside", context=context)
        graph.add(*nodes, outside)
        return nodes, outside, executor

    yield build
    graph.stop()


@pytest.mark.parametrize("config", [CONFIG, HAND_CONFIG], ids=["dlr_joint", "ub_hand"])
def test_each_period_the_kinematics_works_on_that_periods_setpoint(tasks, config):
    (trajectory, kinematics), outside, executor = tasks(config)
    task = kinematics.deadline_task
    # Rate-monotonic: the 4 ms loop yields to the 1 ms chain, and its inputs from outside
    # (the impedance mode's motor_states) are served as they come.
    assert task.period == pytest.approx(0.004) and task.priority < LOOP_PRIORITY
    assert task.serve_between
    seen = {"setpoint": [], "actuator_setpoint": []}
    for topic in seen:
        outside.create_subscription(JointState, topic,
                                    lambda msg, topic=topic: seen[topic].append(msg),
                                    setpoint_qos(False))
    setpoints, outputs = [], []
    trajectory.streams.writers["setpoint"].direct_readers.append(
        lambda msg: setpoints.append(dict(zip(msg.name, msg.position))))
    kinematics.streams.writers["actuator_setpoint"].direct_readers.append(
        lambda msg: outputs.append(np.array(msg.position)))
    for k in range(50):
        task.run(k * 0.004)
        # One set-point and its actuator set-point per period, the latter computed from
        # the former: nothing waited for DDS.
        assert len(setpoints) == len(outputs) == k + 1
        taken = taken_setpoint(kinematics)
        assert {name: taken[name] for name in setpoints[-1]} == setpoints[-1]
        assert np.all(np.isfinite(outputs[-1]))
        executor.spin_once(timeout_sec=0.0)
    assert kinematics.status.counters["setpoints"] == 50
    assert kinematics.status.counters["cycles"] == 50
    # The readers outside get both streams from the relay process (its node's name comes
    # with the graph's discovery, which may lag behind the data).
    assert spin_until(executor, lambda: seen["setpoint"] and seen["actuator_setpoint"])
    assert spin_until(executor, lambda: all(
        any(info.node_name == "relay"
            for info in outside.get_publishers_info_by_topic(f"/{topic}")) for topic in seen))


def taken_setpoint(kinematics) -> dict:
    """The set-point the kinematics task holds, by name."""
    if kinematics.config["device"] == "ub_hand":
        return {name: q[hand.joint_names.index(name)]
                for hand, q in zip(kinematics.hands.hands, kinematics._q)
                for name in hand.joint_names}
    return dict(zip(("theta", "stiffness"), kinematics._setpoint["position"]))


def test_one_loop_needs_one_period(tasks):
    with pytest.raises(ConfigError, match="trajectory 'period' 0.002 s and kinematics"):
        tasks(overrides={"trajectory": {"period": 0.002}})
