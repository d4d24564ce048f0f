"""The ``comedi`` backend: a COMEDI board (the Sensoray 626 by default) through comedilib.

Bindings are ctypes over the system's comedilib (Debian package ``libcomedi0``, file
``libcomedi.so.0``), loaded only when this backend is built. The same channel map as the
``sim`` backend decides which channel carries which signal; codes are converted with
comedilib's own ``comedi_to_phys`` / ``comedi_from_phys`` and the ranges and maxdata the
driver reports, then scaled by the map (physical units per volt).

Each read cycle reads the sample-clock counter first (on the simulated board of the
tests that read latches the sample), then the encoder counters and the analog inputs.
With a multiplexer in the map (the UB Hand's two interfacing boards, thesis 2.6), each
cycle serves one slot: the read takes the analog inputs of the slot the input board
addresses, the write puts that slot's actuators' values on the DAC with the output
board addressed to the same slot, then addresses the next slot's sensors (so they
settle before the next conversion). Every actuator and sensor is refreshed once per
``slots`` cycles.

Start-up problems (no library, no device file, no permission, another board, a missing
subdevice, a channel the board does not have) are :class:`Result` errors whose message
names the device, what was expected and the fix; the bridge refuses to start on them.
Run-time read/write errors are results too: the bridge counts them and zeroes outputs.
"""
from __future__ import annotations

import ctypes
import errno as errno_codes
import os

import numpy as np

from .backends import OK, Result, Sample, Status
from .channels import ChannelMap, InputDecoder

SUBD_AI, SUBD_AO, SUBD_DIO, SUBD_COUNTER = 1, 2, 5, 6
COMEDI_OUTPUT = 1
AREF_GROUND = 0
LIBRARY_FIX = ("install comedilib (Debian: apt-get install libcomedi0) or set the bridge's "
               "'comedi_library' parameter to its path")


class ComediRange(ctypes.Structure):
    _fields_ = [("min", ctypes.c_double), ("max", ctypes.c_double), ("unit", ctypes.c_uint)]


def load_library(path: str) -> ctypes.CDLL:
    """comedilib with the signatures of comedilib.h for the calls this backend makes.

    Raises
    ------
    OSError
        When the library cannot be loaded.
    """
    lib = ctypes.CDLL(path, use_errno=True)
    handle, uint, lsampl = ctypes.c_void_p, ctypes.c_uint, ctypes.c_uint
    signatures = {
        "comedi_open": ([ctypes.c_char_p], handle),
        "comedi_close": ([handle], ctypes.c_int),
        "comedi_get_board_name": ([handle], ctypes.c_char_p),
        "comedi_find_subdevice_by_type": ([handle, ctypes.c_int, uint], ctypes.c_int),
        "comedi_get_n_channels": ([handle, uint], ctypes.c_int),
        "comedi_get_maxdata": ([handle, uint, uint], lsampl),
        "comedi_get_range": ([handle, uint, uint, uint], ctypes.POINTER(ComediRange)),
        "comedi_to_phys": ([lsampl, ctypes.POINTER(ComediRange), lsampl], ctypes.c_double),
        "comedi_from_phys": ([ctypes.c_double, ctypes.POINTER(ComediRange), lsampl], lsampl),
        "comedi_data_read": ([handle, uint, uint, uint, uint, ctypes.POINTER(lsampl)],
                             ctypes.c_int),
        "comedi_data_write": ([handle, uint, uint, uint, uint, lsampl], ctypes.c_int),
        "comedi_dio_config": ([handle, uint, uint, uint], ctypes.c_int),
        "comedi_dio_write": ([handle, uint, uint, uint], ctypes.c_int),
        "comedi_errno": ([], ctypes.c_int),
        "comedi_strerror": ([ctypes.c_int], ctypes.c_char_p),
    }
    for name, (args, result) in signatures.items():
        function = getattr(lib, name)
        function.argtypes, function.restype = args, result
    return lib


