"""The supervisor's rules (thesis 2.6): watch every task, latch faults, gate the outputs.

Pure logic on times in seconds (ROS time: simulated in lockstep, wall in realtime);
the node feeds it arrivals and signal checks and publishes what it decides.

* Every watched stream has a timeout: a stream silent for longer is a fault (a task
  that stopped, a publisher that died). Silence is measured at "now": in lockstep the
  sample being judged, once every stream has delivered what the chain owes for it
  (:mod:`.sample_barrier`). In realtime (the caller gives a ``skew``) the streams come
  through separate DDS readers, in no order between them, up to ``skew`` behind one
  another: a stream is silent when its own stamps skip more than its timeout (judged the
  moment it is back, from its stamps alone), or when "now" (the caller's present) is
  more than its timeout plus ``skew`` past its last stamp (a stream that stops while
  others go on). With a ``gap_limit``, a gap in its own stamps over the timeout but not
  over its period plus ``gap_limit`` is a miss instead (samples missed by a task, or by
  the whole machine, kept from running for a few periods, that runs on time again: a
  stall of s leaves a gap of about s plus the period in any stream, so that the limit is
  on the stall, alike for a 1 ms and a 4 ms stream): a fault only when the stream has
  more than ``miss_limit`` of them within ``MISS_WINDOW``.
* In realtime (the caller gives a :class:`Lateness`), a stream is late when ``count``
  messages in a row each arrived more than ``tolerance`` after their stamp, beyond the
  ``skew`` (arrival: the caller's present; the realtime supervisor's is the newest stamp
  it has heard; a task that takes too long over its samples: its output carries the
  sample's stamp) or were stamped more than ``tolerance`` after the previous one's stamp
  plus the stream's period (a task that runs slow but never long enough silent for its
  timeout). One message on time clears it. In lockstep every stamp is on the simulated
  grid and nothing can be late.
* A signal check that fails (non-finite value, value beyond its limit) is a fault.
* Outputs are enabled once every stream has been heard and is fresh (start-up arming),
  for ``steady`` seconds in a row when that is given (a graph that has just started runs
  its first periods slowly), and no fault is active; a fault disables them and stays
  latched until :meth:`reset`, which is refused while any fault condition persists.
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field


# Realtime silences say which rule found them: a gap in the stream's own stamps (it
# skipped samples, or this process lost them), or its last stamp too far behind the
# newest stamp of any stream (it stopped, or its messages come late).
OWN_STAMPS = " in its own stamps"
MISS_WINDOW = 1.0       # [s]: the span over which a stream's misses are counted


@dataclass
class Stream:
    """A watched stream: its timeout [s] and when it was last heard [s]."""

    name: str
    timeout: float
    period: float = 0.0
    last: float | None = None
    count: int = 0
    late_run: int = 0
    worst_lateness: float = 0.0
    missed: int = 0
    recent_misses: deque = field(default_factory=deque)


@dataclass(frozen=True)
class Lateness:
    """When, in realtime, a stream counts as late (module docstring)."""

    tolerance: float
    count: int


@dataclass(frozen=True)
class Fault:
    """Why the outputs were disabled, and when [s]."""

    time: float
    source: str
    reason: str


@dataclass
class Watchdog:
    """Latching watchdog over named streams.

    Parameters
    ----------
    timeouts : dict of str to float
        Stream name -> longest allowed silence [s].
    periods : dict of str to float, optional
        Stream name -> its nominal period [s] (judged only with a :class:`Lateness`).
    lateness : Lateness, optional
        Realtime: when a stream counts as late; None (lockstep): never.
    steady : float, optional
        How long every stream must have been fresh, without a fault condition, before
        the outputs are first enabled [s]; 0: at once.
    skew : float, optional
        Realtime: how far behind one another the streams' messages may be delivered [s]
        (module docstring); None (lockstep): every stream is judged at "now".
    gap_limit : float, optional
        Realtime (with a ``skew``): how much longer than its period a gap in a stream's
        own stamps may be and still be a miss rather than a silence [s] (a stream whose
        timeout is longer than that has no misses); None: every gap over the timeout is
        a silence.
    miss_limit : int, optional
        With a ``gap_limit``: the misses a stream may have within ``MISS_WINDOW``; one
        more is a fault.
    """

    timeouts: dict[str, float]
    periods: dict[str, float] = field(default_factory=dict)
    lateness: Lateness | None = None
    steady: float = 0.0
    skew: float | None = None
    gap_limit: float | None = None
    miss_limit: int = 0
    streams: dict[str, Stream] = field(init=False)
    fault: Fault | None = field(default=None, init=False)
    armed: bool = field(default=False, init=False)
    _signal_faults: dict[str, str] = field(default_factory=dict, init=False)
    _steady_since: float | None = field(default=None, init=False)

    def __post_init__(self):
        self.streams = {name: Stream(name, timeout, self.periods.get(name, 0.0))
                        for name, timeout in self.timeouts.items()}

    @property
    def enabled(self) -> bool:
        """Whether the outputs may be driven."""
        return self.armed and self.fault is None

    def heard(self, name: str, stamp: float, arrival: float | None = None) -> None:
        """Record one message of stream ``name`` stamped ``stamp`` that arrived at
        ``arrival`` [s] (judged for lateness when both that and a :class:`Lateness`
        are given; with a ``skew``, a gap in the stream's stamps longer than its timeout
        is a silence, or with a ``gap_limit`` up to it a miss). The stream's last stamp
        is the newest heard."""
        stream = self.streams[name]
        if self.skew is not None and stream.last is not None:
            gap = stamp - stream.last
            if gap > stream.timeout:
                limit = max(stream.timeout, (self.gap_limit or 0.0) + stream.period)
                if not self.armed:
                    self._steady_since = None
                elif gap > limit:
                    self._latch(stamp, name, _silence(gap, limit) + OWN_STAMPS)
                else:
                    self._miss(stream, stamp, gap)
        if self.lateness is not None and arrival is not None:
            lateness = arrival - stamp - (self.skew or 0.0)
            if stream.last is not None and stream.period > 0.0:
                lateness = max(lateness, stamp - stream.last - stream.period)
            stream.worst_lateness = max(stream.worst_lateness, lateness)
            stream.late_run = stream.late_run + 1 if lateness > self.lateness.tolerance else 0
        if stream.last is None or stamp > stream.last:
            stream.last = stamp
        stream.count += 1

    def _miss(self, stream: Stream, stamp: float, gap: float) -> None:
        stream.missed += 1
        misses = stream.recent_misses
        misses.append(stamp)
        while misses[0] <= stamp - MISS_WINDOW:
            misses.popleft()
        if len(misses) > self.miss_limit:
            self._latch(stamp, stream.name,
                        f"{len(misses)} gaps over {1e3 * stream.timeout:.1f} ms within "
                        f"{MISS_WINDOW:.0f} s (limit {self.miss_limit}), the last "
                        f"{1e3 * gap:.1f} ms{OWN_STAMPS}")

    def signal(self, source: str, ok: bool, reason: str, now: float) -> None:
        """Report the outcome of a signal check; a failure latches a fault."""
        if ok:
            self._signal_faults.pop(source, None)
        else:
            self._signal_faults[source] = reason
            self._latch(now, source, reason)

    def latch(self, source: str, reason: str, now: float) -> None:
        """A fault of an instant (a clock jump, a foreign enable): latched, with no
        condition left that would refuse a reset."""
        self._signal_faults.pop(source, None)
        self._latch(now, source, reason)

    def silent(self, now: float, skewed: bool = True) -> list[str]:
        """The streams heard before and silent at ``now`` [s] for longer than their
        timeout (plus ``skew`` when ``skewed``: false asks which look silent beside the
        newest stamp, those whose messages may still be on their way)."""
        judged = now - (self.skew or 0.0) if skewed else now
        return [s.name for s in self.streams.values()
                if s.last is not None and judged - s.last > s.timeout]

    def active_conditions(self, now: float) -> list[tuple[str, str]]:
        """Fault conditions that hold at ``now``: (source, reason) pairs."""
        conditions = list(self._signal_faults.items())
        silent = set(self.silent(now))
        behind = ("" if self.skew is None else
                  f", behind the newest stamp (allowance {1e3 * self.skew:.1f} ms)")
        for stream in self.streams.values():
            if stream.name in silent:
                conditions.append((stream.name,
                                   _silence(now - stream.last, stream.timeout) + behind))
            elif self.lateness is not None and stream.late_run >= self.lateness.count:
                conditions.append((stream.name, f"late: {stream.late_run} messages in a row "
                                                f"more than {1e3 * self.lateness.tolerance:.1f}"
                                                f" ms behind their deadline"))
        return conditions

    def check(self, now: float) -> None:
        """Evaluate the timeouts at ``now``; arm once every stream has been fresh for
        ``steady``.

        Before arming, a silent stream only keeps the outputs off, and the steady
        stretch starts again (tasks start in any order, and a late-starting supervisor
        sees old stamps); after arming it latches.
        """
        conditions = self.active_conditions(now)
        if not self.armed:
            if conditions or any(s.last is None for s in self.streams.values()):
                self._steady_since = None
                return
            if self._steady_since is None:
                self._steady_since = now
            self.armed = now - self._steady_since >= self.steady
        elif conditions:
            self._latch(now, *conditions[0])

    def reset(self, now: float) -> tuple[bool, str]:
        """Operator reset: clear the latched fault unless a condition persists."""
        conditions = self.active_conditions(now)
        if conditions:
            return False, "reset refused: " + "; ".join(f"{s}: {r}" for s, r in conditions)
        self.fault = None
        return True, "reset accepted"

    def _latch(self, now: float, source: str, reason: str) -> None:
        if self.fault is None:
            self.fault = Fault(now, source, reason)


def _silence(seconds: float, timeout: float) -> str:
    return f"silent for {1e3 * seconds:.1f} ms (limit {1e3 * timeout:.1f} ms)"
