"""Supervisor node: watches every task and signal, gates the outputs.

Streams (default: ``motor_states``, ``motor_command`` at 1 ms, ``actuator_setpoint``,
``setpoint`` at 4 ms) have their contents checked by the ``device``'s limits
(:mod:`..core.limits`: lengths, finite values, joint range, motor torque, stiffness,
tension, slack elements and tendons, stuck encoders). A fault publishes ``enable =
false`` at once, is latched, and is reported on ``diagnostics``; the service
``supervisor/reset`` (std_srvs/Trigger) clears it unless the condition persists, and its
response says which condition refused it. An ERROR on ``diagnostics`` from a node in
``fault_reporters`` (the DAQ bridge's board errors) is a fault too.

The verdict goes to the bridge on ``supervisor/heartbeat`` (std_msgs/Header): the stamp
is the time judged through, ``frame_id`` the outputs' state and this supervisor's token,
``"enabled <token>"`` or ``"disabled <token>"`` (:mod:`node_support.core.verdicts`). The
bridge drives the outputs only on this supervisor's ``enabled`` verdict, and writes the
safe state when the verdicts stop (a supervisor that dies). ``enable`` (std_msgs/Bool,
latched) announces the state to everyone else; it switches nothing. An ``enable`` this
supervisor did not send is a fault ("enable: ... foreign"), and ``false`` is published
again at once.

Realtime: each stream has a timeout; a gap in a stream's own stamps over it but not over
its period plus ``gap_limit`` is a miss (the stream's ``missed`` on ``diagnostics``), a
fault only when the stream has more than ``miss_limit`` within a second: on this machine
nearly every such gap is the host keeping a CPU from running for 3-10 ms
(docs/benchmarks.md), which no task can help and after which the chain runs on time
again. A stream whose messages come ``late_count`` times in a row more than
``late_tolerance`` after their sample or their period is late; a node in
``timing_reporters`` whose ``late_share`` exceeds ``late_share_limit`` is a fault; the
heartbeat goes out every ``heartbeat_period``. Each message is judged at the newest
stamp heard on any stream (the samples' clock), not at the wall clock: on a busy machine
this process can be kept from its queue for tens of ms, and judged at the wall clock the
first message taken after such a delay made every other stream look silent and every
message late. Nor do the streams come in step (each has its own DDS reader and its own
path: measured, the set-points straight from their task 13 ms ahead of the samples
through the chain's relay): a stream is silent when its own stamps skip more than its
period plus ``gap_limit``, judged the moment it is back, or when the newest stamp of any
stream is past its last by its timeout plus ``delivery_allowance`` (a stream that stops
while the others go on); a message is late behind the newest stamp only beyond that
allowance. A message that makes another stream look silent at its stamp has the messages
still waiting in the readers, up to its stamp, taken first, and all are judged in stamp
order (the others may wait there, behind this one in the queue). Lateness thus means
behind the newest sample (a joint control task answering an old one), or a stream
stamped slower than its period; a bridge late against the wall clock reports it itself
(``timing_reporters``). The wall clock judges only a graph gone silent altogether:
checked every ``check_period``, a silence latches when the second check after the last
message still sees it and the readers hold no message (messages waiting there mean this
process is behind on its queue, not that the graph is silent: they are taken and judged
at their stamps), and it too is judged ``delivery_allowance`` back from the wall clock:
the 1 kHz streams come through the chain's relay process (:mod:`node_support.relay`),
which the machine may keep from running for tens of ms while the chain itself keeps
time. A stopped chain shows in its next sample's stamp at once; one that never sends
again, after its timeout plus the allowance (its outputs are its own to hold either way:
a dead chain writes nothing). The heartbeat goes out from the message path too, so that
it keeps its period while the queue is worked off.

The outputs are first enabled once every stream has kept time for
``steady_before_enable`` (the chain's first periods after its start run slowly, and
while its processes still match one another's endpoints the middleware can hold a
process's input for a third of a second).

Lockstep: stamps are the only clock. Sample t (a ``motor_states`` stamp) is judged once
every stream has delivered what the chain owes for it (its message stamped at or after
t's tick on the stream's period); readers keep every message, so a supervisor that falls
behind judges the same samples in the same order, only later. Before the outputs are
first enabled it waits for every stream as long as it takes (tasks start in any order;
``diagnostics`` says which it waits for). After that, a stream that owes a message for
longer than ``stall_timeout`` wall seconds belongs to a task that has stopped (seconds
this supervisor watched: a check of its own that comes late counts two check periods at
most; and what its readers already hold is taken first, so that a supervisor the
machine kept from running does not take its own wait for a stopped task):
it is a fault named after the stream (the one furthest upstream when several wait:
``streams`` are listed from the samples upstream), and the sample is judged without it.
Simulated
time that steps back, or forward by more than ``clock_jump_limit`` between judged
samples, is a fault. Each judged sample's verdict is published at once.

Both clocks: a message stamped more than ``FUTURE_LIMIT`` ahead of this supervisor's
clock (once it has one) is a fault of its own stream, counted (``future_stamps``) and not
used: judged, it would make every other stream look silent for as long. The streams are
taken as their wire bytes and decoded here (:class:`node_support.core.cdr.JointStateDecoder`:
rclpy's conversion to a message object was about a quarter of what this process spent
on each of the hand's 2500 messages a second, ``bench/stream_intake.py``); bytes that are
no JointState are a fault of their stream too, counted (``undecodable``) and not used.
"""
from __future__ import annotations