class ComediBackend:
    """A COMEDI device behind the :class:`~daq_bridge.core.backends.Backend` interface.

    Parameters
    ----------
    channel_map : ChannelMap
        The wiring (the same file as the sim backend's).
    device : str
        Device file, e.g. ``/dev/comedi0``.
    library : str
        comedilib to load (``libcomedi.so.0``; the tests give their stub's path).
    board_names : sequence of str
        Board names accepted (``s626`` for the Sensoray 626).
    """

    def __init__(self, channel_map: ChannelMap, device: str, library: str,
                 board_names=("s626",)):
        self.channel_map = channel_map
        self.device = device
        self.library = library
        self.board_names = tuple(board_names)
        self._lib = None
        self._handle = None
        self._decoder = InputDecoder(channel_map)
        self._input_slot = 0          # the slot the input board addresses
        self._read_slot = 0           # the slot the last read took
        self.subdevices: dict[str, int] = {}

    # -- lifecycle ---------------------------------------------------------------------
    def _error(self, what: str, fix: str) -> Result:
        return Result(Status.ERROR, f"comedi device {self.device}: {what}. Fix: {fix}")

    def _last_error(self) -> str:
        code = self._lib.comedi_errno()
        return f"{self._lib.comedi_strerror(code).decode()} (errno {code})"

    def configure(self) -> Result:
        try:
            self._lib = load_library(self.library)
        except OSError as error:
            return self._error(f"cannot load comedilib '{self.library}' ({error})", LIBRARY_FIX)
        if not os.path.exists(self.device):
            return self._error("no such device file; expected a COMEDI device node",
                               "load the board's driver (modprobe s626) and check the "
                               "bridge's 'device' parameter")
        handle = self._lib.comedi_open(self.device.encode())
        if not handle:
            code = ctypes.get_errno() or self._lib.comedi_errno()
            if code in (errno_codes.EACCES, errno_codes.EPERM):
                return self._error("permission denied opening it",
                                   "add the user to the device's group (ls -l "
                                   f"{self.device}) or install a udev rule")
            return self._error(f"comedi_open failed: {os.strerror(code)}",
                               "check that the driver is loaded and the board is present")
        self._handle = handle
        name = (self._lib.comedi_get_board_name(handle) or b"").decode()
        if name not in self.board_names:
            return self._close_with(self._error(
                f"board is '{name}', expected one of {list(self.board_names)}",
                "point 'device' at the right board, or allow it in 'board_names'"))
        needed = {"analog output": SUBD_AO, "counter": SUBD_COUNTER}
        if self.channel_map.analog:
            needed["analog input"] = SUBD_AI
        if self.channel_map.multiplexer is not None:
            needed["digital I/O"] = SUBD_DIO
        for label, kind in needed.items():
            index = self._lib.comedi_find_subdevice_by_type(handle, kind, 0)
            if index < 0:
                return self._close_with(self._error(
                    f"board '{name}' has no {label} subdevice, which the channel map "
                    f"{self.channel_map.source} uses", "use a board that has one, or remove "
                                                      "those channels from the map"))
            self.subdevices[label] = index
        return self._check_channels(name)

    def _check_channels(self, name: str) -> Result:
        m = self.channel_map
        used = {"analog output": [a.dac for a in m.actuators],
                "counter": [e.counter for e in m.encoders] + [m.clock_counter]}
        if m.analog:
            used["analog input"] = [a.adc for a in m.analog]
        if m.multiplexer is not None:
            used["digital I/O"] = list(m.multiplexer.select_lines + m.multiplexer.input_select_lines)
        for label, channels in used.items():
            available = self._lib.comedi_get_n_channels(self._handle, self.subdevices[label])
            beyond = [c for c in channels if c >= available]
            if beyond:
                return self._close_with(self._error(
                    f"{label} channel(s) {beyond} of {m.source} do not exist on '{name}' "
                    f"({available} channels)", "correct the channel map"))
        self._ranges = {}
        for label, channels in used.items():
            if label in ("analog output", "analog input"):
                for channel in channels:
                    rng = self._lib.comedi_get_range(self._handle, self.subdevices[label],
                                                     channel, 0)
                    maxdata = self._lib.comedi_get_maxdata(self._handle,
                                                           self.subdevices[label], channel)
                    if not rng or maxdata == 0:
                        return self._close_with(self._error(
                            f"no range 0 for {label} channel {channel}: {self._last_error()}",
                            "check the driver"))
                    self._ranges[label, channel] = (rng, maxdata)
        self._decoder.reset()
        return OK

    def _close_with(self, result: Result) -> Result:
        if self._handle:
            self._lib.comedi_close(self._handle)
        self._handle = None
        return result

    def activate(self) -> Result:
        if self._handle is None:
            return self._error("not configured", "call configure() first")
        mux = self.channel_map.multiplexer
        if mux is not None:
            for line in mux.select_lines + mux.input_select_lines:
                if self._lib.comedi_dio_config(self._handle, self.subdevices["digital I/O"],
                                               line, COMEDI_OUTPUT) < 0:
                    return self._error(f"digital line {line} cannot be an output: "
                                       f"{self._last_error()}", "check the channel map")
        result = self._write_all(np.zeros(len(self.channel_map.actuators)))
        if result.ok and mux is not None and not self._address_input(0):
            return Result(Status.ERROR, f"{self.device}: select write failed: "
                                        f"{self._last_error()}")
        return result

    def deactivate(self) -> Result:
        if self._handle is None:
            return OK
        result = self._write_all(np.zeros(len(self.channel_map.actuators)))
        self._close_with(OK)
        return result

    # -- cycles ------------------------------------------------------------------------
    def _read(self, label: str, channel: int) -> int | None:
        data = ctypes.c_uint(0)
        if self._lib.comedi_data_read(self._handle, self.subdevices[label], channel, 0,
                                      AREF_GROUND, ctypes.byref(data)) < 0:
            return None
        return data.value

    def read(self) -> tuple[Result, Sample | None]:
        if self._handle is None:
            return Result(Status.ERROR, "backend is not active"), None
        m = self.channel_map
        counters = np.zeros(m.board.n_counter, dtype=np.int64)
        for channel in [m.clock_counter] + [e.counter for e in m.encoders]:
            value = self._read("counter", channel)
            if value is None:
                return Result(Status.ERROR, f"{self.device}: counter {channel} read failed: "
                                            f"{self._last_error()}"), None
            counters[channel] = value
        analog = np.full(len(m.analog), np.nan)
        for i, channel in enumerate(m.analog):
            if channel.slot != self._input_slot:
                continue
            code = self._read("analog input", channel.adc)
            if code is None:
                return Result(Status.ERROR, f"{self.device}: ADC {channel.adc} read failed: "
                                            f"{self._last_error()}"), None
            rng, maxdata = self._ranges["analog input", channel.adc]
            analog[i] = channel.scale * self._lib.comedi_to_phys(code, rng, maxdata)
        _, positions = self._decoder.decode(counters)
        self._read_slot = self._input_slot
        # The bridge stamps a comedi sample with its own clock: a real board's counters
        # carry no sample clock.
        return OK, Sample(time=None, positions=positions, analog=analog,
                          slot=None if m.multiplexer is None else self._read_slot)

    def _write_channel(self, actuator, value: float) -> bool:
        rng, maxdata = self._ranges["analog output", actuator.dac]
        volts = float(np.clip(value, -actuator.limit, actuator.limit)) / actuator.scale
        code = self._lib.comedi_from_phys(volts, rng, maxdata)
        return self._lib.comedi_data_write(self._handle, self.subdevices["analog output"],
                                           actuator.dac, 0, AREF_GROUND, code) >= 0

    def _address(self, lines, slot: int) -> bool:
        return all(self._lib.comedi_dio_write(self._handle, self.subdevices["digital I/O"], line,
                                              (slot >> bit) & 1) >= 0
                   for bit, line in enumerate(lines))

    def _address_input(self, slot: int) -> bool:
        if not self._address(self.channel_map.multiplexer.input_select_lines, slot):
            return False
        self._input_slot = slot
        return True

    def _write_all(self, values: np.ndarray) -> Result:
        mux = self.channel_map.multiplexer
        for slot in range(1 if mux is None else mux.slots):
            if not self._write_slot(values, slot):
                return Result(Status.ERROR, f"{self.device}: write failed: {self._last_error()}")
        return OK

    def _write_slot(self, values: np.ndarray, slot: int) -> bool:
        mux = self.channel_map.multiplexer
        if mux is not None and not self._address(mux.select_lines, slot):
            return False
        return all(self._write_channel(a, v) for a, v in zip(self.channel_map.actuators, values)
                   if a.slot == slot)

    def write_zero_everywhere(self) -> Result:
        """Zero on every actuator now: every slot written in this one cycle."""
        if self._handle is None:
            return Result(Status.ERROR, "backend is not active")
        result = self._write_all(np.zeros(len(self.channel_map.actuators)))
        mux = self.channel_map.multiplexer
        if result.ok and mux is not None and not self._address_input(
                (self._read_slot + 1) % mux.slots):
            return Result(Status.ERROR, f"{self.device}: select write failed: "
                                        f"{self._last_error()}")
        return result

    def write(self, values: np.ndarray) -> Result:
        if self._handle is None:
            return Result(Status.ERROR, "backend is not active")
        if len(values) != len(self.channel_map.actuators):
            return Result(Status.ERROR, f"{len(values)} actuator values, expected "
                                        f"{len(self.channel_map.actuators)}")
        mux = self.channel_map.multiplexer
        slot = 0 if mux is None else self._read_slot
        if not self._write_slot(np.asarray(values, dtype=float), slot) or (
                mux is not None and not self._address_input((slot + 1) % mux.slots)):
            return Result(Status.ERROR, f"{self.device}: write failed: {self._last_error()}")
        return OK
