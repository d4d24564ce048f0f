"""The whole graph in one process, on simulated time: for the demo and the tests.

Every node is built exactly as ``ros2 run`` builds it (same classes, the same
``--params-file``), in one fresh rclpy Context, spun by one executor, each run for a
bounded wall time. Simulated time advances only when the control loop closes, so a run
is deterministic and not bound to the wall clock. One /clock reader sets every node's
clock (:func:`share_clock_reader`), and the bridge hands ``motor_states`` to the joint
control task and to ``robot_state`` directly, the joint control task its
``motor_command`` to the bridge (:func:`connect_handed_streams`).

The default executor is rclpy's EventsExecutor: it handles events in arrival order and
does not rebuild a wait set per callback, which made the DLR graph about 4x faster here
than with the SingleThreadedExecutor (1.0x against 0.25x realtime); both are supported.
"""
from __future__ import annotations

import time
from pathlib import Path
from typing import Mapping

import rclpy
import yaml
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.experimental.events_executor import EventsExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.task import Future
from rosgraph_msgs.msg import Clock

from daq_bridge.nodes.bridge_node import BridgeNode
from node_support import connect_streams, stream_qos
from supervisor.nodes.recorder_node import RecorderNode
from supervisor.nodes.supervisor_node import SupervisorNode
from tendon_sim.nodes.plant_node import PlantNode

from ubhand_control.nodes.element_identification_node import ElementIdentificationNode
from ubhand_control.nodes.glove_node import GloveNode
from ubhand_control.nodes.joint_control_node import JointControlNode
from ubhand_control.nodes.kinematics_node import KinematicsNode
from ubhand_control.nodes.robot_state_node import RobotStateNode
from ubhand_control.nodes.trajectory_node import TrajectoryNode

NODE_CLASSES = {
    "plant": PlantNode,
    "daq_bridge": BridgeNode,
    "joint_control": JointControlNode,
    "kinematics": KinematicsNode,
    "trajectory": TrajectoryNode,
    "supervisor": SupervisorNode,
    "recorder": RecorderNode,
    "robot_state": RobotStateNode,
    "glove": GloveNode,
    "element_identification": ElementIdentificationNode,
}
# The recorder subscribes first, so it misses nothing; the plant comes last, so every
# other node is listening when the first sample goes out.
START_ORDER = ("recorder", "supervisor", "robot_state", "element_identification", "trajectory",
               "glove", "kinematics", "joint_control", "daq_bridge", "plant")
# Nodes a parameters file must have a section for: only some devices have a URDF, and a
# graph takes its set-points from the trajectory or from the glove; the online
# identification runs in the identification's graph.
OPTIONAL_NODES = ("robot_state", "glove", "element_identification")


def configured_nodes(params_file: str | Path) -> tuple[str, ...]:
    """The nodes of :data:`START_ORDER` the graph of ``params_file`` runs: all but those
    of :data:`OPTIONAL_NODES` the file has no section for."""
    sections = yaml.safe_load(Path(params_file).read_text(encoding="utf-8")) or {}
    return tuple(n for n in START_ORDER if n not in OPTIONAL_NODES or n in sections)
EXECUTORS = {"events": EventsExecutor, "single_threaded": SingleThreadedExecutor}


class ClockDriver(Node):
    """Owns /clock when no plant node does (a board behind the comedi backend)."""

    def __init__(self, context):
        super().__init__("clock_driver", context=context)
        # Reliable and transient-local, as the tasks read it (node_support.SimulatedTicks).
        self._publisher = self.create_publisher(Clock, "/clock",
                                                stream_qos(lockstep=True, writer=True))
        self.time_ns = 0

    def tick(self, period_ns: int = 1_000_000) -> None:
        self.time_ns += period_ns
        msg = Clock()
        msg.clock.sec, msg.clock.nanosec = divmod(self.time_ns, 1_000_000_000)
        self._publisher.publish(msg)


