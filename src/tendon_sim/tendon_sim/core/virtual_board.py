"""The simulated plant behind a virtual Sensoray 626 board.

The plant is stepped one sample period at a time with the DAC codes held (ZOH); what it
returns are board codes quantized exactly as the real board, its encoders and its ADC
would produce them, so the bridge above cannot tell it from hardware (thesis 7.4.3).

With a multiplexer in the channel map (the UB Hand's two interfacing boards, 2.6), each
write carries the output board's slot, whose actuators alone take the new values (the
demultiplexer's sample-and-hold keeps the others), and the slot the input board is to
address next; the ADC then reads that slot's sensors, and the board message ends with it.
The output slot ``slots`` (one past the last) addresses every slot at once: the
boards' common line that zeroes all outputs in one write, for the safe state.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np

from daq_bridge.core.channels import ChannelMap
from ubhand_description.core.validation import ConfigError


@dataclass
class PlantModel:
    """A plant as the board sees it.

    Attributes
    ----------
    step : callable
        ``step(t, x, u, dt) -> x``: the state after ``dt`` with ``u`` held.
    output : callable
        ``output(x) -> y``, the measured signals, shape (n_outputs,).
    output_names : sequence of str
        Names of the outputs; the channel map's sensors refer to them.
    actuator_names : sequence of str
        The actuators, in the order of the model's first inputs.
    extra_inputs : ndarray
        Inputs not driven by the board (a load force), appended after the actuators.
    params : object
        The model's parameters (for fault injection and inspection), or None.
    integration : StepDoublingStats or None
        What step doubling did over the periods (``integrator: step_doubling``), or None.
    """

    step: Callable[[float, np.ndarray, np.ndarray, float], np.ndarray]
    output: Callable[[np.ndarray], np.ndarray]
    output_names: Sequence[str]
    actuator_names: Sequence[str]
    extra_inputs: np.ndarray
    params: object = None
    integration: object = None


class VirtualBoard:
    """One plant wired to one board through a channel map.

    Raises
    ------
    ConfigError
        When the map's actuators are not the model's, or a sensor names no output.
    """

    def __init__(self, model: PlantModel, channel_map: ChannelMap, x0: np.ndarray):
        if channel_map.actuator_names != list(model.actuator_names):
            raise ConfigError(f"{channel_map.source}: this plant's actuators are "
                              f"{list(model.actuator_names)} in that order; the map has "
                              f"{channel_map.actuator_names}.")
        unknown = sorted(set(channel_map.signal_names) - set(model.output_names))
        if unknown:
            raise ConfigError(f"{channel_map.source}: sensors {unknown} are no output of this "
                              f"plant (outputs: {list(model.output_names)}).")
        self.model = model
        self.channel_map = channel_map
        self.x = np.asarray(x0, dtype=float).copy()
        self.tick = 0
        self.codes = channel_map.zero_output_codes()
        self.select = 0
        self.input_select = 0
        self.applied = np.zeros(len(channel_map.actuators))
        # Sample tick at which each actuator last took a value (-1: never).
        self.latched_at = np.full(len(channel_map.actuators), -1, dtype=np.int64)
        self.stuck: dict[str, float] = {}
        index = {name: i for i, name in enumerate(model.output_names)}
        self._encoder_outputs = np.array([index[e.name] for e in channel_map.encoders],
                                         dtype=np.int64)
        self._analog_outputs = np.array([index[a.name] for a in channel_map.analog],
                                        dtype=np.int64)
        # The outputs of one state are read twice a period (the board's sensors and the
        # plant's true state); a hand's cost ~0.2 ms each. Kept while ``x`` is the same
        # array: a step replaces it (whoever edits it in place must assign it anew).
        self._outputs_of: np.ndarray | None = None
        self._outputs = np.zeros(len(index))

    @property
    def time(self) -> float:
        """Simulated time [s]."""
        return self.tick * self.channel_map.period

    def write(self, codes: np.ndarray, select: int = 0, input_select: int = 0) -> None:
        """Latch new DAC codes, shape (n_dac,), into the actuators of multiplexer slot
        ``select`` (all of them without a multiplexer), which hold them until rewritten;
        address the sensors of slot ``input_select`` for the next reading."""
        self.codes = np.asarray(codes, dtype=np.int64)
        self.select = int(select)
        self.input_select = int(input_select)
        mask = (np.ones(len(self.applied), dtype=bool) if self.select == self.channel_map.slots
                else self.channel_map.slot_mask(self.select))
        self.applied = np.where(mask, self.channel_map.decode_outputs(self.codes), self.applied)
        self.latched_at[mask] = self.tick

    def step(self) -> None:
        """Advance one sample period with the latched actuator values."""
        u = np.concatenate([self.applied, self.model.extra_inputs])
        self.x = self.model.step(self.time, self.x, u, self.channel_map.period)
        self.tick += 1

    def outputs(self) -> dict[str, float]:
        """True (unquantized) outputs by name."""
        return dict(zip(self.model.output_names, self.output_values()))

    def output_values(self) -> np.ndarray:
        """The model's outputs at the current state, shape (n_outputs,), in the order of
        ``model.output_names``; computed once per state (shared: copy to change)."""
        if self._outputs_of is not self.x:
            self._outputs = np.asarray(self.model.output(self.x), dtype=float)
            self._outputs_of = self.x
        return self._outputs

    def stick(self, signal: str, value: float) -> None:
        """Fault injection: the sensor of ``signal`` reads ``value`` from now on."""
        if signal not in self.model.output_names:
            raise KeyError(f"no sensor {signal!r}; outputs: {list(self.model.output_names)}")
        self.stuck[signal] = float(value)

    def read(self) -> np.ndarray:
        """Board input message: ADC codes (of the addressed slot's sensors), counter values
        and, with a multiplexer, that slot: shape (n_adc + n_counter [+ 1],)."""
        values = self.output_values()
        if self.stuck:
            values = values.copy()
            for name, value in self.stuck.items():
                values[self.model.output_names.index(name)] = value
        adc, counters = self.channel_map.encode_input_values(
            values[self._encoder_outputs], values[self._analog_outputs], self.tick,
            self.input_select)
        tail = [] if self.channel_map.multiplexer is None else [self.input_select]
        return np.concatenate([adc, counters, np.array(tail, dtype=np.int64)])
