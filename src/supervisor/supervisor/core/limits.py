"""The supervisor's signal checks, per device: what makes a message on a watched stream
unacceptable. Pure functions of the message's fields (and, for slack, of what the same
signal did before).

Every device: each field either empty or one value per name, every value finite, every
``motor_command`` effort within the actuators' limit.

* DLR joint: theta within +-theta_max (``motor_states``, ``setpoint``), the stiffness
  set-point within [0, S_max]; an elastic element that stays slack (compression <= 0,
  eq. (5.3)-(5.4), the condition eq. (5.11) guards against) for ``slack_time`` after it
  was engaged (carrying the least pretension, that of the safe state). On smooth
  trajectories an engaged element never comes within 0.2 mm of slack (the demo), but a
  0.1 rad filtered step at S = 60 N m/rad unloads one for a few milliseconds; one that
  stays slack has broken.
* UB Hand: every tendon tension (``motor_states`` effort) below the 70 N the actuators
  can pull; a tendon that stays slack (tension below ``slack_tension``) for
  ``slack_time`` while the kinematics task asks it for at least ten times that
  (``actuator_setpoint`` effort): a position-controlled tendon at its pretension can
  dip slack at will (0.5 N is 10 um of stretch), and a single-acting one does for some
  40 ms when its finger opens fast (measured on the grasp sequences), but one that
  should pull and stays slack has come off its pulley or broken. A tendon counts as
  taut at ten times ``slack_tension``; one that has not been taut since the outputs
  were enabled is given ``engage_time`` instead of ``slack_time``: the safe state lets
  tendons go slack, and the first driven sample comes only once the joint control task
  has heard the enable (the supervisor's heartbeat, every 10 ms, through another
  process) and the bridge's ramp has faded the command in (in realtime soaks the
  enable reached the loop up to 60 ms after the supervisor's, and a slack tendon was
  then taut 20-30 ms after that); every motor angle within what the joint ranges and the largest
  tension's stretch allow (eq. (2.1)), with a margin: a motor beyond it has lost its
  tendon or its joint is beyond its range.
* Rotary pendulum: the arm angle ``alpha`` within +-``arm_range`` and, if a
  ``pendulum_range`` is set, the pendulum ``theta`` within it (``motor_states``): a
  balance-only run treats a pendulum fallen past it as a fault, a swing-up run sets none.
* DLR joint and UB Hand: a motor encoder stuck at a plausible value
  (:class:`StuckReadings`).

Slack and stuck readings are judged only while the motors are driven (``driving``: the
supervisor's outputs enabled). With the outputs off the safe state itself lets a hand
tendon go slack and holds every motor still, so judging then would latch a fault before
the outputs were ever enabled and refuse every reset; after a reset a condition that
persists is seen again within its hold time.
"""
from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass

from ubhand_description.core.dlr_joint import DlrJointDescription, compressions
from ubhand_description.core.ub_hand import HandDescription, tendon_displacement

FIELDS = ("position", "velocity", "effort")


@dataclass(frozen=True)
class Message:
    """A JointState's content: names and the three value fields (each may be empty)."""

    name: tuple[str, ...]
    position: tuple[float, ...]
    velocity: tuple[float, ...]
    effort: tuple[float, ...]


def basic_violation(msg: Message) -> str:
    """Wrong lengths or non-finite values ('' when fine)."""
    for field_name in FIELDS:
        values = getattr(msg, field_name)
        if values and len(values) != len(msg.name):
            return f"'{field_name}' has {len(values)} values for {len(msg.name)} names"
        if not all(math.isfinite(v) for v in values):
            return f"non-finite {field_name} {list(values)}"
    return ""


def effort_violation(msg: Message, limit: float) -> str:
    """A ``motor_command`` effort beyond +-limit ('' when fine)."""
    bound = limit * (1.0 + 1e-9)
    for actuator, effort in zip(msg.name, msg.effort):
        if abs(effort) > bound:
            return f"{actuator} command {effort:.4f} beyond +-{limit:.3f}"
    return ""


