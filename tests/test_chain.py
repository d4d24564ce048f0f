"""The 1 ms chain as one loop (ubhand_bringup.chain): plant, bridge and joint control in one
process, each period's read -> update -> write in one call, the streams still published
for the readers outside, the supervisor's verdicts still gating the outputs.

The loop's deadlines are not waited for here: each test runs the chain's period work
directly, on a clock of its own (the samples' stamps, which the realtime chain takes from
the wall clock), so nothing depends on the wall clock."""
import subprocess

import numpy as np
import pytest
import rclpy
from daq_bridge.nodes import bridge_node
from node_support import stamp_from_seconds
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, Header

from conftest import CONFIG, ROOT
from graph_helpers import InProcessNodes, spin_until
from node_support import latched_qos, setpoint_qos, stream_qos
from node_support.core.verdicts import new_token, verdict_frame
from tendon_sim.nodes import plant_node
from ubhand_bringup.chain import build_chain

SETPOINT = 0.1          # [rad], both motors


@pytest.fixture
def chain(context, monkeypatch):
    """The DLR chain built as the ``chain`` executable builds it, plus an outside node
    (a supervisor's or a recorder's view) in the same executor; stopped whatever happens."""
    monkeypatch.chdir(ROOT)
    # The realtime chain stamps each sample with the wall clock, and the joint control
    # task's dt comes from the stamps: run faster than 1 kHz, its derivative filter would
    # see time pass slower than the plant does. Here the stamp is the period's deadline.
    clock = {"now": 0.0}
    for module in (bridge_node, plant_node):
        monkeypatch.setattr(module, "wall_stamp", lambda: stamp_from_seconds(clock["now"]))
    graph = InProcessNodes(context)
    executor = graph.executor

    def build(bridge_overrides=(), joint_control_overrides=()):
        # Realtime rules on the wall clock (stale commands, the heartbeat) are off: the
        # test runs the periods as fast as this machine does, not at 1 kHz. No fade-in
        # after an enable: the DAC is compared with the command itself.
        bridge = {"command_timeout": 60.0, "heartbeat_timeout": 0.0, "enable_ramp": 0.0,
                  **dict(bridge_overrides)}
        nodes = build_chain({"daq_bridge": bridge,
                             "joint_control": dict(joint_control_overrides)}, context=context,
                            cli_args=["--ros-args", "--params-file", str(CONFIG)])
        # The deadline loop cancels the plant's own timer; here the test is the loop.
        nodes[0].deadline_task.timer.cancel()
        outside = rclpy.create_node("outside", context=context)
        graph.add(*nodes, outside)
        return nodes, outside, executor

    def run_period(deadline):
        clock["now"] = deadline
        graph.nodes[0].deadline_task.run(deadline)

    build.run_period = run_period
    yield build
    graph.stop()


class Command:
    """What a motor_command said: the messages are refilled, so a reader copies."""

    def __init__(self, msg):
        self.stamp, self.effort = stamp(msg), np.array(msg.effort)


def stamp(msg):
    return msg.header.stamp.sec, msg.header.stamp.nanosec


def capture(bridge, joint_control):
    """Every sample's stamp, command and DAC codes, as the chain hands them on."""
    samples, commands, dac = [], [], []
    bridge.streams.writers["motor_states"].direct_readers.append(
        lambda msg: samples.append(stamp(msg)))
    joint_control.streams.writers["motor_command"].direct_readers.append(
        lambda msg: commands.append(Command(msg)))
    bridge.streams.writers["board/dac"].direct_readers.append(
        lambda msg: dac.append(np.array(msg.data)))
    return samples, commands, dac


def relay_of(bridge):
    """The relay that publishes the chain's outside streams."""
    return bridge.streams.writers["motor_states"].publisher._relay


def wait_for_relay(outside, executor, topics):
    """Until ``outside`` sees the relay process's publisher on each of ``topics``
    (it is a process of its own: it starts and is discovered after the chain's nodes)."""
    def matched():
        return all(any(info.node_name == "relay"
                       for info in outside.get_publishers_info_by_topic(f"/{topic}"))
                   for topic in topics)
    assert spin_until(executor, matched, rounds=3000), "the relay was never discovered"
    for _ in range(20):                     # the readers' side of the match
        executor.spin_once(timeout_sec=0.01)


def publish_setpoint(outside, executor, joint_control):
    publisher = outside.create_publisher(JointState, "actuator_setpoint", setpoint_qos(False))
    msg = JointState(name=["alpha", "beta"], position=[SETPOINT] * 2, velocity=[0.0] * 2,
                     effort=[0.0] * 2)
    publisher.publish(msg)
    assert spin_until(executor, lambda: joint_control._reference is not None)


