"""A CyberGlove-style glove, emulated: answers the polled binary protocol of
:mod:`.glove` with records of a hand that closes and opens.

:class:`GloveEmulator` is the pure part: bytes in (requests), bytes out (records), its
motion a function of the records it has sent, so that a session is the same however
fast it is polled. :mod:`ubhand_control.glove_emulator` serves it on a pseudo-terminal.
"""
from __future__ import annotations

import math

import numpy as np

from .glove import ERROR_HEADER, HEADER, REQUEST, TERMINATOR


class GloveEmulator:
    """The glove's side of the protocol.

    Parameters
    ----------
    n_sensors : int
        Data bytes per record (the calibration's ``sensors``).
    flexion : sequence of int
        The sensors that close the hand (the calibration's flexion joints); the others
        hold mid-range.
    cycle : float
        Seconds of records (one per ``period``) for one close-and-open.
    period : float
        The time one record stands for [s] (the glove task's 4 ms).
    unplugged : bool
        Answer every request with the error reply ``e g`` (glove not plugged in).
    """

    def __init__(self, n_sensors: int, flexion, cycle: float = 2.0, period: float = 0.004,
                 unplugged: bool = False):
        if not 1 <= n_sensors <= 255:
            raise ValueError(f"n_sensors must be 1..255, got {n_sensors}")
        self.n_sensors = n_sensors
        self.flexion = np.array(sorted(set(flexion)), dtype=int)
        if np.any((self.flexion < 0) | (self.flexion >= n_sensors)):
            raise ValueError(f"flexion sensors {self.flexion.tolist()} outside 0..{n_sensors - 1}")
        self.cycle, self.period, self.unplugged = cycle, period, unplugged
        self.sent = 0

    def raw(self, t: float) -> np.ndarray:
        """The record at ``t`` [s] of the session: raw bytes 1..255, shape (n_sensors,);
        the flexion sensors follow 1 - cos over a cycle (open, closed, open)."""
        values = np.full(self.n_sensors, 128.0)
        closing = 0.5 * (1.0 - math.cos(2.0 * math.pi * t / self.cycle))
        values[self.flexion] = 1.0 + 253.0 * closing
        return np.clip(np.rint(values), 1, 255).astype(np.uint8)

    def answer(self, received: bytes) -> bytes:
        """The bytes the glove sends back for what it ``received``: one record per
        request byte ``G``; anything else is ignored, as the glove does."""
        out = bytearray()
        for _ in range(received.count(REQUEST)):
            if self.unplugged:
                out += bytes((ERROR_HEADER, ord("g"), TERMINATOR))
                continue
            out.append(HEADER)
            out += self.raw(self.sent * self.period).tobytes()
            out.append(TERMINATOR)
            self.sent += 1
        return bytes(out)