import time
from collections import deque

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.exceptions import InvalidTopicNameException
from rclpy.node import Node
from rclpy.validate_topic_name import validate_topic_name
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, Header
from std_srvs.srv import Trigger

from rclpy.clock import Clock, ClockType, JumpThreshold
from rclpy.duration import Duration

from ubhand_description.core.dlr_joint import load_dlr_joint
from ubhand_description.core.ub_hand import load_hand

from ..core.limits import DlrLimits, HandLimits, Message, PendulumLimits, StuckReadings
from ..core.sample_barrier import SampleBarrier
from ..core.watchdog import Lateness, Watchdog
from node_support.core.cdr import DecodedJointState, JointStateDecoder
from node_support.core.timing import WatchedWait
from node_support.core.verdicts import new_token, verdict_frame
from node_support import (ConfigError, Field, clock_nanoseconds, declare_validated,
                          is_lockstep, latched_qos, node_options, run_node, setpoint_qos,
                          stamp_from_nanoseconds, stream_qos, take_waiting)


SETPOINT_STREAMS = ("setpoint", "actuator_setpoint")
# [s] Far above any lag between /clock and the streams under load, far below a stamp
# that is wrong.
FUTURE_LIMIT = 1.0
STALL_CHECK_PERIOD = 0.05   # [s] wall: how often lockstep looks for a task that has stopped
SCHEMA = {
    "device": Field("str", default="dlr_joint", choices=("dlr_joint", "ub_hand", "pendulum"),
                    doc="whose limits the streams are checked against"),
    "description_file": Field("str", default="", doc="device data YAML; '' = packaged"),
    "slack_tension": Field("float", default=0.1, positive=True,
                           doc="ub_hand: a taut tendon below this is slack [N]"),
    "slack_time": Field("float", default=0.1, positive=True,
                        doc="how long a tendon or element must stay slack to be a fault [s]"),
    "engage_time": Field("float", default=1.0, positive=True,
                         doc="ub_hand: how long a tendon not taut since the outputs were "
                             "enabled may stay slack (the loop hears the enable and winds "
                             "in what the safe state let go) [s]"),
    "arm_range": Field("float", default=5.0, positive=True,
                       doc="pendulum: |alpha| limit [rad] (the swing-up takes the arm "
                           "3.9 rad out)"),
    "pendulum_range": Field("float", default=0.0, low=0.0,
                            doc="pendulum: |theta| limit [rad]; 0 = any angle"),
    "angle_margin": Field("float", default=0.3, positive=True,
                          doc="ub_hand: motor angle beyond the joints' range [rad]"),
    "clock_jump_limit": Field("float", default=0.005, positive=True,
                              doc="lockstep: largest forward step of simulated time [s]"),
    "streams": Field("str_list", default=["motor_states", "motor_command", "actuator_setpoint",
                                          "setpoint"], doc="JointState topics to watch"),
    "timeouts": Field("float_list", default=[0.0025, 0.0025, 0.0105, 0.0105], positive=True,
                      doc="longest silence per stream [s] (the 1 kHz streams': one "
                          "missed sample passes, two in a row do not; in realtime a "
                          "longer gap in its own stamps is a miss up to its period "
                          "plus gap_limit)"),
    "periods": Field("float_list", default=[0.001, 0.001, 0.004, 0.004], positive=True,
                     doc="nominal period per stream [s]"),
    "late_tolerance": Field("float", default=0.001, positive=True,
                            doc="realtime: how far behind its sample or its period a "
                                "message may arrive [s]"),
    "late_count": Field("int", default=10, positive=True,
                        doc="realtime: late messages in a row that make a stream late"),
    "stuck_time": Field("float", default=0.1, positive=True,
                        doc="how long a motor encoder may keep one value while its "
                            "command swings [s]"),
    "stuck_effort": Field("float", default=-1.0,
                          doc="command swing that must move a motor [N m]; negative = "
                              "10 % of effort_limit"),
    "check_period": Field("float", default=0.001, positive=True,
                          doc="realtime: how often the wall clock checks for silence; "
                              "the second check after the last message judges it [s]"),
    # 3 s: in a graph just started, Fast DDS opens a remote process's shared-memory port on
    # its first send there and waits out the port's health check inside the writer's
    # matching; a process so held (the chain, the supervisor) took or sent nothing for
    # 190-344 ms, 1.0-2.0 s after the chain's first heartbeat (docs/benchmarks.md).
    "steady_before_enable": Field("float", default=3.0, low=0.0,
                                  doc="realtime: how long every stream must have kept "
                                      "time before the outputs are first enabled (a graph "
                                      "just started runs its first periods slowly, and its "
                                      "processes still match one another's endpoints) [s]"),
    "delivery_allowance": Field("float", default=0.05, low=0.0,
                                doc="realtime: how far behind the wall clock, and behind "
                                    "one another, the streams' messages may come (the "
                                    "chain's relay, DDS, this node's own queue) before a "
                                    "stream that stops while others go on, or a graph "
                                    "gone silent, is judged [s]; a gap in a stream's own "
                                    "stamps is judged at once"),
    "gap_limit": Field("float", default=0.02, positive=True,
                       doc="realtime: how much longer than its period a gap in a "
                           "stream's own stamps may be and count as missed samples (a "
                           "task, or the machine, kept from running for a few periods) "
                           "rather than a stopped task [s]; a gap over a stream's timeout "
                           "and up to its period plus this is a miss (a stream with a "
                           "longer timeout has none)"),
    "miss_limit": Field("int", default=3, low=0,
                        doc="realtime: misses a stream may have within any 1 s; one more "
                            "is a fault"),
    "heartbeat_period": Field("float", default=0.01, positive=True,
                              doc="interval of supervisor/heartbeat, which the bridge watches "
                                  "[s]"),
    "fault_reporters": Field("str_list", default=["daq_bridge"],
                             doc="nodes whose ERROR on diagnostics disables the outputs"),
    "timing_reporters": Field("str_list", default=["daq_bridge"],
                              doc="realtime: nodes whose reported late_share (cycles past "
                                  "their deadline, of the last 1000) is checked"),
    "late_share_limit": Field("float", default=0.05, low=0.0, high=1.0,
                              doc="realtime: the largest late_share a timing reporter may "
                                  "report"),
    "stall_timeout": Field("float", default=2.0, positive=True,
                           doc="lockstep: wall seconds a stream may owe a sample's message "
                               "before its task counts as stopped [s]"),
    "effort_limit": Field("float", default=-1.0,
                          doc="largest motor_command effort [N m or N]; negative = the "
                              "device's (DLR: its motor torque limit; hand: 70 N times R; "
                              "pendulum: 10 V)"),
}


