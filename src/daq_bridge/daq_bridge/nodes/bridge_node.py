"""DAQ bridge node: the only node that talks to the board.

Each board sample is published as ``motor_states`` (the channel map's joints; positions
in rad or m, efforts in N m or N), stamped with the board's sample clock (``sim`` in
lockstep, where that clock is the graph's simulated time) or the node's clock when it
takes the sample (``comedi``, and ``sim`` in realtime). The joint control task answers
with ``motor_command`` carrying the same stamp; the bridge writes it to the DAC at once,
exactly one write per sample.
With a multiplexed board (the UB Hand's) each cycle serves one slot: its
``motor_states`` carries only the joints that cycle measured (a JointState names the
joints it has), and the command is written to that slot's actuators.
What is written, sample by sample, is the output guard's decision
(:mod:`..core.output_guard`): the command that answers the sample when the supervisor
has enabled the outputs, else the device's safe state (``safe_state``: zero, or the DLR
joint's least pretension, :mod:`..core.safe_state`); the safe state as well when commands
have gone stale (``command_timeout``) or the supervisor's heartbeat has been silent for
``heartbeat_timeout`` (then an ERROR on ``diagnostics`` until the supervisor enables
again). After each enable the written command fades in from the safe state over
``enable_ramp`` (a bumpless start). A sample whose command never comes is counted; the
DAC holds its last value, as hardware does.
Only the supervisor's word switches the outputs on: its verdicts on
``supervisor/heartbeat`` (``frame_id`` ``"enabled <token>"`` or ``"disabled <token>"``),
from the supervisor whose token the bridge heard first
(:mod:`node_support.core.verdicts`). A verdict with another token, or none, is refused,
counted (``refused_verdicts``) and reported as an ERROR naming it, which the supervisor
takes as a fault; the ERROR clears one second after the last refused one. The ``enable``
topic is the supervisor's announcement, not an input here. In realtime an ``enabled``
verdict enables the outputs when the previous one did not (after a heartbeat timeout the
supervisor must disable and enable again); in lockstep (with ``require_enable``) the
verdict on each sample, stamped with the sample, decides it: the sample is written once
its verdict has come, so what is written follows from the stamps alone; a supervisor
that has judged once and then gives no verdict for ``verdict_timeout`` wall seconds
leaves the safe state (an ERROR) until its next verdict.

Backends (switching is the only change, thesis 7.4.3): ``sim`` reaches the simulated
plant's virtual board over the ``board/*`` topics and follows its samples; ``comedi``
reads a COMEDI board every ``channel_map`` period on the node's clock: on rclpy's timer, or
(``loop: deadline``, run by itself) on the absolute deadlines of run_node's loop. A read or write
error zeroes the outputs, is counted, and is reported at once as an ERROR on
``diagnostics``, on which the supervisor disables the outputs.
"""
from __future__ import annotations

import time

import numpy as np
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Header, Int32MultiArray

from node_support.core.timing import LoopTiming
from node_support.core.verdicts import SupervisorBinding
from node_support import (ConfigError, DeadlineTask, Field, JointStateBuffer, StatusReporter,
                          Streams, declare_validated, int32_codes, is_lockstep, node_options,
                          read_joint_state, run_node, stamp_from_seconds, stamp_seconds,
                          stream_qos, wall_stamp)

from ubhand_description.core.dlr_joint import load_dlr_joint

from ..core.backends import Sample, SimBackend
from ..core.channels import load_channel_map
from ..core.output_guard import OutputGuard, Write
from ..core.safe_state import SAFE_STATES, dlr_safe_torques

