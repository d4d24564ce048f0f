"""scripts/dlr_graph.sh starts the graph as separate processes and stops it cleanly."""
import os
import signal
import subprocess
import time

import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from conftest import ROOT
from graph_helpers import run_to_end
from node_support.core.bag import bag_file

SCRIPT = ROOT / "scripts" / "dlr_graph.sh"
pytestmark = pytest.mark.skipif(not (ROOT / ".venv" / "bin" / "plant").exists(),
                                reason="needs the .venv made by 'make setup'")


def read_back(path, topic="/motor_states"):
    """Message counts per topic (from the summary a finished file has), the enable
    values, and the stamps [s] of ``topic``."""
    with open(bag_file(path), "rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        counts = {c.topic: summary.statistics.channel_message_counts.get(i, 0)
                  for i, c in summary.channels.items()}
        enables, stamps = [], []
        for _, channel, _, msg in reader.iter_decoded_messages(topics=["/enable", topic]):
            if channel.topic == "/enable":
                enables.append(msg.data)
            else:
                stamps.append(msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec)
    return counts, enables, stamps


def _recorded(bag, topic) -> int:
    """How many messages of ``topic`` the bag's metadata.yaml counts so far."""
    import yaml

    try:
        info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    except (OSError, KeyError, TypeError, yaml.YAMLError):
        return 0
    return next((t["message_count"] for t in info["topics_with_message_count"]
                 if t["topic_metadata"]["name"] == topic), 0)


def test_lockstep_graph_in_separate_processes_runs_and_records(tmp_path):
    """--duration in lockstep is simulated time: 0.5 s is samples 0 to 500 ms, each once,
    however slow the machine."""
    output = tmp_path / "multi"
    result = run_to_end(["bash", str(SCRIPT), "--mode", "lockstep", "--duration", "0.5",
                         "--output", str(output)], timeout=600, cwd=ROOT)
    assert result.returncode == 0, result.stderr[-2000:]
    counts, enables, stamps = read_back(output)
    assert counts["/motor_states"] == 501
    # robot_state, started in lockstep: the URDF once, the joints every 4 ms of readings
    # from the first (the last, one hop behind the plant's end, may be cut by the stop).
    assert counts["/robot_description"] == 1
    joint_stamps = read_back(output, "/joint_states")[2]
    assert [round(1e3 * t) for t in joint_stamps][:125] == list(range(0, 500, 4))
    steps = [b - a for a, b in zip(stamps, stamps[1:])]
    odd = [(i, round(stamps[i], 6), round(step, 6)) for i, step in enumerate(steps)
           if abs(step - 1e-3) >= 1e-7]
    assert not odd, odd[:10]                    # reliable in lockstep: every sample once
    assert True in enables                      # the supervisor armed the outputs
    assert "Traceback" not in result.stderr
    assert "did not stop" not in result.stderr, result.stderr[-3000:]


def test_ctrl_c_stops_every_node_and_closes_the_recording(tmp_path):
    output = tmp_path / "interrupted"
    # SIGINT at its default in the script, whatever this process's parent left it at (a
    # background job starts with SIGINT ignored, and bash cannot trap a signal ignored
    # at its start).
    process = subprocess.Popen(["bash", str(SCRIPT), "--output", str(output)], cwd=ROOT,
                               stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                               start_new_session=True,
                               preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        # Interrupted once the recorder has written motor_states (its metadata.yaml is
        # refreshed every chunk period), however long the start takes on this machine.
        for _ in range(1200):
            if _recorded(output, "/motor_states") > 0 or process.poll() is not None:
                break
            time.sleep(0.1)
        os.killpg(process.pid, signal.SIGINT)      # what a terminal's Ctrl-C does
        _, stderr = process.communicate(timeout=60)
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
            process.wait()
    assert "graph stopped" in stderr
    assert "did not stop" not in stderr
    counts, _, _ = read_back(output)
    assert counts["/motor_states"] > 0
    leftovers = subprocess.run(["pgrep", "-f", str(output)], capture_output=True, text=True)
    assert leftovers.stdout == ""


def _script_environment(*args, **env):
    """The ROS environment dlr_graph.sh would give its nodes (it starts none)."""
    base = {k: v for k, v in os.environ.items()
            if k not in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE")}
    result = subprocess.run(["bash", str(SCRIPT), *args, "--print-env"], capture_output=True,
                            text=True, timeout=30, cwd=ROOT, env={**base, **env})
    assert result.returncode == 0, result.stderr
    return dict(line.split("=", 1) for line in result.stdout.split())


def test_the_script_keeps_the_users_domain_and_always_localhost_discovery():
    assert _script_environment(ROS_DOMAIN_ID="42", ROS_AUTOMATIC_DISCOVERY_RANGE="SUBNET") == {
        "ROS_DOMAIN_ID": "42", "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    own = _script_environment()
    assert own["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    assert 1 <= int(own["ROS_DOMAIN_ID"]) <= 100


def test_network_discovery_is_an_explicit_option_of_the_script():
    """Only checked by the environment it would pass: nothing is started with it."""
    assert _script_environment("--discovery", "subnet")[
        "ROS_AUTOMATIC_DISCOVERY_RANGE"] == "SUBNET"
    refused = subprocess.run(["bash", str(SCRIPT), "--discovery", "all", "--print-env"],
                             capture_output=True, text=True, timeout=30, cwd=ROOT)
    assert refused.returncode == 2 and "localhost or subnet" in refused.stderr


def test_the_script_refuses_an_existing_output_before_starting_anything(tmp_path):
    existing = tmp_path / "earlier"
    existing.mkdir()
    (existing / "keep.txt").write_text("an earlier run")
    result = subprocess.run(["bash", str(SCRIPT), "--duration", "1", "--output", str(existing)],
                            capture_output=True, text=True, timeout=60, cwd=ROOT)
    assert result.returncode == 2 and "exists" in result.stderr
    assert [p.name for p in existing.iterdir()] == ["keep.txt"]
