"""The 1 ms chain in one process: plant (in simulation), DAQ bridge and joint control task,
run as one loop on absolute deadlines, the way ros2_control's controller manager runs
read -> update -> write.

    chain --ros-args --params-file config/dlr_joint.yaml [-p daq_bridge:backend:=comedi]

Each node is the one ``ros2 run`` starts, with its own parameters (the file's ``plant``,
``daq_bridge``, ``joint_control`` sections), diagnostics and outside topics; what
changes is how the chain's own streams travel (:func:`node_support.connect_streams`):
each period the plant steps and hands its board sample to the bridge, the bridge hands
``motor_states`` to the joint control task, whose ``motor_command`` the bridge writes to
the DAC at once, all in one call. ``motor_states`` and ``motor_command`` are still
published every period for the supervisor, the recorder and any user, ``plant/state``
every ``STATE_DECIMATION``-th period (an override of the ``plant`` section's
``state_decimation`` given to :func:`build_chain` wins), by the relay process
(:mod:`node_support.relay`, node ``relay``, shared with the 4 ms tasks), and so are the
nodes' status reports: the loop hands each message over without waiting, and never waits
on DDS. The
board codes (``board/*``) stay inside the process, as they do on a real board. The
supervisor's ``enable`` and heartbeat reach the bridge over DDS, served between two
periods (within 1 ms).

The loop's thread asks for SCHED_FIFO at ``LOOP_PRIORITY`` (as ros2_control's controller
manager does), and says on stderr when the system refuses it. The chain is realtime only (``use_sim_time`` false, the plant's ``mode`` realtime): in
lockstep each node already runs when its input comes. With the comedi backend no plant
is built and the board's reads are the loop's period.
"""
from __future__ import annotations

from typing import Mapping

from rclpy.parameter import Parameter

from daq_bridge.nodes.bridge_node import BridgeNode
from node_support import DeadlineTask, connect_streams, run_nodes
from node_support.relay import StreamRelay
from tendon_sim.nodes.plant_node import PlantNode
from ubhand_control.nodes.joint_control_node import JointControlNode

REALTIME = [Parameter("use_sim_time", value=False)]
# plant/state every 10th sample (100 Hz): each published stream costs the chain ~40 us a
# period and every reader of it more; the true state is for plots, not for control.
STATE_DECIMATION = 10
# The loop thread's SCHED_FIFO priority, where permitted (ros2_control's controller
# manager takes 50 for its update loop); the process's other threads go just below it
# (node_support.loop.realtime_priority).
LOOP_PRIORITY = 50


def build_chain(overrides: Mapping[str, Mapping] | None = None, **node_kwargs) -> list:
    """The chain's nodes, connected: ``[plant, daq_bridge, joint_control]``, or without the
    plant on the comedi backend. One of them carries the loop's ``deadline_task``; the
    outside streams go through a relay process started here, which ends when the nodes'
    context shuts down.

    ``overrides``: node name -> {parameter: value}, replacing the parameters file's;
    ``node_kwargs`` go to every node (a ``context``, ``cli_args``). The chain's own
    settings (realtime, the plant's deadline loop) win over both.
    """
    overrides = overrides or {}

    def parameters(name: str, own=()):
        return [Parameter(k, value=v) for k, v in overrides.get(name, {}).items()] + [
            *REALTIME, *own]

    bridge = BridgeNode(parameter_overrides=parameters("daq_bridge"), **node_kwargs)
    joint_control = JointControlNode(parameter_overrides=parameters("joint_control"),
                                     **node_kwargs)
    connect_streams(bridge.streams, joint_control.streams, "motor_states")
    connect_streams(joint_control.streams, bridge.streams, "motor_command")
    relay = StreamRelay("chain")
    outside = [bridge.streams.writers["motor_states"],
               joint_control.streams.writers["motor_command"]]
    if bridge.config["backend"] != "sim":
        # The board is the plant; its reads pace the loop (the comedi backend is polled).
        bridge.deadline_task = DeadlineTask(bridge.backend.channel_map.period,
                                            lambda _: bridge.poll(), bridge.poll_timer,
                                            priority=LOOP_PRIORITY)
        return relay_streams(relay, [bridge, joint_control], outside)
    plant = PlantNode(parameter_overrides=[Parameter("state_decimation",
                                                     value=STATE_DECIMATION)]
                      + parameters("plant", (Parameter("mode", value="realtime"),
                                             Parameter("loop", value="deadline"))),
                      **node_kwargs)
    # The board codes stay inside, as on a real board (the comedi backend has no board
    # topics): motor_states and motor_command carry the same samples in physical units.
    connect_streams(plant.streams, bridge.streams, "board/inputs", publish_outside=False)
    connect_streams(bridge.streams, plant.streams, "board/dac", publish_outside=False)
    plant.deadline_task.priority = LOOP_PRIORITY
    return relay_streams(relay, [plant, bridge, joint_control],
                         outside + [plant.streams.writers["plant/state"]])


def relay_streams(relay: StreamRelay, nodes: list, streams: list) -> list:
    """``nodes``, their outside ``streams`` and status reports (of those that report)
    published by ``relay``'s process (a report written in the loop would wait on DDS as
    a sample would)."""
    for stream in streams:
        stream.publisher = relay.take_over(stream.publisher)
    for node in nodes:
        status = getattr(node, "status", None)
        if status is not None:
            status.publisher = relay.take_over(status.publisher)
    relay.start(nodes[0].context, nodes[0].get_namespace())
    return nodes


def main(args=None):
    run_nodes(build_chain, args)