# 1 s of a 1 kHz stream. A supervisor kept from running falls behind its readers, and a
# reader that overflows drops the oldest samples. With 200 a hand soak faulted on 21 ms of
# silence in motor_states that its recording (nothing lost, largest gap 8.9 ms) did not
# have; in another, on a busy machine, the supervisor judged up to 272 ms behind the
# stamps, and the gaps over 20 ms it heard came while it was 219-239 ms behind
# (docs/benchmarks.md).
REALTIME_READER_DEPTH = 1000


class SupervisorNode(Node):
    def __init__(self, **kwargs):
        super().__init__("supervisor", **node_options(), **kwargs)
        self.config = c = declare_validated(self, SCHEMA)
        for name in c["streams"]:
            try:
                validate_topic_name(name)
            except InvalidTopicNameException as error:
                why = str(error).splitlines()[0].rstrip(":")
                raise ConfigError(f"node '{self.get_name()}' parameters: 'streams' entry "
                                  f"{name!r} is not a topic name ({why}). Fix: give relative "
                                  f"topic names such as motor_states.") from None
        for key in ("timeouts", "periods"):
            if len(c[key]) != len(c["streams"]):
                raise ConfigError(f"node '{self.get_name()}' parameters: '{key}' has "
                                  f"{len(c[key])} values for {len(c['streams'])} streams. "
                                  f"Fix: give one value per stream.")
        if c["device"] == "ub_hand":
            hand = load_hand(c["description_file"] or None)
            limit = c["effort_limit"] if c["effort_limit"] > 0 else (
                hand.actuation["tendon_force_max"] * hand.actuation["pulley_radius"])
        elif c["device"] == "pendulum":
            limit = c["effort_limit"] if c["effort_limit"] > 0 else 10.0    # the amplifier's
        else:
            description = load_dlr_joint(c["description_file"] or None)
            limit = (c["effort_limit"] if c["effort_limit"] > 0
                     else description.limits.motor_torque_max)
        stuck = StuckReadings(c["stuck_time"], c["stuck_effort"] if c["stuck_effort"] > 0
                              else 0.1 * limit)
        if c["device"] == "pendulum":
            self.limits = PendulumLimits(limit, c["arm_range"], c["pendulum_range"])
        elif c["device"] == "ub_hand":
            self.limits = HandLimits(hand, limit, c["slack_tension"], c["slack_time"],
                                     c["angle_margin"], stuck, c["engage_time"])
        else:
            self.limits = DlrLimits(description, limit, c["slack_time"], stuck)
        lockstep = is_lockstep(self)
        self.watchdog = Watchdog(dict(zip(c["streams"], c["timeouts"])),
                                 dict(zip(c["streams"], c["periods"])),
                                 None if lockstep else Lateness(c["late_tolerance"],
                                                                c["late_count"]),
                                 0.0 if lockstep else c["steady_before_enable"],
                                 None if lockstep else c["delivery_allowance"],
                                 None if lockstep else c["gap_limit"], c["miss_limit"])
        self._lockstep = lockstep
        self.barrier = None
        self._stream_readers = {}
        self._decoders = {name: JointStateDecoder() for name in c["streams"]}
        self._stream_order = {name: k for k, name in enumerate(c["streams"])}
        for name in c["streams"]:
            if lockstep:
                # Every message kept: a supervisor that falls behind judges the same
                # samples from the same messages, later.
                qos = stream_qos(True, writer=True)
            else:
                # Every message is judged: the chain's relay can hand on a burst of
                # samples after the machine kept it from running, and a reader of depth
                # 1 would keep only the newest, a gap in the stamps that is not the
                # chain's (and a set-point looks silent beside the samples before it).
                qos = setpoint_qos(False) if name in SETPOINT_STREAMS else stream_qos(False)
                qos.depth = REALTIME_READER_DEPTH
            self._stream_readers[name] = self.create_subscription(
                JointState, name, lambda data, name=name: self._on_stream(name, data), qos,
                raw=True)
        if lockstep:
            if "motor_states" not in c["streams"]:
                raise ConfigError(f"node '{self.get_name()}' parameters: in lockstep the "
                                  f"samples are the motor_states stamps, and 'streams' lacks "
                                  f"motor_states. Fix: watch motor_states.")
            self.barrier = SampleBarrier(
                {n: round(p * 1e9) for n, p in zip(c["streams"], c["periods"])},
                "motor_states")
            self._owed_sample: int | None = None        # [ns] the sample a stream owes
            self._stall_wait = WatchedWait(STALL_CHECK_PERIOD)
            self.create_timer(STALL_CHECK_PERIOD, self._guard_stalls,
                              clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.create_service(Trigger, "supervisor/reset", self._on_reset)
        self.create_subscription(DiagnosticArray, "diagnostics", self._on_diagnostics, 100)
        self.token = new_token()
        self._enable_pub = self.create_publisher(Bool, "enable", latched_qos())
        # Every enable on the topic comes back here, this supervisor's own in the order it
        # sent them: one that does not match the oldest unanswered is someone else's.
        self._sent_enables: deque[bool] = deque()
        self.foreign_enables = 0
        self.future_stamps = 0
        self.undecodable = 0
        self.create_subscription(Bool, "enable", self._on_enable_topic,
                                 latched_qos(depth=10))
        self._diag_pub = self.create_publisher(DiagnosticArray, "diagnostics", 10)
        self._published_enable: bool | None = None
        self._reported_fault = None
        self._waiting_for: list[str] = []
        self.last_reset_answer = ""
        self._heartbeat_pub = self.create_publisher(
            Header, "supervisor/heartbeat", stream_qos(True, writer=True) if lockstep else 10)
        if lockstep:
            # A forward jump shows in the judged samples' stamps; a backward one only on
            # /clock (samples never go back). Kept: it calls back while the handle lives.
            self._jump_handle = self.get_clock().create_jump_callback(
                JumpThreshold(min_forward=None, min_backward=Duration(nanoseconds=-1),
                              on_clock_change=False),
                post_callback=self._on_clock_jump)
        else:
            self._present: float | None = None     # [s] the newest stamp heard
            self._silence_suspected = False
            # Neither timer is ever reset: rclpy's events executor re-evaluates its timers
            # on every reset, and dispatches a timer due meanwhile once per evaluation,
            # each call pushing its next time a period on (its callbacks in a burst, then
            # as many periods of silence; reset on every message, 172 of a hand soak's 1538
            # heartbeats came within 1 ms of the one before: docs/benchmarks.md).
            self.create_timer(c["check_period"], self._check)
            self._next_beat = 0.0                   # [s] time.monotonic()
            self.create_timer(c["heartbeat_period"] / 2, self._beat_when_due)
        self.create_timer(1.0, self._publish_diagnostics)
        # Said now, not first at a fault: the first log call of a process builds the
        # caches of the frame inspection rclpy's logger does (23 ms in a calm process,
        # the supervisor's heartbeat held 240 ms at a fault in a hand soak; later calls
        # take under a millisecond).
        self.get_logger().info(f"watching {', '.join(c['streams'])} "
                               f"({'lockstep' if lockstep else 'realtime'})")
        self._publish_enable()

    def _beat(self) -> None:
        self._heartbeat_pub.publish(Header(stamp=self.get_clock().now().to_msg(),
                                           frame_id=self._verdict()))
        if not self._lockstep:
            # On a grid of periods, so that beats found due late (the message path checks
            # on each message, the timer every half period) keep the period on average; a
            # beat sent early (a change of state) or more than a period late starts the
            # grid again.
            now, period = time.monotonic(), self.config["heartbeat_period"]
            on_grid = 0.0 <= now - self._next_beat < period
            self._next_beat = (self._next_beat if on_grid else now) + period

    def _beat_when_due(self) -> None:
        """Realtime: the heartbeat, when it is due (asked by a timer every half
        ``heartbeat_period`` and by the message path after each message judged)."""
        if time.monotonic() >= self._next_beat:
            self._beat()

    def _verdict(self) -> str:
        return verdict_frame(self.watchdog.enabled, self.token)

    def _on_enable_topic(self, msg: Bool) -> None:
        if self._sent_enables and self._sent_enables[0] == msg.data:
            self._sent_enables.popleft()
            return
        self.foreign_enables += 1
        reason = (f"enable = {str(msg.data).lower()} from a publisher other than this "
                  f"supervisor (foreign enables: {self.foreign_enables})")
        self.watchdog.latch("enable", reason, self._now())
        if self.watchdog.enabled == self._published_enable:
            # No change of state to publish: its own word goes out again all the same,
            # for every reader that took the foreign one.
            self.get_logger().error(f"{reason}: enable = "
                                    f"{str(self._published_enable).lower()} published again")
            self._announce(self._published_enable)
        self._publish_enable()

    def _announce(self, enabled: bool) -> None:
        """Publish ``enable``, remembered so that its echo is told from a foreign one."""
        self._sent_enables.append(enabled)
        self._enable_pub.publish(Bool(data=enabled))

    def _now(self) -> float:
        """The time faults are stamped with: in lockstep the newest judged sample's."""
        if self._lockstep:
            judged = self.barrier.judged
            return 0.0 if judged is None else judged * 1e-9
        # Realtime the node's clock is the system clock (use_sim_time false); read
        # directly it costs a tenth of a microsecond, through rclpy's Clock 15-20 us, and
        # it is read for every 1 kHz message.
        return time.time_ns() * 1e-9

    def _limit_violation(self, name: str, msg: DecodedJointState) -> str:
        """Why ``msg`` on stream ``name`` is unacceptable ('' when it is fine)."""
        return self.limits.violation(name, Message(msg.name, msg.position, msg.velocity,
                                                   msg.effort),
                                     msg.stamp * 1e-9, driving=self.watchdog.enabled)

    def _decoded(self, name: str, data: bytes) -> DecodedJointState | None:
        """Stream ``name``'s message ``data`` (wire bytes) decoded; None, and a fault of
        the stream, when they are no JointState."""
        try:
            return self._decoders[name].decode(data)
        except ValueError as error:
            self.undecodable += 1
            self.watchdog.signal(name, False, f"a message that is no JointState ({error}; "
                                              f"undecodable: {self.undecodable}): not used",
                                 self._now())
            self._publish_enable()
            return None

    def _on_clock_jump(self, jump) -> None:
        if not self.watchdog.armed:
            # Before arming the clock is still catching up with a graph that started
            # first (a supervisor that joins late sees time leap to the present).
            return
        delta = jump.delta.nanoseconds * 1e-9
        direction = "back" if delta < 0 else "forward"
        self.watchdog.latch("clock", f"simulated time jumped {direction} by "
                                     f"{1e3 * abs(delta):.1f} ms", self._now())
        self._publish_enable()

    def _from_the_future(self, name: str, stamp: int, clock: int) -> bool:
        """Whether ``stamp`` [ns] is beyond ``FUTURE_LIMIT`` ahead of ``clock`` [ns]
        (no clock yet, 0: nothing to compare with); such a message is a fault."""
        ahead = (stamp - clock) * 1e-9
        if clock <= 0 or ahead <= FUTURE_LIMIT:
            return False
        self.future_stamps += 1
        self.watchdog.signal(name, False, f"stamped {ahead:.3f} s ahead of the clock "
                                          f"(limit {FUTURE_LIMIT:.1f} s; future stamps: "
                                          f"{self.future_stamps}): not used", self._now())
        self._publish_enable()
        return True

    def _on_stream(self, name: str, data: bytes) -> None:
        msg = self._decoded(name, data)
        if msg is None:
            return
        stamp = msg.stamp
        if self._lockstep:
            if self._from_the_future(name, stamp, clock_nanoseconds(self.get_clock())):
                return
            if name in self.barrier.stalled and (self.barrier.judged is None
                                                 or stamp > self.barrier.judged):
                self.watchdog.signal(name, True, "", self._now())    # its task is back
            self.barrier.add(name, stamp, msg)
            self._judge_ready()
            return
        # A message that makes another stream look silent at its stamp may have been
        # taken ahead of messages still waiting in the readers (a supervisor behind on
        # its queue, or a burst from the chain's relay): then every waiting message is
        # taken and all are judged in the samples' order (stamps; at one stamp, the order
        # of 'streams'), whatever order the executor would serve the readers in. Judged
        # stream by stream, each would find the others silent, and itself late.
        backlog = [(stamp, self._stream_order[name], name, msg)]
        newest = stamp * 1e-9 if self._present is None else max(self._present, stamp * 1e-9)
        if any(other != name for other in self.watchdog.silent(newest, skewed=False)):
            backlog += self._waiting(up_to=stamp)
        self._judge_in_order(backlog)

    def _waiting(self, up_to: int | None = None) -> list:
        """The messages waiting in the stream readers, taken: (stamp [ns], order in
        'streams', stream, message), from each reader up to its first message stamped
        after ``up_to`` [ns] (None: all)."""
        taken_messages = []
        for name, subscription in self._stream_readers.items():
            for _ in range(REALTIME_READER_DEPTH):
                waiting = take_waiting(subscription)
                if waiting is None:
                    break
                message = self._decoded(name, waiting)
                if message is None:
                    continue
                taken = message.stamp
                taken_messages.append((taken, self._stream_order[name], name, message))
                if up_to is not None and taken > up_to:
                    # Up to this message's stamp only: the readers are taken one after
                    # another while messages keep coming, and the one taken last would
                    # otherwise run ahead of the others by the time the others took
                    # (measured: 5-10 samples), which makes those late.
                    break
        return taken_messages

    def _judge_in_order(self, backlog: list) -> None:
        """Realtime: each of ``backlog`` (:meth:`_waiting`'s entries) heard and judged,
        in the samples' order."""
        backlog.sort(key=lambda entry: entry[:2])
        for stamp, _, stream, message in backlog:
            # At once, not at the next check: this message may make its stream late.
            if self._take(stream, message, stamp):
                self.watchdog.check(self._present)
                self._publish_enable()
            self._beat_when_due()           # on time while a long backlog is judged
        self._silence_suspected = False

    def _take(self, name: str, msg: DecodedJointState, stamp: int) -> bool:
        """Realtime: one message of stream ``name`` stamped ``stamp`` [ns] heard and its
        contents checked, at the samples' clock (module docstring: the wall clock would
        count this process's own queue against the tasks); False when it is refused."""
        now = self._now()
        if self._from_the_future(name, stamp, round(now * 1e9)):
            return False
        seconds = stamp * 1e-9
        if self._present is None or seconds > self._present:
            self._present = seconds
        self.watchdog.heard(name, seconds, self._present)
        reason = self._limit_violation(name, msg)
        self.watchdog.signal(name, not reason, reason, now)
        return True

    # -- lockstep: judged sample by sample, on stamps --------------------------------
    def _judge_ready(self) -> None:
        """Judge every sample for which every stream has delivered what it owes."""
        while (sample := self.barrier.next_sample()) is not None:
            if self.barrier.missing(sample):
                return
            self._judge(sample)

    def _judge(self, sample: int) -> None:
        previous = self.barrier.judged
        for stamp, name, msg in self.barrier.pop(sample):
            seconds = stamp * 1e-9
            self.watchdog.heard(name, seconds)
            reason = self._limit_violation(name, msg)
            # A message stamped before the samples already judged (unstamped: 0) is
            # judged now: its fault is stamped with the time it was seen, not its own.
            seen = seconds if previous is None else max(seconds, previous * 1e-9)
            self.watchdog.signal(name, not reason, reason, seen)
        self._owed_sample = None
        now = sample * 1e-9
        limit = self.config["clock_jump_limit"]
        if previous is not None and (sample - previous) * 1e-9 > limit + 1e-9:
            self.watchdog.latch("clock", f"simulated time jumped forward by "
                                         f"{(sample - previous) * 1e-6:.1f} ms", now)
        self.watchdog.check(now)
        self._publish_enable()
        self._heartbeat_pub.publish(Header(stamp=stamp_from_nanoseconds(sample),
                                           frame_id=self._verdict()))

    def _guard_stalls(self) -> None:
        """Wall clock, lockstep: a stream that has owed a sample's message for
        ``stall_timeout`` of watched time belongs to a task that has stopped (module
        docstring)."""
        sample = self.barrier.next_sample()
        if sample is None:
            # No sample to judge, but a stream shows time went on: the samples stopped.
            frontier, judged = self.barrier.frontier(), self.barrier.judged
            period = self.barrier.periods["motor_states"]
            if judged is None or frontier is None or frontier < judged + period:
                self._owed_sample = None
                return
            sample, missing = judged + period, ["motor_states"]
            missing += [m for m in self.barrier.missing(sample) if m != "motor_states"]
        else:
            missing = self.barrier.missing(sample)
            if not missing:
                return
        wall = time.monotonic()
        if self._owed_sample != sample:
            self._owed_sample = sample
            self._stall_wait.restart(wall)
            return
        # Only time this guard watched counts, so that a supervisor kept from running
        # does not take its own wait for a stopped task.
        if self._stall_wait.check(wall) < self.config["stall_timeout"]:
            return
        if self._take_waiting(missing):
            return                          # it had come, behind this process's queue
        if not self.watchdog.armed:
            # Starting up, tasks come up in any order and as slowly as they must: the
            # outputs stay off until every stream has delivered, and no time passes.
            self._waiting_for = sorted(missing)
            self._publish_diagnostics()
            self._stall_wait.restart(wall)
            return
        # The fault names the stream furthest upstream: a set-point source that stopped
        # leaves the command waiting too ('streams' run from the samples upstream).
        for name in reversed([s for s in self.config["streams"] if s in missing]):
            self.watchdog.signal(name, False, f"stalled: no message for t = {sample * 1e-9:.3f} "
                                              f"s within {self.config['stall_timeout']:.1f} s "
                                              f"(wall): its task has stopped", sample * 1e-9)
        self.barrier.stall(missing)
        self._judge_ready()

    def _take_waiting(self, streams: list[str]) -> bool:
        """Lockstep: take what the readers of ``streams`` hold, each message as it would
        have come; whether there was any."""
        taken = False
        for name in streams:
            while (waiting := take_waiting(self._stream_readers[name])) is not None:
                taken = True
                self._on_stream(name, waiting)
        return taken

    def _on_diagnostics(self, msg: DiagnosticArray) -> None:
        """An ERROR from a fault reporter (a board read/write error) is a fault; its next
        OK or WARN clears the condition (the latch still waits for a reset)."""
        for status in msg.status:
            reporter = status.name.split(":", 1)[0]
            if reporter in self.config["fault_reporters"]:
                failed = status.level == DiagnosticStatus.ERROR
                self.watchdog.signal(reporter, not failed, status.message, self._now())
            if not self._lockstep and reporter in self.config["timing_reporters"]:
                self._check_timing(reporter, status)
        self._publish_enable()

    def _check_timing(self, reporter: str, status: DiagnosticStatus) -> None:
        values = {kv.key: kv.value for kv in status.values}
        try:
            share = float(values["late_share"])
        except (KeyError, ValueError):
            return              # a report without timing (or not a number): nothing to judge
        limit = self.config["late_share_limit"]
        self.watchdog.signal(f"{reporter} timing", share <= limit,
                             f"{100 * share:.1f} % of its last cycles past their deadline "
                             f"(limit {100 * limit:.1f} %)", self._now())

    def _check(self) -> None:
        """Wall clock, realtime, every ``check_period``. The first check after the last
        message only suspects a silence (module docstring); the next judges it,
        unless messages wait in the readers: then this process is behind on its queue
        and the graph is not silent, and they are judged at their stamps instead."""
        if not self._silence_suspected:
            self._silence_suspected = True
            return
        waiting = self._waiting()
        if waiting:
            self._judge_in_order(waiting)
            return
        self.watchdog.check(self._wall_judgement())
        self._publish_enable()

    def _wall_judgement(self) -> float:
        """Realtime: the time the wall clock judges silence at [s]: the wall clock, or
        the newest stamp heard when that is later (the watchdog allows the streams
        ``delivery_allowance`` behind it)."""
        now = self._now()
        return now if self._present is None else max(now, self._present)

    def _on_reset(self, _request: Trigger.Request, response: Trigger.Response
                  ) -> Trigger.Response:
        now = self._now() if self._lockstep else self._wall_judgement()
        response.success, self.last_reset_answer = self.watchdog.reset(now)
        response.message = self.last_reset_answer
        self.get_logger().info(self.last_reset_answer)
        self._publish_enable()
        self._publish_diagnostics()
        return response

    def _publish_enable(self) -> None:
        enabled = self.watchdog.enabled
        fault = self.watchdog.fault
        if enabled == self._published_enable:
            if fault is not None and fault is not self._reported_fault:
                # A fault while the outputs were off (before arming): said at once too.
                self._reported_fault = fault
                self.get_logger().error(f"fault at t = {fault.time:.3f} s: {fault.source}: "
                                        f"{fault.reason}")
                self._publish_diagnostics()
            return
        self._reported_fault = fault
        self._published_enable = enabled
        self._announce(enabled)
        if not self._lockstep:
            self._beat()            # the bridge acts on the verdict, not on the announcement
        fault = self.watchdog.fault
        if fault is not None:
            self.get_logger().error(f"outputs disabled at t = {fault.time:.3f} s: "
                                    f"{fault.source}: {fault.reason}")
        self._publish_diagnostics()

    def _publish_diagnostics(self) -> None:
        fault = self.watchdog.fault
        if fault is not None:
            level, message = DiagnosticStatus.ERROR, f"{fault.source}: {fault.reason}"
        elif not self.watchdog.armed:
            level, message = DiagnosticStatus.WARN, "waiting for every stream" + (
                f" (still for {', '.join(self._waiting_for)})" if self._waiting_for else "")
        else:
            level, message = DiagnosticStatus.OK, "outputs enabled"
        status = DiagnosticStatus(level=level, name=f"{self.get_name()}: watchdog",
                                  message=message)
        values = [("enabled", self.watchdog.enabled)]
        if fault is not None:
            values += [("fault_time", f"{fault.time:.6f}"), ("fault_source", fault.source)]
        values += [(f"{s.name}.count", s.count) for s in self.watchdog.streams.values()]
        values += [(f"{s.name}.missed", s.missed) for s in self.watchdog.streams.values()]
        values += [("future_stamps", self.future_stamps), ("undecodable", self.undecodable)]
        if self.last_reset_answer:
            values.append(("last_reset", self.last_reset_answer))
        status.values = [KeyValue(key=k, value=str(v)) for k, v in values]
        array = DiagnosticArray(status=[status])
        array.header.stamp = self.get_clock().now().to_msg()
        self._diag_pub.publish(array)


def main(args=None):
    run_node(SupervisorNode, args)
