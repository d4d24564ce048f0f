"""Smooth set-point trajectories for named channels (joint positions, stiffness, ...).

A trajectory is an initial value per channel and a list of segments. In each segment
every channel either holds its value or follows one shape starting from the value it had
at the segment's start::

    step      filtered step to ``to``: a critically damped second-order response
              v = v0 + (to - v0) (1 - (1 + s/tau) exp(-s/tau)),  s = time into the segment
    min_jerk  minimum-jerk move to ``to`` over the segment: v0 + (to - v0)(10 r^3 - 15 r^4 + 6 r^5)
    sine      v0 + amplitude sin(2 pi frequency s)

File layout (YAML)::

    initial: {theta: 0.0, stiffness: 60.0}
    segments:
      - duration: 1.0                                  # all channels hold
      - duration: 2.0
        theta: {shape: min_jerk, to: 0.3}
        stiffness: {shape: step, to: 150.0, tau: 0.05}

Values and rates are analytic, so a consumer gets exact set-point velocities.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping

import numpy as np

from ubhand_description.core.validation import ConfigError, Field, load_yaml_file, validate

SHAPES = {
    "hold": {"shape": Field("str", choices=("hold",))},
    "step": {"shape": Field("str", choices=("step",)),
             "to": Field("float", doc="target value"),
             "tau": Field("float", positive=True, doc="filter time constant [s]")},
    "min_jerk": {"shape": Field("str", choices=("min_jerk",)),
                 "to": Field("float", doc="target value")},
    "sine": {"shape": Field("str", choices=("sine",)),
             "amplitude": Field("float", doc="amplitude"),
             "frequency": Field("float", positive=True, doc="frequency [Hz]")},
}


@dataclass(frozen=True)
class Shape:
    """One channel's motion within a segment."""

    kind: str
    to: float = 0.0
    tau: float = 1.0
    amplitude: float = 0.0
    frequency: float = 1.0

    def evaluate(self, start: float, s: float, duration: float) -> tuple[float, float]:
        """Value and rate at time ``s`` [s] into a segment of ``duration`` [s]."""
        if self.kind == "hold":
            return start, 0.0
        delta = self.to - start
        if self.kind == "step":
            x = s / self.tau
            decay = math.exp(-x)
            return start + delta * (1.0 - (1.0 + x) * decay), delta * x * decay / self.tau
        if self.kind == "min_jerk":
            r = min(max(s / duration, 0.0), 1.0)
            value = start + delta * r ** 3 * (10.0 - 15.0 * r + 6.0 * r ** 2)
            rate = delta * 30.0 * r ** 2 * (1.0 - r) ** 2 / duration if s < duration else 0.0
            return value, rate
        w = 2.0 * math.pi * self.frequency
        return start + self.amplitude * math.sin(w * s), self.amplitude * w * math.cos(w * s)


@dataclass(frozen=True)
class Segment:
    duration: float
    shapes: Mapping[str, Shape]


class Trajectory:
    """Piecewise trajectory of named channels; see the module docstring.

    Parameters
    ----------
    initial : mapping of str to float
        Channel names and their values at t = 0.
    segments : list of Segment
        Consecutive segments; after the last one every channel holds its final value.
    """

    def __init__(self, initial: Mapping[str, float], segments: list[Segment]):
        self.channels = list(initial)
        self.segments = segments
        self._starts = []          # (t0, values at t0) of each segment
        t, values = 0.0, dict(initial)
        for segment in segments:
            self._starts.append((t, dict(values)))
            for name in self.channels:
                shape = segment.shapes.get(name, Shape("hold"))
                values[name] = shape.evaluate(values[name], segment.duration, segment.duration)[0]
            t += segment.duration
        self.duration = t
        self._final = values

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Values and rates of every channel at time ``t`` [s], each shape (n_channels,)."""
        index = None
        for i, (t0, _) in enumerate(self._starts):
            if t0 <= t < t0 + self.segments[i].duration:
                index = i
        if index is None:
            return np.array([self._final[c] for c in self.channels]), np.zeros(len(self.channels))
        t0, start = self._starts[index]
        segment = self.segments[index]
        out = [segment.shapes.get(c, Shape("hold")).evaluate(start[c], t - t0, segment.duration)
               for c in self.channels]
        return np.array([v for v, _ in out]), np.array([r for _, r in out])


def trajectory_from_mapping(data: Mapping, source: str,
                            channels: list[str] | None = None) -> Trajectory:
    """Build a :class:`Trajectory` from the YAML layout of the module docstring.

    Parameters
    ----------
    channels : list of str, optional
        The channels the consumer expects; ``initial`` must name exactly these.

    Raises
    ------
    ConfigError
        On unknown keys, a missing or unknown channel, an unknown shape, bad numbers.
    """
    if not isinstance(data, Mapping) or set(data) - {"initial", "segments"} or "initial" not in data:
        raise ConfigError(f"{source}: expected keys 'initial' (channel: value) and 'segments' "
                          f"(a list). Fix the file's top level.")
    initial_raw = data["initial"]
    if not isinstance(initial_raw, Mapping) or not initial_raw:
        raise ConfigError(f"{source}: 'initial' must map channel names to values.")
    initial = validate(f"{source} [initial]", initial_raw,
                       {name: Field("float") for name in initial_raw})
    if channels is not None and list(initial) != list(channels):
        raise ConfigError(f"{source}: 'initial' names channels {list(initial)}; this consumer "
                          f"needs exactly {list(channels)} in that order.")
    segments_raw = data.get("segments") or []
    if not isinstance(segments_raw, list):
        raise ConfigError(f"{source}: 'segments' must be a list of segments.")
    segments = []
    for i, raw in enumerate(segments_raw):
        where = f"{source} [segments[{i}]]"
        if not isinstance(raw, Mapping) or "duration" not in raw:
            raise ConfigError(f"{where}: each segment needs a 'duration' [s].")
        unknown = sorted(set(raw) - set(initial) - {"duration"})
        if unknown:
            raise ConfigError(f"{where}: unknown key(s) {unknown}; a segment holds 'duration' "
                              f"and channel names {list(initial)}.")
        duration = validate(where, {"duration": raw["duration"]},
                            {"duration": Field("float", positive=True, doc="[s]")})["duration"]
        shapes = {}
        for name in initial:
            if name not in raw:
                continue
            spec = raw[name]
            kind = spec.get("shape") if isinstance(spec, Mapping) else None
            if kind not in SHAPES:
                raise ConfigError(f"{where} [{name}]: 'shape' must be one of {list(SHAPES)}, "
                                  f"got {kind!r}.")
            values = validate(f"{where} [{name}]", spec, SHAPES[kind])
            values["kind"] = values.pop("shape")
            shapes[name] = Shape(**values)
        segments.append(Segment(duration=duration, shapes=shapes))
    return Trajectory(initial, segments)


def load_trajectory(path: str | Path, channels: list[str] | None = None) -> Trajectory:
    """Load a trajectory file; see :func:`trajectory_from_mapping`."""
    data = load_yaml_file(path, "trajectory file", "give an absolute path or one relative "
                                                   "to the directory you start from.")
    return trajectory_from_mapping(data, str(path), channels)
