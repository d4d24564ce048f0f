"""Recorder node: every topic of a run into one MCAP file, in the layout rosbag2 writes.

Profile ``ros2``; one schema per message type, encoding ``ros2msg`` with the full
concatenated definition; channels with message encoding ``cdr`` and the publishers'
QoS as ``offered_qos_profiles``; messages stored as received (serialized CDR), log and
publish time = the node's clock at reception (simulated time in lockstep). A metadata
record ``run`` holds the run's parameters file. Topics are discovered as they appear;
the QoS of each subscription matches its publishers (reliable only when all are).

What a crash can lose: messages are gathered into chunks of ``chunk_size`` bytes
(uncompressed) and each finished chunk goes straight to the operating system (the file
is flushed after every message, which costs nothing while a chunk fills), so after a
SIGKILL the file reads, with a streaming reader, up to its
last finished chunk: at most ``chunk_size`` bytes of messages are lost (at the hand
graph's about 0.7 MB/s, 256 KiB is 0.4 s). SIGINT or SIGTERM finish the file (summary
and index). A write that fails (a full disk) stops the recording, reports an ERROR on
``diagnostics`` and leaves everything else running: a recorder never stops the control.
"""
from __future__ import annotations

import datetime
import importlib
from pathlib import Path

from mcap.writer import CompressionType, Writer
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from ..core.msg_definitions import full_definition
from node_support import (ConfigError, Field, StatusReporter, declare_validated,
                            node_options, run_node)

SCHEMA = {
    "output": Field("str", default="", doc="MCAP file; '' = runs/run-<time>.mcap"),
    "topics": Field("str_list", default=[""], doc="topics to record; [''] = all"),
    "discovery_period": Field("float", default=0.25, positive=True, doc="wall [s]"),
    "metadata_file": Field("str", default="", doc="parameters file stored as metadata"),
    "chunk_size": Field("int", default=262144, low=4096,
                        doc="bytes of messages per chunk: the most a SIGKILL can lose"),
}


def message_class(type_name: str):
    """The Python class of ``pkg/msg/Type``."""
    package, _, name = type_name.partition("/msg/")
    return getattr(importlib.import_module(f"{package}.msg"), name)


def _qos_yaml(profiles) -> str:
    entries = []
    for qos in profiles:
        entries.append(f"- history: {int(qos.history)}\n  depth: {qos.depth}\n"
                       f"  reliability: {int(qos.reliability)}\n"
                       f"  durability: {int(qos.durability)}")
    return "\n".join(entries)


class RecorderNode(Node):
    def __init__(self, **kwargs):
        super().__init__("recorder", **node_options(), **kwargs)
        self.config = c = declare_validated(self, SCHEMA)
        stamp = datetime.datetime.now().strftime("%Y%m%d-%H%M%S")
        self.path = Path(c["output"] or f"runs/run-{stamp}.mcap")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._wanted = [t for t in c["topics"] if t]
        metadata = Path(c["metadata_file"]) if c["metadata_file"] else None
        if metadata is not None and not metadata.is_file():
            raise ConfigError(f"node 'recorder' parameters: metadata_file {metadata} not "
                              f"found. Fix: give the parameters file of the run.")
        self._stream = open(self.path, "wb")
        self._writer = Writer(self._stream, chunk_size=c["chunk_size"],
                              compression=CompressionType.ZSTD)
        self._writer.start(profile="ros2", library="tendon-robots recorder")
        if metadata is not None:
            self._writer.add_metadata("run", {"parameters_file": str(metadata),
                                              "parameters": metadata.read_text("utf-8")})
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self.counts: dict[str, int] = {}
        self._recording_subscriptions = []
        self._closed = False
        self.status = StatusReporter(self, "recorder", {"written": 0, "dropped": 0},
                                     hardware_id=str(self.path), warn_prefixes=("dropped",),
                                     clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.status.message = f"recording to {self.path}"
        self.discover()
        self.create_timer(c["discovery_period"], self.discover,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))

    def discover(self) -> None:
        """Subscribe to every new topic that has a publisher."""
        for topic, types in self.get_topic_names_and_types():
            if topic in self._channels or (self._wanted and topic not in self._wanted):
                continue
            publishers = self.get_publishers_info_by_topic(topic)
            if not publishers:
                continue
            self._subscribe(topic, types[0], [p.qos_profile for p in publishers])

    def _subscribe(self, topic: str, type_name: str, offered) -> None:
        if type_name not in self._schemas:
            self._schemas[type_name] = self._writer.register_schema(
                name=type_name, encoding="ros2msg",
                data=full_definition(type_name).encode("utf-8"))
        self._channels[topic] = self._writer.register_channel(
            topic=topic, message_encoding="cdr", schema_id=self._schemas[type_name],
            metadata={"offered_qos_profiles": _qos_yaml(offered)})
        self.counts[topic] = 0
        reliable = all(q.reliability == ReliabilityPolicy.RELIABLE for q in offered)
        latched = all(q.durability == DurabilityPolicy.TRANSIENT_LOCAL for q in offered)
        qos = QoSProfile(
            history=HistoryPolicy.KEEP_LAST, depth=1000,
            reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
            durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)
        self._recording_subscriptions.append(self.create_subscription(
            message_class(type_name), topic, lambda data, topic=topic: self._write(topic, data),
            qos, raw=True))

    def _write(self, topic: str, data: bytes) -> None:
        if self._closed:
            self.status.counters["dropped"] += 1
            return
        now = self.get_clock().now().nanoseconds
        try:
            self._writer.add_message(self._channels[topic], log_time=now, data=data,
                                     publish_time=now, sequence=self.counts[topic])
            # The writer writes only when it finishes a chunk: hand that to the
            # operating system at once (a no-op while the chunk fills).
            self._stream.flush()
        except OSError as error:
            self._fail(error)
            return
        self.counts[topic] += 1
        self.status.counters["written"] += 1

    def _fail(self, error: OSError) -> None:
        """A write failed (a full disk): stop recording, say so, keep the node alive."""
        self._closed = True
        self.status.counters["dropped"] += 1
        self.status.error = True
        self.status.message = (f"recording stopped: writing {self.path} failed: "
                               f"{error.strerror or error}. The file holds what was written "
                               f"before; free space and start a new recording.")
        self.get_logger().error(self.status.message)
        self.status.publish()
        try:
            self._stream.close()
        except OSError:
            pass

    def close(self) -> None:
        """Finish the file (summary and index); later messages are dropped."""
        if not self._closed:
            self._closed = True
            try:
                self._writer.finish()
                self._stream.close()
            except OSError as error:
                self._fail(error)

    def destroy_node(self):
        self.close()
        return super().destroy_node()


def main(args=None):
    run_node(RecorderNode, args)
