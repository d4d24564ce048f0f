"""scripts/dlr_graph.sh starts the graph as separate processes and stops it cleanly."""
import os
import signal
import subprocess
import time

import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from conftest import ROOT

SCRIPT = ROOT / "scripts" / "dlr_graph.sh"
pytestmark = pytest.mark.skipif(not (ROOT / ".venv" / "bin" / "plant").exists(),
                                reason="needs the .venv made by 'make setup'")


def read_back(path):
    """Message counts per topic (from the summary a finished file has), the enable
    values, and the joint_states stamps."""
    with open(path, "rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        counts = {c.topic: summary.statistics.channel_message_counts.get(i, 0)
                  for i, c in summary.channels.items()}
        enables, stamps = [], []
        for _, channel, _, msg in reader.iter_decoded_messages(
                topics=["/enable", "/joint_states"]):
            if channel.topic == "/enable":
                enables.append(msg.data)
            else:
                stamps.append(msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec)
    return counts, enables, stamps


def test_lockstep_graph_in_separate_processes_runs_and_records(tmp_path):
    output = tmp_path / "multi.mcap"
    result = subprocess.run(["bash", str(SCRIPT), "--mode", "lockstep", "--duration", "4",
                             "--output", str(output)], capture_output=True, text=True,
                            timeout=120, cwd=ROOT)
    assert result.returncode == 0, result.stderr[-2000:]
    counts, enables, stamps = read_back(output)
    assert counts["/joint_states"] > 20       # how many depends on the machine, not the code
    steps = [b - a for a, b in zip(stamps, stamps[1:])]
    odd = [(i, round(stamps[i], 6), round(step, 6)) for i, step in enumerate(steps)
           if abs(step - 1e-3) >= 1e-7]
    assert not odd, odd[:10]                    # reliable in lockstep: every sample once
    assert True in enables                      # the supervisor armed the outputs
    assert "Traceback" not in result.stderr
    assert "did not stop" not in result.stderr, result.stderr[-3000:]


def test_ctrl_c_stops_every_node_and_closes_the_recording(tmp_path):
    output = tmp_path / "interrupted.mcap"
    process = subprocess.Popen(["bash", str(SCRIPT), "--output", str(output)], cwd=ROOT,
                               stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                               start_new_session=True)
    time.sleep(6)
    os.killpg(process.pid, signal.SIGINT)      # what a terminal's Ctrl-C does
    _, stderr = process.communicate(timeout=30)
    assert "graph stopped" in stderr
    assert "did not stop" not in stderr
    counts, _, _ = read_back(output)
    assert counts["/joint_states"] > 0
    leftovers = subprocess.run(["pgrep", "-f", str(output)], capture_output=True, text=True)
    assert leftovers.stdout == ""
