"""The chain's relay (node_support.relay): what the loop hands it goes into the ring as
the message's wire form, and a message too long for a slot is published by the chain
itself, never dropped; so is one sent once the relay is gone. (tests/test_chain.py runs
the relay process itself.)"""
import os

import rclpy
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState

from node_support import stream_qos
from node_support.core.ring import RingReader
from node_support.relay import StreamRelay


def test_a_relayed_message_enters_the_ring_and_one_too_long_goes_out_directly(context):
    node = rclpy.create_node("relayed", context=context)
    relay = StreamRelay(slots=4, slot_bytes=256)
    try:
        publisher = node.create_publisher(JointState, "motor_states", stream_qos(False, True))
        relayed = relay.take_over(publisher)
        direct = []
        publisher.publish = direct.append
        reader = RingReader(os.dup(relay._ring.fd))
        small = JointState(name=["alpha", "beta"], position=[0.1, 0.2])
        small.header.stamp.sec, small.header.stamp.nanosec = 7, 8
        relayed.publish(small)
        (message,) = reader.take()
        assert deserialize_message(message.data, JointState) == small and direct == []
        large = JointState(name=[f"motor_{k}" for k in range(40)], position=[0.0] * 40)
        relayed.publish(large)
        assert direct == [large] and relay.oversize == 1 and reader.take() == []
        reader.close()
        relay.stop()                    # the relay gone: the chain publishes for itself
        relayed.publish(small)
        assert direct == [large, small]
    finally:
        relay.stop()
        node.destroy_node()
