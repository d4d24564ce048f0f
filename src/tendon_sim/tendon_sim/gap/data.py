"""Experiment tables for the diagnosis: CSV in, validated and resampled.

A table has a header row, a strictly increasing time column ``t`` [s] (uniform or not)
and signal columns named as the model names its inputs and outputs, in SI units; other
columns are ignored. ``columns`` maps model names to other header names (``q=position``).
Every refusal names the file, the row or column, and the fix.
"""
from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from node_support.core.bag import bag_file


class DataError(ValueError):
    """A table was refused; the message says where and how to fix it."""


@dataclass(frozen=True)
class Experiment:
    """Uniformly resampled signals: t (m,), and each named signal (m,)."""

    source: str
    t: np.ndarray
    signals: Mapping[str, np.ndarray]

    @property
    def dt(self) -> float:
        return float(self.t[1] - self.t[0])

    def reversed(self, names) -> "Experiment":
        """The same experiment with those of ``names`` it has read with the other sign
        (another sign convention)."""
        return Experiment(self.source, self.t, {
            **self.signals, **{n: -self.signals[n] for n in names if n in self.signals}})

    def window(self, start: float, stop: float) -> "Experiment":
        """The samples with ``start <= t < stop`` [s], time restarting at zero."""
        keep = (self.t >= start) & (self.t < stop)
        if keep.sum() < 10:
            raise DataError(f"{self.source}: {keep.sum()} samples in [{start}, {stop}) s; at "
                            f"least 10 are needed.")
        t = self.t[keep]
        return Experiment(self.source, t - t[0], {k: v[keep] for k, v in self.signals.items()})


def load_csv(path: str | Path, names: Sequence[str],
             columns: Mapping[str, str] | None = None,
             optional: Sequence[str] = ()) -> Experiment:
    """Read ``names`` (and ``t``) from a CSV table; resample to its median step.

    ``optional`` names are read too when the table has them (after ``columns``), and
    left out otherwise: an output's measured rate, ``<output>_dot``, is one.

    Raises
    ------
    DataError
        On a missing file or column, a non-numeric or non-finite cell, a time column
        that does not strictly increase, or fewer than 10 rows.
    """
    path = Path(path)
    columns = dict(columns or {})
    if not path.is_file():
        raise DataError(f"{path}: file not found. Fix: give the path of a CSV table.")
    with open(path, newline="", encoding="utf-8") as stream:
        reader = csv.reader(stream)
        header = next(reader, None)
        if not header:
            raise DataError(f"{path}: empty file. Fix: the first row names the columns.")
        header = [h.strip() for h in header]
        present = [name for name in optional if columns.get(name, name) in header]
        names = [*names, *present]
        wanted = ["t", *names]
        index = {}
        for name in wanted:
            column = columns.get(name, name)
            if column not in header:
                raise DataError(f"{path}: column '{column}' (for '{name}') is missing; the "
                                f"header has {header}. Fix: add it, or map it with "
                                f"--columns {name}=<header name>.")
            index[name] = header.index(column)
        rows = []
        for line, row in enumerate(reader, start=2):
            values = []
            for name in wanted:
                cell = row[index[name]] if index[name] < len(row) else ""
                try:
                    value = float(cell)
                except ValueError:
                    raise DataError(f"{path}: row {line}, column '{header[index[name]]}': "
                                    f"{cell!r} is not a number. Fix the cell.") from None
                if not math.isfinite(value):
                    raise DataError(f"{path}: row {line}, column '{header[index[name]]}': "
                                    f"{cell!r} is not finite. Fix or drop the row.")
                values.append(value)
            rows.append(values)
    table = np.array(rows)
    if len(table) < 10:
        raise DataError(f"{path}: {len(table)} rows; at least 10 are needed.")
    t = table[:, 0]
    steps = np.diff(t)
    if np.any(steps <= 0):
        bad = int(np.argmax(steps <= 0)) + 3           # data row number (header is row 1)
        raise DataError(f"{path}: row {bad}: column '{columns.get('t', 't')}' does not "
                        f"increase ({t[bad - 3]} then {t[bad - 2]}). Fix: sort the rows and "
                        f"drop repeated times.")
    return _resampled(path, t, {name: table[:, i + 1] for i, name in enumerate(names)})


