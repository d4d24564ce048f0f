"""The output guard: what the DAC may be given, sample by sample (no ROS, no clock).

The bridge feeds it every board sample, every command that answers one, every enable
and every supervisor heartbeat, each with its time on the sample clock [s]; the guard
answers what to write. Its rules:

* exactly one write per sample: the command that answers the sample (same stamp), or
  the device's safe state; a command for an older sample is late and not written;
* the safe state while the outputs are not enabled (``require_enable``: until the
  supervisor enables them), and whenever the newest command is older than
  ``command_timeout`` (a stale-command guard that works without the supervisor);
* with ``heartbeat_timeout`` > 0, an enabled guard whose supervisor heartbeat has been
  silent that long disables itself and stays disabled until the next enable;
* with ``drop_repeated`` (lockstep), a sample not newer than the previous one (a plant
  offering its first sample again) is dropped: each sample is answered once;
* before any controller has answered, a disabled guard writes the safe state at once
  (nothing to wait for); once one has, it waits for the answer and writes the safe state
  then, so that in lockstep simulated time cannot run ahead of the control task.

With ``gate_on_verdicts`` (lockstep) the supervisor's verdict on each sample decides it,
and the enable signal and the timeouts on sample time do not: a sample is written once
its verdict has come, the command when the verdict is ``enabled`` (and the command has
come), else the safe state. The supervisor judges a sample only after it has seen the
sample's command, so what is written, and when, follows from the stamps alone. A
supervisor that gives no verdict for long once it has given one (the caller's
wall-clock guard calls :meth:`supervisor_lost`) leaves the safe state on every sample
until its next verdict.

Bumpless start: over the first ``ramp_samples`` commands written after each enable the
command's share of the write ramps 1/n, 2/n, ... 1 (:meth:`command_share`), the rest
being the safe state, so the outputs leave the safe state continuously however far the
first command is from it.

Counters (``counters``, monotonic): ``samples``, ``missed_commands`` (a sample whose
command never came), ``stale_commands``, ``late_commands``, ``repeated_samples``,
``heartbeat_timeouts``.
"""
from __future__ import annotations

import enum
from dataclasses import dataclass, field


class Write(enum.Enum):
    """What the bridge writes now."""

    NOTHING = "nothing"      # wait (for the sample's command), or already written
    COMMAND = "command"      # the command just received
    SAFE = "safe"            # the device's safe state


@dataclass(frozen=True)
class SampleVerdict:
    """The guard's answer to a board sample.

    ``accepted``: false for a repeated sample, which must be neither published nor
    answered. ``write``: ``Write.SAFE`` or ``Write.NOTHING``. ``supervisor_silent``: how
    long the heartbeat had been silent [s] when this sample disabled the outputs for it,
    else None.
    """

    accepted: bool
    write: Write = Write.NOTHING
    supervisor_silent: float | None = None


