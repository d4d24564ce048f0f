"""Plant node: a simulated device behind the virtual Sensoray 626 board.

Board topics: ``board/dac`` carries the DAC codes (then, with a multiplexer, the slot they
are for and the slot the input board addresses next), ``board/inputs`` the ADC codes,
the counters (then the slot they were read from).

The plant reports on ``diagnostics`` how long one period of its model takes (mean, p99,
max over the periods so far), as the thesis's realtime simulator did (7.4.3).

Lockstep mode: owns simulated time, publishes ``/clock`` and the board inputs, and steps
one sample period per DAC write, and on nothing else: a slow node delays the run, never
changes it. Only when no write has come for ``lockstep_timeout`` wall seconds that it
watched (a watchdog tick of its own that comes late counts two check periods at most,
and a write its reader holds is taken first: a plant the machine kept from running does
not take its own wait for a stopped chain) -- a chain that has stopped for good: the
supervisor and the bridge have their own, shorter guards, so this is the bridge itself
gone -- does it step with the held codes, counting
``late_commands`` and reporting an ERROR that names the wait. With ``end_time`` > 0 it
stops stepping at that simulated time and the node ends (``scripts/dlr_graph.sh
--duration`` in lockstep). Realtime mode: steps on a 1 ms wall-clock timer with the
latest codes.
"""
from __future__ import annotations

import dataclasses
import math
import time

import numpy as np
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState
from std_msgs.msg import Int32MultiArray, MultiArrayDimension

from daq_bridge.core.channels import load_channel_map
from node_support.core.timing import LoopTiming, WatchedWait
from node_support import (ConfigError, DeadlineTask, Field, JointStateBuffer,
                          StatusReporter, Streams, declare_validated, int32_codes, next_deadline,
                          node_options, run_node, stamp_from_seconds, stream_qos,
                          take_waiting, wall_stamp)

from ubhand_description.models.integrators import ExecutionStats
from ..core.plants import DEVICES, TENDON_MODELS, build_plant
from ..core.virtual_board import PlantModel, VirtualBoard

SCHEMA = {
    "device": Field("str", default="dlr_joint", choices=DEVICES, doc="plant model"),
    "description_file": Field("str", default="", doc="device data YAML; '' = packaged"),
    "channel_map": Field("str", doc="channel map YAML shared with the DAQ bridge"),
    "mode": Field("str", default="lockstep", choices=("lockstep", "realtime")),
    "substeps": Field("int", default=0, low=0, high=10000,
                      doc="RK4 steps per period; 0 = the model's own choice"),
    "integrator": Field("str", default="rk4", choices=("rk4", "step_doubling"),
                        doc="rk4: fixed steps; step_doubling: from them, halved until "
                            "rtol / atol or the step_budget is spent (thesis 7.2, Fig. 7.2)"),
    "rtol": Field("float", default=1e-6, positive=True, doc="step_doubling: relative tolerance"),
    "atol": Field("float", default=1e-9, positive=True,
                  doc="step_doubling: absolute tolerance, in the state's units"),
    "step_budget": Field("float", default=0.0, low=0.0,
                         doc="step_doubling: wall time a period may spend refining [s]; "
                             "0 = no budget (deterministic in lockstep)"),
    "loop": Field("str", default="timer", choices=("timer", "deadline"),
                  doc="realtime, run by itself: step on rclpy's 1 ms timer, or on the "
                      "deadline loop of run_node (sleep to just before each absolute "
                      "deadline, poll the callbacks, spin to it)"),
    "lockstep_timeout": Field("float", default=5.0, positive=True,
                              doc="lockstep: wall seconds without a DAC write after which "
                                  "the chain counts as stopped and the plant steps with the "
                                  "held codes [s]"),
    "end_time": Field("float", default=0.0, low=0.0,
                      doc="lockstep: simulated time at which the plant stops and its node "
                          "ends; 0 = never [s]"),
    "state_decimation": Field("int", default=1, low=0, high=1000,
                              doc="publish plant/state (the true, unquantized outputs) every "
                                  "this many samples; 0 = never (a realtime graph saves one "
                                  "publish a period)"),
    "initial_positions": Field("float_list", default=[0.0, 0.0, 0.0], length=3,
                               doc="dlr_joint: theta, alpha, beta; pendulum: alpha, "
                                   "theta (and one unused) at t = 0 [rad]"),
    "tendon_model": Field("str", default="three_mass", choices=TENDON_MODELS,
                          doc="tendon_rig: the transmission model"),
    "initial_tension": Field("float", default=2.0, positive=True,
                             doc="tendon_rig: preload at rest at t = 0 [N]"),
    "load_force": Field("float", default=0.0, doc="tendon_rig: constant force d on the load [N]"),
    "contact_cylinder": Field("float_list", default=[],
                              doc="ub_hand: grasped cylinder [px, py, pz, ax, ay, az, radius] "
                                  "in the hand frame [m], or [] for none"),
    "pad_stiffness": Field("float", default=2000.0, positive=True,
                           doc="ub_hand: fingertip pad stiffness [N/m]"),
    "pad_damping": Field("float", default=5.0, low=0.0, doc="ub_hand: pad damping [N s/m]"),
    "reality": Field("str", default="", choices=("", "link_friction"),
                     doc="an effect the nominal model lacks, for the sim-to-real diagnosis: "
                         "'link_friction' (dlr_joint) adds Coulomb friction on the link"),
    "reality_friction": Field("float", default=0.03, low=0.0,
                              doc="the link's Coulomb friction of 'link_friction' [N m]"),
    "reality_file": Field("str", default="",
                          doc="a corrected model written by 'sim2real diagnose --export': "
                              "the plant runs its nominal parameters and every effect it "
                              "lists ('' = none; dlr_joint and pendulum)"),
}
# Devices whose plant and diagnosis model share states, inputs and outputs one to one.
REALITY_FILE_DEVICES = ("dlr_joint", "pendulum")