def _resampled(path, t: np.ndarray, columns: Mapping[str, np.ndarray]) -> Experiment:
    """Signals on a uniform grid at the median step of ``t`` (strictly increasing)."""
    dt = float(np.median(np.diff(t)))
    grid = t[0] + dt * np.arange(int(np.floor((t[-1] - t[0]) / dt)) + 1)
    signals = {name: np.interp(grid, t, values) for name, values in columns.items()}
    return Experiment(source=str(path), t=grid - grid[0], signals=signals)


def _signal_source(name: str, text: str) -> tuple[str, str, str]:
    topic, _, rest = text.partition(".")
    field, _, joint = rest.partition(".")
    if not topic.startswith("/") or field not in ("position", "velocity", "effort") or not joint:
        raise DataError(f"signal '{name}': source {text!r} is not /topic.field.joint with "
                        f"field position, velocity or effort (e.g. /motor_states.position."
                        f"theta). Fix the --columns entry.")
    return topic, field, joint


def load_mcap(path: str | Path, names: Sequence[str], sources: Mapping[str, str],
              optional: Sequence[str] = ()) -> Experiment:
    """Read ``names`` from the ``sensor_msgs/JointState`` topics of a recording (a bag
folder, or its .mcap file).

    ``sources`` maps each name to ``/topic.field.joint`` (``/motor_states.position.theta``,
    ``/motor_command.effort.alpha``). The time base is the header stamps of the first
    name's topic; every other signal is taken at the same stamp, or held from its last
    message before it (a command answering sample k is applied from k on). ``optional``
    names are read when the recording has them.

    Raises
    ------
    DataError
        On a missing or unreadable file, a name without a source, a signal the recording
        never carries, or fewer than 10 samples.
    """
    try:
        path = bag_file(path)
    except FileNotFoundError as error:
        raise DataError(f"{error}. Fix: give a recording's bag folder or .mcap file.") from None
    wanted = {}
    for name in [*names, *optional]:
        if name not in sources:
            if name in optional:
                continue
            raise DataError(f"{path}: no source for signal '{name}'. Fix: map it with "
                            f"--columns {name}=/topic.field.joint.")
        wanted[name] = _signal_source(name, sources[name])
    from mcap.exceptions import McapError
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    series = {name: {} for name in wanted}
    topics = sorted({topic for topic, _, _ in wanted.values()})
    try:
        with open(path, "rb") as stream:
            reader = make_reader(stream, decoder_factories=[DecoderFactory()])
            for _, channel, _, msg in reader.iter_decoded_messages(topics=topics):
                if not hasattr(msg, "name"):
                    continue
                stamp = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
                for name, (topic, field, joint) in wanted.items():
                    values = getattr(msg, field)
                    if topic == channel.topic and joint in msg.name:
                        index = list(msg.name).index(joint)
                        if index < len(values):
                            series[name][stamp] = float(values[index])
    except (McapError, ValueError, OSError) as error:
        raise DataError(f"{path}: cannot read it as MCAP ({error}). Fix: give a recording "
                        f"made by the project's recorder.") from None
    for name in list(series):
        if not series[name]:
            if name in optional:
                del series[name]
                continue
            topic, field, joint = wanted[name]
            raise DataError(f"{path}: signal '{name}' ({topic} {field} of '{joint}') is "
                            f"never in the recording. Fix: map it with --columns "
                            f"{name}=/topic.field.joint.")
    base = np.array(sorted(series[names[0]]))
    if len(base) < 10:
        raise DataError(f"{path}: {len(base)} samples of '{names[0]}'; at least 10 are needed.")
    columns = {}
    for name, values in series.items():
        stamps = np.array(sorted(values))
        data = np.array([values[s] for s in stamps])
        held = np.searchsorted(stamps, base, side="right") - 1
        columns[name] = data[np.clip(held, 0, None)]
    return _resampled(path, base, columns)
