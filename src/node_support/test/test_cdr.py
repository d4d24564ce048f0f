"""The JointState wire form the chain hands its relay (core.cdr), read back by two
decoders this project did not write: rclpy's (the one every ROS reader of the topic
uses) and rosbags' (the one rosbag2 tools use); and the decoder the supervisor takes
its streams with, reading what rclpy's own serializer wrote."""
import array

import pytest

from hypothesis import given, settings, strategies as st
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.typesys import Stores, get_typestore
from sensor_msgs.msg import JointState

from node_support.core.cdr import JointStateDecoder, JointStateEncoder

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
# ROS strings end at their first NUL (rclpy's own conversion stops there too).
text = st.text(alphabet=st.characters(blacklist_characters="\x00",
                                      blacklist_categories=("Cs",)), max_size=12)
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


def _serialized(frame_id, names, position, velocity, effort, sec=0, nanosec=0) -> bytes:
    message = JointState(name=names, position=position, velocity=velocity, effort=effort)
    message.header.frame_id = frame_id
    message.header.stamp.sec, message.header.stamp.nanosec = sec, nanosec
    return bytes(serialize_message(message))


@settings(max_examples=80, deadline=None)
@given(names=names, position=values, velocity=values, effort=values, frame_id=text,
       sec=st.integers(0, 2**31 - 1), nanosec=st.integers(0, 999_999_999))
def test_the_decoder_reads_what_rclpy_serialized_and_nothing_cut_short(
        names, position, velocity, effort, frame_id, sec, nanosec):
    data = _serialized(frame_id, names, position, velocity, effort, sec, nanosec)
    decoded = JointStateDecoder().decode(data)
    assert decoded.stamp == sec * 10**9 + nanosec and decoded.frame_id == frame_id
    assert (list(decoded.name), list(decoded.position), list(decoded.velocity),
            list(decoded.effort)) == (names, position, velocity, effort)
    # Cut anywhere, the bytes either decode to the same content (only the padding rclpy
    # appends was cut) or are refused: never a shorter or shifted message.
    for length in range(len(data)):
        try:
            assert JointStateDecoder().decode(data[:length]) == decoded
        except ValueError:
            pass


def test_one_decoder_follows_a_stream_whose_names_change():
    decoder = JointStateDecoder()
    first = _serialized("", ["alpha", "beta"], [1.0, 2.0], [], [3.0, 4.0])
    second = _serialized("", ["alphabet"], [5.0], [6.0], [])
    for data, names, position in ((first, ("alpha", "beta"), (1.0, 2.0)),
                                  (second, ("alphabet",), (5.0,)),
                                  (first, ("alpha", "beta"), (1.0, 2.0))):
        decoded = decoder.decode(data)
        assert decoded.name == names and decoded.position == position


@pytest.mark.parametrize("data, why", [
    (b"", "not a little-endian CDR"),
    (b"\x00\x00\x00\x00" + bytes(40), "not a little-endian CDR"),      # big-endian
    (b"\x00\x01\x00\x00" + bytes(8) + b"\xff\x00\x00\x00" + bytes(24), "terminating NUL")])
def test_bytes_that_are_no_joint_state_are_refused_with_the_reason(data, why):
    with pytest.raises(ValueError, match=why):
        JointStateDecoder().decode(data)
