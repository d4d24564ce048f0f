"""In realtime, a task that runs late for late_count periods disables the outputs.

The supervisor runs on the wall clock (use_sim_time false) in its own Context; the test
plays the DAQ bridge (``motor_states`` every sample, stamped when it is taken), the
joint control task (``motor_command`` carrying the stamp of the sample it answers) and
the 4 ms set-point tasks. A late joint control task is one whose every answer carries
the stamp of a sample taken 200 ms before: it still answers every sample, so no stream
falls silent. The lateness is in the stamps, not in how fast this harness runs; the
tolerance (50 ms) is far above what a busy machine adds to an answer sent on time.
The assertions are on what the supervisor concludes, never on how fast the test ran.
"""
import contextlib
import time

import pytest
import rclpy
import rclpy.time
from rclpy.context import Context
from rclpy.duration import Duration
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool
from std_srvs.srv import Trigger

from node_support import latched_qos, setpoint_qos, stream_qos
from supervisor.nodes.supervisor_node import SupervisorNode
from ubhand_control.core.dlr_inverse import inverse_model
from ubhand_description.core.dlr_joint import load_dlr_joint

DLR = load_dlr_joint()
REST = inverse_model(0.05, 100.0, DLR.params, DLR.limits.stiffness_threshold)
LATE_COUNT = 10
# Far above the default: this harness sends each message and spins until the supervisor
# has it, and beside busy processes that can take ms; it must never look late itself.
LATE_TOLERANCE = 0.05
ANSWER_DELAY = 0.2         # [s]: a task that answers each sample 200 ms late


STREAMS = ("motor_states", "motor_command", "setpoint", "actuator_setpoint")
SETPOINT_STREAMS = ("setpoint", "actuator_setpoint")
SAMPLE_FIELDS = {
    "motor_states": dict(names=("theta", "alpha", "beta"),
                         position=[0.05, REST.alpha, REST.beta]),
    "motor_command": dict(names=("alpha", "beta"), effort=[0.1, 0.1]),
    "setpoint": dict(names=("theta", "stiffness"), position=[0.05, 100.0]),
    "actuator_setpoint": dict(names=("alpha", "beta"), position=[REST.alpha, REST.beta])}
# Synthetic stamps, a second before the test starts: judged at the samples' clock, not
# the wall's, the supervisor finds them exactly 1 ms apart however slowly this runs.
GRID_START = rclpy.time.Time(seconds=time.time() - 1.0)


