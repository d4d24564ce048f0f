"""Channel maps: which board channel carries which signal, and its scaling.

One YAML file describes the wiring; the bridge (any backend) and the virtual board of
the simulated plant read the same file, so simulation and hardware are wired alike.
Layout (SI units)::

    board: s626                      # a key of daq_bridge.core.board.BOARDS
    sample_clock: {counter: 5, period: 0.001}   # counter counting 1 ms sample ticks
    actuators:                       # DAC outputs, physical = scale * volts
      alpha: {dac: 0, scale: 0.106, limit: 1.0}
    encoders:                        # counters, rad = sign * 2 pi * counts / counts_per_rev
      theta: {counter: 0, counts_per_rev: 16384, sign: 1}      #   + offset (default 0)
    analog_inputs:                   # ADC inputs, physical = scale * volts
      t_in: {adc: 2, scale: 10.0, joint: x_act, field: effort}

Signals are named as the plant model names its outputs. The bridge publishes them as one
JointState: an encoder is the position of the joint of its own name; an analog input is
the ``position`` or ``effort`` of the joint it names. ``encoders`` and ``analog_inputs``
are each optional, not both.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ubhand_description.core.validation import ConfigError, Field, load_yaml_file, validate

from . import codec
from .board import BOARDS, BoardDescription

TOP_KEYS = ("board", "sample_clock", "actuators", "encoders", "analog_inputs", "multiplexer")
MUX_SCHEMA = {
    "select_lines": Field("int_list", low=0,
                          doc="digital outputs that address the output (DAC) board's slot"),
    "input_select_lines": Field("int_list", low=0,
                                doc="digital outputs that address the input (ADC) board's slot"),
    "slots": Field("int", low=2, doc="actuators (sensors) sharing each DAC (ADC) channel"),
}
FIELDS = ("position", "effort")
CLOCK_SCHEMA = {
    "counter": Field("int", low=0, doc="counter channel counting sample ticks"),
    "period": Field("float", positive=True, doc="sample period [s]"),
}
ACTUATOR_SCHEMA = {
    "dac": Field("int", low=0, doc="DAC channel"),
    "scale": Field("float", doc="physical units per volt, non-zero (e.g. N m/V)"),
    "limit": Field("float", positive=True, doc="largest magnitude written (physical units)"),
    "slot": Field("int", default=0, low=0, doc="multiplexer slot (0 without a multiplexer)"),
}
ANALOG_SCHEMA = {
    "adc": Field("int", low=0, doc="ADC channel"),
    "scale": Field("float", doc="physical units per volt, non-zero"),
    "joint": Field("str", doc="JointState name it belongs to"),
    "field": Field("str", choices=FIELDS, doc="JointState field it fills"),
    "slot": Field("int", default=0, low=0, doc="multiplexer slot (0 without a multiplexer)"),
}
ENCODER_SCHEMA = {
    "counter": Field("int", low=0, doc="counter channel"),
    "counts_per_rev": Field("int", low=1, doc="counts per revolution after quadrature"),
    "sign": Field("int", low=-1, high=1, doc="+1 or -1"),
    "offset": Field("float", default=0.0,
                    doc="the angle at zero counts [rad]: an incremental encoder counts from "
                        "where it was powered"),
}


@dataclass(frozen=True)
class Actuator:
    """One DAC output: ``volts = value / scale``, ``|value| <= limit``."""

    name: str
    dac: int
    scale: float
    limit: float
    slot: int = 0


@dataclass(frozen=True)
class Multiplexer:
    """The UB Hand's two interfacing boards (thesis 2.6, Fig. 2.18): ``slots`` actuators
    share each DAC channel (demultiplexed by the output board, addressed in binary on
    ``select_lines``) and ``slots`` sensors each ADC channel (multiplexed by the input
    board, addressed on ``input_select_lines``).

    One read/write cycle serves one slot: read that slot's sensors, write its actuators,
    then address the next slot's sensors, so that they settle before the next cycle's
    conversion. Each actuator and sensor is refreshed once every ``slots`` cycles (4 ms
    for the hand), and an actuator's command is computed from its own sensors' reading
    of the same cycle."""

    select_lines: tuple[int, ...]
    input_select_lines: tuple[int, ...]
    slots: int


@dataclass(frozen=True)
class Encoder:
    """One encoder counter: ``rad = sign * 2 pi * counts / counts_per_rev + offset``."""

    name: str
    counter: int
    counts_per_rev: int
    sign: int
    offset: float = 0.0

    @property
    def rad_per_count(self) -> float:
        """Resolution [rad]."""
        return 2.0 * math.pi / self.counts_per_rev


@dataclass(frozen=True)
class AnalogInput:
    """One ADC input: ``value = scale * volts``, published as ``field`` of ``joint``."""

    name: str
    adc: int
    scale: float
    joint: str
    field: str
    slot: int = 0


@dataclass(frozen=True)
class ChannelMap:
    """The wiring of one device to one board."""

    board: BoardDescription
    actuators: tuple[Actuator, ...]
    encoders: tuple[Encoder, ...]
    analog: tuple[AnalogInput, ...]
    clock_counter: int
    period: float
    source: str
    multiplexer: Multiplexer | None = None

    @property
    def joints(self) -> list[str]:
        """JointState names: encoders, then the joints the analog inputs name."""
        names = [e.name for e in self.encoders]
        for a in self.analog:
            if a.joint not in names:
                names.append(a.joint)
        return names

    @property
    def signal_names(self) -> list[str]:
        """Every measured signal: encoders then analog inputs."""
        return [e.name for e in self.encoders] + [a.name for a in self.analog]

    @property
    def actuator_names(self) -> list[str]:
        return [a.name for a in self.actuators]

    @property
    def encoder_names(self) -> list[str]:
        return [e.name for e in self.encoders]

    # -- outputs: physical <-> DAC codes --------------------------------------------------
    @property
    def slots(self) -> int:
        """Read/write cycles for one full update (1 without a multiplexer)."""
        return 1 if self.multiplexer is None else self.multiplexer.slots

    def joint_slot(self, joint: str) -> int | None:
        """The multiplexer slot whose cycle refreshes ``joint`` (None: every cycle)."""
        if self.multiplexer is None:
            return None
        slots = {a.slot for a in self.analog if a.joint == joint}
        return slots.pop() if slots else None

    @functools.cached_property
    def _slot_joints(self) -> dict[int | None, list[str]]:
        """Per multiplexer slot (None: no multiplexer), the joints its cycle refreshes;
        worked out once, since the bridge needs it every sample."""
        slot_of = {j: self.joint_slot(j) for j in self.joints}
        keys = [None] + list(range(self.slots))
        return {key: [j for j, s in slot_of.items() if key is None or s in (None, key)]
                for key in keys}

    @functools.cached_property
    def _arrays(self) -> dict[str, np.ndarray]:
        """Each channel list as index, scale and slot arrays for :mod:`.codec`."""
        def column(items, attribute, dtype):
            return np.array([getattr(item, attribute) for item in items], dtype=dtype)

        return {"dac": column(self.actuators, "dac", np.int64),
                "actuator_scale": column(self.actuators, "scale", float),
                "limit": column(self.actuators, "limit", float),
                "actuator_slot": column(self.actuators, "slot", np.int64),
                "counter": column(self.encoders, "counter", np.int64),
                "sign": column(self.encoders, "sign", float),
                "offset": column(self.encoders, "offset", float),
                "rad_per_count": column(self.encoders, "rad_per_count", float),
                "adc": column(self.analog, "adc", np.int64),
                "analog_scale": column(self.analog, "scale", float),
                "analog_slot": column(self.analog, "slot", np.int64)}

    def encode_outputs(self, values: np.ndarray, slot: int = 0) -> np.ndarray:
        """DAC codes, shape (n_dac,), for actuator values in :attr:`actuator_names` order:
        the actuators of multiplexer ``slot`` on their channels.

        Values are clipped to each actuator's limit; unused channels are held at 0 V.
        """
        a, dac = self._arrays, self.board.dac
        return codec.encode_outputs(np.asarray(values, dtype=float), a["dac"],
                                    a["actuator_scale"], a["limit"], a["actuator_slot"], slot,
                                    self.board.n_dac, dac.min, dac.max, dac.maxdata)

    def zero_output_codes(self) -> np.ndarray:
        """DAC codes that command zero on every actuator, shape (n_dac,)."""
        return self.encode_outputs(np.zeros(len(self.actuators)))

    def decode_outputs(self, codes: np.ndarray) -> np.ndarray:
        """Actuator values, shape (n_actuators,), that DAC ``codes`` produce (each
        actuator read from its channel, whatever slot is selected)."""
        a, dac = self._arrays, self.board.dac
        return codec.decode_channels(np.asarray(codes, dtype=np.int64), a["dac"],
                                     a["actuator_scale"], dac.min, dac.max, dac.maxdata)

    @functools.cached_property
    def _slot_masks(self) -> dict[tuple[int, bool], np.ndarray]:
        return {(slot, analog): np.array([c.slot == slot for c in channels], dtype=bool)
                for slot in range(self.slots)
                for analog, channels in ((False, self.actuators), (True, self.analog))}

    def slot_mask(self, slot: int, analog: bool = False) -> np.ndarray:
        """Which actuators (or analog inputs) multiplexer ``slot`` serves, shape (n,)
        (a shared array: copy it to change it)."""
        mask = self._slot_masks.get((slot, analog))
        if mask is None:
            return np.zeros(len(self.analog if analog else self.actuators), dtype=bool)
        return mask

    # -- inputs: physical <-> counter codes -----------------------------------------------
    def encode_inputs(self, signals, tick: int, slot: int = 0) -> tuple[np.ndarray, np.ndarray]:
        """Board input codes for the measured ``signals`` (name -> physical value), with
        the analog inputs of multiplexer ``slot`` on the ADC.

        Returns
        -------
        adc : ndarray of int, shape (n_adc,)
            ADC codes; channels this map does not wire read 0 V.
        counters : ndarray of int, shape (n_counter,)
            Counter values, wrapped to the counter width; the sample clock counts ``tick``.
        """
        return self.encode_input_values(
            np.array([signals[e.name] for e in self.encoders], dtype=float),
            np.array([signals[a.name] for a in self.analog], dtype=float), tick, slot)

    def encode_input_values(self, positions: np.ndarray, analog: np.ndarray, tick: int,
                            slot: int = 0) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`encode_inputs` from arrays: encoder angles [rad], shape (n_encoders,),
        and analog values, shape (n_analog,), in map order."""
        a, board = self._arrays, self.board
        counters, adc = codec.encode_inputs(
            positions, a["sign"], a["offset"], a["rad_per_count"], a["counter"],
            board.n_counter, 1 << board.counter_bits, tick, self.clock_counter, analog,
            a["adc"], a["analog_scale"], a["analog_slot"], slot, board.n_adc, board.adc.min,
            board.adc.max, board.adc.maxdata)
        return adc, counters

    def joint_fields(self, positions: np.ndarray, analog: np.ndarray, slot: int | None = None
                     ) -> tuple[list[str], dict[str, np.ndarray]]:
        """JointState names and fields (``position``, and ``effort`` when wired) from
        encoder positions and analog values in map order.

        With a multiplexer, only the joints that multiplexer ``slot``'s cycle refreshed
        (and those read every cycle) are returned: a value is published when it was
        measured, never held over from an older cycle.
        """
        joints = self._slot_joints[slot]
        index = {name: i for i, name in enumerate(joints)}
        fields: dict[str, np.ndarray] = {}
        for encoder, value in zip(self.encoders, positions):
            if encoder.name in index:
                fields.setdefault("position", np.zeros(len(joints)))[index[encoder.name]] = value
        for channel, value in zip(self.analog, analog):
            if channel.joint in index:
                fields.setdefault(channel.field, np.zeros(len(joints)))[
                    index[channel.joint]] = value
        return list(joints), fields

    def decode_analog(self, adc: np.ndarray) -> np.ndarray:
        """Physical values of the analog inputs, in map order, from ADC codes (each
        input read from its channel, whatever slot is selected)."""
        a, rng = self._arrays, self.board.adc
        return codec.decode_channels(np.asarray(adc, dtype=np.int64), a["adc"],
                                     a["analog_scale"], rng.min, rng.max, rng.maxdata)