def build_board(values: dict, budget_spent=None) -> VirtualBoard:
    """The virtual board for validated node parameters (also used by the tests)."""
    model, x0 = build_plant(values, budget_spent)
    channel_map = load_channel_map(values["channel_map"])
    if values["reality_file"]:
        model = with_reality_file(model, x0, values, channel_map.period)
    return VirtualBoard(model, channel_map, x0)


def with_reality_file(model: PlantModel, x0: np.ndarray, values: dict, period: float
                      ) -> PlantModel:
    """``model`` stepped as the corrected model of ``reality_file`` (its parameters and
    effects, :class:`..gap.export.EffectPlant`), its names and start kept."""
    from ..gap.export import EffectPlant, corrected_model

    path = values["reality_file"]
    source = f"plant parameter 'reality_file' = {path!r}"
    if values["device"] not in REALITY_FILE_DEVICES:
        raise ConfigError(f"{source}: the {values['device']} plant cannot run a corrected "
                          f"model (only {', '.join(REALITY_FILE_DEVICES)}). Fix: leave it ''.")
    if values["reality"] or values["integrator"] != "rk4":
        raise ConfigError(f"{source}: with reality = {values['reality']!r} and integrator = "
                          f"{values['integrator']!r}; a corrected model brings its own "
                          f"effects and integration. Fix: reality '' and integrator rk4.")
    try:
        corrected = corrected_model(path)
    except ConfigError as error:
        raise ConfigError(f"{source}: {error}") from None
    if corrected.name != values["device"] or len(corrected.states) != len(x0):
        raise ConfigError(f"{source}: a {corrected.name} model, not the {values['device']} "
                          f"plant's. Fix: export the diagnosis of this device.")
    if values["substeps"]:
        corrected = dataclasses.replace(corrected, substeps=values["substeps"])
    plant = EffectPlant(corrected, period)
    return dataclasses.replace(model, step=plant.step, output=plant.output,
                               params=plant.params)