class StuckReadings:
    """A motor encoder stuck at a plausible value: its reading has not changed by a
    single count for ``hold`` seconds since its motor's command swung by more than
    ``effort_span`` (``hold`` also gives the motor time to answer the swing).

    Why that is a fault: a motor whose torque changes must move, unless the change is
    balanced by the load it drives (an elastic element, a tendon) changing its force,
    and that takes the motor moving too: on the DLR joint's stiffest element (300 N m/rad
    at the joint, 13.6 N m/rad at the motor) one encoder count (2 pi / 16384) is 5 mN m,
    20 times below the default span of 10 % of the 1 N m limit; on a hand tendon
    (1e5 N/m, R = 6 mm) that span, 7 N, stretches it by 0.07-0.14 mm, a hundred codes of
    its potentiometer. A reading that is merely steady is not suspect: a motor held at
    rest under a steady command keeps one count for as long as it likes. Readings are
    matched to commands by name (the motor command for ``alpha`` is checked against the
    ``alpha`` reading).

    Parameters
    ----------
    hold : float
        How long a reading must stay unchanged [s].
    effort_span : float
        Command swing that must have moved the motor [N m].
    """

    def __init__(self, hold: float, effort_span: float):
        self.hold = hold
        self.effort_span = effort_span
        self._reading: dict[str, float] = {}
        self._command: dict[str, tuple[float, float]] = {}    # low, high since that reading
        self._swung: dict[str, float] = {}                    # when the span was exceeded [s]

    def command(self, name: str, effort: float, now: float) -> None:
        """A command ``effort`` [N m] to motor ``name`` at ``now`` [s]."""
        low, high = self._command.get(name, (effort, effort))
        low, high = min(low, effort), max(high, effort)
        self._command[name] = (low, high)
        if high - low > self.effort_span:
            self._swung.setdefault(name, now)

    def reading(self, name: str, value: float, now: float) -> str:
        """Check motor ``name``'s reading ``value`` at ``now`` [s] ('' when fine)."""
        if self._reading.get(name) != value:
            self._reading[name] = value
            self._command.pop(name, None)
            self._swung.pop(name, None)
            return ""
        swung = self._swung.get(name)
        if swung is not None and now - swung >= self.hold:
            low, high = self._command[name]
            return (f"{name} encoder stuck at {value:.5f} rad for {1e3 * (now - swung):.0f} ms "
                    f"since its command swung by {high - low:.3f} N m")
        return ""

    def clear(self) -> None:
        """Forget everything (the motors are not driven)."""
        self._reading.clear()
        self._command.clear()
        self._swung.clear()


class _Engagement:
    """Slack after engagement: a signal that has been taut (at least ``taut``) is a fault
    when it has stayed slack (at most ``slack``) for ``hold`` seconds; one not taut yet
    is one after ``unengaged_hold``, or never when that is None. ``forget_on_pause``:
    whether a pause (the motors not driven) also forgets which were taut."""

    def __init__(self, hold: float, unengaged_hold: float | None = None,
                 forget_on_pause: bool = False):
        self.hold, self.unengaged_hold = hold, unengaged_hold
        self.forget_on_pause = forget_on_pause
        self.engaged: set[str] = set()
        self._since: dict[str, float] = {}

    def slack_for(self, name: str, value: float, taut: float, slack: float, now: float,
                  judged: bool = True) -> tuple[float, bool] | None:
        """How long ``name`` has been slack at ``now`` [s] and whether it had been taut,
        once that is a fault; else None. ``judged`` false restarts its timer (slack is
        not a fault then)."""
        if value >= taut:
            self.engaged.add(name)
        engaged = name in self.engaged
        hold = self.hold if engaged else self.unengaged_hold
        if not judged or value > slack or hold is None:
            self._since.pop(name, None)
            return None
        since = self._since.setdefault(name, now)
        return (now - since, engaged) if now - since >= hold else None

    def check(self, name: str, value: float, taut: float, slack: float, now: float,
              what: str) -> str:
        """:meth:`slack_for` as the fault's reason, ``what`` and how long ('' if none)."""
        slack_for = self.slack_for(name, value, taut, slack, now)
        return "" if slack_for is None else f"{what} for {1e3 * slack_for[0]:.0f} ms"

    def pause(self) -> None:
        """Restart every slack timer (the motors are not driven)."""
        self._since.clear()
        if self.forget_on_pause:
            self.engaged.clear()


