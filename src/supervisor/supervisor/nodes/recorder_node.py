"""Recorder node: every topic of a run into one rosbag2 bag.

The bag is a folder (``output``, as ``ros2 bag record -o`` names it; default
``runs/run-<time>``) holding ``metadata.yaml`` and ``<name>_0.mcap``
(:mod:`node_support.core.bag`): profile ``ros2``; one schema per message type, encoding
``ros2msg`` with the full concatenated definition; channels with message encoding
``cdr`` and the publishers' complete QoS as ``offered_qos_profiles``; messages stored as
received (serialized CDR), log and publish time = the node's clock at reception
(simulated time in lockstep: once /clock is recorded, the newest /clock message recorded,
which is what the node's clock was set to). A metadata record ``run`` holds the run's parameters
file. Topics are discovered as they appear; the QoS of each subscription matches its
publishers (reliable only when all are). An existing output is never overwritten: the
node refuses to start.

What a crash can lose: a chunk is closed when it holds ``chunk_size`` bytes or has been
open for ``chunk_period`` seconds (wall), and goes straight to the operating system, with
``metadata.yaml`` refreshed; so after a SIGKILL at most ``chunk_period`` of messages is
lost. Such a file has no summary: ``recorder --recover BAG`` rewrites it complete (and
its ``metadata.yaml``) from what it holds. SIGINT or SIGTERM finish the bag. A write that
fails (a full disk) stops the recording, reports an ERROR on ``diagnostics`` and leaves
everything else running: a recorder never stops the control.
"""
from __future__ import annotations

import datetime
import importlib
import struct
import sys
import time
from pathlib import Path

from mcap.writer import CompressionType, Writer
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from node_support import (ConfigError, Field, StatusReporter, clock_nanoseconds,
                          declare_validated, node_options, run_node)
from node_support.core.bag import BagInfo, Topic, mcap_name, qos_profile, qos_yaml

from ..core.bag_recovery import recover
from ..core.msg_definitions import full_definition

SCHEMA = {
    "output": Field("str", default="", doc="bag folder to create; '' = runs/run-<time>"),
    "topics": Field("str_list", default=[""], doc="topics to record; [''] = all"),
    "discovery_period": Field("float", default=0.25, positive=True, doc="wall [s]"),
    "metadata_file": Field("str", default="", doc="parameters file stored as metadata"),
    "chunk_size": Field("int", default=262144, low=4096,
                        doc="bytes of messages after which a chunk is closed"),
    "chunk_period": Field("float", default=0.5, positive=True,
                          doc="wall seconds after which a chunk is closed: the most a "
                              "SIGKILL can lose [s]"),
}

# /clock on the wire: the 4-byte encapsulation header, then builtin_interfaces/Time.
CLOCK_TYPE = "rosgraph_msgs/msg/Clock"
_CLOCK_STAMP = struct.Struct("<iI")


def message_class(type_name: str):
    """The Python class of ``pkg/msg/Type``."""
    package, _, name = type_name.partition("/msg/")
    return getattr(importlib.import_module(f"{package}.msg"), name)


def offered_profile(qos) -> dict:
    """A discovered publisher's QoS as rosbag2 records it (discovery carries no history:
    it reads ``unknown``, depth 0, as in rosbag2's own recordings)."""
    return qos_profile(qos.history.name.lower(), qos.depth, qos.reliability.name.lower(),
                       qos.durability.name.lower())


def bag_folder(output: str) -> Path:
    """The bag folder for the ``output`` parameter.

    Raises
    ------
    ConfigError
        When it exists (a recording is never overwritten) or cannot be created.
    """
    stamp = datetime.datetime.now().strftime("%Y%m%d-%H%M%S")
    folder = Path(output or f"runs/run-{stamp}")
    if folder.exists():
        raise ConfigError(f"node 'recorder' parameters: output {folder} exists; a recording "
                          f"never overwrites another. Fix: give a new output name, or move "
                          f"{folder} away.")
    try:
        folder.mkdir(parents=True)
    except OSError as error:
        raise ConfigError(f"node 'recorder' parameters: output {folder} cannot be created "
                          f"({error.strerror or error}). Fix: give a writable path.") from None
    return folder


