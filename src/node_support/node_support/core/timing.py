"""Timing statistics of a periodic task (thesis 7.4.3 reports them the same way).

A :class:`LoopTiming` keeps the last ``window`` cycles of a task with nominal period T:
each cycle's period (the interval since the previous cycle) and its latency (how long
after the moment it serves it completed: a sample's reading to the command written for
it, or a timer's deadline to the step done). A cycle is late when its latency exceeds
``deadline`` (default: one period, the next sample). Times are seconds on one
monotonic clock; the caller reads it, this module reads none.
"""
from __future__ import annotations

from collections import deque

import numpy as np


class LoopTiming:
    """Rolling timing statistics; see the module docstring.

    Parameters
    ----------
    period : float
        Nominal period T [s].
    window : int
        Cycles kept.
    deadline : float, optional
        Latency beyond which a cycle is late [s]; default T.
    """

    def __init__(self, period: float, window: int = 1000, deadline: float | None = None):
        self.period = period
        self.deadline = period if deadline is None else deadline
        self._latency: deque[float] = deque(maxlen=window)
        self._period_error: deque[float] = deque(maxlen=window)
        self._previous: float | None = None
        self.cycles = 0
        self.late = 0

    def cycle(self, now: float, served: float) -> None:
        """One cycle completed at ``now`` for the moment ``served`` [s]."""
        if self._previous is not None:
            self._period_error.append(now - self._previous - self.period)
        self._previous = now
        latency = now - served
        self._latency.append(latency)
        self.cycles += 1
        self.late += latency > self.deadline

    def summary(self) -> dict[str, float]:
        """Over the window: latency p50 / p99 / p99.9 and |period error| p99 [us], and
        the share of late cycles."""
        if not self._latency:
            return {"latency_p50_us": 0.0, "latency_p99_us": 0.0, "latency_p999_us": 0.0,
                    "period_error_p99_us": 0.0, "late_share": 0.0}
        latency = np.sort(np.fromiter(self._latency, float, len(self._latency)))
        errors = (np.sort(np.abs(np.fromiter(self._period_error, float,
                                             len(self._period_error))))
                  if self._period_error else np.zeros(1))
        p50, p99, p999 = percentiles(latency, (50.0, 99.0, 99.9))
        return {"latency_p50_us": 1e6 * p50, "latency_p99_us": 1e6 * p99,
                "latency_p999_us": 1e6 * p999,
                "period_error_p99_us": 1e6 * percentiles(errors, (99.0,))[0],
                "late_share": float(np.count_nonzero(latency > self.deadline)) / latency.size}


def percentiles(ordered: np.ndarray, q) -> list[float]:
    """``np.percentile(ordered, q)`` (its default, linear interpolation) of an array
    already sorted: a status report in a 1 kHz loop's slack has no room for
    ``np.percentile``'s own overhead (about 150 us a call here, against 5)."""
    last = ordered.size - 1
    values = []
    for quantile in q:
        position = quantile / 100.0 * last
        low = int(position)
        high = min(low + 1, last)
        values.append(float(ordered[low] + (ordered[high] - ordered[low]) * (position - low)))
    return values


class WatchedWait:
    """How long a guard that checks every ``check_period`` [s] has watched a wait: each
    :meth:`check` adds the time since the previous check or :meth:`restart`, two check
    periods at most, so that time the guard's own process (or the whole machine) was
    held up is not counted as the others' silence. Times are seconds on one monotonic
    clock; the caller reads it.

    Parameters
    ----------
    check_period : float
        How often the guard checks [s], > 0.
    waited : float
        The wait already watched before the first check [s] (``math.inf``: over at once).
    """

    def __init__(self, check_period: float, waited: float = 0.0):
        self.check_period = check_period
        self.waited = waited
        self._last: float | None = None

    def restart(self, now: float) -> None:
        """A new wait begins at ``now`` [s]."""
        self.waited, self._last = 0.0, now

    def check(self, now: float) -> float:
        """The wait watched up to ``now`` [s]."""
        if self._last is not None:
            self.waited += min(now - self._last, 2.0 * self.check_period)
        self._last = now
        return self.waited
