"""In lockstep the plant offers its first sample again until a write comes (so that a
bridge that starts late is not waited for forever); the bridge answers each sample once."""
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState

from conftest import ROOT
from daq_bridge.nodes.bridge_node import BridgeNode
from tendon_sim.nodes.plant_node import PlantNode

CHANNELS = str(ROOT / "config" / "dlr_joint_channels.yaml")


def _capture(publisher):
    sent = []
    publisher.publish = sent.append
    return sent


def test_a_sample_offered_again_is_published_and_answered_once(context):
    plant = PlantNode(context=context, parameter_overrides=[
        Parameter("channel_map", value=CHANNELS), Parameter("use_sim_time", value=True)])
    bridge = BridgeNode(context=context, parameter_overrides=[
        Parameter("channel_map", value=CHANNELS), Parameter("use_sim_time", value=True),
        Parameter("require_enable", value=False)])
    offered = _capture(plant._inputs_pub)
    states, writes = _capture(bridge._state_pub), _capture(bridge._dac_pub)
    try:
        plant._publish_sample()
        plant._publish_sample()                 # the same board time, offered again
        for msg in offered:
            bridge._on_board(msg)
        assert len(states) == 1
        assert bridge.counters["repeated_samples"] == 1
        command = JointState(name=list(bridge.actuators), effort=[0.1] * len(bridge.actuators))
        command.header.stamp = states[0].header.stamp
        bridge._on_command(command)
        bridge._on_board(offered[0])           # a late copy after the write
        bridge._on_command(command)
        assert len(writes) == 1
        assert len(states) == 1 and bridge.counters["repeated_samples"] == 2
    finally:
        bridge.destroy_node()
        plant.destroy_node()