@dataclass
class OutputGuard:
    """See the module docstring. Times in seconds on the sample clock.

    Read-only state: ``enabled``; ``sample_time``, the newest accepted sample's time;
    ``heartbeat_time``, the newest heartbeat's (or enable's) arrival;
    ``last_command_time``, the newest valid command's stamp (None before any).
    """

    require_enable: bool = True
    command_timeout: float = 0.005
    heartbeat_timeout: float = 0.0
    drop_repeated: bool = False
    gate_on_verdicts: bool = False
    ramp_samples: int = 0
    counters: dict = field(default_factory=lambda: {
        "samples": 0, "missed_commands": 0, "stale_commands": 0, "late_commands": 0,
        "repeated_samples": 0, "heartbeat_timeouts": 0})

    def __post_init__(self):
        self.enabled = not self.require_enable
        self._commands_since_enable = 0
        self.sample_time: float | None = None
        self._board_time: float | None = None
        self.heartbeat_time = -float("inf")
        self.last_command_time: float | None = None
        self._written = True
        self._verdict_time: float | None = None      # the newest verdict's sample
        self._command_waiting = False                 # the sample's command, unwritten
        self.supervisor_gone = False

    def _set_enabled(self, enabled: bool) -> None:
        if enabled and not self.enabled:
            self._commands_since_enable = 0
        self.enabled = bool(enabled)

    def _command_written(self) -> Write:
        self._commands_since_enable += 1
        return Write.COMMAND

    def command_share(self) -> float:
        """The share of the command in the write just decided (``Write.COMMAND``), in
        (0, 1]: the rest of the write is the safe state."""
        if self.ramp_samples <= 0:
            return 1.0
        return min(1.0, self._commands_since_enable / self.ramp_samples)

    def waiting_for_verdict(self) -> bool:
        """Gated: the current sample is not written yet for want of its verdict."""
        return (self.gate_on_verdicts and not self._written and not self._has_verdict())

    def _has_verdict(self) -> bool:
        return (self._verdict_time is not None and self.sample_time is not None
                and abs(self._verdict_time - self.sample_time) <= 1e-6)

    def sample(self, sample_time: float, board_time: float | None = None) -> SampleVerdict:
        """A board sample taken at ``sample_time`` (``board_time``: the board's own sample
        clock, compared for repeats; None when it has none)."""
        if self.drop_repeated and board_time is not None:
            if self._board_time is not None and board_time <= self._board_time:
                self.counters["repeated_samples"] += 1
                return SampleVerdict(accepted=False)
            self._board_time = board_time
        if not self._written:
            self.counters["missed_commands"] += 1
        self.counters["samples"] += 1
        self.sample_time = sample_time
        self._command_waiting = False
        if self.gate_on_verdicts:
            self._written = self.supervisor_gone
            return SampleVerdict(True, Write.SAFE if self.supervisor_gone else Write.NOTHING)
        silent = None
        if (self.enabled and self.heartbeat_timeout > 0.0 and self.require_enable
                and sample_time - self.heartbeat_time > self.heartbeat_timeout):
            silent = sample_time - self.heartbeat_time
            self._set_enabled(False)
            self.counters["heartbeat_timeouts"] += 1
        self._written = False
        stale = (self.last_command_time is not None
                 and sample_time - self.last_command_time > self.command_timeout)
        if stale:
            self.counters["stale_commands"] += 1
        if stale or (not self.enabled and self.last_command_time is None):
            self._written = True
            return SampleVerdict(True, Write.SAFE, silent)
        return SampleVerdict(True, Write.NOTHING, silent)

    def command(self, command_time: float) -> Write:
        """A valid command stamped ``command_time``: any shows the controller alive; only
        one that answers the current sample, not yet answered, is written."""
        self.last_command_time = max(command_time, self.last_command_time or command_time)
        if self.sample_time is None or abs(command_time - self.sample_time) > 1e-6:
            self.counters["late_commands"] += 1
            return Write.NOTHING
        if self._written:
            return Write.NOTHING
        if self.gate_on_verdicts and not self._has_verdict():
            self._command_waiting = True                  # written with its verdict
            return Write.NOTHING
        self._written = True
        return self._command_written() if self.enabled else Write.SAFE

    def verdict(self, sample_time: float, enabled: bool) -> Write:
        """Gated: the supervisor's verdict on the sample taken at ``sample_time``. Written
        now: the safe state when it is not ``enabled``; the command when it is and the
        command has come (else the command is written when it comes)."""
        self.heartbeat_time = sample_time
        self._set_enabled(enabled)
        self.supervisor_gone = False
        self._verdict_time = sample_time
        if self._written or not self._has_verdict():
            return Write.NOTHING
        if not self.enabled:
            self._written = True
            return Write.SAFE
        if self._command_waiting:
            self._written = True
            return self._command_written()
        return Write.NOTHING

    def supervisor_lost(self) -> Write:
        """Gated: the supervisor gave no verdict for too long. The safe state now and on
        every sample until its next verdict."""
        self.supervisor_gone = True
        self._set_enabled(False)
        self.counters["heartbeat_timeouts"] += 1
        if self._written:
            return Write.NOTHING
        self._written = True
        return Write.SAFE

    def enable(self, enabled: bool, now: float) -> Write:
        """The supervisor's enable (``now``: its arrival; an enable is a heartbeat too).
        Disabling while a sample waits for its command writes the safe state at once."""
        if self.gate_on_verdicts:
            return Write.NOTHING               # only the verdicts decide
        self._set_enabled(enabled)
        if self.enabled:
            self.heartbeat_time = now
            return Write.NOTHING
        if not self._written and self.sample_time is not None:
            self._written = True
            return Write.SAFE
        return Write.NOTHING

    def heartbeat(self, now: float) -> None:
        """The supervisor's heartbeat, arrived at ``now``."""
        self.heartbeat_time = now
