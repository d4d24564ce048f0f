"""Board backends behind one interface (after ros2_control's ``SystemInterface``).

Each call returns a :class:`Result` instead of raising, so the 1 ms loop can hold or
zero its outputs and report the status. Lifecycle: ``configure`` -> ``activate`` ->
``read``/``write`` ... -> ``deactivate``.
"""
from __future__ import annotations

import enum
from dataclasses import dataclass
from typing import Callable, Protocol

import numpy as np

from .channels import ChannelMap, InputDecoder


class Status(enum.Enum):
    OK = "ok"
    NO_DATA = "no_data"
    ERROR = "error"


@dataclass(frozen=True)
class Result:
    """Outcome of a backend call; ``message`` says what went wrong."""

    status: Status
    message: str = ""

    @property
    def ok(self) -> bool:
        return self.status is Status.OK


OK = Result(Status.OK)


@dataclass(frozen=True)
class Sample:
    """One board reading in physical units.

    Attributes
    ----------
    time : float or None
        Sample time from the board's sample clock [s]; None when the board has none
        (the bridge then stamps the sample with its own clock).
    positions : ndarray, shape (n_encoders,)
        Encoder positions [rad], in the channel map's order.
    analog : ndarray, shape (n_analog,)
        Analog inputs in physical units, in the channel map's order; with a multiplexer
        only those of ``slot`` were read (the others are NaN).
    slot : int or None
        The multiplexer slot this cycle read (None without a multiplexer).
    """

    time: float | None
    positions: np.ndarray
    analog: np.ndarray
    slot: int | None = None


class Backend(Protocol):
    """What the bridge node needs from a board."""

    channel_map: ChannelMap

    def configure(self) -> Result: ...

    def activate(self) -> Result: ...

    def read(self) -> tuple[Result, Sample | None]: ...

    def write(self, values: np.ndarray) -> Result: ...

    def write_zero_everywhere(self) -> Result: ...

    def deactivate(self) -> Result: ...


class SimBackend:
    """The simulated plant's virtual Sensoray 626, reached over the board topics.

    The node hands every received board message to :meth:`receive` and gives the
    backend a ``send_codes`` callable that publishes DAC codes to the plant. With a
    multiplexer, a cycle serves the slot the board message says it read: the write goes
    to that slot's actuators and addresses the next slot's sensors (both slots are sent
    after the codes).
    """

    def __init__(self, channel_map: ChannelMap, send_codes: Callable[[np.ndarray], None]):
        self.channel_map = channel_map
        self._send_codes = send_codes
        self._decoder = InputDecoder(channel_map)
        self._pending: tuple[np.ndarray, np.ndarray, int] | None = None
        self._active = False
        self._slot = 0
        self._muxed = channel_map.multiplexer is not None

    def configure(self) -> Result:
        self._decoder.reset()
        return OK

    def activate(self) -> Result:
        self._active = True
        return OK

    def deactivate(self) -> Result:
        if self._active:
            zero = self.channel_map.zero_output_codes()
            for slot in range(self.channel_map.slots):
                self._send(zero, slot)
        self._active = False
        return OK

    def _send(self, codes: np.ndarray, slot: int) -> None:
        if self._muxed:
            codes = np.append(codes, [slot, (slot + 1) % self.channel_map.slots])
        self._send_codes(codes)

    def receive(self, data: np.ndarray) -> Result:
        """Take one raw board message: ``n_adc`` ADC codes, ``n_counter`` counts and,
        with a multiplexer, the slot the ADC codes belong to."""
        board = self.channel_map.board
        expected = board.n_adc + board.n_counter + int(self._muxed)
        if len(data) != expected:
            return Result(Status.ERROR, f"board message has {len(data)} values, expected "
                                        f"{expected} ({board.n_adc} ADC + {board.n_counter} "
                                        f"counters{' + slot' if self._muxed else ''})")
        data = np.asarray(data, dtype=np.int64)
        slot = int(data[-1]) if self._muxed else 0
        if not 0 <= slot < self.channel_map.slots:
            return Result(Status.ERROR, f"board message names slot {slot}; the multiplexer "
                                        f"has {self.channel_map.slots}")
        self._pending = (data[:board.n_adc], data[board.n_adc:board.n_adc + board.n_counter],
                         slot)
        return OK

    def read(self) -> tuple[Result, Sample | None]:
        if not self._active:
            return Result(Status.ERROR, "backend is not active"), None
        if self._pending is None:
            return Result(Status.NO_DATA), None
        adc, counters, self._slot = self._pending
        self._pending = None
        time, positions = self._decoder.decode(counters)
        analog = self.channel_map.decode_analog(adc)
        if not self._muxed:
            return OK, Sample(time=time, positions=positions, analog=analog)
        analog[~self.channel_map.slot_mask(self._slot, analog=True)] = np.nan
        return OK, Sample(time=time, positions=positions, analog=analog, slot=self._slot)

    def write(self, values: np.ndarray) -> Result:
        if not self._active:
            return Result(Status.ERROR, "backend is not active")
        if len(values) != len(self.channel_map.actuators):
            return Result(Status.ERROR, f"{len(values)} actuator values, expected "
                                        f"{len(self.channel_map.actuators)}")
        self._send(self.channel_map.encode_outputs(np.asarray(values, dtype=float), self._slot),
                   self._slot)
        return OK

    def write_zero_everywhere(self) -> Result:
        """Zero on every actuator in this one write (with a multiplexer: all slots at
        once), in place of this cycle's write."""
        if not self._active:
            return Result(Status.ERROR, "backend is not active")
        zero = self.channel_map.zero_output_codes()
        if not self._muxed:
            self._send_codes(zero)
            return OK
        self._send_codes(np.append(zero, [self.channel_map.slots,
                                          (self._slot + 1) % self.channel_map.slots]))
        return OK
