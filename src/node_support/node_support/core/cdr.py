"""``sensor_msgs/msg/JointState`` in its DDS wire form (CDR, little-endian, the
encapsulation rmw_fastrtps writes), encoded and decoded without rclpy.

rclpy's ``serialize_message`` costs about 120 us a message here, more than a publish;
the 1 ms chain hands its outside streams to the relay process as these bytes instead
(:mod:`..relay`), about 5 us each: what does not change from message to message (the
frame id, the names, the arrays' lengths) is laid out once and reused. A reader of
every 1 kHz message (the supervisor) takes them as bytes and decodes them here for the
same reason: rclpy's conversion to a message object costs some 30 us for a hand's
16 names, the decoder a few, the names kept while they repeat.

Layout (OMG CDR: each primitive aligned to its size from the payload's start, after
the 4-byte encapsulation header): stamp (int32 s, uint32 ns), frame_id (uint32 length
with the terminating NUL, bytes, NUL), name (uint32 count, then each string as
frame_id), then position, velocity, effort (uint32 count, padding to 8, float64 each).
"""
from __future__ import annotations

import struct
from typing import NamedTuple, Sequence

ENCAPSULATION = b"\x00\x01\x00\x00"        # CDR, little-endian, no options
# CDR aligns each value to its size counted from the payload's start, after the
# encapsulation header: the decoder's offsets are the payload's.
_PAYLOAD = len(ENCAPSULATION)
_STAMP = struct.Struct("<iI")
_COUNT = struct.Struct("<I")


def _string(text: str, offset: int) -> tuple[bytes, int]:
    data = text.encode("utf-8") + b"\x00"
    pad = -offset % 4
    return b"\x00" * pad + struct.pack("<I", len(data)) + data, offset + pad + 4 + len(data)


class JointStateEncoder:
    """Encodes JointState contents to the bytes a DDS reader of the topic expects.

    One encoder serves one stream: the layout is rebuilt only when the frame id, the
    names or an array's length change.
    """

    def __init__(self):
        self._key = None
        self._middle = b""
        self._pads: tuple[bytes, bytes, bytes] = (b"", b"", b"")

    def _layout(self, frame_id: str, names: Sequence[str], lengths: tuple[int, int, int]):
        offset = 8                                  # after the stamp
        middle, offset = _string(frame_id, offset)
        pad = -offset % 4
        middle += b"\x00" * pad + struct.pack("<I", len(names))
        offset += pad + 4
        for name in names:
            encoded, offset = _string(name, offset)
            middle += encoded
        pads = []
        for length in lengths:
            pad = -offset % 4
            count = b"\x00" * pad + struct.pack("<I", length)
            offset += pad + 4
            align = -offset % 8 if length else 0
            pads.append(count + b"\x00" * align)
            offset += align + 8 * length
        self._middle, self._pads = middle, tuple(pads)

    def encode(self, sec: int, nanosec: int, frame_id: str, names: Sequence[str],
               position, velocity, effort) -> bytes:
        """The message's bytes. ``position``, ``velocity``, ``effort``: float64 buffers
        (``array.array('d')``, as rclpy holds them, or numpy float64 arrays)."""
        arrays = (position, velocity, effort)
        key = (frame_id, tuple(names), tuple(len(a) for a in arrays))
        if key != self._key:
            self._layout(frame_id, names, key[2])
            self._key = key
        p, v, e = self._pads
        return b"".join((ENCAPSULATION, _STAMP.pack(sec, nanosec), self._middle,
                         p, memoryview(position).cast("B"), v, memoryview(velocity).cast("B"),
                         e, memoryview(effort).cast("B")))


class DecodedJointState(NamedTuple):
    """A JointState's content as decoded: the stamp [ns since the epoch], the frame id,
    the names and the three value fields (tuples; each may be empty)."""

    stamp: int
    frame_id: str
    name: tuple[str, ...]
    position: tuple[float, ...]
    velocity: tuple[float, ...]
    effort: tuple[float, ...]


class JointStateDecoder:
    """Decodes the bytes a DDS reader of a JointState topic takes (``raw=True``).

    One decoder serves one stream: the frame id and the names are decoded again only
    when their bytes differ from the previous message's. Raises ``ValueError`` naming
    what is wrong when the bytes are not a little-endian CDR JointState (another
    encapsulation, a length past the end, a string without its NUL).
    """

    def __init__(self):
        self._head_bytes = b""          # the frame id and the names, as last received
        self._head: tuple[str, tuple[str, ...]] = ("", ())
        self._doubles: dict[int, struct.Struct] = {}

    def decode(self, data: bytes) -> DecodedJointState:
        size = len(data)
        if size < _PAYLOAD + 12 or data[:_PAYLOAD] != ENCAPSULATION:
            raise ValueError(f"{size} bytes starting {bytes(data[:_PAYLOAD]).hex()}: not a "
                             f"little-endian CDR message (expected the encapsulation "
                             f"{ENCAPSULATION.hex()} and at least {_PAYLOAD + 12} bytes)")
        sec, nanosec = _STAMP.unpack_from(data, _PAYLOAD)
        known = len(self._head_bytes)
        if known and data[_PAYLOAD + 8:_PAYLOAD + 8 + known] == self._head_bytes:
            end = 8 + known
        else:
            frame_id, names, end = _read_head(data)
            self._head = frame_id, names
            self._head_bytes = bytes(data[_PAYLOAD + 8:_PAYLOAD + end])
        fields = []
        offset = end
        for _ in range(3):
            count, offset = _read_uint32(data, offset)
            if count:
                offset += -offset % 8
            at = _PAYLOAD + offset
            if at + 8 * count > size:
                raise ValueError(f"an array of {count} values past the end of {size} bytes")
            doubles = self._doubles.get(count)
            if doubles is None:
                doubles = self._doubles[count] = struct.Struct(f"<{count}d")
            fields.append(doubles.unpack_from(data, at))
            offset += 8 * count
        return DecodedJointState(sec * 1_000_000_000 + nanosec, *self._head, *fields)


def _read_uint32(data: bytes, offset: int) -> tuple[int, int]:
    """The uint32 at payload ``offset`` (aligned to 4), and the offset after it."""
    offset += -offset % 4
    at = _PAYLOAD + offset
    if at + 4 > len(data):
        raise ValueError(f"a length past the end of {len(data)} bytes")
    return _COUNT.unpack_from(data, at)[0], offset + 4


def _read_string(data: bytes, offset: int) -> tuple[str, int]:
    """The string at payload ``offset``, and the offset after it."""
    length, offset = _read_uint32(data, offset)
    at = _PAYLOAD + offset
    if length == 0 or at + length > len(data) or data[at + length - 1] != 0:
        raise ValueError(f"a string of {length} bytes without its terminating NUL "
                         f"within {len(data)} bytes")
    return bytes(data[at:at + length - 1]).decode("utf-8"), offset + length


def _read_head(data: bytes) -> tuple[str, tuple[str, ...], int]:
    """The frame id and the names, and the payload offset after them."""
    frame_id, offset = _read_string(data, 8)
    count, offset = _read_uint32(data, offset)
    names = []
    for _ in range(count):
        name, offset = _read_string(data, offset)
        names.append(name)
    return frame_id, tuple(names), offset