SCHEMA = {
    "backend": Field("str", default="sim", choices=("sim", "comedi"), doc="board backend"),
    "channel_map": Field("str", doc="channel map YAML"),
    "device": Field("str", default="/dev/comedi0", doc="comedi: device file"),
    "comedi_library": Field("str", default="libcomedi.so.0", doc="comedi: comedilib to load"),
    "board_names": Field("str_list", default=["s626"], doc="comedi: accepted board names"),
    "command_timeout": Field("float", default=0.005, positive=True,
                             doc="zero the outputs when the newest command is older [s]"),
    "require_enable": Field("bool", default=True,
                            doc="output the safe state until the supervisor's verdict "
                                "enables the outputs"),
    "heartbeat_timeout": Field("float", default=0.05, low=0.0,
                               doc="with require_enable: the safe state when the supervisor's "
                                   "heartbeat has been silent this long while enabled [s] "
                                   "(sample time); 0 = not watched"),
    "verdict_timeout": Field("float", default=3.0, positive=True,
                             doc="lockstep, with require_enable: wall seconds a sample may "
                                 "wait for the supervisor's verdict before the supervisor "
                                 "counts as stopped [s]"),
    "enable_ramp": Field("float", default=0.05, low=0.0,
                         doc="after each enable the command's share of the write ramps "
                             "from the safe state to 1 over this time [s]; 0 = at once"),
    "safe_state": Field("str", default="zero", choices=SAFE_STATES,
                        doc="what is written while outputs are not enabled (core.safe_state)"),
    "description_file": Field("str", default="",
                              doc="dlr_pretension: the DLR joint's data YAML; '' = packaged"),
    "loop": Field("str", default="timer", choices=("timer", "deadline"),
                  doc="comedi, run by itself: read the board on rclpy's timer, or on the "
                      "deadline loop of run_node (sleep to just before each absolute "
                      "deadline, poll the callbacks, spin to it)"),
}