class PlantNode(Node):
    def __init__(self, **kwargs):
        super().__init__("plant", **node_options(), **kwargs)
        self.config = declare_validated(self, SCHEMA)
        self._step_started = 0.0
        budget = self.config["step_budget"]
        self.board = build_board(self.config, (
            lambda: time.perf_counter() - self._step_started > budget) if budget else None)
        self.lockstep = self.config["mode"] == "lockstep"
        qos, writer = stream_qos(self.lockstep), stream_qos(self.lockstep, writer=True)
        self.streams = Streams(self)
        self._inputs_pub = self.streams.writer(Int32MultiArray, "board/inputs", writer)
        self._truth_pub = self.streams.writer(JointState, "plant/state", writer)
        self._clock_pub = (self.create_publisher(ClockMsg, "/clock", writer) if self.lockstep
                           else None)
        self.streams.reader(Int32MultiArray, "board/dac", self._on_dac, qos)
        self._wall = Clock(clock_type=ClockType.STEADY_TIME)
        # Reported on the wall clock: in lockstep simulated time stops when the graph does.
        self.execution = ExecutionStats()
        # Realtime: each step's completion against its 1 ms deadline (latency, late share).
        self.timing = None if self.lockstep else LoopTiming(self.board.channel_map.period)
        self._served: float | None = None
        # Called, without arguments, after each step has gone out: an in-process runner
        # (ubhand_bringup.lockstep_graph) spins its executor until simulated time is due.
        self.step_observers: list = []
        self.status = StatusReporter(self, "plant", {"writes": 0, "late_commands": 0,
                                                     "rejected_writes": 0, "step_mean_us": 0.0,
                                                     "step_p99_us": 0.0, "step_max_us": 0.0,
                                                     **self._integration_counters()},
                                     hardware_id=self.config["device"],
                                     warn_prefixes=("late", "rejected", "unconverged"),
                                     clock=self._wall, timing=self.timing)
        # Wall seconds watched since the last sample went out (inf: none yet, so the
        # first watchdog tick offers it).
        self._wait = WatchedWait(min(0.05, self.config["lockstep_timeout"] / 4), math.inf)
        board = self.board.channel_map.board
        self._inputs_msg = Int32MultiArray()
        self._inputs_msg.layout.dim = [
            MultiArrayDimension(label="adc", size=board.n_adc, stride=board.n_adc),
            MultiArrayDimension(label="counter", size=board.n_counter, stride=board.n_counter)]
        self._truth_msg = JointStateBuffer()
        if self.lockstep:
            # The first sample goes out on the first watchdog tick, not from here, so that
            # nodes created after the plant (a recorder) can subscribe first.
            self.create_timer(self._wait.check_period, self._watchdog, clock=self._wall)
        else:
            period = self.board.channel_map.period
            timer = self.create_timer(period, self._advance, clock=self._wall)
            if self.config["loop"] == "deadline":
                # Run by itself (run_node) the plant then steps on absolute deadlines;
                # spun by another executor (an in-process graph), on the timer. Not the
                # default: it holds the floor alone but costs the CPU-bound graph of
                # separate processes samples (README, "Benchmarks").
                self.deadline_task = DeadlineTask(period, self._advance_at, timer)

    def _on_dac(self, msg: Int32MultiArray) -> None:
        data = np.asarray(msg.data, dtype=np.int64)
        channel_map = self.board.channel_map
        n_dac, muxed = channel_map.board.n_dac, channel_map.multiplexer is not None
        codes = data[:n_dac]
        selects = [int(v) for v in data[n_dac:]] if muxed else [0, 0]
        if (len(data) != n_dac + 2 * int(muxed) or codes.min() < 0
                or codes.max() > channel_map.board.dac.maxdata
                or not (0 <= selects[0] <= channel_map.slots
                        and 0 <= selects[1] < channel_map.slots)):
            self.status.counters["rejected_writes"] += 1
            return
        self.status.counters["writes"] += 1
        self.board.write(codes, *selects)
        if self.lockstep:
            if self.status.error:                 # the chain is back
                self.status.error, self.status.message = False, ""
                self.status.publish()
            self._advance()

    def _watchdog(self) -> None:
        # Only time this watchdog watched counts, and a DAC write already in the reader
        # is taken before the wait is called a stall.
        if self._wait.check(time.monotonic()) < self.config["lockstep_timeout"]:
            return
        if self.status.counters["writes"] == 0:
            self._publish_sample()      # nobody is listening yet: offer the sample again
            return
        if self.finished or self._take_waiting_write():
            return
        self.status.counters["late_commands"] += 1
        self.status.error = True
        self.status.message = (f"stalled: no DAC write for the sample at t = "
                               f"{self.board.time:.3f} s within "
                               f"{self.config['lockstep_timeout']:.1f} s (wall); stepping "
                               f"with the held codes")
        self.status.publish()
        self._advance()

    def _take_waiting_write(self) -> bool:
        """Lockstep: the DAC write this node's reader holds, taken and acted on; whether
        there was one (none when the bridge hands its writes over in-process)."""
        reader = self.streams.readers.get("board/dac")
        waiting = None if reader is None else take_waiting(reader[0])
        if waiting is None:
            return False
        self._on_dac(waiting)
        return True

    def _integration_counters(self) -> dict:
        stats = self.board.model.integration
        if stats is None:
            return {}
        return {"unconverged_steps": stats.unconverged, "budget_spent_steps": stats.budget_spent,
                "max_substeps": stats.max_substeps}

    def _advance_at(self, served: float) -> None:
        """One realtime step for the deadline ``served`` of the node's deadline loop."""
        self._served = served
        self._advance(on_grid=False)

    @property
    def finished(self) -> bool:
        """Lockstep with ``end_time``: simulated time has reached it."""
        end = self.config["end_time"]
        return bool(self.lockstep and end > 0.0 and self.board.time >= end - 1e-9)

    def _advance(self, on_grid: bool = True) -> None:
        if self.finished:
            return
        start = self._step_started = time.perf_counter()
        if self._clock_pub is None and on_grid:
            # Realtime on the timer: the step against its deadline on the 1 ms grid
            # (next_deadline: a step more than a period behind starts a new grid).
            self._served = (start if self._served is None else
                            next_deadline(self._served, start, self.board.channel_map.period))
        self.board.step()
        self.execution.add(time.perf_counter() - start)
        if self.execution.count % 1000 == 0:
            # The model's execution time per period, as 7.4.3 reports it.
            summary = self.execution.summary()
            for key in ("mean", "p99", "max"):
                self.status.counters[f"step_{key}_us"] = round(1e6 * summary[key], 1)
            self.status.counters.update(self._integration_counters())
        self._publish_sample()
        if self._clock_pub is None:
            self.timing.cycle(time.perf_counter(), self._served)
        for observer in self.step_observers:
            observer()

    def _publish_sample(self) -> None:
        if self._clock_pub is not None:
            stamp = stamp_from_seconds(self.board.time)
            self._clock_pub.publish(ClockMsg(clock=stamp))
        else:
            stamp = wall_stamp()
        # One message refilled: its readers take the values at once (DDS serializes
        # them; the bridge in the same process decodes them before the next sample).
        self._inputs_msg.data = int32_codes(self.board.read())
        self._inputs_pub.publish(self._inputs_msg)
        decimation = self.config["state_decimation"]
        if decimation and self.board.tick % decimation == 0:
            self._truth_pub.publish(self._truth_msg.fill(self.board.model.output_names, stamp,
                                                         position=self.board.output_values()))
        self._wait.restart(time.monotonic())

    @property
    def late_commands(self) -> int:
        """Steps taken on the timeout, with the held codes."""
        return self.status.counters["late_commands"]


def main(args=None):
    run_node(PlantNode, args)


def board_from_params_file(path, overrides: dict | None = None) -> VirtualBoard:
    """The virtual board the ``plant`` section of a ros__parameters file describes, with
    ``overrides`` (parameter -> value) in place of its values (for a plant run in-process
    behind the comedilib stand-in instead of as a node)."""
    from ubhand_description.core.validation import load_yaml_file, validate

    data = load_yaml_file(path, "parameters file", "give the graph's ros__parameters YAML")
    try:
        given = dict(data["plant"]["ros__parameters"])
    except (KeyError, TypeError):
        raise ConfigError(f"{path}: no 'plant: ros__parameters:' section. Fix: add one.") from None
    given.pop("use_sim_time", None)
    given.update(overrides or {})
    return build_board(validate(f"{path} [plant]", given, SCHEMA))
