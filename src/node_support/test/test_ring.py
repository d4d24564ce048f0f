"""The shared-memory ring the chain hands its outside streams over by (core.ring): the
writer never waits, the reader gets every message in order while it keeps up, and what
the writer overwrote before it was read is counted, never returned half-written."""
import os

import pytest

from node_support.core.ring import RingReader, RingWriter


@pytest.fixture
def ring():
    writer = RingWriter(slots=4, slot_bytes=16)
    reader = RingReader(os.dup(writer.fd))     # as a child process inherits it
    yield writer, reader
    reader.close()
    writer.close()


def test_a_reader_that_keeps_up_gets_every_message_in_order(ring):
    writer, reader = ring
    for round_ in range(5):                    # round the ring more than once
        sent = [(k % 3, f"m{round_}.{k}".encode()) for k in range(3)]
        for channel, data in sent:
            assert writer.write(channel, data)
        assert [(m.channel, m.data) for m in reader.take()] == sent
    assert reader.take() == [] and reader.lost == 0


def test_a_reader_left_behind_gets_the_newest_slots_and_counts_the_rest_lost(ring):
    writer, reader = ring
    for k in range(10):
        writer.write(1, bytes([k]))
    assert [m.data for m in reader.take()] == [bytes([k]) for k in range(6, 10)]
    assert reader.lost == 6


def test_a_slot_being_rewritten_is_counted_lost_not_returned(ring):
    writer, reader = ring
    writer.write(0, b"first")
    # The writer comes round to slot 0 again (4 slots) while the reader has not read
    # it: its sequence number no longer says "message 1".
    for k in range(4):
        writer.write(0, b"next")
    reader.read = 0          # the reader's view before it saw the header move on
    messages = reader.take()
    assert b"first" not in [m.data for m in messages]
    assert reader.lost + len(messages) == 5 and len(messages) == 4


def test_a_message_longer_than_a_slot_is_refused_and_counted(ring):
    writer, reader = ring
    assert not writer.write(0, b"x" * 17)
    assert writer.oversize == 1
    assert writer.write(0, b"x" * 16)
    assert [m.data for m in reader.take()] == [b"x" * 16]


def test_the_writer_never_waits_for_a_reader():
    writer = RingWriter(slots=8, slot_bytes=64)
    try:
        for k in range(10_000):
            assert writer.write(k % 2, b"sample")
        assert writer.written == 10_000
    finally:
        writer.close()


def test_each_message_carries_the_monotonic_time_it_was_written(ring):
    import time

    writer, reader = ring
    before = time.monotonic_ns()
    writer.write(0, b"a")
    between = time.monotonic_ns()
    writer.write(0, b"b")
    after = time.monotonic_ns()
    first, second = reader.take()
    assert before <= first.written_ns <= between <= second.written_ns <= after
