"""The 1 ms streams of the control chain, which nodes of one process may hand each other
directly.

A node creates the writers and readers of its chain streams through :class:`Streams`
instead of ``create_publisher`` / ``create_subscription``. Nothing changes while each
node runs alone. :func:`connect_streams` then joins two nodes of the same process on one topic,
the way ros2_control's controller manager joins a hardware interface to a controller:
the reader's subscription is destroyed, and every message its writer publishes is
first handed to the reader's callback, in the writer's thread, then published for the
readers outside the process (supervisor, recorder, any user). A chain of connected
nodes thus runs read -> update -> write in one call, and no stage waits on DDS.
"""
from __future__ import annotations

from typing import Any, Callable


class StreamPublisher:
    """A publisher whose messages go to the in-process readers :func:`connect_streams` gave it
    (called in order, before the message is published) and then to DDS, unless it has
    been made :meth:`internal`."""

    def __init__(self, node, publisher):
        self.node = node
        self.publisher = publisher
        self.direct_readers: list[Callable[[Any], None]] = []

    def publish(self, msg) -> None:
        for reader in self.direct_readers:
            reader(msg)
        if self.publisher is not None:
            self.publisher.publish(msg)

    def internal(self) -> None:
        """Hand messages to the direct readers only: the DDS publisher is destroyed, and
        the topic no longer exists for anyone outside the process."""
        if self.publisher is not None:
            self.node.destroy_publisher(self.publisher)
            self.publisher = None


class Streams:
    """A node's chain streams by topic name (as the node gives it, relative)."""

    def __init__(self, node):
        self.node = node
        self.writers: dict[str, StreamPublisher] = {}
        self.readers: dict[str, tuple[Any, Callable[[Any], None]]] = {}

    def writer(self, msg_type, topic: str, qos) -> StreamPublisher:
        publisher = StreamPublisher(self.node, self.node.create_publisher(msg_type, topic, qos))
        self.writers[topic] = publisher
        return publisher

    def reader(self, msg_type, topic: str, callback: Callable[[Any], None], qos) -> None:
        subscription = self.node.create_subscription(msg_type, topic, callback, qos)
        self.readers[topic] = (subscription, callback)


def take_waiting(subscription):
    """The oldest message ``subscription``'s reader holds, taken as its callback would
    get it (the wire bytes for a raw one), or None when it holds none: for a node that
    must see what has already come before it concludes that nothing has."""
    with subscription.handle:
        waiting = subscription.handle.take_message(subscription.msg_type, subscription.raw)
    return None if waiting is None else waiting[0]


def connect_streams(writer: Streams, reader: Streams, topic: str,
                    publish_outside: bool = True) -> None:
    """Hand ``topic`` from ``writer``'s node to ``reader``'s directly (same process, same
    namespace); the reader no longer subscribes to it over DDS, and with
    ``publish_outside`` false nobody outside the process gets it either.

    Raises
    ------
    ValueError
        When either node has no chain stream of that name, or the two are not in one
        namespace (then the relative names are different topics).
    """
    if topic not in writer.writers or topic not in reader.readers:
        raise ValueError(
            f"cannot connect '{topic}': node '{writer.node.get_name()}' writes "
            f"{sorted(writer.writers)}, node '{reader.node.get_name()}' reads "
            f"{sorted(reader.readers)}")
    if writer.node.get_namespace() != reader.node.get_namespace():
        raise ValueError(
            f"cannot connect '{topic}': nodes '{writer.node.get_name()}' and "
            f"'{reader.node.get_name()}' are in namespaces '{writer.node.get_namespace()}' "
            f"and '{reader.node.get_namespace()}'")
    subscription, callback = reader.readers.pop(topic)
    reader.node.destroy_subscription(subscription)
    writer.writers[topic].direct_readers.append(callback)
    if not publish_outside:
        writer.writers[topic].internal()