class Tasks:
    """The supervisor and the streams it watches, in one fresh Context."""

    def __init__(self, parameters=None):
        self.context = Context()
        rclpy.init(context=self.context)
        # Timeouts far above any stall of this process: only lateness is judged here.
        parameters = parameters or [Parameter("timeouts", value=[0.5, 0.5, 0.5, 0.5]),
                                    Parameter("late_tolerance", value=LATE_TOLERANCE),
                                    Parameter("late_count", value=LATE_COUNT)]
        self.supervisor = SupervisorNode(context=self.context, parameter_overrides=[
            # Armed as soon as every stream has been heard: the harness's few samples
            # are no graph starting up.
            Parameter("use_sim_time", value=False),
            Parameter("steady_before_enable", value=0.0), *parameters,
            # Its own heartbeat, a 100 Hz timer on this single-threaded harness, is not
            # what is tested here; slowed, it adds nothing to the pacing above.
            Parameter("heartbeat_period", value=1.0)])
        self.node = Node("tasks", context=self.context)
        self.publishers = {name: self.node.create_publisher(JointState, name, qos)
                           for name, qos in (("motor_states", stream_qos(False)),
                                             ("motor_command", stream_qos(False)),
                                             ("setpoint", setpoint_qos(False)),
                                             ("actuator_setpoint", setpoint_qos(False)))}
        self.reset_client = self.node.create_client(Trigger, "supervisor/reset")
        self.enable = []
        self.node.create_subscription(Bool, "enable", lambda m: self.enable.append(m.data),
                                      latched_qos())
        self.executor = SingleThreadedExecutor(context=self.context)
        for node in (self.supervisor, self.node):
            self.executor.add_node(node)
        self.samples = 0
        self.next_sample = time.monotonic()
        assert self.spin_until(lambda: all(p.get_subscription_count() for p in
                                           self.publishers.values()), 10.0)

    def reset(self) -> Trigger.Response:
        """Call the supervisor's reset service; its response."""
        assert self.spin_until(lambda: self.reset_client.service_is_ready(), 10.0)
        future = self.reset_client.call_async(Trigger.Request())
        assert self.spin_until(future.done, 10.0)
        return future.result()

    def spin_until(self, condition, timeout: float) -> bool:
        end = time.monotonic() + timeout
        while not condition():
            if time.monotonic() > end:
                return False
            self.executor.spin_once(timeout_sec=0.002)
        return True

    def _send(self, name, stamp, **fields):
        stream = self.supervisor.watchdog.streams[name]
        heard = stream.count
        self._publish(name, stamp, **fields)
        assert self.spin_until(lambda: stream.count > heard, 2.0)

    def _publish(self, name, stamp, **fields):
        msg = JointState(name=list(fields.pop("names")), **fields)
        msg.header.stamp = stamp
        self.publishers[name].publish(msg)

    def publish_samples(self, start: int, count: int, streams=STREAMS) -> None:
        """Samples ``start`` .. ``start + count - 1`` of ``streams``, stamped on a 1 ms
        grid from ``GRID_START`` (the set-points every 4th), published without letting
        the supervisor take any: what it finds when it was kept from its queue."""
        for k in range(start, start + count):
            stamp = (GRID_START + Duration(nanoseconds=k * 1_000_000)).to_msg()
            for name in streams:
                if name in SETPOINT_STREAMS and k % 4:
                    continue
                self._publish(name, stamp, **SAMPLE_FIELDS[name])

    def sample(self, answer_delay: float = 0.0) -> None:
        """One 1 ms sample: the bridge's reading, and the joint control task's answer,
        carrying the stamp of a sample taken ``answer_delay`` seconds before (0: this
        one). Samples are paced at 1 ms, and follow at once when this process fell
        behind."""
        self.next_sample = max(self.next_sample + 0.001, time.monotonic() - 0.001)
        time.sleep(max(0.0, self.next_sample - time.monotonic()))
        now = self.supervisor.get_clock().now()
        self._send("motor_states", now.to_msg(), names=("theta", "alpha", "beta"),
                   position=[0.05, REST.alpha, REST.beta])
        answered = now - Duration(seconds=answer_delay)
        self._send("motor_command", answered.to_msg(), names=("alpha", "beta"),
                   effort=[0.1, 0.1])
        if self.samples % 4 == 0:
            self._send("setpoint", self.supervisor.get_clock().now().to_msg(),
                       names=("theta", "stiffness"), position=[0.05, 100.0])
            self._send("actuator_setpoint", self.supervisor.get_clock().now().to_msg(),
                       names=("alpha", "beta"), position=[REST.alpha, REST.beta])
        self.samples += 1

    def close(self):
        self.executor.shutdown()
        self.supervisor.destroy_node()
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)


@pytest.fixture
def tasks():
    graph = Tasks()
    yield graph
    graph.close()


