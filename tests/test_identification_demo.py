"""The identification of the DLR joint's element (thesis 5.6) from one command: the
pull-up run of Fig. 5.9 in lockstep, its recording fitted offline and the online
estimator's ``element_estimate`` (issue: no config ran the experiment, the online
estimator had no node)."""
import math
import re

from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool

from conftest import ROOT
from node_support import latched_qos, stream_qos
from ubhand_bringup.identification_demo import main as identification_demo
from ubhand_description.core.dlr_joint import load_dlr_joint

ELEMENT = load_dlr_joint(str(ROOT / "config" / "dlr_joint_vertical.yaml")).params


def _errors(out: str, label: str) -> list[float]:
    """The three percent errors of a summary row (k, b, gamma)."""
    line = next(l for l in out.splitlines() if l.strip().startswith(label))
    return [float(v) / 100 for v in re.findall(r"\(\s*([+-][0-9.]+) %\)", line)]


def test_the_pull_up_run_identifies_the_element_offline_and_online(tmp_path, capfd,
                                                                     monkeypatch):
    """The whole run (12 s: lifts ever faster, after the first second). The simulated
    element is Table 5.3's; the offline fit of both loads within Table 5.2's spreads (k,
    b 10 %, gamma 1 %); the link's balance alone cannot see b (the thesis's quasi-static
    runs); the online estimator, started from Table 5.2's k 3.4 % low, within 2 % on k, 1 %
    on gamma and Table 5.2's 10 % on b at the end (its b swings with the motion's speed:
    the damping shows only in the fast moves)."""
    monkeypatch.chdir(ROOT)
    out_dir = tmp_path / "run"
    code = identification_demo(["--out", str(out_dir)])
    captured = capfd.readouterr()
    assert "Traceback" not in captured.err
    assert code == 0, captured.out
    k, b, gamma = _errors(captured.out, "offline, both loads")
    assert abs(k) <= 0.10 and abs(b) <= 0.10 and abs(gamma) <= 0.01, captured.out
    assert _errors(captured.out, "offline, link")[1] < -0.5, captured.out
    k, b, gamma = _errors(captured.out, "online (5.6.2), end")
    assert abs(k) <= 0.02 and abs(b) <= 0.10 and abs(gamma) <= 0.01, captured.out
    assert "outputs enabled, no fault" in captured.out
    assert (tmp_path / "run-identification" / "identification.png").stat().st_size > 10_000


def test_the_online_node_refuses_bad_messages_by_name_and_learns_only_while_enabled(
        context):
    from ubhand_control.nodes.element_identification_node import ElementIdentificationNode

    node = ElementIdentificationNode(context=context)
    feeder = Node("feeder", context=context)
    executor = SingleThreadedExecutor(context=context)
    try:
        for n in (node, feeder):
            executor.add_node(n)
        readings = feeder.create_publisher(JointState, "motor_states", stream_qos(False))
        commands = feeder.create_publisher(JointState, "motor_command", stream_qos(False))
        enable = feeder.create_publisher(Bool, "enable", latched_qos())

        def send(publisher, **fields):
            msg = JointState(**fields)
            publisher.publish(msg)
            for _ in range(50):
                executor.spin_once(timeout_sec=0.01)

        counters = node.status.counters
        send(readings, name=["theta", "alpha", "beta"], position=[0.0, 0.1, 0.0])
        assert counters["readings"] == 1 and counters["rejected_readings"] == 0
        enable.publish(Bool(data=True))
        for _ in range(50):
            executor.spin_once(timeout_sec=0.01)
        send(readings, name=["theta", "alpha", "beta"], position=[0.0, math.nan, 0.0])
        send(readings, name=["theta", "beta"], position=[0.0, 0.0])
        send(commands, name=["beta"], effort=[0.1])
        assert counters["rejected_readings"] == 2 and counters["rejected_commands"] == 1
        assert "motor_command" in node.status.message and "'alpha'" in node.status.message
        assert counters["samples_used"] == 0 and node.identification.estimate is None
    finally:
        executor.shutdown()
        feeder.destroy_node()
        node.destroy_node()