def share_clock_reader(nodes) -> None:
    """Let one /clock reader set the simulated time of every node on it.

    Each node on simulated time has its own rclpy TimeSource, and each of those reads
    /clock: eight of the DLR graph's 27 deliveries a simulated millisecond. In one
    process one reader can set every node's clock (:meth:`TimeSource.attach_clock`);
    the nodes keep ``use_sim_time`` true and judge time by stamps as before. rclpy has no
    public handle on a node's TimeSource, hence ``_time_source``.
    """
    on_sim_time = [n for n in nodes if n.get_parameter("use_sim_time").value]
    if not on_sim_time:
        return
    reader = on_sim_time[0]._time_source
    for node in on_sim_time[1:]:
        node._time_source.detach_node()          # its /clock subscription goes
        reader.attach_clock(node.get_clock())


# The bridge's and the joint control task's 1 kHz streams, (topic, writer, reader),
# handed from node to node in the writer's call (node_support.connect_streams), as the
# realtime chain does, and still published for the supervisor, the recorder and any
# user. Each was a delivery through DDS converted to a message object: handed over, the
# DLR graph runs about a fifth faster (docs/benchmarks.md). The board codes stay on DDS:
# handed over directly, a write without a supervisor to wait for would step the plant
# inside its own step.
HANDED_STREAMS = (("motor_states", "daq_bridge", "joint_control"),
                  ("motor_command", "joint_control", "daq_bridge"),
                  ("motor_states", "daq_bridge", "robot_state"))


def connect_handed_streams(nodes: Mapping[str, Node]) -> list[tuple[str, str, str, object]]:
    """Connect the :data:`HANDED_STREAMS` whose writer and reader are both in ``nodes``
    (name -> node); return each connection as (topic, writer, reader, the reader's
    callback)."""
    connected = []
    for topic, writer, reader in HANDED_STREAMS:
        if writer in nodes and reader in nodes:
            callback = nodes[reader].streams.readers[topic][1]
            connect_streams(nodes[writer].streams, nodes[reader].streams, topic)
            connected.append((topic, writer, reader, callback))
    return connected


