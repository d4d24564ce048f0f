"""Which samples of a lockstep graph can be judged, and in what order (no ROS, no clock).

In lockstep the chain owes, for each sample t (a stamp of the sample stream,
``motor_states``), one message on every watched stream stamped at or after t's tick on
that stream's period (``motor_command`` stamped t; a 4 ms set-point stamped
floor(t / 4 ms) * 4 ms). A supervisor process may receive the streams in any order and
late; :class:`SampleBarrier` buffers what arrives and hands a sample over only once
every stream has delivered what it owes for it, with every buffered message stamped at
or before it, in stamp order. So a supervisor judges the same samples, in the same order,
from the same messages, whatever the load. A stream declared stalled (its task has
stopped: the caller decides when, on the wall clock) is not waited for until it
delivers again. Stamps are integer nanoseconds.
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field
from typing import Any


@dataclass
class SampleBarrier:
    """See the module docstring.

    Parameters
    ----------
    periods : dict of str to int
        Stream name -> its period [ns]; the streams watched.
    sample_stream : str
        The stream whose stamps are the samples.
    """

    periods: dict[str, int]
    sample_stream: str
    judged: int | None = None
    stalled: set[str] = field(default_factory=set)

    def __post_init__(self):
        if self.sample_stream not in self.periods:
            raise ValueError(f"sample stream {self.sample_stream!r} is not among the streams "
                             f"{sorted(self.periods)}")
        self._buffers: dict[str, deque] = {name: deque() for name in self.periods}
        self.newest: dict[str, int | None] = dict.fromkeys(self.periods)
        self._order = {name: i for i, name in enumerate(self.periods)}

    def add(self, stream: str, stamp: int, item: Any = None) -> None:
        """A message of ``stream`` stamped ``stamp``; ``item`` is handed back by
        :meth:`pop`. A message not newer than the judged sample is still handed back
        (it is judged with the next sample); a stalled stream that delivers again is
        waited for again."""
        self._buffers[stream].append((stamp, item))
        newest = self.newest[stream]
        self.newest[stream] = stamp if newest is None else max(newest, stamp)
        if stream in self.stalled and (self.judged is None or stamp > self.judged):
            self.stalled.discard(stream)

    def owed(self, stream: str, sample: int) -> int:
        """The stamp ``stream`` owes for ``sample``: the sample's tick on its period."""
        period = self.periods[stream]
        return sample // period * period

    def frontier(self) -> int | None:
        """The newest stamp on any stream."""
        stamps = [s for s in self.newest.values() if s is not None]
        return max(stamps) if stamps else None

    def next_sample(self) -> int | None:
        """The next sample to judge: the oldest buffered sample-stream stamp newer than the
        judged one; while the sample stream is stalled, one sample period on, if any
        stream shows that time got there. None when there is none yet."""
        judged = -1 if self.judged is None else self.judged
        for stamp, _ in self._buffers[self.sample_stream]:
            if stamp > judged:
                return stamp
        if self.sample_stream in self.stalled and self.judged is not None:
            candidate = self.judged + self.periods[self.sample_stream]
            frontier = self.frontier()
            if frontier is not None and frontier >= candidate:
                return candidate
        return None

    def missing(self, sample: int) -> list[str]:
        """The streams, not stalled, that still owe their message for ``sample``."""
        return [name for name in self.periods if name not in self.stalled
                and (self.newest[name] is None or self.newest[name] < self.owed(name, sample))]

    def pop(self, sample: int) -> list[tuple[int, str, Any]]:
        """Judge ``sample``: every buffered message stamped at or before it, as (stamp,
        stream, item) in stamp order (streams in their given order at equal stamps)."""
        out = []
        for name, buffer in self._buffers.items():
            while buffer and buffer[0][0] <= sample:
                stamp, item = buffer.popleft()
                out.append((stamp, name, item))
        out.sort(key=lambda entry: (entry[0], self._order[entry[1]]))
        self.judged = sample
        return out

    def stall(self, streams) -> None:
        """Stop waiting for ``streams`` until they deliver a message after the judged
        sample."""
        self.stalled.update(streams)
