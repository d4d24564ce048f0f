"""The channel map's code <-> physical conversions as compiled loops, run every sample.

Each function does in one call what :class:`~.channels.ChannelMap` describes channel by
channel; on a board's few channels a loop of numpy calls costs several microseconds a
call, these a fraction of one. The formulas are :class:`~.board.AnalogRange`'s (comedilib's
linear ``comedi_to_phys`` / ``comedi_from_phys``), evaluated in the same order, so the
codes are the same to the bit. Arrays: float64 values, int64 codes and indices.
"""
from __future__ import annotations

import math

import numpy as np

from ubhand_description.models.jit import njit


@njit(cache=True, error_model="numpy")
def volts_to_codes(volts, vmin, vmax, maxdata):
    """Nearest code for each voltage, clamped to [0, maxdata] (a NaN reads code 0, as
    a converter gives some code for any input): shape of ``volts``."""
    codes = np.empty(volts.shape[0], dtype=np.int64)
    for i in range(volts.shape[0]):
        code = (volts[i] - vmin) / (vmax - vmin) * maxdata + 0.5
        if not code > 0.0:                      # below the range, or NaN
            codes[i] = 0
        elif code >= maxdata:
            codes[i] = maxdata
        else:
            codes[i] = math.floor(code)
    return codes


@njit(cache=True, error_model="numpy")
def encode_outputs(values, dac, scale, limit, slot_of, slot, n_dac, vmin, vmax, maxdata):
    """DAC codes, shape (n_dac,): each actuator ``i`` of ``slot`` clipped to
    ``limit[i]``, divided by ``scale[i]`` onto channel ``dac[i]``; other channels 0 V."""
    volts = np.zeros(n_dac)
    for i in range(values.shape[0]):
        if slot_of[i] == slot:
            volts[dac[i]] = min(max(values[i], -limit[i]), limit[i]) / scale[i]
    return volts_to_codes(volts, vmin, vmax, maxdata)


@njit(cache=True, error_model="numpy")
def decode_channels(codes, channel, scale, vmin, vmax, maxdata):
    """Physical value of each channel ``i``: ``scale[i]`` times the voltage of code
    ``codes[channel[i]]``."""
    values = np.empty(channel.shape[0])
    for i in range(channel.shape[0]):
        values[i] = scale[i] * (vmin + (vmax - vmin) * codes[channel[i]] / maxdata)
    return values


@njit(cache=True, error_model="numpy")
def encode_inputs(positions, sign, offset, rad_per_count, counter, n_counter, span, tick,
                  clock_counter, analog, adc, analog_scale, analog_slot, slot, n_adc, vmin,
                  vmax, maxdata):
    """Counter values, shape (n_counter,) (wrapped to ``span``; the sample clock counts
    ``tick``), then ADC codes, shape (n_adc,) (the inputs of ``slot``; others 0 V)."""
    counters = np.zeros(n_counter, dtype=np.int64)
    for i in range(positions.shape[0]):
        counts = sign[i] * (positions[i] - offset[i]) / rad_per_count[i] + 0.5
        # A non-finite angle (a plant that diverged) counts 0: a counter holds some value.
        counters[counter[i]] = math.floor(counts) % span if math.isfinite(counts) else 0
    counters[clock_counter] = tick % span
    volts = np.zeros(n_adc)
    for i in range(analog.shape[0]):
        if analog_slot[i] == slot:
            volts[adc[i]] = analog[i] / analog_scale[i]
    return counters, volts_to_codes(volts, vmin, vmax, maxdata)


@njit(cache=True, error_model="numpy")
def unwrap_counters(counts, previous, raw, span):
    """Unwrapped counts after ``raw``: ``counts`` plus each counter's signed change from
    ``previous`` across wrap-around."""
    out = np.empty(counts.shape[0], dtype=np.int64)
    for i in range(counts.shape[0]):
        delta = (raw[i] - previous[i]) % span
        out[i] = counts[i] + (delta - span if delta >= span // 2 else delta)
    return out


@njit(cache=True, error_model="numpy")
def decode_positions(counts, sign, rad_per_count, offset, counter):
    """Encoder angles [rad]: ``sign * counts * rad_per_count + offset`` per encoder."""
    positions = np.empty(counter.shape[0])
    for i in range(counter.shape[0]):
        positions[i] = sign[i] * counts[counter[i]] * rad_per_count[i] + offset[i]
    return positions