def test_each_period_reads_computes_and_writes_in_one_call(chain):
    # Outputs enabled without a supervisor: the command itself is written.
    (plant, bridge, joint_control), outside, executor = chain(
        [("require_enable", False)], [("follow_verdicts", False)])
    publish_setpoint(outside, executor, joint_control)
    seen = {"motor_states": [], "motor_command": []}
    for topic in seen:
        outside.create_subscription(JointState, topic,
                                    lambda msg, topic=topic: seen[topic].append(msg),
                                    stream_qos(False))
    wait_for_relay(outside, executor, seen)
    samples, commands, dac = capture(bridge, joint_control)
    channel_map = bridge.backend.channel_map
    periods = 400
    for k in range(periods):
        before = len(dac)
        chain.run_period(1.0 + k * 1e-3)
        # The sample's command is on the DAC before the period's work returns: no stage
        # waited for a message from another.
        assert len(dac) == before + 1 and len(commands) == k + 1
        assert np.array_equal(dac[-1], channel_map.encode_outputs(commands[-1].effort))
        executor.spin_once(timeout_sec=0.0)     # what comes over DDS meanwhile
    counters = bridge.counters
    assert plant.board.tick == periods
    assert joint_control.status.counters["cycles"] == periods
    # Served by DDS too, each command would come twice: the second would count late.
    assert counters["writes"] == periods and counters["late_commands"] == 0
    assert counters["missed_commands"] == 0
    # A P loop of 20 N m/rad on motors that load nothing but the springs' balance:
    # both motors at the set-point within a small fraction of it after 0.4 s.
    outputs = plant.board.outputs()
    assert abs(outputs["alpha"] - SETPOINT) < 0.1 * SETPOINT, outputs
    assert abs(outputs["beta"] - SETPOINT) < 0.1 * SETPOINT, outputs
    # The outside readers get the chain's streams from its relay process, each command
    # with its sample's stamp.
    assert spin_until(executor, lambda: seen["motor_states"] and seen["motor_command"])
    assert [c.stamp for c in commands] == samples
    assert {stamp(m) for m in seen["motor_command"]} <= set(samples)
    assert list(seen["motor_command"][-1].name) == ["alpha", "beta"]


def test_only_the_supervisors_verdicts_switch_the_chain_outputs(chain):
    """The outside node plays the supervisor (its token) and a careless user: an
    ``enable: true`` on the topic and a verdict with another token leave the safe state."""
    (plant, bridge, joint_control), outside, executor = chain()
    publish_setpoint(outside, executor, joint_control)
    _, commands, dac = capture(bridge, joint_control)
    channel_map = bridge.backend.channel_map
    heartbeat = outside.create_publisher(Header, "supervisor/heartbeat", 10)
    enable = outside.create_publisher(Bool, "enable", latched_qos())
    assert spin_until(executor, lambda: heartbeat.get_subscription_count() > 0)
    supervisor, stranger = new_token(), new_token()

    def run(periods, start):
        for k in range(start, start + periods):
            chain.run_period(1.0 + k * 1e-3)
            executor.spin_once(timeout_sec=0.0)

    def written_command():
        # A command of the P loop toward the set-point, not the safe state's value.
        return (np.array_equal(dac[-1], channel_map.encode_outputs(commands[-1].effort))
                and not written_safe())

    def written_safe():
        return np.array_equal(dac[-1], channel_map.encode_outputs(bridge._safe()))

    heartbeat.publish(Header(frame_id=verdict_frame(False, supervisor)))
    assert spin_until(executor, lambda: bridge.binding.token == supervisor)
    run(20, 0)
    assert not bridge.guard.enabled and written_safe()
    enable.publish(Bool(data=True))
    heartbeat.publish(Header(frame_id=verdict_frame(True, stranger)))
    assert spin_until(executor, lambda: bridge.counters["refused_verdicts"] == 1)
    run(20, 20)
    assert not bridge.guard.enabled and written_safe()
    assert bridge.status.error and stranger in bridge.status.message
    heartbeat.publish(Header(frame_id=verdict_frame(True, supervisor)))
    assert spin_until(executor, lambda: bridge.guard.enabled)
    run(20, 40)
    assert written_command()
    heartbeat.publish(Header(frame_id=verdict_frame(False, supervisor)))
    assert spin_until(executor, lambda: not bridge.guard.enabled)
    run(1, 60)
    assert written_safe()


def test_the_relay_process_ends_with_the_chains_context(context, monkeypatch):
    """The chain's relay is a process of its own: shutting the nodes' context down (what
    the chain executable does when it stops) ends it, and frees its ring."""
    monkeypatch.chdir(ROOT)
    nodes = build_chain({"daq_bridge": {"heartbeat_timeout": 0.0}}, context=context,
                        cli_args=["--ros-args", "--params-file", str(CONFIG)])
    relay = relay_of(nodes[1])
    process = relay.process
    try:
        assert process.poll() is None
        rclpy.try_shutdown(context=context)
        assert process.poll() is not None and relay.process is None
    finally:
        relay.stop()
        for node in reversed(nodes):
            node.destroy_node()


def test_the_script_runs_the_chain_in_realtime_only():
    result = subprocess.run(["bash", str(ROOT / "scripts" / "dlr_graph.sh"), "--mode",
                             "lockstep", "--layout", "chain", "--print-env"],
                            capture_output=True, text=True, cwd=ROOT, timeout=60)
    assert result.returncode == 2
    assert "--layout chain is realtime only" in result.stderr