class InputDecoder:
    """Turns successive raw counter readings into positions and sample times.

    Counters wrap; the decoder keeps the last raw value of each to unwrap them, so one
    instance must see every reading of one board in order.
    """

    def __init__(self, channel_map: ChannelMap):
        self._map = channel_map
        self._raw: np.ndarray | None = None
        self._counts = np.zeros(channel_map.board.n_counter, dtype=np.int64)

    def reset(self) -> None:
        """Forget the counter history (after a board re-open)."""
        self._raw = None

    def decode(self, counters: np.ndarray) -> tuple[float, np.ndarray]:
        """Sample time [s] and encoder positions [rad] in :attr:`ChannelMap.encoder_names` order."""
        counters = np.asarray(counters, dtype=np.int64)
        span = 1 << self._map.board.counter_bits
        if self._raw is None:
            self._counts = np.where(counters >= span // 2, counters - span, counters)
        else:
            self._counts = codec.unwrap_counters(self._counts, self._raw, counters, span)
        self._raw = counters
        a = self._map._arrays
        positions = codec.decode_positions(self._counts, a["sign"], a["rad_per_count"],
                                           a["offset"], a["counter"])
        return float(self._counts[self._map.clock_counter]) * self._map.period, positions


def _section(path: Path, data: dict, key: str) -> dict:
    section = data.get(key)
    if not isinstance(section, dict) or not section:
        raise ConfigError(f"{path}: '{key}' must map signal names to channel entries. "
                          f"Fix: add at least one entry.")
    return section


def _scaled_channel(path, where: str, entry, schema, channel_key: str, available: int,
                    board_name: str) -> dict:
    """Validate one DAC or ADC entry: a non-zero scale and a channel the board has."""
    values = validate(f"{path} [{where}]", entry, schema)
    if values["scale"] == 0.0:
        raise ConfigError(f"{path} [{where}]: 'scale' is 0. Fix: give the physical units per "
                          f"volt of the amplifier or sensor.")
    if values[channel_key] >= available:
        raise ConfigError(f"{path} [{where}]: {channel_key} {values[channel_key]} does not "
                          f"exist on {board_name} (channels 0-{available - 1}).")
    return values


def _check_joint_fields(path, encoders, analog) -> None:
    """Each JointState field is filled for every joint or for none (its arrays must
    match the names), and no joint field is measured twice."""
    filled: dict[str, set] = {e.name: {"position"} for e in encoders}
    for a in analog:
        fields = filled.setdefault(a.joint, set())
        if a.field in fields:
            raise ConfigError(f"{path} [analog_inputs.{a.name}]: {a.joint}.{a.field} is "
                              f"already measured. Fix: give each joint field one sensor.")
        fields.add(a.field)
    for field_name in FIELDS:
        having = [j for j, f in filled.items() if field_name in f]
        if having and len(having) != len(filled):
            missing = sorted(set(filled) - set(having))
            raise ConfigError(f"{path}: joints {missing} have no {field_name} while others do; "
                              f"a JointState needs it for all. Fix: wire one for each.")


def load_channel_map(path: str | Path) -> ChannelMap:
    """Load and validate a channel map file.

    Raises
    ------
    ConfigError
        On a missing file, unknown keys, a channel beyond the board's, a channel used
        twice, or a zero scale.
    """
    path = Path(path)
    data = load_yaml_file(path, "channel map", "give the path of a channel map YAML (see "
                                               "config/dlr_joint_channels.yaml).")
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected a mapping with keys {', '.join(TOP_KEYS)}.")
    unknown = sorted(set(data) - set(TOP_KEYS))
    if unknown:
        raise ConfigError(f"{path}: unknown key(s) {unknown}; allowed: {', '.join(TOP_KEYS)}.")
    if "board" not in data:
        raise ConfigError(f"{path}: 'board' is missing. Fix: add e.g. 'board: s626'.")
    board = BOARDS.get(data["board"])
    if board is None:
        raise ConfigError(f"{path}: board {data['board']!r} is unknown; known boards: "
                          f"{', '.join(BOARDS)}.")
    clock = validate(f"{path} [sample_clock]", data.get("sample_clock"), CLOCK_SCHEMA)
    actuators = []
    for name, entry in _section(path, data, "actuators").items():
        values = _scaled_channel(path, f"actuators.{name}", entry, ACTUATOR_SCHEMA, "dac",
                                 board.n_dac, board.name)
        actuators.append(Actuator(name=str(name), **values))
    encoders = []
    if not data.get("encoders") and not data.get("analog_inputs"):
        raise ConfigError(f"{path}: no sensors: give 'encoders', 'analog_inputs' or both.")
    for name, entry in (data.get("encoders") or {}).items():
        values = validate(f"{path} [encoders.{name}]", entry, ENCODER_SCHEMA)
        if values["sign"] == 0:
            raise ConfigError(f"{path} [encoders.{name}]: 'sign' must be +1 or -1.")
        encoders.append(Encoder(name=str(name), **values))
    analog = []
    for name, entry in (data.get("analog_inputs") or {}).items():
        values = _scaled_channel(path, f"analog_inputs.{name}", entry, ANALOG_SCHEMA, "adc",
                                 board.n_adc, board.name)
        analog.append(AnalogInput(name=str(name), **values))
    _check_joint_fields(path, encoders, analog)
    counters = [e.counter for e in encoders] + [clock["counter"]]
    for channel in counters:
        if channel >= board.n_counter:
            raise ConfigError(f"{path}: counter {channel} does not exist on {board.name} "
                              f"(channels 0-{board.n_counter - 1}).")
    multiplexer = None
    if data.get("multiplexer") is not None:
        mux = validate(f"{path} [multiplexer]", data["multiplexer"], MUX_SCHEMA)
        multiplexer = Multiplexer(tuple(mux["select_lines"]), tuple(mux["input_select_lines"]),
                                  mux["slots"])
        for key, lines in (("select_lines", multiplexer.select_lines),
                           ("input_select_lines", multiplexer.input_select_lines)):
            if (1 << len(lines)) < multiplexer.slots:
                raise ConfigError(f"{path} [multiplexer]: {len(lines)} {key} address "
                                  f"{1 << len(lines)} slots, not {multiplexer.slots}. Fix: add "
                                  f"lines or lower 'slots'.")
        lines = multiplexer.select_lines + multiplexer.input_select_lines
        beyond = [c for c in lines if c >= board.n_dio]
        if beyond:
            raise ConfigError(f"{path} [multiplexer]: digital line(s) {beyond} do not exist on "
                              f"{board.name} (0-{board.n_dio - 1}).")
        if len(set(lines)) != len(lines):
            raise ConfigError(f"{path} [multiplexer]: a digital line is used twice ({list(lines)})."
                              f" Fix: give each select line its own channel.")
        encoder_names = {e.name for e in encoders}
        for joint in sorted({a.joint for a in analog}):
            joint_slots = sorted({a.slot for a in analog if a.joint == joint})
            if len(joint_slots) > 1 or joint in encoder_names:
                also = " and an encoder, read every cycle" if joint in encoder_names else ""
                raise ConfigError(f"{path} [analog_inputs]: joint {joint!r} has multiplexed "
                                  f"sensors in slots {joint_slots}{also}, so no cycle would "
                                  f"measure it whole. Fix: put all of a joint's sensors in one "
                                  f"slot, and no encoder on a multiplexed joint.")
    slots = multiplexer.slots if multiplexer is not None else 1
    for kind, channels in (("actuators", actuators), ("analog_inputs", analog)):
        for channel in channels:
            if channel.slot >= slots:
                raise ConfigError(f"{path} [{kind}.{channel.name}]: slot {channel.slot} with "
                                  f"{slots} slot(s). Fix: give a slot below {slots}.")
    dacs = [(a.dac, a.slot) for a in actuators]
    adcs = [(a.adc, a.slot) for a in analog]
    for kind, used in (("counter", counters), ("dac", dacs), ("adc", adcs)):
        if len(set(used)) != len(used):
            raise ConfigError(f"{path}: a {kind} channel is used twice ({used}). Fix: give "
                              f"each signal its own channel.")
    return ChannelMap(board=board, actuators=tuple(actuators), encoders=tuple(encoders),
                      analog=tuple(analog), multiplexer=multiplexer,
                      clock_counter=clock["counter"], period=clock["period"], source=str(path))