class BridgeNode(Node):
    def __init__(self, **kwargs):
        super().__init__("daq_bridge", **node_options(), **kwargs)
        self.config = c = declare_validated(self, SCHEMA)
        channel_map = load_channel_map(c["channel_map"])
        self._lockstep = is_lockstep(self)
        qos, writer = stream_qos(self._lockstep), stream_qos(self._lockstep, writer=True)
        self.streams = Streams(self)
        if c["backend"] == "sim" and c["loop"] == "deadline":
            raise ConfigError(f"node '{self.get_name()}' parameters: 'loop' = 'deadline' "
                              f"needs a polled board; the sim backend follows the plant's "
                              f"samples. Fix: use loop 'timer', or give the plant loop "
                              f"'deadline'.")
        if c["backend"] == "sim":
            self._dac_pub = self.streams.writer(Int32MultiArray, "board/dac", writer)
            self._dac_msg = Int32MultiArray()
            self.backend = SimBackend(channel_map, self._send_codes)
        else:
            from ..core.comedi import ComediBackend       # loads comedilib only when chosen
            self.backend = ComediBackend(channel_map, c["device"], c["comedi_library"],
                                         c["board_names"])
        for step in (self.backend.configure, self.backend.activate):
            result = step()
            if not result.ok:
                raise ConfigError(f"node '{self.get_name()}', backend {c['backend']}: "
                                  f"{result.message}")
        self.actuators = channel_map.actuator_names
        self._zero = np.zeros(len(self.actuators))
        self._positions: dict[str, float] | None = None
        self._dlr = None
        if c["safe_state"] == "dlr_pretension":
            if self.actuators != ["alpha", "beta"] or not {"theta", "alpha", "beta"} <= set(
                    channel_map.encoder_names) or channel_map.multiplexer is not None:
                raise ConfigError(f"node '{self.get_name()}' parameters: safe_state "
                                  f"'dlr_pretension' needs actuators [alpha, beta], encoders "
                                  f"theta, alpha, beta and no multiplexer in "
                                  f"{channel_map.source}. Fix: use "
                                  f"safe_state 'zero' for another device.")
            self._dlr = load_dlr_joint(c["description_file"] or None)
        self._state_pub = self.streams.writer(JointState, "motor_states", writer)
        self._state_msg = JointStateBuffer()
        self.streams.reader(JointState, "motor_command", self._on_command, qos)
        gated = self._lockstep and c["require_enable"]
        self.create_subscription(Header, "supervisor/heartbeat", self._on_heartbeat,
                                 stream_qos(True, writer=True) if gated else 10)
        self.guard = OutputGuard(c["require_enable"], c["command_timeout"],
                                 c["heartbeat_timeout"], drop_repeated=self._lockstep,
                                 gate_on_verdicts=gated,
                                 ramp_samples=round(c["enable_ramp"] / channel_map.period))
        self._waiting_command = None
        self._sample_wall = 0.0
        if gated:
            self.create_timer(0.05, self._guard_verdicts,
                              clock=Clock(clock_type=ClockType.STEADY_TIME))
        # Another supervisor is obeyed only once the bound one has been silent longer
        # than the bridge waits for it anyway.
        self.binding = SupervisorBinding(c["verdict_timeout"] if gated else
                                         c["heartbeat_timeout"] or c["command_timeout"])
        self._refused_wall = -float("inf")
        self.counters = self.guard.counters
        self.counters.update({"writes": 0, "rejected_commands": 0, "board_errors": 0,
                              "refused_verdicts": 0})
        # Sense to actuate: a sample's reading to the DAC write of its command, on the
        # wall clock; late beyond one sample period.
        self.timing = LoopTiming(channel_map.period)
        self._read_wall = 0.0
        self.status = StatusReporter(self, "bridge", self.counters,
                                     hardware_id=channel_map.board.name, timing=self.timing)
        self.status.message = self._output_state()
        self._failures = {"board": False, "supervisor": False, "foreign": False}
        if c["backend"] == "sim":
            self.streams.reader(Int32MultiArray, "board/inputs", self._on_board, qos)
        else:
            self.poll_timer = self.create_timer(channel_map.period, self.poll)
            if c["loop"] == "deadline":
                # The board is this node's clock on hardware: its reads on absolute
                # deadlines when it runs by itself (each command written the moment it
                # comes, not at the next deadline); spun by another executor, on the timer.
                self.deadline_task = DeadlineTask(channel_map.period, lambda _: self.poll(),
                                                  self.poll_timer, serve_between=True)

    def _safe(self) -> np.ndarray:
        """The device's safe state for the actuators (core.safe_state)."""
        if self._dlr is None:
            return self._zero
        return dlr_safe_torques(self._positions, self._dlr)

    def _write_safe(self) -> None:
        self._write(self._safe(), safe=True)

    def _write_command(self, values: np.ndarray) -> None:
        share = self.guard.command_share()
        if share < 1.0:                         # fading in after an enable
            safe = self._safe()
            values = safe + share * (values - safe)
        self._write(values)

    # -- board side ------------------------------------------------------------------
    def _send_codes(self, codes: np.ndarray) -> None:
        self._dac_msg.data = int32_codes(codes)       # refilled: read at once (plant_node)
        self._dac_pub.publish(self._dac_msg)

    def _output_state(self) -> str:
        return ("enabled" if self.guard.enabled
                else f"outputs disabled ({self.config['safe_state']})")

    def _report(self, message: str = "", **failures: bool) -> None:
        """Set (True) or clear (False) a failure: ``board``, ``supervisor`` (lost) or
        ``foreign`` (a verdict refused). The status is ERROR while any holds, and a
        recovery of one never hides another."""
        self._failures.update(failures)
        self.status.error = any(self._failures.values())
        if message or not self.status.error:
            self.status.message = message or self._output_state()
        self.status.publish()

    def _board_error(self, message: str) -> None:
        self.counters["board_errors"] += 1
        self._report(board=True, message=f"board error: {message}")

    def _write(self, values: np.ndarray, safe: bool = False) -> None:
        # The safe state of a multiplexed board goes to every slot in this cycle (zero
        # is the only one such a device has): one slot a cycle would take 4 ms.
        everywhere = safe and self.backend.channel_map.multiplexer is not None
        result = self.backend.write_zero_everywhere() if everywhere else self.backend.write(
            values)
        if result.ok:
            self.counters["writes"] += 1
            if self._failures["board"]:             # a good cycle again: report recovery
                self._report(board=False)
            return
        self._board_error(result.message)
        if np.any(values != 0.0):
            self.backend.write(self._zero)

    def _on_board(self, msg: Int32MultiArray) -> None:
        result = self.backend.receive(np.asarray(msg.data))
        if not result.ok:
            self._board_error(result.message)
            return
        self.poll()

    def poll(self) -> None:
        """One board cycle: read a sample, publish it, write what the guard decides
        (the comedi backend's period; ``poll_timer`` runs it when nothing else does)."""
        result, sample = self.backend.read()
        if not result.ok:
            self._board_error(result.message)
            self._write(self._zero)
            return
        self._on_sample(sample)

    def _on_sample(self, sample: Sample) -> None:
        # The board's sample clock is the graph's time only in lockstep (the plant
        # publishes it on /clock); in realtime it counts from the plant's start, and a
        # stamp on it could not be compared with any other node's.
        stamp = (stamp_from_seconds(sample.time) if self._lockstep and sample.time is not None
                 else self.get_clock().now().to_msg() if self._lockstep else wall_stamp())
        verdict = self.guard.sample(stamp_seconds(stamp), sample.time)
        if not verdict.accepted:
            return
        self._sample_wall = time.monotonic()
        self._waiting_command = None
        if verdict.supervisor_silent is not None:
            self._supervisor_lost(verdict.supervisor_silent)
        self._read_wall = time.monotonic()
        if self._dlr is not None:
            self._positions = dict(zip(self.backend.channel_map.encoder_names,
                                       sample.positions))
        if verdict.write is Write.SAFE:
            self._write_safe()
        names, fields = self.backend.channel_map.joint_fields(sample.positions, sample.analog,
                                                              sample.slot)
        self._state_pub.publish(self._state_msg.fill(names, stamp, **fields))

    # -- controller side -------------------------------------------------------------
    def _on_command(self, msg: JointState) -> None:
        values, _ = read_joint_state(msg, self.actuators, ("effort",))
        if values is None:
            self.counters["rejected_commands"] += 1
            return
        write = self.guard.command(stamp_seconds(msg.header.stamp))
        if write is Write.NOTHING:
            if self.guard.waiting_for_verdict():
                self._waiting_command = values["effort"]
            return
        if write is Write.COMMAND:
            self._write_command(values["effort"])
        else:
            self._write_safe()
        self.timing.cycle(time.monotonic(), self._read_wall)

    def _clock_seconds(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _on_heartbeat(self, msg: Header) -> None:
        gated = self.guard.gate_on_verdicts
        wall = time.monotonic()
        now = wall if gated else self._clock_seconds()
        heard = self.binding.hear(msg.frame_id, now)
        if not heard.accepted:
            self.counters["refused_verdicts"] = self.binding.refused
            self._refused_wall = wall
            self._report(foreign=True, message=(
                f"refused a verdict on supervisor/heartbeat: {heard.reason}; only the "
                f"supervisor's word switches the outputs"))
            return
        if self._failures["foreign"] and wall - self._refused_wall > 1.0:
            self._report(foreign=False)
        if not gated:
            self.guard.heartbeat(now)
            if heard.rising or not heard.enabled:
                self._enable(heard.enabled, now)
            return
        was_gone = self.guard.supervisor_gone
        write = self.guard.verdict(stamp_seconds(msg.stamp), heard.enabled)
        if was_gone:
            self._report(supervisor=False)
        if not self.status.error:
            self.status.message = self._output_state()
        if write is Write.SAFE:
            self._write_safe()
        elif write is Write.COMMAND:
            self._write_command(self._waiting_command)
            self.timing.cycle(time.monotonic(), self._read_wall)

    def _guard_verdicts(self) -> None:
        """Wall clock, lockstep: a supervisor that gives no verdict for a waiting sample
        within ``verdict_timeout`` has stopped."""
        if not self.guard.waiting_for_verdict():
            return
        if self.guard.heartbeat_time == -float("inf"):
            # No verdict yet: the graph is starting, as slowly as it must; nothing is
            # written and no time passes until the supervisor has judged the first sample.
            self.status.message = "waiting for the supervisor's first verdict"
            return
        waited = time.monotonic() - self._sample_wall
        if waited < self.config["verdict_timeout"]:
            return
        self._report(supervisor=True, message=(
            f"no verdict from the supervisor on the sample at t = "
            f"{self.guard.sample_time:.3f} s within {self.config['verdict_timeout']:.1f} s "
            f"(wall): it has stopped; safe state until its next verdict"))
        if self.guard.supervisor_lost() is Write.SAFE:
            self._write_safe()

    def _supervisor_lost(self, silent: float) -> None:
        self._report(supervisor=True, message=(
            f"supervisor heartbeat silent for {1e3 * silent:.1f} ms (limit "
            f"{1e3 * self.guard.heartbeat_timeout:.1f} ms): safe state until the "
            f"supervisor enables again"))

    def _enable(self, enabled: bool, now: float) -> None:
        """Realtime: the bound supervisor's verdict changed (or first heard) at ``now``."""
        write = self.guard.enable(enabled, now)
        if enabled and self._failures["supervisor"]:
            self._report(supervisor=False)              # enabled again: the heartbeat is back
        if not self.status.error:
            self.status.message = self._output_state()
        if write is Write.SAFE:
            self._write_safe()

    def destroy_node(self):
        self.backend.deactivate()
        return super().destroy_node()


def main(args=None):
    run_node(BridgeNode, args)
