"""The JointState wire form the chain hands its relay (core.cdr), read back by two
decoders this project did not write: rclpy's (the one every ROS reader of the topic
uses) and rosbags' (the one rosbag2 tools use)."""
import array

from hypothesis import given, settings, strategies as st
from rclpy.serialization import deserialize_message
from rosbags.typesys import Stores, get_typestore
from sensor_msgs.msg import JointState

from node_support.core.cdr import JointStateEncoder

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
# ROS strings end at their first NUL (rclpy's own conversion stops there too).
text = st.text(alphabet=st.characters(blacklist_characters="\x00"), max_size=12)
names = st.lists(text, max_size=6)
values = st.lists(st.floats(allow_nan=False, width=64), max_size=6)


@settings(max_examples=60, deadline=None)
@given(names=names, position=values, velocity=values, effort=values,
       frame_id=text, sec=st.integers(0, 2**31 - 1),
       nanosec=st.integers(0, 999_999_999))
def test_both_decoders_read_back_what_was_encoded(names, position, velocity, effort,
                                                   frame_id, sec, nanosec):
    encoder = JointStateEncoder()
    for _ in range(2):                  # the second time from the kept layout
        data = encoder.encode(sec, nanosec, frame_id, names, array.array("d", position),
                              array.array("d", velocity), array.array("d", effort))
        message = deserialize_message(data, JointState)
        assert (message.header.stamp.sec, message.header.stamp.nanosec) == (sec, nanosec)
        assert message.header.frame_id == frame_id and list(message.name) == names
        assert (list(message.position), list(message.velocity), list(message.effort)) == (
            position, velocity, effort)
        other = TYPESTORE.deserialize_cdr(data, "sensor_msgs/msg/JointState")
        assert list(other.name) == names and other.header.frame_id == frame_id
        assert (list(other.position), list(other.velocity), list(other.effort)) == (
            position, velocity, effort)


def test_a_message_whose_layout_changes_is_laid_out_anew():
    encoder = JointStateEncoder()
    first = encoder.encode(1, 2, "", ["alpha", "beta"], array.array("d", [1.0, 2.0]),
                           array.array("d"), array.array("d", [3.0, 4.0]))
    second = encoder.encode(1, 2, "", ["theta"], array.array("d", [5.0]),
                            array.array("d", [6.0]), array.array("d"))
    assert list(deserialize_message(first, JointState).effort) == [3.0, 4.0]
    message = deserialize_message(second, JointState)
    assert list(message.name) == ["theta"] and list(message.velocity) == [6.0]
