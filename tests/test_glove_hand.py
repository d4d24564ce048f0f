"""The glove drives the hand as shipped: config/glove_calibration.yaml's joints are set-
points the hand's kinematics task takes (issue: it refused every one, 'unknown
name(s) [index_mcp, ...]')."""
import numpy as np
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter

from conftest import ROOT
from ubhand_control.core.glove import load_calibration
from ubhand_control.nodes.glove_node import GloveNode
from ubhand_control.nodes.kinematics_node import KinematicsNode

CALIBRATION = ROOT / "config" / "glove_calibration.yaml"


def test_the_shipped_calibration_names_only_the_hands_independent_joints():
    from ubhand_description.core.ub_hand import load_hand

    hand = load_hand(None)
    independent = {j.name: j for j in hand.joints if j.independent}
    calibration = load_calibration(CALIBRATION)
    assert set(calibration.names) <= set(independent), calibration.names
    for joint in calibration.joints:           # its range inside the joint's (Table 2.1)
        assert independent[joint.name].lower <= joint.min < joint.max <= (
            independent[joint.name].upper + 1e-9), joint


def test_a_glove_session_drives_the_hands_kinematics_task(context, tmp_path, monkeypatch):
    monkeypatch.chdir(ROOT)
    calibration = load_calibration(CALIBRATION)
    session = tmp_path / "session.csv"
    columns = ["t"] + [f"s{i}" for i in range(calibration.sensors)]
    rows = [[0.004 * k] + [1 + (7 * k + i) % 250 for i in range(calibration.sensors)]
            for k in range(100)]
    session.write_text(",".join(columns) + "\n"
                       + "\n".join(",".join(str(v) for v in row) for row in rows) + "\n")
    glove = GloveNode(context=context, parameter_overrides=[
        Parameter("calibration_file", value=str(CALIBRATION)),
        Parameter("csv_file", value=str(session))])
    kinematics = KinematicsNode(context=context, cli_args=[
        "--ros-args", "--params-file", str(ROOT / "config" / "ub_hand.yaml")],
        parameter_overrides=[Parameter("use_sim_time", value=False)])
    executor = SingleThreadedExecutor(context=context)
    for node in (glove, kinematics):
        executor.add_node(node)
    counters = kinematics.status.counters
    try:
        for _ in range(3000):
            if counters["setpoints"] >= 20:
                break
            executor.spin_once(timeout_sec=0.01)
        assert counters["setpoints"] >= 20, (counters, kinematics.status.message)
        assert counters["rejected_setpoints"] == 0, kinematics.status.message
        assert np.all(np.isfinite(glove.angles))
    finally:
        for node in (glove, kinematics):
            executor.remove_node(node)
            node.destroy_node()
        executor.shutdown()


def test_a_glove_port_that_cannot_be_opened_is_an_error(context, tmp_path):
    glove = GloveNode(context=context, parameter_overrides=[
        Parameter("calibration_file", value=str(CALIBRATION)),
        Parameter("port", value=str(tmp_path / "ttyNOPE"))])
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(glove)
    try:
        for _ in range(500):
            if "cannot open" in glove.status.message:
                break
            executor.spin_once(timeout_sec=0.01)
        assert "cannot open" in glove.status.message and glove.status.error
    finally:
        executor.remove_node(glove)
        glove.destroy_node()
        executor.shutdown()


def test_a_warning_says_which_counters_it_warns_of(context):
    import rclpy

    from diagnostic_msgs.msg import DiagnosticStatus
    from node_support import StatusReporter

    node = rclpy.create_node("counting", context=context)
    try:
        status = StatusReporter(node, "plant", {"writes": 5, "late_commands": 2,
                                                "rejected_writes": 0},
                                warn_prefixes=("late", "rejected"))
        sent = []
        status.publisher.publish = sent.append
        status.publish()
        (report,) = sent[0].status
        assert report.level == DiagnosticStatus.WARN
        assert report.message == "counted: late_commands 2"
    finally:
        node.destroy_node()


def test_the_glove_emulator_command_serves_records_on_a_pseudo_terminal():
    import subprocess
    import sys

    import serial

    from ubhand_control.core.glove import FrameParser

    process = subprocess.Popen([sys.executable, "-m", "ubhand_control.glove_emulator",
                                "--calibration", str(CALIBRATION)], cwd=ROOT,
                               stdout=subprocess.PIPE, text=True)
    try:
        port = process.stdout.readline().strip()
        assert port.startswith("/dev/"), port
        parser, records = FrameParser(load_calibration(CALIBRATION).sensors), []
        with serial.Serial(port, 115200, timeout=0.5) as glove:
            for _ in range(20):
                glove.write(b"G")
                records += parser.feed(glove.read(glove.in_waiting or 1))
                if len(records) >= 2:
                    break
        assert len(records) >= 2 and parser.framing_errors == 0
    finally:
        process.terminate()
        assert process.wait(timeout=10) == 0
