"""The realtime graph's relay (node_support.relay): the loops (the chain, the 4 ms tasks)
share one relay process, which publishes what each hands it with the topic and QoS of the
publisher it stands in for, outlives the loop that spawned it while another loop uses it,
and ends with the last; a message too long for a slot, or sent while no relay is there,
is published by the loop itself. (tests/test_chain.py and tests/test_tasks.py run the
relay behind the graph's own nodes.)"""
import os
import signal
import subprocess

import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from sensor_msgs.msg import JointState

from graph_helpers import spin_until
from node_support import stream_qos
from node_support.core.ring import RingReader, RingWriter
from node_support.relay import GONE_CHECK, StreamRelay, _RelayProcess

QOS = stream_qos(False, True)


def joint_state(sec: int, names=("alpha", "beta")) -> JointState:
    msg = JointState(name=list(names), position=[0.1 * k for k in range(len(names))])
    msg.header.stamp.sec, msg.header.stamp.nanosec = sec, 8
    return msg


@pytest.fixture
def loops(context):
    """``(relays, heard, executor)``: two loops' relays ("one" on topic ``one``, "two" on
    ``two``), each standing in for a publisher of a node of its own, and what a reader
    outside heard on each topic; every relay is stopped and every node destroyed after
    the test, and a relay process still running then is killed and fails it."""
    outside = rclpy.create_node("outside", context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(outside)
    heard = {"one": [], "two": []}
    for topic in heard:
        outside.create_subscription(JointState, topic, heard[topic].append, QOS)
    nodes, relays = [], {}
    for name in heard:
        node = rclpy.create_node(f"loop_{name}", context=context)
        relay = StreamRelay(name)
        relays[name] = (relay, relay.take_over(node.create_publisher(JointState, name, QOS)))
        nodes.append(node)
    processes = []
    try:
        yield relays, heard, executor, processes
    finally:
        for relay, _ in relays.values():
            if relay.process is not None:
                processes.append(relay.process)
            relay.stop()
        executor.shutdown(timeout_sec=1.0)
        for node in [outside, *nodes]:
            node.destroy_node()
        left = []
        for process in processes:
            try:
                process.wait(timeout=10.0)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()
                left.append(process.pid)
        assert not left, f"relay processes {left} outlived their loops"


def test_two_loops_share_one_relay_which_outlives_its_spawner(loops):
    relays, heard, executor, processes = loops
    (one, to_one), (two, to_two) = relays["one"], relays["two"]
    one.start(executor.context)
    two.start(executor.context)
    assert one.connected and two.connected
    # The first loop spawned the relay; the second found it.
    assert one.process is not None and two.process is None
    spawned = one.process
    processes.append(spawned)
    direct = []                     # what the loops publish themselves: nothing, here
    to_one.fallback.publish = to_two.fallback.publish = direct.append
    assert _publish_until_heard(executor, to_one, joint_state(1), heard["one"])
    assert _publish_until_heard(executor, to_two, joint_state(2), heard["two"])
    # The spawner leaves; the relay still publishes for the other loop.
    one.stop()
    assert spawned.poll() is None
    assert _publish_until_heard(executor, to_two, joint_state(3), heard["two"])
    assert direct == []
    # The last loop leaves: the relay ends.
    two.stop()
    assert spawned.wait(timeout=10.0) == 0


def _publish_until_heard(executor, publisher, msg, heard: list) -> bool:
    """Publish ``msg`` every 0.1 s until the outside reader has it (at most 30 s): the
    streams are best-effort and volatile, so a message the relay publishes before its
    writer has matched the reader is gone, and on a busy machine matching takes a while."""
    for _ in range(300):
        publisher.publish(msg)
        if spin_until(executor, lambda: bool(heard) and heard[-1] == msg, rounds=10):
            return True
    return False


def test_a_message_too_long_or_without_a_relay_goes_out_directly(loops):
    relays, heard, executor, processes = loops
    one, to_one = relays["one"]
    direct = []
    to_one.fallback.publish = direct.append
    early = joint_state(1)
    to_one.publish(early)                  # before start: no relay yet
    assert direct == [early]
    one.start(executor.context)
    processes.append(one.process)
    large = joint_state(2, names=[f"motor_{k}" for k in range(400)])
    to_one.publish(large)
    assert direct == [early, large] and one.oversize == 1
    one.stop()
    late = joint_state(3)
    to_one.publish(late)
    assert direct == [early, large, late]


def test_a_loop_whose_relay_dies_publishes_for_itself(loops):
    relays, heard, executor, processes = loops
    one, to_one = relays["one"]
    one.start(executor.context)
    processes.append(one.process)
    direct = []
    to_one.fallback.publish = direct.append
    os.kill(one.process.pid, signal.SIGKILL)
    one.process.wait(timeout=10.0)
    sent = [joint_state(k) for k in range(2 * GONE_CHECK)]
    for msg in sent:
        to_one.publish(msg)
    # At most the messages before its next look went into the dead relay's ring.
    assert not one.connected
    assert direct == sent[len(sent) - len(direct):]
    assert len(direct) > len(sent) - GONE_CHECK


class _RingLoop:
    """The relay's side of a loop with its ring and a publisher that notes what it got."""

    def __init__(self, name: str, published: list):
        self.name, self.published, self.ready = name, published, True
        self.writer = RingWriter(slots=16, slot_bytes=16)
        self.ring = RingReader(os.dup(self.writer.fd))      # as the relay inherits it

    def publish(self, message) -> None:
        self.published.append((self.name, message.data))

    def close(self) -> None:
        self.ring.close()
        self.writer.close()


def test_the_relay_publishes_the_rings_messages_in_the_order_they_were_written():
    # Ring by ring, a relay kept from running sent the 4 ms loop's newest set-point before
    # the 1 ms loop's older samples, which the supervisor could then find silent beside it.
    published = []
    tasks, chain = _RingLoop("tasks", published), _RingLoop("chain", published)
    try:
        relay = _RelayProcess(None, None, {"relayed": 0})
        relay.loops = [tasks, chain]                # the tasks connected first
        written = []
        for k in range(12):
            loop = tasks if k % 4 == 3 else chain
            loop.writer.write(0, bytes([k]))
            written.append((loop.name, bytes([k])))
        relay.relay()
        assert published == written
        assert relay.counters["relayed"] == 12 and relay.counters["lost_in_ring"] == 0
    finally:
        tasks.close()
        chain.close()