def test_a_joint_control_task_that_runs_late_disables_the_outputs(tasks):
    watchdog = tasks.supervisor.watchdog
    for _ in range(100):
        tasks.sample()
    assert watchdog.enabled and tasks.enable[-1] is True
    # Each answer now carries the stamp of a sample 200 ms old.
    late_from = tasks.samples
    for _ in range(LATE_COUNT + 5):
        tasks.sample(answer_delay=ANSWER_DELAY)
        if watchdog.fault is not None:
            break
    fault = watchdog.fault
    assert fault is not None and fault.source == "motor_command"
    assert f"late: {LATE_COUNT} messages in a row more than 50.0 ms" in fault.reason
    # The 10th late answer is sent at sample late_from + 9: the fault is latched when
    # the supervisor takes it, not one sample later.
    assert tasks.samples == late_from + LATE_COUNT
    assert tasks.spin_until(lambda: tasks.enable[-1] is False, 2.0)
    # Refused while the task is still late ...
    tasks.sample(answer_delay=ANSWER_DELAY)
    answer = tasks.reset()
    assert not answer.success and answer.message.startswith("reset refused")
    assert "motor_command: late" in answer.message
    # ... accepted once it answers on time again.
    for _ in range(5):
        tasks.sample()
    answer = tasks.reset()
    assert answer.success and answer.message == "reset accepted"
    assert tasks.spin_until(lambda: tasks.enable[-1] is True, 2.0)


def _timing_report(share):
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

    status = DiagnosticStatus(level=DiagnosticStatus.OK, name="daq_bridge: bridge",
                              values=[KeyValue(key="late_share", value=str(share))])
    return DiagnosticArray(status=[status])


def test_a_bridge_that_reports_late_cycles_disables_the_outputs(tasks):
    """The bridge's own timing (a sample's reading to its command's DAC write, over its
    last 1000 cycles): above late_share_limit (5 %) the outputs go off; reset once a
    report is back under it."""
    from diagnostic_msgs.msg import DiagnosticArray

    reports = tasks.node.create_publisher(DiagnosticArray, "diagnostics", 10)
    for _ in range(50):
        tasks.sample()
    assert tasks.supervisor.watchdog.enabled
    reports.publish(_timing_report(0.04))
    for _ in range(20):
        tasks.sample()
    assert tasks.supervisor.watchdog.enabled
    reports.publish(_timing_report(0.12))
    assert tasks.spin_until(lambda: tasks.supervisor.watchdog.fault is not None, 2.0)
    fault = tasks.supervisor.watchdog.fault
    assert fault.source == "daq_bridge timing" and "12.0 % of its last cycles" in fault.reason
    reports.publish(_timing_report(0.01))
    for _ in range(5):
        tasks.sample()
    assert tasks.reset().success


@pytest.fixture
def stamped_tasks():
    """The supervisor as configured for the graph (1 kHz timeouts 2.5 ms, set-points
    10.5 ms), judged on synthetic stamps only: its wall-clock check (a graph gone silent)
    slowed far past anything this test waits."""
    graph = Tasks([Parameter("check_period", value=30.0)])
    yield graph
    graph.close()


def test_a_supervisor_kept_from_its_queue_blames_no_task(stamped_tasks):
    """Each burst is 20 ms of samples the supervisor did not take in time: its readers
    keep the newest message of each stream, and whichever it takes first makes the others
    look 20 ms silent at the samples' clock until they are taken too. Every stream kept
    its period: no fault."""
    tasks, watchdog = stamped_tasks, stamped_tasks.supervisor.watchdog
    sample = 0
    for _ in range(6):
        tasks.publish_samples(sample, 20)
        sample += 20
        heard = watchdog.streams["motor_states"].count
        assert tasks.spin_until(lambda: watchdog.streams["motor_states"].count > heard
                                and all(s.last is not None and s.last >= watchdog.streams[
                                    "motor_states"].last - 0.004
                                        for s in watchdog.streams.values()), 5.0)
        for _ in range(20):
            tasks.executor.spin_once(timeout_sec=0.001)
    assert watchdog.armed and watchdog.fault is None, watchdog.fault


def _publish_and_take(tasks, start, count, streams=STREAMS):
    """Samples ``start`` .. ``start + count - 1`` of ``streams`` published, then spun
    until the supervisor has heard the last of each."""
    tasks.publish_samples(start, count, streams)
    watched = tasks.supervisor.watchdog.streams
    sent = {name: [k for k in range(start, start + count)
                   if name not in SETPOINT_STREAMS or k % 4 == 0] for name in streams}
    newest = {name: samples[-1] for name, samples in sent.items() if samples}
    assert tasks.spin_until(lambda: all(
        watched[name].last is not None and watched[name].last >= _sample_time(k) - 1e-7
        for name, k in newest.items()), 5.0)


