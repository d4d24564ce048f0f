"""The chain's outside streams published by a process of their own, so that the 1 ms loop
never waits on DDS.

A DDS publish here goes through a lock in shared memory that the readers' processes
take too (Fast DDS's shared-memory port: ``perf record -e sched:sched_switch`` on the
realtime graph showed the chain's loop thread blocked there 77 times a second, for up
to 6 ms, by threads of the supervisor and the recorder that the scheduler had put
aside), and rclpy holds the GIL while it waits, so no thread of the chain's process can
publish for it. :class:`StreamRelay` takes over chosen publishers of the chain's nodes
(its 1 ms streams and its status reports): each message is encoded to its wire form (a
``JointState`` by :mod:`.core.cdr`, about 5 us; anything else by rclpy's serializer,
about 120) into a ring in shared memory (:mod:`.core.ring`; never waits), and a child
process (node ``chain_relay`` for the chain, ``tasks_relay`` for the 4 ms tasks) publishes
the bytes with the publisher's own topic and QoS.
Stamps are the chain's: a reader judges the samples by them, not by when they come. A
message longer than a ring slot, or one sent once the relay is gone, is published by
the chain itself (:attr:`StreamRelay.oversize` counts the former): nothing is dropped.
The child ends with the chain (:meth:`StreamRelay.stop`, or when it sees its parent
gone); its ``diagnostics`` report what it relayed and what the ring lost.
"""
from __future__ import annotations

import atexit
import gc
import json
import os
import select
import signal
import subprocess
import sys
import time

from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState

from .core.cdr import JointStateEncoder
from .core.ring import RingReader, RingWriter

RING_SLOTS = 1024          # 0.4 s of the chain's streams: the relay may be kept that long
SLOT_BYTES = 4096          # the UB Hand's 16-motor motor_states serializes to under 1 kB
PARENT_CHECK = 0.1         # [s]: how often the relay looks whether the chain is still there
READY_WAIT = 5.0           # [s] the relay waits for its readers before it says it is ready
START_TIMEOUT = 30.0       # [s] the chain waits for that (a Python process with rclpy)


class RelayedPublisher:
    """Stands in for a publisher whose messages the relay process publishes;
    ``fallback`` (the publisher itself) takes those too long for a slot."""

    def __init__(self, relay: "StreamRelay", channel: int, fallback):
        self._relay, self._channel, self._fallback = relay, channel, fallback
        self._encoder = JointStateEncoder() if fallback.msg_type is JointState else None

    @property
    def fallback(self):
        return self._fallback

    def publish(self, msg) -> None:
        if self._encoder is not None:
            stamp = msg.header.stamp
            data = self._encoder.encode(stamp.sec, stamp.nanosec, msg.header.frame_id,
                                        msg.name, msg.position, msg.velocity, msg.effort)
        else:
            data = serialize_message(msg)
        if not self._relay.send(self._channel, data):
            self._fallback.publish(msg)


class StreamRelay:
    """The chain's side: :meth:`take_over` the chain's outside stream writers, then
    :meth:`start` the relay process; :meth:`stop` ends it (also at exit)."""

    def __init__(self, name: str = "chain_relay", slots: int = RING_SLOTS,
                 slot_bytes: int = SLOT_BYTES):
        self.name = name
        self._ring = RingWriter(slots, slot_bytes)
        self._event = os.eventfd(0, os.EFD_CLOEXEC | os.EFD_NONBLOCK)
        self._topics: list[dict] = []
        self._relayed: list[RelayedPublisher] = []
        self.process: subprocess.Popen | None = None
        self.oversize = 0

    def take_over(self, publisher) -> RelayedPublisher:
        """The stand-in that publishes ``publisher``'s messages through the relay (with
        its topic and QoS); ``publisher`` itself stays for messages too long for a ring
        slot. Before :meth:`start`."""
        qos = publisher.qos_profile
        self._topics.append({
            "topic": publisher.topic_name,
            "type": f"{publisher.msg_type.__module__}:{publisher.msg_type.__name__}",
            "qos": {"history": int(qos.history), "depth": qos.depth,
                    "reliability": int(qos.reliability), "durability": int(qos.durability)}})
        relayed = RelayedPublisher(self, len(self._topics) - 1, publisher)
        self._relayed.append(relayed)
        return relayed

    def send(self, channel: int, data: bytes) -> bool:
        """One serialized message into the ring and the relay woken; False when it is
        too long for a slot or the relay is gone. Never waits."""
        if self._ring is None:
            return False
        if not self._ring.write(channel, data):
            self.oversize += 1
            return False
        try:
            os.eventfd_write(self._event, 1)
        except BlockingIOError:
            pass                    # the counter is full: the relay is awake anyway
        return True

    def start(self, context, namespace: str = "/") -> None:
        """Start the relay process (``sys.executable -m node_support.relay``), which
        inherits this process's environment (its ROS domain and discovery range); it
        is stopped when ``context`` (the chain nodes' rclpy context) shuts down, or at
        exit."""
        for topic, relayed in zip(self._topics, self._relayed):
            topic["readers"] = relayed.fallback.get_subscription_count()
        ready, ready_writer = os.pipe()
        command = [sys.executable, "-m", "node_support.relay", "--ring-fd", str(self._ring.fd),
                   "--event-fd", str(self._event), "--ready-fd", str(ready_writer),
                   "--parent", str(os.getpid()), "--topics", json.dumps(self._topics),
                   "--name", self.name,
                   "--ros-args", "-r", f"__ns:={namespace}"]
        self.process = subprocess.Popen(command,
                                        pass_fds=(self._ring.fd, self._event, ready_writer))
        os.close(ready_writer)
        context.on_shutdown(self.stop)
        atexit.register(self.stop)
        try:
            readable, _, _ = select.select([ready], [], [], START_TIMEOUT)
            came_up = bool(readable) and os.read(ready, 1) == b"r"
        finally:
            os.close(ready)
        if not came_up:
            print(f"warning: the relay process {self.name} did not come up within "
                  f"{START_TIMEOUT:.0f} s; its parent publishes its outside streams itself "
                  f"(its loop then waits on DDS)", file=sys.stderr)
            self.stop()

    def stop(self) -> None:
        """End the relay process (what it has taken it still publishes) and free the
        ring. Idempotent."""
        process, self.process = self.process, None
        if process is not None:
            process.terminate()
            try:
                process.wait(timeout=5.0)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()
        if self._ring is not None:
            ring, self._ring = self._ring, None
            os.close(self._event)
            ring.close()


