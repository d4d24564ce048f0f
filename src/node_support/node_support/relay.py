"""The realtime graph's outside streams published by a process of their own, so that no
loop waits on DDS.

A DDS publish here goes through a lock in shared memory that the readers' processes
take too (Fast DDS's shared-memory port: ``perf record -e sched:sched_switch`` on the
realtime graph showed the chain's loop thread blocked there 77 times a second, for up
to 6 ms, by threads of the supervisor and the recorder that the scheduler had put
aside), and rclpy holds the GIL while it waits, so no thread of the loop's process can
publish for it. :class:`StreamRelay` takes over chosen publishers of a loop's nodes
(its streams and its status reports): each message is encoded to its wire form (a
``JointState`` by :mod:`.core.cdr`, about 5 us; anything else by rclpy's serializer,
about 120) into a ring in shared memory (:mod:`.core.ring`; never waits), and the relay
process (node ``relay``) publishes the bytes with the publisher's own topic and QoS.

One relay serves every loop of a graph (the 1 ms chain and the 4 ms tasks): the first
to start spawns it, the others find it at a Unix socket named after the user, the ROS
domain and the namespace (:func:`rendezvous_address`), and each hands it its ring's and
its wake-up's descriptors over that socket. Why one: the supervisor judges each stream
by the newest stamp of any (:mod:`supervisor.core.watchdog`); with a relay per loop, one
relay kept from a CPU for 50 ms while the other ran made a stream look silent that was
not (most faults of the one-minute hand soaks, docs/benchmarks.md). Through one relay, the
streams are late together or not at all, and it publishes the rings' messages in the order
they were written.

Stamps are the loop's: a reader judges the samples by them, not by when they come. A
message longer than a ring slot, one sent before the relay is reached, or once it is
gone, is published by the loop's process itself (:attr:`StreamRelay.oversize` counts the
first): nothing is dropped, but for the under ``GONE_CHECK`` messages a relay that dies
took before its loop noticed (the loop looks every ``GONE_CHECK`` messages, a system
call each time). The relay publishes what a loop put in its ring until that
loop's process leaves (:meth:`StreamRelay.stop`, or its end), and ends when no loop is
left; its ``diagnostics`` report what it relayed and what the rings lost.
"""
from __future__ import annotations

import atexit
import gc
import hashlib
import json
import os
import select
import signal
import socket
import subprocess
import sys
import time

from rclpy.qos import QoSProfile
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState

from .core.cdr import JointStateEncoder
from .core.ring import Message, RingReader, RingWriter

RING_SLOTS = 1024          # 0.4 s of the chain's streams: the relay may be kept that long
SLOT_BYTES = 4096          # the UB Hand's 16-motor motor_states serializes to under 1 kB
IDLE_CHECK = 0.1           # [s]: how often the relay serves its node and its socket
READY_WAIT = 5.0           # [s] the relay waits for a loop's readers before it says ready
START_TIMEOUT = 30.0       # [s] a loop waits for the relay (a Python process with rclpy)
STOP_TIMEOUT = 5.0         # [s] a leaving loop waits for the relay to drain its ring
GONE_CHECK = 16            # messages between two looks whether the relay is still there
HANDSHAKE_BYTES = 65536    # longest hand-over a loop sends (its topics, as JSON)


