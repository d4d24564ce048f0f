"""Whose word switches the outputs: the supervisor's verdicts, told from anyone else's.

The supervisor draws a token when it starts and sends every verdict on
``supervisor/heartbeat`` as a std_msgs/Header whose ``frame_id`` is ``"<state> <token>"``,
``<state>`` ``enabled`` or ``disabled``. A reader (the DAQ bridge) binds to the token of
the first verdict it hears and from then on refuses every verdict with another token, or
none, until the bound supervisor has been silent for ``rebind_after`` (it has stopped;
a restarted supervisor draws a new token). The token keeps out publishers that are not
the supervisor by mistake (a stray ``enable``, a test tool, a second supervisor); it is
sent in the clear, so it is no defence against a participant that reads the topic and
forges it (that takes DDS Security, which the PyPI Fast DDS wheel is not built with).

No ROS, no clock: times are the caller's, in seconds.
"""
from __future__ import annotations

import secrets
from dataclasses import dataclass

ENABLED, DISABLED = "enabled", "disabled"


def new_token() -> str:
    """A supervisor's token: 16 hex digits, drawn once per start."""
    return secrets.token_hex(8)


def verdict_frame(enabled: bool, token: str) -> str:
    """The heartbeat's ``frame_id`` for a verdict."""
    return f"{ENABLED if enabled else DISABLED} {token}"


def parse_verdict(frame_id: str) -> tuple[bool, str] | None:
    """``(enabled, token)`` of a heartbeat's ``frame_id``; None when it is not a verdict."""
    state, _, token = frame_id.partition(" ")
    if state not in (ENABLED, DISABLED) or not token or " " in token:
        return None
    return state == ENABLED, token


@dataclass(frozen=True)
class Heard:
    """What one heartbeat means to the reader.

    ``accepted``: it is the bound supervisor's. ``enabled``: its verdict. ``rising``: it
    enables and the supervisor's previous verdict (since binding) did not, the only
    verdict that may switch outputs on. ``reason``: why it was refused ('' if accepted).
    """

    accepted: bool
    enabled: bool = False
    rising: bool = False
    reason: str = ""


class SupervisorBinding:
    """The token a reader obeys (see the module docstring).

    ``rebind_after`` [s]: how long the bound supervisor must have been silent before
    another token is obeyed. Read-only: ``token`` (None before the first verdict),
    ``refused`` (count of refused heartbeats).
    """

    def __init__(self, rebind_after: float):
        if not rebind_after > 0.0:
            raise ValueError(f"rebind_after must be > 0 s, got {rebind_after!r}")
        self.rebind_after = float(rebind_after)
        self.token: str | None = None
        self.refused = 0
        self._last_time = -float("inf")
        self._last_enabled: bool | None = None

    def hear(self, frame_id: str, now: float) -> Heard:
        """A heartbeat with ``frame_id`` arrived at ``now``."""
        parsed = parse_verdict(frame_id)
        if parsed is None:
            self.refused += 1
            return Heard(False, reason=f"frame_id {frame_id!r} is not '<enabled|disabled> "
                                       f"<token>'")
        enabled, token = parsed
        if token != self.token:
            silent = now - self._last_time
            if self.token is not None and silent <= self.rebind_after:
                self.refused += 1
                return Heard(False, reason=(
                    f"token {token} is not the watched supervisor's ({self.token}, heard "
                    f"{1e3 * silent:.1f} ms ago)"))
            self.token, self._last_enabled = token, None
        self._last_time = now
        rising = enabled and self._last_enabled is not True
        self._last_enabled = enabled
        return Heard(True, enabled, rising)
