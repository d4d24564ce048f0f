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
    dt = float(np.median(steps))
    grid = t[0] + dt * np.arange(int(np.floor((t[-1] - t[0]) / dt)) + 1)
    signals = {name: np.interp(grid, t, table[:, i + 1]) for i, name in enumerate(names)}
    return Experiment(source=str(path), t=grid - grid[0], signals=signals)