def _message_type(spec: str):
    import importlib

    module, name = spec.split(":")
    return getattr(importlib.import_module(module), name)


def main(argv=None) -> None:
    """The relay process: publishes what its parent (the chain, the 4 ms tasks) puts in
    the ring until SIGTERM or until its parent is gone."""
    import argparse

    import rclpy
    from rclpy.experimental import EventsExecutor
    from rclpy.qos import QoSProfile
    from rclpy.signals import SignalHandlerOptions

    from .status import StatusReporter

    argv = sys.argv[1:] if argv is None else argv
    ros_args = argv[argv.index("--ros-args"):] if "--ros-args" in argv else []
    parser = argparse.ArgumentParser(prog="node_support.relay", description=__doc__)
    parser.add_argument("--ring-fd", type=int, required=True)
    parser.add_argument("--event-fd", type=int, required=True)
    parser.add_argument("--ready-fd", type=int, required=True)
    parser.add_argument("--parent", type=int, required=True)
    parser.add_argument("--topics", required=True)
    parser.add_argument("--name", default="chain_relay", help="the relay's node name")
    args = parser.parse_args(argv[:len(argv) - len(ros_args)])
    stop = []
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_: stop.append(True))
    ring = RingReader(args.ring_fd)
    rclpy.init(args=[args.name, *ros_args], signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node(args.name)
    topics = json.loads(args.topics)
    publishers = [node.create_publisher(_message_type(t["type"]), t["topic"],
                                        QoSProfile(**t["qos"]))
                  for t in topics]
    counters = {"relayed": 0, "lost_in_ring": 0}
    StatusReporter(node, "relay", counters, warn_prefixes=("lost",))
    executor = EventsExecutor()
    executor.add_node(node)
    ready_by = time.monotonic() + READY_WAIT
    while time.monotonic() < ready_by and any(
            p.get_subscription_count() < t["readers"] for p, t in zip(publishers, topics)):
        executor.spin_once(timeout_sec=0.05)
    # What start-up built (rclpy and the message types, some 36 k objects) lives as long
    # as the process; frozen, the collector's full passes skip it, as in every node's
    # process (node_support.loop.run_nodes). Unfrozen, each pass, about one in 25 s, held
    # the relay's streams back 20-34 ms (gc callbacks in DLR soaks; 0.03-0.05 ms frozen).
    gc.collect()
    gc.freeze()
    ring.read = ring.written()      # the chain's loop starts after this: nothing is skipped
    os.write(args.ready_fd, b"r")
    os.close(args.ready_fd)
    served = time.monotonic()

    def relay() -> None:
        for message in ring.take():
            publishers[message.channel].publish(message.data)
            counters["relayed"] += 1
        counters["lost_in_ring"] = ring.lost

    try:
        while not stop and os.getppid() == args.parent:
            readable, _, _ = select.select([args.event_fd], [], [], PARENT_CHECK)
            if readable:
                try:
                    os.eventfd_read(args.event_fd)
                except BlockingIOError:
                    pass
            relay()
            if time.monotonic() - served >= PARENT_CHECK:
                executor.spin_once(timeout_sec=0.0)      # its status report
                served = time.monotonic()
        relay()
    finally:
        executor.remove_node(node)
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()
        rclpy.try_shutdown()
        ring.close()


if __name__ == "__main__":
    main()