def _sample_time(k: int) -> float:
    return (GRID_START.nanoseconds + k * 1_000_000) * 1e-9


@contextlib.contextmanager
def armed_tasks(allowance: float):
    """The graph's supervisor with ``delivery_allowance``, judged on synthetic stamps
    only, armed on samples 0 .. 40 of every stream; closed afterwards."""
    tasks = Tasks([Parameter("check_period", value=30.0),
                   Parameter("delivery_allowance", value=allowance)])
    try:
        for k in range(41):
            _publish_and_take(tasks, k, 1)
        assert tasks.supervisor.watchdog.enabled
        yield tasks
    finally:
        tasks.close()


def assert_fault(watchdog, source: str, reason: str, sample: int) -> None:
    fault = watchdog.fault
    assert fault is not None and (fault.source, fault.reason) == (source, reason), fault
    assert fault.time == pytest.approx(_sample_time(sample), abs=1e-6)


def test_a_stream_that_stops_while_the_others_go_on_is_a_fault_past_the_allowance():
    """motor_command stops after sample 40; motor_states goes on. The streams may come
    up to delivery_allowance (10 ms here) behind one another, so the command is silent
    at sample 53: 13 ms past its last, over its 2.5 ms timeout plus the allowance. The
    fault is stamped with that sample, whatever the wall clock did meanwhile."""
    with armed_tasks(0.01) as tasks:
        watchdog = tasks.supervisor.watchdog
        for k in range(41, 53):
            _publish_and_take(tasks, k, 1, streams=("motor_states",))
            assert watchdog.fault is None, (k, watchdog.fault)
        _publish_and_take(tasks, 53, 1, streams=("motor_states",))
        assert_fault(watchdog, "motor_command", "silent for 13.0 ms (limit 2.5 ms), behind "
                     "the newest stamp (allowance 10.0 ms)", 53)


@pytest.mark.parametrize("ahead, behind", [
    (("motor_command",), ("motor_states", *SETPOINT_STREAMS)),
    (SETPOINT_STREAMS, ("motor_states", "motor_command"))])
def test_streams_delivered_out_of_step_are_neither_silent_nor_late(stamped_tasks, ahead,
                                                                   behind):
    """Each stream in order, but some 16 samples ahead of the others (measured: the
    set-points, straight from their task, 13 ms ahead of the samples through the chain's
    relay). Within the delivery allowance (50 ms) no stream is silent, and none is late
    for 10 messages in a row behind the newest stamp."""
    tasks, watchdog = stamped_tasks, stamped_tasks.supervisor.watchdog
    for k in range(40):
        _publish_and_take(tasks, k, 1)
    assert watchdog.enabled
    for k in range(40, 200, 16):
        _publish_and_take(tasks, k, 16, streams=ahead)
        _publish_and_take(tasks, k, 16, streams=behind)
    assert watchdog.enabled, watchdog.fault


def test_a_stream_that_skips_a_few_samples_misses_them_one_that_skips_more_is_a_fault():
    """Every stream skips samples 41 to 43 (the chain, or the machine, kept from running
    for 4 ms) and comes back at 44: over the 2.5 ms timeout, within the stream's 1 ms
    period plus the 20 ms gap limit, a miss. Then every stream skips 45 to 67 and comes
    back at 68: 24 ms, over those 21 ms, a silence, however far behind one another the
    streams may come (an allowance of an hour): the fault is stamped with the sample they
    came back with."""
    with armed_tasks(3600.0) as tasks:
        watchdog = tasks.supervisor.watchdog
        _publish_and_take(tasks, 44, 1)
        assert watchdog.enabled, watchdog.fault
        assert watchdog.streams["motor_states"].missed == 1
        _publish_and_take(tasks, 68, 1)
        assert_fault(watchdog, "motor_states",
                     "silent for 24.0 ms (limit 21.0 ms) in its own stamps", 68)