class LockstepGraph:
    """Build and run the graph.

    Parameters
    ----------
    params_file : path
        A ``ros__parameters`` YAML (e.g. ``config/dlr_joint.yaml``).
    nodes : sequence of str, optional
        Which nodes to start (names of :data:`NODE_CLASSES`); default:
        :func:`configured_nodes`.
    overrides : mapping of node name to mapping of parameter to value
        Parameters that replace the file's, per node.
    executor : {"events", "single_threaded"}
        The rclpy executor that spins every node.
    board : VirtualBoard, optional
        A plant the bridge reaches by itself (behind the comedi backend and the comedilib
        stand-in). Then no plant node starts: a :class:`ClockDriver` advances /clock one
        period each time the bridge has written the sample's command.
    """

    def __init__(self, params_file: str | Path, nodes=None,
                 overrides: Mapping[str, Mapping] | None = None, executor: str = "events",
                 board=None):
        self.context = Context()
        rclpy.init(context=self.context)
        self.executor = EXECUTORS[executor](context=self.context)
        self.nodes = {}
        self.clock = None
        overrides = overrides or {}
        nodes = configured_nodes(params_file) if nodes is None else nodes
        try:
            for name in [n for n in START_ORDER if n in nodes]:
                node = NODE_CLASSES[name](
                    context=self.context,
                    cli_args=["--ros-args", "--params-file", str(params_file)],
                    parameter_overrides=[Parameter(k, value=v)
                                         for k, v in overrides.get(name, {}).items()])
                self.nodes[name] = node
                self.executor.add_node(node)
        except Exception:
            self.close()
            raise
        share_clock_reader(self.nodes.values())
        self._direct = connect_handed_streams(self.nodes)
        self._external_board = board
        if board is not None:
            self.clock = ClockDriver(self.context)
            self.executor.add_node(self.clock)
        if "recorder" in self.nodes:
            self.nodes["recorder"].discover()    # every topic exists now: record from t = 0
        self.step_wall_times: list[float] = []

    @property
    def plant(self) -> PlantNode:
        return self.nodes["plant"]

    @property
    def board(self):
        """The simulated plant's virtual board, wherever it runs."""
        return self._external_board if self._external_board is not None else self.plant.board

    def spin_until(self, predicate, wall_timeout: float) -> bool:
        """Spin until ``predicate()`` is true or ``wall_timeout`` seconds pass."""
        deadline = time.monotonic() + wall_timeout
        while not predicate():
            if time.monotonic() > deadline:
                return False
            self.executor.spin_once(timeout_sec=0.01)
        return True

    def run_until(self, sim_time: float, wall_timeout: float = 600.0) -> None:
        """Advance simulated time to ``sim_time`` [s]; record the wall time of each step.

        Raises
        ------
        TimeoutError
            When the wall-clock budget runs out first.
        """
        if self.clock is not None:
            self._drive_clock_until(sim_time, wall_timeout)
            return
        if self._reached(sim_time):
            return
        due, last_wall = Future(), time.perf_counter()

        def stepped() -> None:
            nonlocal last_wall
            now = time.perf_counter()
            self.step_wall_times.append(now - last_wall)
            last_wall = now
            if self._reached(sim_time):
                due.set_result(None)

        # Spun inside the executor until the step that reaches sim_time: a spin_once
        # from Python for each of the 20-30 events of a simulated ms cost 10 % of a run.
        self.plant.step_observers.append(stepped)
        try:
            self.executor.spin_until_future_complete(due, timeout_sec=wall_timeout)
        finally:
            self.plant.step_observers.remove(stepped)
        if not due.done():
            raise self._timed_out(sim_time, wall_timeout)

    def _drive_clock_until(self, sim_time: float, wall_timeout: float) -> None:
        """:meth:`run_until` for a board the bridge reaches by itself: one /clock tick
        each time the bridge has written the sample's command."""
        board = self.board
        deadline = time.monotonic() + wall_timeout
        last_tick, last_wall = board.tick, time.perf_counter()
        bridge = self.nodes["daq_bridge"]
        while not self._reached(sim_time):
            if time.monotonic() > deadline:
                raise self._timed_out(sim_time, wall_timeout)
            writes = bridge.counters["writes"]
            self.clock.tick()
            self.spin_until(lambda writes=writes: bridge.counters["writes"] > writes,
                            deadline - time.monotonic())
            if board.tick != last_tick:
                now = time.perf_counter()
                self.step_wall_times.append((now - last_wall) / (board.tick - last_tick))
                last_tick, last_wall = board.tick, now

    def _reached(self, sim_time: float) -> bool:
        """Whether the board's time is at ``sim_time`` [s] (sums of 1 ms steps: within
        1e-12 s)."""
        return self.board.time >= sim_time - 1e-12

    def _timed_out(self, sim_time: float, wall_timeout: float) -> TimeoutError:
        return TimeoutError(f"simulated time reached only {self.board.time:.3f} s of "
                            f"{sim_time:.3f} s in {wall_timeout:.0f} s of wall time")

    def remove(self, name: str) -> None:
        """Stop spinning one node (a stalled task), without destroying it: nothing reaches
        it, by DDS or handed over, until :meth:`resume`."""
        self.executor.remove_node(self.nodes[name])
        for topic, writer, reader, callback in self._direct:
            if reader == name:
                self.nodes[writer].streams.writers[topic].direct_readers.remove(callback)

    def resume(self, name: str) -> None:
        """Spin a node :meth:`remove` stopped again; what was handed to it meanwhile is
        lost, as a stalled task's 1 ms readers keep only their newest message."""
        self.executor.add_node(self.nodes[name])
        for topic, writer, reader, callback in self._direct:
            if reader == name:
                self.nodes[writer].streams.writers[topic].direct_readers.append(callback)

    def close(self) -> None:
        """Destroy every node (the recorder finishes its file) and shut the context down."""
        for node in list(self.nodes.values())[::-1] + ([self.clock] if self.clock else []):
            node.destroy_node()
        self.executor.shutdown()
        rclpy.try_shutdown(context=self.context)