def rendezvous_address(namespace: str) -> bytes:
    """The relay's socket for this user's graph in this process's ROS domain and under
    ``namespace``: a name in Linux's abstract socket namespace (nothing on disk; it goes
    with the socket)."""
    domain = os.environ.get("ROS_DOMAIN_ID", "0")
    graph = hashlib.sha1(f"{os.getuid()}/{domain}/{namespace}".encode()).hexdigest()
    return f"\0ubhand-relay/{graph}".encode()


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
    """A loop's side: :meth:`take_over` its outside stream writers, then :meth:`start`,
    which reaches the graph's relay process (spawning it when there is none);
    :meth:`stop` leaves it (also at exit). ``name`` says whose ring it is in the relay's
    diagnostics."""

    def __init__(self, name: str = "chain", slots: int = RING_SLOTS,
                 slot_bytes: int = SLOT_BYTES):
        self.name = name
        self._ring = RingWriter(slots, slot_bytes)
        self._event = os.eventfd(0, os.EFD_CLOEXEC | os.EFD_NONBLOCK)
        self._topics: list[dict] = []
        self._relayed: list[RelayedPublisher] = []
        self._socket: socket.socket | None = None
        self.process: subprocess.Popen | None = None     # the relay, when spawned here
        self.oversize = 0

    @property
    def connected(self) -> bool:
        """Whether the relay publishes what :meth:`send` is given."""
        return self._socket is not None

    def take_over(self, publisher) -> RelayedPublisher:
        """The stand-in that publishes ``publisher``'s messages through the relay (with
        its topic and QoS); ``publisher`` itself stays for messages too long for a ring
        slot, and for those sent while the relay is not reached. Before :meth:`start`."""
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
        too long for a slot or the relay is not there. Never waits."""
        if self._socket is None:
            return False
        if self._ring.written % GONE_CHECK == GONE_CHECK - 1 and self._relay_gone():
            return False
        if not self._ring.write(channel, data):
            self.oversize += 1
            return False
        try:
            os.eventfd_write(self._event, 1)
        except BlockingIOError:
            pass                    # the counter is full: the relay is awake anyway
        return True

    def _relay_gone(self) -> bool:
        """Whether the relay has hung up (it never writes unasked); if so the loop's
        process publishes for itself from now on."""
        try:
            gone = self._socket.recv(1, socket.MSG_DONTWAIT | socket.MSG_PEEK) == b""
        except BlockingIOError:
            return False
        except OSError:
            gone = True
        if gone:
            self._socket.close()
            self._socket = None
            print(f"warning: the relay process went away; {self.name} publishes its outside "
                  f"streams itself (its loop now waits on DDS)", file=sys.stderr)
        return gone

    def start(self, context, namespace: str = "/") -> None:
        """Hand the ring to the graph's relay, and wait until it says it is ready (its
        publishers matched the readers this process's publishers have, or
        ``READY_WAIT`` passed). A relay this process spawns (``sys.executable -m
        node_support.relay``) inherits its environment (its ROS domain and discovery
        range). ``context`` (the nodes' rclpy context) shutting down, or the exit,
        :meth:`stop` it."""
        for topic, relayed in zip(self._topics, self._relayed):
            topic["readers"] = relayed.fallback.get_subscription_count()
        address = rendezvous_address(namespace)
        deadline = time.monotonic() + START_TIMEOUT
        context.on_shutdown(self.stop)
        atexit.register(self.stop)
        while self._socket is None and time.monotonic() < deadline:
            connection = self._connect(address, namespace, deadline)
            if connection is None:
                break
            if self._hand_over(connection, deadline):
                connection.setblocking(False)
                self._socket = connection
            else:
                connection.close()      # a relay on its way out, or one that failed
        if self._socket is None:
            print(f"warning: the relay process did not come up within "
                  f"{START_TIMEOUT:.0f} s; {self.name} publishes its outside streams "
                  f"itself (its loop then waits on DDS)", file=sys.stderr)

    def _connect(self, address: bytes, namespace: str, deadline: float):
        """A connection to the relay at ``address``, spawning one while none listens
        there (two loops starting at once may both spawn one: the second to bind the
        address gives way); None by ``deadline``."""
        while time.monotonic() < deadline:
            connection = socket.socket(socket.AF_UNIX, socket.SOCK_SEQPACKET)
            try:
                connection.connect(address)
                return connection
            except (ConnectionRefusedError, FileNotFoundError):
                connection.close()
            if self.process is None or self.process.poll() is not None:
                self.process = subprocess.Popen(
                    [sys.executable, "-m", "node_support.relay", "--address",
                     address.hex(), "--ros-args", "-r", f"__ns:={namespace}"],
                    start_new_session=True)    # a Ctrl-C to one loop's terminal is not its
            time.sleep(0.02)
        return None

    def _hand_over(self, connection: socket.socket, deadline: float) -> bool:
        """Give the relay this ring (its topics, the ring's and the wake-up's
        descriptors) and wait for its word that it publishes them."""
        request = json.dumps({"name": self.name, "topics": self._topics}).encode()
        try:
            connection.settimeout(max(0.1, deadline - time.monotonic()))
            socket.send_fds(connection, [request], [self._ring.fd, self._event])
            return connection.recv(16) == b"ready"
        except OSError:
            return False

    def stop(self) -> None:
        """Leave the relay once it has published what this ring holds, and free the
        ring; a relay spawned here that has no loop left is waited for. Idempotent."""
        connection, self._socket = self._socket, None
        reply = b""
        if connection is not None:
            try:
                connection.settimeout(STOP_TIMEOUT)
                connection.send(b"bye")
                reply = connection.recv(16)
            except OSError:
                pass
            connection.close()
        process, self.process = self.process, None
        if process is not None:
            if reply == b"last":
                try:
                    process.wait(timeout=STOP_TIMEOUT)
                except subprocess.TimeoutExpired:
                    pass        # a loop came meanwhile: it ends once that one leaves
            _spawned.append(process)
        _spawned[:] = [p for p in _spawned if p.poll() is None]    # reaps those ended
        if self._ring is not None:
            ring, self._ring = self._ring, None
            os.close(self._event)
            ring.close()


_spawned: list[subprocess.Popen] = []


def _message_type(spec: str):
    import importlib

    module, name = spec.split(":")
    return getattr(importlib.import_module(module), name)


class _Loop:
    """The relay's side of one loop: its ring, wake-up, publishers and socket."""

    def __init__(self, node, connection: socket.socket):
        request, fds, _, _ = socket.recv_fds(connection, HANDSHAKE_BYTES, 2)
        if len(fds) != 2:
            for fd in fds:
                os.close(fd)
            raise ValueError(f"a loop's hand-over needs 2 descriptors, got {len(fds)}")
        hand_over = json.loads(request)
        self.name = hand_over["name"]
        self.topics = hand_over["topics"]
        self.connection = connection
        self.ring, self.event = RingReader(fds[0]), fds[1]
        self.publishers = [node.create_publisher(_message_type(t["type"]), t["topic"],
                                                 QoSProfile(**t["qos"]))
                           for t in self.topics]
        self.ready_by = time.monotonic() + READY_WAIT
        self.ready = False

    def matched(self) -> bool:
        return all(p.get_subscription_count() >= t["readers"]
                   for p, t in zip(self.publishers, self.topics))

    def publish(self, message: Message) -> None:
        self.publishers[message.channel].publish(message.data)

    def close(self, node) -> None:
        for publisher in self.publishers:
            node.destroy_publisher(publisher)
        self.connection.close()
        os.close(self.event)
        self.ring.close()


class _RelayProcess:
    """The relay process's state between two wake-ups: the socket it listens on, the loops
    it serves, and its node's counters; one method per thing that can happen."""

    def __init__(self, node, listener: socket.socket, counters: dict):
        self.node, self.listener, self.counters = node, listener, counters
        self.loops: list[_Loop] = []
        self.lost_before = 0            # what the rings of loops that have left lost
        self.idle_until = time.monotonic() + START_TIMEOUT

    @property
    def serving(self) -> bool:
        """Until the last loop has left (or, before the first came, ``START_TIMEOUT``)."""
        return bool(self.loops) or time.monotonic() < self.idle_until

    def wait(self) -> list:
        """What became readable within ``IDLE_CHECK``: the socket, a loop's connection (it
        leaves), a ready loop's wake-up (its wake-ups are read here)."""
        watched = [self.listener, *(loop.connection for loop in self.loops),
                   *(loop.event for loop in self.loops if loop.ready)]
        readable, _, _ = select.select(watched, [], [], IDLE_CHECK)
        for loop in self.loops:
            if loop.event in readable:
                try:
                    os.eventfd_read(loop.event)
                except BlockingIOError:
                    pass
        return readable

    def relay(self) -> None:
        """Publish what every ready loop's ring holds, all rings' messages in the order
        they were written: ring by ring, after the relay was kept from running, the 4 ms
        set-points went out before the 1 ms samples of the same span, and the supervisor,
        judging each stream by the newest stamp of any, could find the samples silent
        beside them."""
        taken = [(message, loop) for loop in self.loops if loop.ready
                 for message in loop.ring.take()]
        taken.sort(key=lambda entry: entry[0].written_ns)
        for message, loop in taken:
            loop.publish(message)
        self.counters["relayed"] += len(taken)
        self.counters["lost_in_ring"] = self.lost_before + sum(loop.ring.lost
                                                                for loop in self.loops)
        self.counters["loops"] = len(self.loops)

    def accept(self) -> None:
        """A loop has connected: take its hand-over."""
        connection, _ = self.listener.accept()
        connection.settimeout(1.0)      # a loop sends its hand-over at once
        try:
            self.loops.append(_Loop(self.node, connection))
        except (OSError, ValueError) as error:
            print(f"relay: a loop's hand-over refused: {error}", file=sys.stderr)
            connection.close()

    def make_ready(self) -> None:
        """Tell each new loop to start once its readers have matched (or ``READY_WAIT``
        has passed); what its ring held before is skipped."""
        for loop in self.loops:
            if not loop.ready and (loop.matched() or time.monotonic() >= loop.ready_by):
                loop.ring.read = loop.ring.written()
                loop.ready = True
                try:
                    loop.connection.send(b"ready")
                except OSError:
                    pass        # it has gone meanwhile: its hang-up ends it in leave()

    def leave(self, readable: list) -> None:
        """The loops whose connection is readable are leaving (a "bye", or their process
        has ended): what they wrote is published, a "bye" answered ("last" when no loop
        is left), and their publishers go."""
        for loop in [loop for loop in self.loops if loop.connection in readable]:
            try:
                word = loop.connection.recv(16)
            except OSError:
                word = b""
            self.relay()                # what the loop wrote before it left
            self.loops.remove(loop)
            self.lost_before += loop.ring.lost
            if word == b"bye":
                try:
                    loop.connection.send(b"last" if not self.loops else b"done")
                except OSError:
                    pass
            loop.close(self.node)
            self.idle_until = time.monotonic()

    def close(self) -> None:
        self.listener.close()
        for loop in self.loops:
            loop.close(self.node)
        self.loops.clear()


def main(argv=None) -> None:
    """The relay process: publishes what the graph's loops put in their rings, from the
    first loop's hand-over until the last has left, or SIGTERM. Exits at once when
    another relay already serves its address."""
    import argparse

    import rclpy
    from rclpy.experimental import EventsExecutor
    from rclpy.signals import SignalHandlerOptions

    from .status import StatusReporter

    argv = sys.argv[1:] if argv is None else argv
    ros_args = argv[argv.index("--ros-args"):] if "--ros-args" in argv else []
    parser = argparse.ArgumentParser(prog="node_support.relay", description=__doc__)
    parser.add_argument("--address", required=True,
                        help="the socket's address, hex (rendezvous_address)")
    args = parser.parse_args(argv[:len(argv) - len(ros_args)])
    listener = socket.socket(socket.AF_UNIX, socket.SOCK_SEQPACKET)
    try:
        listener.bind(bytes.fromhex(args.address))
    except OSError:
        return                      # another relay was first: the loops use that one
    listener.listen(8)
    stop = []
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_: stop.append(True))
    rclpy.init(args=["relay", *ros_args], signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node("relay")
    counters = {"relayed": 0, "lost_in_ring": 0, "loops": 0}
    StatusReporter(node, "relay", counters, warn_prefixes=("lost",))
    executor = EventsExecutor()
    executor.add_node(node)
    # What start-up built (rclpy and the message types, some 36 k objects) lives as long
    # as the process; frozen, the collector's full passes skip it, as in every node's
    # process (node_support.loop.run_nodes). Unfrozen, each pass, about one in 25 s, held
    # the relay's streams back 20-34 ms (gc callbacks in DLR soaks; 0.03-0.05 ms frozen).
    gc.collect()
    gc.freeze()
    relay = _RelayProcess(node, listener, counters)
    served = time.monotonic()
    try:
        while not stop and relay.serving:
            readable = relay.wait()
            relay.relay()
            if listener in readable:
                relay.accept()
            relay.make_ready()
            relay.leave(readable)
            if time.monotonic() - served >= IDLE_CHECK:
                executor.spin_once(timeout_sec=0.0)      # its status report
                served = time.monotonic()
        listener.close()            # a loop coming now spawns a relay of its own
        relay.relay()
    finally:
        relay.close()
        executor.remove_node(node)
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