def test_a_stream_that_misses_more_than_miss_limit_times_in_a_second_is_a_fault():
    """The 1 kHz streams come every 4 ms from sample 40 on (three samples missed each
    time; the 4 ms set-points keep their period): the first three misses pass, the
    fourth within a second is a fault."""
    with armed_tasks(3600.0) as tasks:
        watchdog = tasks.supervisor.watchdog
        for k in (44, 48, 52):
            _publish_and_take(tasks, k, 1)
            assert watchdog.enabled, (k, watchdog.fault)
        _publish_and_take(tasks, 56, 1)
        assert_fault(watchdog, "motor_states", "4 gaps over 2.5 ms within 1 s (limit 3), "
                     "the last 4.0 ms in its own stamps", 56)


@pytest.mark.parametrize("allowance", [3600.0, 0.0])
def test_a_graph_gone_silent_is_judged_at_the_wall_clock_after_the_delivery_allowance(
        allowance):
    """Every stream stops. Their messages may come up to ``delivery_allowance`` behind
    the wall clock (through the chain's relay): within it the silence is no fault,
    however long this harness waits; past it, the stream is silent at the wall clock."""
    graph = Tasks([Parameter("timeouts", value=[0.5, 0.5, 0.5, 0.5]),
                   Parameter("late_tolerance", value=LATE_TOLERANCE),
                   Parameter("delivery_allowance", value=allowance)])
    try:
        watchdog = graph.supervisor.watchdog
        for _ in range(8):
            graph.sample()
        assert graph.spin_until(lambda: watchdog.armed, 5.0) and watchdog.fault is None
        faulted = graph.spin_until(lambda: watchdog.fault is not None, 1.5)
        if allowance:
            assert not faulted, watchdog.fault
        else:
            assert faulted and watchdog.fault.reason.startswith("silent for")
            assert not graph.supervisor.watchdog.enabled
    finally:
        graph.close()


def test_a_supervisor_behind_its_queue_is_no_graph_gone_silent():
    """Messages wait in the supervisor's readers, stamped longer ago than their timeout
    plus the allowance (0 here): a supervisor kept from its queue, as on a machine that
    gives it no CPU for a while. Its wall-clock check, which judges a graph gone silent,
    takes them instead and judges them at their stamps: no fault. With the readers
    empty, the same check finds the silence."""
    graph = Tasks([Parameter("timeouts", value=[0.5, 0.5, 0.5, 0.5]),
                   Parameter("late_tolerance", value=LATE_TOLERANCE),
                   Parameter("delivery_allowance", value=0.0),
                   Parameter("check_period", value=30.0)])
    try:
        supervisor, watchdog = graph.supervisor, graph.supervisor.watchdog
        for _ in range(8):
            graph.sample()
        assert graph.spin_until(lambda: watchdog.armed, 5.0) and watchdog.fault is None
        heard = watchdog.streams["motor_states"].count
        for _ in range(5):                       # 1 ms apart, none taken
            stamp = supervisor.get_clock().now().to_msg()
            graph._publish("motor_states", stamp, **SAMPLE_FIELDS["motor_states"])
            graph._publish("motor_command", stamp, **SAMPLE_FIELDS["motor_command"])
            time.sleep(0.001)
        time.sleep(2.0)           # past the 0.5 s timeout; ample for the messages to arrive
        supervisor._check()       # the check timer, twice, before any message is taken
        supervisor._check()
        assert watchdog.fault is None, watchdog.fault
        assert watchdog.streams["motor_states"].count == heard + 5
        supervisor._check()
        supervisor._check()
        assert watchdog.fault is not None and watchdog.fault.reason.startswith("silent for")
    finally:
        graph.close()
