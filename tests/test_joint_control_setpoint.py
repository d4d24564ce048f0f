"""The realtime joint control task sends no command before it has a set-point.

Without one it has nothing to follow; were it to answer with its held command, the
supervisor would see ``motor_command`` keep time, enable the outputs, and judge a loop
that drives nothing (in realtime soaks of the hand: every command zero for the 100 ms
after the enable, and a tendon the safe state had let go slack faulted as slack).
"""
from sensor_msgs.msg import JointState

from ubhand_control.nodes.joint_control_node import JointControlNode


def _sample(names, k):
    msg = JointState(name=list(names), position=[0.01] * len(names),
                     velocity=[0.0] * len(names), effort=[0.0] * len(names))
    msg.header.stamp.sec, msg.header.stamp.nanosec = 100, k * 1_000_000
    return msg


def test_no_command_before_the_first_setpoint_then_one_per_sample(context):
    node = JointControlNode(context=context)
    try:
        published = []          # (stamp, names) at each publish: the message is refilled
        node._pub.publish = lambda m: published.append((m.header.stamp.nanosec, list(m.name)))
        controller = node.controller
        for k in range(5):
            node._on_measurement(_sample(controller.measured_names, k))
        assert published == []
        assert node.status.counters["without_setpoint"] == 5
        setpoint = JointState(name=list(controller.reference_names))
        for field in controller.reference_fields:
            setattr(setpoint, field, [0.0] * len(controller.reference_names))
        node._on_setpoint(setpoint)
        assert node.status.counters["rejected_setpoints"] == 0
        for k in range(5, 8):
            node._on_measurement(_sample(controller.measured_names, k))
        assert [stamp for stamp, _ in published] == [5_000_000, 6_000_000, 7_000_000]
        assert all(names == list(node.actuators) for _, names in published)
        assert node.status.counters["without_setpoint"] == 5
    finally:
        node.destroy_node()
