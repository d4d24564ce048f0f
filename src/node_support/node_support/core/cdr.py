"""``sensor_msgs/msg/JointState`` in its DDS wire form (CDR, little-endian, the
encapsulation rmw_fastrtps writes), encoded without rclpy.

rclpy's ``serialize_message`` costs about 120 us a message here, more than a publish;
the 1 ms chain hands its outside streams to the relay process as these bytes instead
(:mod:`..relay`), about 5 us each: what does not change from message to message (the
frame id, the names, the arrays' lengths) is laid out once and reused.

Layout (OMG CDR: each primitive aligned to its size from the payload's start, after
the 4-byte encapsulation header): stamp (int32 s, uint32 ns), frame_id (uint32 length
with the terminating NUL, bytes, NUL), name (uint32 count, then each string as
frame_id), then position, velocity, effort (uint32 count, padding to 8, float64 each).
"""
from __future__ import annotations

import struct
from typing import Sequence

ENCAPSULATION = b"\x00\x01\x00\x00"        # CDR, little-endian, no options
_STAMP = struct.Struct("<iI")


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