class _MotorLimits(ABC):
    """What every device checks alike: lengths and finite values, each motor command
    within the limit, the commands' record for the stuck-encoder check; the device's own
    checks are :meth:`_device_violation`, and :meth:`_pause` restarts the timers of the
    checks judged only while the motors are driven (module docstring)."""

    def __init__(self, effort_limit: float, stuck: StuckReadings):
        self.effort_limit = effort_limit
        self.stuck = stuck

    def violation(self, stream: str, msg: Message, now: float, driving: bool = True) -> str:
        """Why ``msg`` on ``stream``, stamped ``now`` [s], is unacceptable ('' if fine);
        ``driving``: whether the motors are driven (module docstring)."""
        reason = basic_violation(msg)
        if reason:
            return reason
        if not driving:
            self._pause()
            self.stuck.clear()
        if stream == "motor_command":
            if driving:
                for motor, effort in zip(msg.name, msg.effort):
                    self.stuck.command(motor, effort, now)
            return effort_violation(msg, self.effort_limit)
        return self._device_violation(stream, msg, now, driving)

    @abstractmethod
    def _pause(self) -> None:
        """Restart the slack timers."""

    @abstractmethod
    def _device_violation(self, stream: str, msg: Message, now: float, driving: bool) -> str:
        """The device's own checks of a message that is not a motor command."""


class DlrLimits(_MotorLimits):
    """Checks of the DLR joint (module docstring)."""

    def __init__(self, description: DlrJointDescription, effort_limit: float,
                 slack_time: float, stuck: StuckReadings):
        super().__init__(effort_limit, stuck)
        self.description = description
        p = description.params
        pretension = description.limits.stiffness_threshold / (2.0 * p.gamma * p.r_j ** 2)
        # Compression at which an element carries the least pretension.
        self._engaged = math.log1p(pretension / p.k) / p.gamma
        self._slack = _Engagement(slack_time)

    def _pause(self) -> None:
        self._slack.pause()

    def _device_violation(self, stream: str, msg: Message, now: float, driving: bool) -> str:
        limits = self.description.limits
        named = dict(zip(msg.name, msg.position)) if msg.position else {}
        if stream in ("motor_states", "setpoint") and "theta" in named and (
                abs(named["theta"]) > limits.theta_max):
            return f"theta = {named['theta']:.4f} rad beyond +-{limits.theta_max} rad"
        if stream == "setpoint" and "stiffness" in named and not (
                0.0 <= named["stiffness"] <= limits.stiffness_max):
            return (f"stiffness set-point {named['stiffness']:.2f} N m/rad outside "
                    f"[0, {limits.stiffness_max}]")
        if stream == "motor_states" and driving and {"theta", "alpha", "beta"} <= named.keys():
            eps = compressions(named["theta"], named["alpha"], named["beta"],
                               self.description.params)
            for element, value in zip(("alpha", "beta"), eps):
                reason = (self._slack.check(element, value, self._engaged, 0.0, now,
                                            f"element {element} slack: compression "
                                            f"{1e3 * value:.3f} mm (eq. (5.11))")
                          or self.stuck.reading(element, named[element], now))
                if reason:
                    return reason
        return ""


