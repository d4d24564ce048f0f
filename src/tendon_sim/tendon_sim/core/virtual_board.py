"""The simulated plant behind a virtual Sensoray 626 board.

The plant is stepped one sample period at a time with the DAC codes held (ZOH); what it
returns are board codes quantized exactly as the real board and encoders would produce
them, so the bridge above cannot tell it from hardware (thesis 7.4.3).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from daq_bridge.core.channels import ChannelMap

from .integrators import rk4


@dataclass
class PlantModel:
    """A model ``f(t, x, u, p)`` with its output map and parameters."""

    f: Callable
    output: Callable[[np.ndarray], np.ndarray]
    params: object
    substeps: int


class VirtualBoard:
    """One plant wired to one board through a channel map.

    Parameters
    ----------
    model : PlantModel
        Inputs are the channel map's actuators in order; outputs its encoders in order.
    channel_map : ChannelMap
        The wiring shared with the bridge.
    x0 : ndarray
        Initial state.
    """

    def __init__(self, model: PlantModel, channel_map: ChannelMap, x0: np.ndarray):
        self.model = model
        self.channel_map = channel_map
        self.x = np.asarray(x0, dtype=float).copy()
        self.tick = 0
        self.codes = channel_map.zero_output_codes()
        self.applied = np.zeros(len(channel_map.actuators))

    @property
    def time(self) -> float:
        """Simulated time [s]."""
        return self.tick * self.channel_map.period

    def write(self, codes: np.ndarray) -> None:
        """Latch new DAC codes, shape (n_dac,); they hold until the next write."""
        self.codes = np.asarray(codes, dtype=np.int64)

    def step(self) -> None:
        """Advance one sample period with the latched codes."""
        self.applied = self.channel_map.decode_outputs(self.codes)
        period = self.channel_map.period
        self.x = rk4(self.model.f, self.time, self.x, self.applied, self.model.params, period,
                     self.model.substeps)
        self.tick += 1

    def read(self) -> np.ndarray:
        """Board input message: ADC codes then counter values, shape (n_adc + n_counter,)."""
        adc, counters = self.channel_map.encode_inputs(self.model.output(self.x), self.tick)
        return np.concatenate([adc, counters])
