"""Schema text for MCAP: the .msg file followed by every type it uses, as rosbag2 writes."""
from supervisor.core.msg_definitions import SEPARATOR, full_definition


def test_joint_state_definition_includes_header_and_time():
    text = full_definition("sensor_msgs/msg/JointState")
    assert text.startswith("# This is a message that holds data")
    sections = text.split(SEPARATOR + "\n")
    assert [s.splitlines()[0] for s in sections[1:]] == ["MSG: std_msgs/Header",
                                                         "MSG: builtin_interfaces/Time"]


def test_constants_are_not_taken_for_types():
    text = full_definition("diagnostic_msgs/msg/DiagnosticArray")
    headers = [line for line in text.splitlines() if line.startswith("MSG: ")]
    assert headers == ["MSG: std_msgs/Header", "MSG: diagnostic_msgs/DiagnosticStatus",
                       "MSG: builtin_interfaces/Time", "MSG: diagnostic_msgs/KeyValue"]


def test_decoder_reads_a_message_with_the_generated_schema():
    from mcap_ros2._dynamic import generate_dynamic
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState

    decoders = generate_dynamic("sensor_msgs/msg/JointState",
                                full_definition("sensor_msgs/msg/JointState"))
    msg = JointState(name=["a", "b"], position=[1.5, -2.0])
    msg.header.stamp.sec = 7
    decoded = decoders["sensor_msgs/msg/JointState"](serialize_message(msg))
    assert decoded.name == ["a", "b"] and decoded.position == [1.5, -2.0]
    assert decoded.header.stamp.sec == 7
