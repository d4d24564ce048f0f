"""A ring of byte messages in shared memory, from one writer process to one reader
process, where the writer never waits. Linux: the memory is an anonymous file
(``memfd``) whose descriptor the reader inherits, so nothing is left behind by a process
that dies.

The 1 ms chain hands its outside streams to a relay process this way (:mod:`..relay`):
a DDS publish can wait for milliseconds on a lock in shared memory held by a thread of
another process, and rclpy holds the GIL while it waits, so no thread of the chain's own
process can publish for it.

Layout: a header of ``HEADER`` bytes (int64: messages written, slots, slot size), then
per slot three int64 (sequence number, channel << 32 | length, the write's
``CLOCK_MONOTONIC`` time in ns: one clock for every process of the machine, so that a
reader of several rings can put their messages in the order they were written), then
the slots' bytes. The writer fills a slot, then its sequence number (the message's
count, from 1), then the header's count. The reader copies a slot and checks its
sequence number before and after: a slot the writer came round to meanwhile is counted
lost, never half read.
The order of those stores is the order the reader sees them where stores are not
reordered (x86-64); the writer's notification after each message (an eventfd write, a
system call) orders them everywhere for a reader that keeps up.
"""
from __future__ import annotations

import mmap
import os
import time
from dataclasses import dataclass

import numpy as np

HEADER = 64             # [bytes]
SLOT_META = 24          # [bytes]: sequence number, channel and length, write time


def ring_bytes(slots: int, slot_bytes: int) -> int:
    """Size of a ring of ``slots`` messages of at most ``slot_bytes`` each [bytes]."""
    return HEADER + slots * SLOT_META + slots * slot_bytes


class _Ring:
    def __init__(self, fd: int, slots: int, slot_bytes: int):
        self.fd = fd
        self.slots, self.slot_bytes = slots, slot_bytes
        buffer = self._map = mmap.mmap(fd, ring_bytes(slots, slot_bytes))
        self._header = np.ndarray((3,), np.int64, buffer, 0)
        self._meta = np.ndarray((slots, 3), np.int64, buffer, HEADER)
        self._data_offset = HEADER + slots * SLOT_META
        self._buffer = buffer

    def _start(self, index: int) -> int:
        return self._data_offset + index * self.slot_bytes

    def close(self) -> None:
        """Unmap the ring and close its descriptor."""
        del self._header, self._meta, self._buffer
        self._map.close()
        os.close(self.fd)


class RingWriter(_Ring):
    """The writer's end: creates the shared memory; ``fd`` is its descriptor, for the
    reader's process to inherit.

    Parameters
    ----------
    slots : int
        Messages the ring holds before the oldest unread one is overwritten.
    slot_bytes : int
        Largest message [bytes]; a longer one is refused (``oversize`` counts them).
    """

    def __init__(self, slots: int = 256, slot_bytes: int = 16384):
        if slots < 1 or slot_bytes < 1:
            raise ValueError(f"a ring needs slots >= 1 and slot_bytes >= 1, got {slots} and "
                             f"{slot_bytes}")
        fd = os.memfd_create("ubhand-ring", os.MFD_CLOEXEC)
        os.ftruncate(fd, ring_bytes(slots, slot_bytes))
        super().__init__(fd, slots, slot_bytes)
        self._header[:] = (0, slots, slot_bytes)
        self._meta[:] = 0
        self.written = 0
        self.oversize = 0

    def write(self, channel: int, data: bytes) -> bool:
        """Put one message of ``channel`` (0 <= channel < 2**31) in the ring; False, and
        counted in ``oversize``, when it is longer than a slot. Never waits."""
        length = len(data)
        if length > self.slot_bytes:
            self.oversize += 1
            return False
        index = self.written % self.slots
        meta = self._meta[index]
        meta[0] = 0                       # being written: a reader copying it sees a change
        start = self._start(index)
        self._buffer[start:start + length] = data
        meta[1] = (channel << 32) | length
        meta[2] = time.monotonic_ns()
        self.written += 1
        meta[0] = self.written
        self._header[0] = self.written
        return True


@dataclass(frozen=True)
class Message:
    """One message taken: its channel, its bytes, and when it was written
    (``time.monotonic_ns()`` of the writer) [ns]."""

    channel: int
    data: bytes
    written_ns: int


class RingReader(_Ring):
    """The reader's end of the ring whose descriptor is ``fd``; :meth:`take` returns what
    came since the last call, oldest first, and counts in ``lost`` what the writer
    overwrote first."""

    def __init__(self, fd: int):
        header = np.frombuffer(os.pread(fd, 24, 0), np.int64)
        super().__init__(fd, int(header[1]), int(header[2]))
        self.read = 0
        self.lost = 0

    def written(self) -> int:
        """Messages the writer has put in the ring so far."""
        return int(self._header[0])

    def take(self) -> list[Message]:
        written = int(self._header[0])
        if written - self.read > self.slots:
            self.lost += written - self.read - self.slots
            self.read = written - self.slots
        messages = []
        while self.read < written:
            sequence = self.read + 1
            index = self.read % self.slots
            self.read += 1
            meta = self._meta[index]
            if int(meta[0]) != sequence:
                self.lost += 1
                continue
            info = int(meta[1])
            channel, length = info >> 32, info & 0xFFFFFFFF
            written_ns = int(meta[2])
            start = self._start(index)
            data = bytes(self._buffer[start:start + length])
            if int(meta[0]) != sequence:        # overwritten while copied
                self.lost += 1
                continue
            messages.append(Message(channel, data, written_ns))
        return messages