class HandLimits(_MotorLimits):
    """Checks of the UB Hand (module docstring).

    Parameters
    ----------
    hand : HandDescription
    effort_limit : float
        Largest motor torque [N m].
    slack_tension : float
        Below this a taut tendon counts as slack [N].
    slack_time : float
        How long a tendon that has been taut must stay slack to be a fault [s].
    angle_margin : float
        Motor angle allowed beyond the range the joints give [rad].
    stuck : StuckReadings
        The stuck-encoder check of the motors.
    engage_time : float
        How long a tendon not taut since the outputs were enabled may stay slack [s].
    """

    def __init__(self, hand: HandDescription, effort_limit: float, slack_tension: float,
                 slack_time: float, angle_margin: float, stuck: StuckReadings,
                 engage_time: float):
        super().__init__(effort_limit, stuck)
        self.tension_limit = hand.actuation["tendon_force_max"]
        self.slack_tension = slack_tension
        radius = hand.actuation["pulley_radius"]
        stretch = self.tension_limit / (hand.tendon["stiffness"] / 2.0)
        joints = {j.name: j for j in hand.joints}
        self.angle_range = {}
        for t in hand.tendons:
            low = sum(w * (joints[j].lower if w > 0 else joints[j].upper) for j, w in t.weights)
            high = sum(w * (joints[j].upper if w > 0 else joints[j].lower) for j, w in t.weights)
            h_low, h_high = (float(tendon_displacement(phi, t.r, t.d, t.theta0, t.h0))
                             for phi in (low, high))
            self.angle_range[t.name] = (h_low / radius - angle_margin,
                                        (h_high + stretch) / radius + angle_margin)
        # Taut since the outputs were enabled: the safe state lets tendons go slack.
        self._slack = _Engagement(slack_time, engage_time, forget_on_pause=True)
        self._commanded: dict[str, float] = {}

    def _pause(self) -> None:
        self._slack.pause()

    def _device_violation(self, stream: str, msg: Message, now: float, driving: bool) -> str:
        if stream == "actuator_setpoint":
            self._commanded.update(zip(msg.name, msg.effort))
        if stream != "motor_states":
            return ""
        for index, name in enumerate(msg.name):
            if name not in self.angle_range:
                continue
            if msg.effort:
                tension = msg.effort[index]
                if tension > self.tension_limit:
                    return f"{name} tension {tension:.1f} N beyond {self.tension_limit:.0f} N"
                reason = self._slack_check(name, tension, now) if driving else ""
                if reason:
                    return reason
            if msg.position:
                low, high = self.angle_range[name]
                if not low <= msg.position[index] <= high:
                    return (f"{name} motor angle {msg.position[index]:.3f} rad outside "
                            f"[{low:.3f}, {high:.3f}] (its joint beyond range, or its tendon lost)")
                reason = self.stuck.reading(name, msg.position[index], now) if driving else ""
                if reason:
                    return reason
        return ""

    def _slack_check(self, name: str, tension: float, now: float) -> str:
        asked, taut = self._commanded.get(name, 0.0), 10.0 * self.slack_tension
        slack_for = self._slack.slack_for(name, tension, taut, self.slack_tension, now,
                                          judged=asked >= taut)
        if slack_for is None:
            return ""
        seconds, engaged = slack_for
        return (f"{name} slack: tension {tension:.3f} N for {1e3 * seconds:.0f} ms "
                f"while {asked:.1f} N is asked"
                + ("" if engaged else " (not taut since the outputs were enabled)"))


class PendulumLimits(_MotorLimits):
    """Checks of the rotary pendulum (module docstring).

    Parameters
    ----------
    effort_limit : float
        Largest motor voltage [V].
    arm_range : float
        |alpha| limit [rad].
    pendulum_range : float
        |theta| limit [rad]; 0 = any angle.
    """

    def __init__(self, effort_limit: float, arm_range: float, pendulum_range: float):
        super().__init__(effort_limit, StuckReadings(math.inf, math.inf))
        self.arm_range = arm_range
        self.pendulum_range = pendulum_range

    def _pause(self) -> None:
        pass

    def _device_violation(self, stream: str, msg: Message, now: float, driving: bool) -> str:
        if stream != "motor_states" or not msg.position:
            return ""
        named = dict(zip(msg.name, msg.position))
        if abs(named.get("alpha", 0.0)) > self.arm_range:
            return f"arm alpha = {named['alpha']:.4f} rad beyond +-{self.arm_range} rad"
        if self.pendulum_range > 0.0 and abs(named.get("theta", 0.0)) > self.pendulum_range:
            return (f"pendulum theta = {named['theta']:.4f} rad beyond "
                    f"+-{self.pendulum_range} rad")
        return ""
