"""A run's bag reads back with every topic, decodable schemas and no gaps, by the mcap
library and by rosbags (the pure-Python rosbag2 reader, not this project's code)."""
import numpy as np
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.rosbag2 import Reader as BagReader
from rosbags.typesys import Stores, get_typestore

from graph_helpers import record

TRAJECTORY = """
initial: {theta: 0.0, stiffness: 90.0}
segments:
  - duration: 0.4
    theta: {shape: sine, amplitude: 0.05, frequency: 2.0}
"""
EXPECTED_TOPICS = {"/clock", "/board/dac", "/board/inputs", "/motor_states", "/motor_command",
                   "/actuator_setpoint", "/setpoint", "/enable", "/plant/state", "/diagnostics"}


def test_recording_holds_every_topic_decodable_and_gapless(make_graph, tmp_path):
    graph = make_graph(TRAJECTORY)
    record(graph, 0.6)
    recorder = graph.nodes["recorder"]
    path, counts = recorder.path, dict(recorder.counts)
    graph.close()

    with open(path, "rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        header = reader.get_header()
        summary = reader.get_summary()
        topics = {c.topic for c in summary.channels.values()}
        assert header.profile == "ros2"
        assert EXPECTED_TOPICS <= topics
        for schema in summary.schemas.values():
            assert schema.encoding == "ros2msg" and "/msg/" in schema.name
        assert {c.message_encoding for c in summary.channels.values()} == {"cdr"}
        metadata = {m.name: m.metadata for m in reader.iter_metadata()}
        assert "ros__parameters" in metadata["run"]["parameters"]

        decoded, stamps = {}, {"/motor_states": [], "/motor_command": []}
        for _, channel, _, ros_msg in reader.iter_decoded_messages():
            decoded.setdefault(channel.topic, ros_msg)
            if channel.topic in stamps:
                stamps[channel.topic].append(ros_msg.header.stamp.sec
                                             + 1e-9 * ros_msg.header.stamp.nanosec)
    assert EXPECTED_TOPICS <= set(decoded)                 # every schema decodes
    assert list(decoded["/motor_states"].name) == ["theta", "alpha", "beta"]
    for topic, times in stamps.items():
        steps = np.diff(times)
        assert len(times) > 500, topic
        assert np.allclose(steps, 1e-3, atol=1e-7), (topic, steps[np.abs(steps - 1e-3) > 1e-7])
    # Nothing dropped between the recorder's count and the file.
    assert summary.statistics.channel_message_counts[
        next(i for i, c in summary.channels.items() if c.topic == "/board/inputs")] == counts[
        "/board/inputs"]


def test_rosbags_reads_every_message_of_the_bag_with_its_qos(make_graph):
    from conftest import CONFIG
    from ubhand_bringup.lockstep_graph import configured_nodes

    graph = make_graph(TRAJECTORY, nodes=configured_nodes(CONFIG))    # robot_state too
    record(graph, 0.3)
    recorder = graph.nodes["recorder"]
    folder = recorder.folder
    graph.close()
    counts = dict(recorder.counts)
    typestore = get_typestore(Stores.ROS2_JAZZY)
    with BagReader(folder) as reader:
        by_topic = {c.topic: c.msgcount for c in reader.connections}
        assert by_topic == counts
        assert reader.message_count == sum(counts.values())
        read = dict.fromkeys(counts, 0)
        for connection, _, raw in reader.messages():
            typestore.deserialize_cdr(raw, connection.msgtype)
            read[connection.topic] += 1
        assert read == counts
        assert counts["/robot_description"] == 1 and counts["/joint_states"] > 0
        motor_states = next(c for c in reader.connections if c.topic == "/motor_states")
        qos = motor_states.ext.offered_qos_profiles[0]
        # Lockstep streams: reliable and transient-local, as the bridge offers them.
        assert qos.reliability.name == "RELIABLE" and qos.durability.name == "TRANSIENT_LOCAL"
