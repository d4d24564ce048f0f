"""Data-acquisition board descriptions and code <-> physical conversion.

The conversion follows comedilib's linear ``comedi_to_phys`` / ``comedi_from_phys``:
``phys = min + (max - min) * code / maxdata`` and the rounded, clamped inverse, so the
``sim`` and ``comedi`` backends quantize identically.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class AnalogRange:
    """A subdevice's voltage range and resolution.

    Attributes
    ----------
    min, max : float
        Range limits [V].
    maxdata : int
        Largest code (2**bits - 1).
    """

    min: float
    max: float
    maxdata: int

    @property
    def lsb(self) -> float:
        """Volts per code step [V]."""
        return (self.max - self.min) / self.maxdata

    def to_phys(self, code):
        """Volts for ``code`` (scalar or array)."""
        return self.min + (self.max - self.min) * np.asarray(code, dtype=float) / self.maxdata

    def from_phys(self, volts):
        """Nearest code for ``volts``, clamped to [0, maxdata] (array of int64)."""
        code = np.floor((np.asarray(volts, dtype=float) - self.min) / (self.max - self.min)
                        * self.maxdata + 0.5)
        return np.clip(code, 0, self.maxdata).astype(np.int64)


@dataclass(frozen=True)
class BoardDescription:
    """What the bridge needs to know about a board.

    Attributes
    ----------
    name : str
        Driver board name (as comedi reports it, e.g. ``s626``).
    n_dac, n_adc, n_counter, n_dio : int
        Channels per subdevice.
    dac, adc : AnalogRange
        Output and input ranges.
    counter_bits : int
        Width of the encoder counters.
    """

    name: str
    n_dac: int
    n_adc: int
    n_counter: int
    n_dio: int
    dac: AnalogRange
    adc: AnalogRange
    counter_bits: int



# Sensoray 626: 4 x 14-bit DAC and 16 x 16-bit differential ADC, both +-10 V;
# 6 x 24-bit encoder counters; 48 digital I/O (Sensoray 626 manual, comedi s626 driver).
SENSORAY_626 = BoardDescription(
    name="s626", n_dac=4, n_adc=16, n_counter=6, n_dio=48,
    dac=AnalogRange(-10.0, 10.0, (1 << 14) - 1),
    adc=AnalogRange(-10.0, 10.0, (1 << 16) - 1),
    counter_bits=24,
)

BOARDS = {SENSORAY_626.name: SENSORAY_626}