class RecorderNode(Node):
    def __init__(self, **kwargs):
        super().__init__("recorder", **node_options(), **kwargs)
        self.config = c = declare_validated(self, SCHEMA)
        self._wanted = [t for t in c["topics"] if t]
        metadata = Path(c["metadata_file"]) if c["metadata_file"] else None
        if metadata is not None and not metadata.is_file():
            raise ConfigError(f"node 'recorder' parameters: metadata_file {metadata} not "
                              f"found. Fix: give the parameters file of the run.")
        self.folder = bag_folder(c["output"])
        self.path = self.folder / mcap_name(self.folder)
        self.bag = BagInfo(self.folder, custom_data={
            "parameters_file": str(metadata) if metadata is not None else ""})
        self._stream = open(self.path, "wb")
        self._writer = Writer(self._stream, chunk_size=c["chunk_size"],
                              compression=CompressionType.ZSTD)
        self._writer.start(profile="ros2", library="tendon-robots recorder")
        if metadata is not None:
            self._writer.add_metadata("run", {"parameters_file": str(metadata),
                                              "parameters": metadata.read_text("utf-8")})
        self.bag.write()
        self._topics: dict[str, Topic] = {}
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self.counts: dict[str, int] = {}
        self._recording_subscriptions = []
        self._closed = False
        # Every message is stamped with the node's clock. Read through rclpy that costs
        # 2 us a message, a sixth of a write; on simulated time it changes only with a
        # /clock message, which this node records as well (in one process both of its
        # /clock readers are served before any message published after it), and on the
        # system clock it is time.time_ns(). use_sim_time is read once, at start.
        self._sim_time = bool(self.get_parameter("use_sim_time").value)
        self._recorded_clock_ns: int | None = None
        wall = Clock(clock_type=ClockType.STEADY_TIME)
        self.status = StatusReporter(self, "recorder", {"written": 0, "dropped": 0},
                                     hardware_id=str(self.folder), warn_prefixes=("dropped",),
                                     clock=wall)
        self.status.message = f"recording to {self.folder}"
        self.discover()
        self.create_timer(c["discovery_period"], self.discover, clock=wall)
        self.create_timer(c["chunk_period"], self._close_chunk, clock=wall)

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
        profiles = [offered_profile(q) for q in offered]
        self._channels[topic] = self._writer.register_channel(
            topic=topic, message_encoding="cdr", schema_id=self._schemas[type_name],
            metadata={"offered_qos_profiles": qos_yaml(profiles)})
        self._topics[topic] = Topic(topic, type_name, profiles)
        self.bag.topics.append(self._topics[topic])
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
        now = self._clock_now(topic, data)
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
        self._topics[topic].count += 1
        self.bag.saw(now)
        self.status.counters["written"] += 1

    def _clock_now(self, topic: str, data: bytes) -> int:
        """The node's clock [ns] as message ``data`` of ``topic`` is received."""
        if not self._sim_time:
            return time.time_ns()
        if (topic == "/clock" and self._topics[topic].type == CLOCK_TYPE
                and len(data) >= 4 + _CLOCK_STAMP.size):
            sec, nanosec = _CLOCK_STAMP.unpack_from(data, 4)
            self._recorded_clock_ns = sec * 1_000_000_000 + nanosec
        if self._recorded_clock_ns is None:
            return clock_nanoseconds(self.get_clock())
        return self._recorded_clock_ns

    def _close_chunk(self) -> None:
        """Close the open chunk and refresh metadata.yaml: what a SIGKILL can lose is
        what came since."""
        if self._closed:
            return
        try:
            self._writer.flush()
            self.bag.write()
        except OSError as error:
            self._fail(error)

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
                self.bag.write()
            except OSError as error:
                self._fail(error)

    def destroy_node(self):
        self.close()
        return super().destroy_node()


def main(args=None):
    """``recorder [--ros-args ...]`` records; ``recorder --recover BAG`` rewrites a bag
    whose recorder was killed."""
    argv = sys.argv[1:] if args is None else list(args)
    if argv[:1] == ["--recover"]:
        if len(argv) != 2:
            print("usage: recorder --recover BAG_FOLDER", file=sys.stderr)
            sys.exit(2)
        try:
            result = recover(argv[1])
        except FileNotFoundError as error:
            print(f"error: {error}. Fix: give the bag folder the recorder wrote.",
                  file=sys.stderr)
            sys.exit(2)
        end = "" if result.end_ns is None else f", up to t = {result.end_ns * 1e-9:.3f} s"
        cut = f" (the file ended in a partial record: {result.stopped})" if result.stopped else ""
        print(f"{argv[1]}: {result.messages} messages recovered{end}{cut}")
        return
    run_node(RecorderNode, args)
