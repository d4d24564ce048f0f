"""What every node of the graph shares: QoS, validated parameters, message helpers.

Every node package depends on this module so that the conventions of DESIGN.md (QoS per
stream kind, parameters validated at start-up, bad messages rejected and counted) are
written once.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any, Callable, Mapping, Sequence

import numpy as np
from rclpy.node import Node
from rclpy.qos import (DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy)
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from sensor_msgs.msg import JointState

from ubhand_description.core.validation import ConfigError, Field, validate

from .core.timing import LoopTiming

# Parameters rclpy declares on every node; they are not part of a node's schema.
ROS_PARAMETERS = ("use_sim_time", "start_type_description_service")


LOCKSTEP_WRITER_DEPTH = 1000   # samples: 1 s of a 1 kHz stream


def stream_qos(lockstep: bool, writer: bool = False) -> QoSProfile:
    """QoS of the 1 ms streams (``writer``: a publisher's).

    Depth 1 in a reader: a controller that fell behind takes the newest sample, never a
    queue of stale ones. Realtime: best-effort (a late sample is worthless). Lockstep:
    reliable, because a lost sample would stall simulated time until the plant's
    timeout. The control chain has one sample in flight, but a reader outside it (the
    recorder, in its own process) can be many samples behind (before the controller
    answers, the bridge and plant run free), and a writer with a history of depth 1
    would drop for it every sample it has not yet acknowledged: a lockstep writer keeps
    ``LOCKSTEP_WRITER_DEPTH``.
    """
    if lockstep:
        return QoSProfile(history=HistoryPolicy.KEEP_LAST,
                          depth=LOCKSTEP_WRITER_DEPTH if writer else 1,
                          reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.VOLATILE)
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                      reliability=ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.VOLATILE)


def latched_qos() -> QoSProfile:
    """QoS of set-points and the enable signal: reliable, transient-local, depth 1."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


def setpoint_qos(lockstep: bool) -> QoSProfile:
    """QoS of the 4 ms set-point streams: reliable; transient-local so a late joiner
    starts from the last set-point."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10 if lockstep else 1,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


def node_options() -> dict:
    """Keyword arguments for ``Node.__init__`` that let :func:`declare_validated` see
    every parameter the user passed, known or not."""
    return {"automatically_declare_parameters_from_overrides": True}


def declare_validated(node: Node, schema: Mapping[str, Field]) -> dict[str, Any]:
    """Declare the node's parameters from ``schema`` and validate what the user passed.

    The node must have been created with :func:`node_options`, so that every override
    (from ``--params-file``, ``-p`` or ``parameter_overrides``) is visible here.

    Raises
    ------
    ConfigError
        Naming the node, the parameter, what was expected and the fix.
    """
    given = {name: param.value for name, param in node.get_parameters_by_prefix("").items()
             if name not in ROS_PARAMETERS and not name.startswith("qos_overrides.")}
    values = validate(f"node '{node.get_name()}' parameters", given, schema)
    for name, value in values.items():
        if name not in given and value is not None:
            node.declare_parameter(name, value)
    return values


def is_lockstep(node: Node) -> bool:
    """A node runs in lockstep when it follows simulated time (``use_sim_time``)."""
    return bool(node.get_parameter("use_sim_time").value)


def joint_state(node: Node, names: Sequence[str], position=None, velocity=None, effort=None,
                stamp=None) -> JointState:
    """Build a JointState; ``stamp`` defaults to the node's clock."""
    msg = JointState()
    msg.header.stamp = stamp if stamp is not None else node.get_clock().now().to_msg()
    msg.name = list(names)
    for field_name, values in (("position", position), ("velocity", velocity),
                               ("effort", effort)):
        if values is not None:
            setattr(msg, field_name, [float(v) for v in values])
    return msg


def read_joint_state(msg: JointState, names: Sequence[str], fields: Sequence[str]) -> (
        tuple[dict[str, np.ndarray] | None, str]):
    """Extract ``fields`` of a JointState, reordered to ``names``.

    Returns
    -------
    values : dict of field name to ndarray, or None
        None when the message is malformed.
    reason : str
        Why it was refused ('' when accepted).
    """
    if len(set(msg.name)) != len(msg.name):
        return None, f"names {list(msg.name)} repeat"
    index = {name: i for i, name in enumerate(msg.name)}
    missing = [n for n in names if n not in index]
    if missing:
        return None, f"names {list(msg.name)} lack {missing}"
    out = {}
    for field_name in fields:
        data = getattr(msg, field_name)
        if len(data) != len(msg.name):
            return None, (f"'{field_name}' has {len(data)} values for {len(msg.name)} names")
        values = np.array([data[index[n]] for n in names], dtype=float)
        if not np.all(np.isfinite(values)):
            return None, f"'{field_name}' holds a non-finite value {values.tolist()}"
        out[field_name] = values
    return out, ""


@dataclass(frozen=True)
class PartialState:
    """What :func:`read_partial_joint_state` read: ``present`` (bool, one per requested
    name), ``values`` (field -> array, one per requested name, 0 where absent) and the
    names the message had that were not requested, in its order."""

    present: np.ndarray
    values: dict[str, np.ndarray]
    unknown: list[str]


def read_partial_joint_state(msg: JointState, names: Sequence[str], fields: Sequence[str],
                             optional: Sequence[str] = ()) -> tuple[PartialState | None, str]:
    """Read a JointState that may name only some of ``names`` (a multiplexed board's
    cycle, a set-point for a few joints).

    Refused (None and why): repeated names; a field of ``fields`` without one value per
    name (an ``optional`` one may be empty: zeros then); any non-finite value in them.
    """
    if len(set(msg.name)) != len(msg.name):
        return None, f"names {list(msg.name)} repeat"
    data = {}
    for field_name in fields:
        values = list(getattr(msg, field_name))
        if not values and field_name in optional:
            values = [0.0] * len(msg.name)
        if len(values) != len(msg.name):
            return None, f"'{field_name}' has {len(values)} values for {len(msg.name)} names"
        if not all(math.isfinite(v) for v in values):
            return None, f"'{field_name}' holds a non-finite value"
        data[field_name] = values
    index = {name: i for i, name in enumerate(msg.name)}
    present = np.array([n in index for n in names], dtype=bool)
    out = {f: np.array([data[f][index[n]] if n in index else 0.0 for n in names])
           for f in fields}
    known = set(names)
    return PartialState(present, out, [n for n in msg.name if n not in known]), ""


def stamp_seconds(stamp) -> float:
    """A builtin_interfaces/Time as seconds."""
    return stamp.sec + 1e-9 * stamp.nanosec


def stamp_from_seconds(seconds: float):
    """A builtin_interfaces/Time for ``seconds`` (rounded to the nanosecond)."""
    from builtin_interfaces.msg import Time

    sec, nanosec = divmod(round(seconds * 1e9), 1_000_000_000)
    return Time(sec=sec, nanosec=nanosec)


__all__ = ["ConfigError", "Field", "StatusReporter", "declare_validated", "is_lockstep",
           "joint_state", "latched_qos", "node_options", "read_joint_state", "run_node",
           "setpoint_qos", "stamp_from_seconds", "stamp_seconds", "stream_qos"]


class StatusReporter:
    """Publishes a node's counters on ``diagnostics`` once a second.

    The level is ERROR while ``error`` is true, WARN while a counter whose name starts
    with one of ``warn_prefixes`` is non-zero, OK otherwise; :meth:`publish` may also be
    called at once to report a change. ``clock`` times the period (default: the node's
    clock; a node that owns simulated time reports on the wall clock). ``timing``, a
    :class:`..core.timing.LoopTiming`, adds its summary (``latency_p50_us`` ...
    ``late_share``) to the values of every report.
    """

    def __init__(self, node: Node, component: str, counters: dict, hardware_id: str = "",
                 warn_prefixes: Sequence[str] = ("rejected",), clock=None, timing=None):
        self._node = node
        self._name = f"{node.get_name()}: {component}"
        self.counters = counters
        self.hardware_id = hardware_id
        self.warn_prefixes = tuple(warn_prefixes)
        self.message = ""
        self.error = False
        self.timing = timing
        self._pub = node.create_publisher(DiagnosticArray, "diagnostics", 10)
        node.create_timer(1.0, self.publish, clock=clock)

    def publish(self) -> None:
        warned = any(v for k, v in self.counters.items() if k.startswith(self.warn_prefixes))
        level = (DiagnosticStatus.ERROR if self.error else
                 DiagnosticStatus.WARN if warned else DiagnosticStatus.OK)
        status = DiagnosticStatus(level=level, name=self._name, message=self.message,
                                  hardware_id=self.hardware_id)
        values = dict(self.counters)
        if self.timing is not None:
            values.update({k: round(v, 4) for k, v in self.timing.summary().items()})
        status.values = [KeyValue(key=k, value=str(v)) for k, v in values.items()]
        array = DiagnosticArray(status=[status])
        array.header.stamp = self._node.get_clock().now().to_msg()
        self._pub.publish(array)


@dataclass
class DeadlineTask:
    """A node's 1 kHz work on absolute deadlines: ``run(served)`` is called once per
    ``period`` [s] for the deadline ``served`` (``time.perf_counter``'s clock). ``timer``
    is the node's rclpy timer that does the same work when another executor spins the
    node (in-process graphs and tests); :func:`run_deadline_loop` cancels it and keeps
    in ``wake`` how late each ``run`` started after its deadline. ``serve_between``: the
    node's callbacks are answered as they come between deadlines (a node whose deadline
    work asks for an answer it must act on at once: the bridge's read, then the
    command's DAC write), instead of all at once just before the next deadline."""

    period: float
    run: Callable[[float], None]
    timer: Any = None
    wake: LoopTiming | None = None
    serve_between: bool = False

    def __post_init__(self):
        if self.wake is None:
            self.wake = LoopTiming(self.period)


DEADLINE_LEAD = 50e-6   # [s]: woken this early, the last stretch is spun, not slept


def next_deadline(deadline: float, now: float, period: float) -> float:
    """The deadline after ``deadline`` on its grid, or, when ``now`` is already more than
    a period past it, a new grid from ``now`` (a loop never runs a burst of catch-up
    periods)."""
    return (deadline if now - deadline <= period else now) + period


def _set_timer_slack(nanoseconds: int) -> None:
    """The kernel lets a sleeping thread wake up to its timer slack late (50 us by
    default); a 1 kHz loop asks for less. Linux only; elsewhere a no-op."""
    import ctypes
    import ctypes.util

    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        libc.prctl(29, nanoseconds, 0, 0, 0)          # PR_SET_TIMERSLACK
    except (OSError, AttributeError):
        pass


def run_deadline_loop(executor, task: DeadlineTask, keep_going: Callable[[], bool],
                      lead: float = DEADLINE_LEAD) -> None:
    """Run ``task`` on absolute deadlines while ``keep_going()``: sleep to ``lead``
    before the deadline, serve the callbacks that came meanwhile and until the deadline
    (the executor polled, not waited on: its own wake-up is far coarser than a sleep's
    here), then ``task.run`` serves the deadline. With ``task.serve_between`` the
    executor is waited on instead of the sleep, so callbacks are served as they come.
    Timer slack is set to 1 ns."""
    if task.timer is not None:
        task.timer.cancel()
    _set_timer_slack(1)
    deadline = time.perf_counter() + task.period
    while keep_going():
        remaining = deadline - time.perf_counter()
        if task.serve_between:
            while remaining > lead:
                executor.spin_once(timeout_sec=remaining - lead)
                remaining = deadline - time.perf_counter()
        elif remaining > lead:
            time.sleep(remaining - lead)
        executor.spin_once(timeout_sec=0.0)
        while time.perf_counter() < deadline:
            executor.spin_once(timeout_sec=0.0)
        task.wake.cycle(time.perf_counter(), deadline)
        task.run(deadline)
        deadline = next_deadline(deadline, time.perf_counter(), task.period)


def run_node(node_class, args=None) -> None:
    """Entry point of every node: start, spin until Ctrl-C or SIGTERM, stop cleanly.

    A :class:`ConfigError` at start-up is printed as one line naming the parameter and
    the fix, and the process exits with status 2 instead of a traceback. rclpy's own
    signal handler is off: it would shut the context down before the node could make
    its last moves (the bridge zeroes its outputs, the recorder closes its file).
    Instead SIGINT and SIGTERM set a flag that the spin loop checks between bounded
    waits, so no exception is thrown into the middle of a callback or of the executor,
    and the node is destroyed while the context still works.
    """
    import faulthandler
    import signal
    import sys

    import rclpy
    from rclpy.experimental import EventsExecutor
    from rclpy.signals import SignalHandlerOptions

    stop = []
    # A node that will not stop can be asked where it is: SIGUSR1 prints every thread's
    # Python stack to stderr (scripts/dlr_graph.sh does so before it kills one).
    faulthandler.register(signal.SIGUSR1, all_threads=True)
    # SIGINT too: a shell script's background jobs start with SIGINT ignored.
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_: stop.append(True))
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    node = executor = None
    try:
        node = node_class()
        # rclpy's C++ events executor: the Python SingleThreadedExecutor rebuilds its wait
        # set on every wake, which kept the realtime DLR graph (separate processes, 2
        # cores) at 376 of its 1000 samples a second; with this one, 848 (README).
        executor = EventsExecutor()
        executor.add_node(node)
        task = getattr(node, "deadline_task", None)
        if task is not None:
            # A 1 kHz node in its own process: its work on absolute deadlines, its
            # callbacks served in between (issue 6's loop), not a timer of the executor.
            run_deadline_loop(executor, task, lambda: rclpy.ok() and not stop)
        # Bounded waits: the flag is seen within 0.1 s even when nothing arrives (a
        # node on simulated time whose /clock has stopped would otherwise wait forever).
        while rclpy.ok() and not stop:
            executor.spin_once(timeout_sec=0.1)
    except ConfigError as error:
        print(f"error: {error}", file=sys.stderr)
        sys.exit(2)
    finally:
        # Take the node out of the executor before destroying it: destroying a node an
        # executor still holds can spin forever in rclpy's destroy_node (its guard
        # condition stays in use), which hung stops here.
        if executor is not None:
            if node is not None:
                executor.remove_node(node)
            executor.shutdown(timeout_sec=1.0)
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
