"""Lockstep does not depend on the wall clock: the same configuration run twice, once
with a node slowed on purpose (in-process) or beside two CPU-bound processes (separate
processes), records the same control signals at the same stamps, and nothing trips."""
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from conftest import ROOT
from node_support.core.bag import bag_file

SIGNALS = ("/motor_command", "/motor_states", "/plant/state")
SCRIPT = ROOT / "scripts" / "dlr_graph.sh"


def control_signals(bag) -> dict:
    """Per topic of SIGNALS: stamp [ns] -> the values it carried (the commands' efforts,
    the bridge's readings, the plant's true state: what the DAC codes did); the enable
    values in order; every ERROR reported on diagnostics (a plant that stepped on its
    wall-clock guard says so there)."""
    out = {topic: {} for topic in SIGNALS}
    enables, errors = [], set()
    with open(bag_file(bag), "rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for _, channel, message, msg in reader.iter_decoded_messages(
                topics=[*SIGNALS, "/enable", "/diagnostics"]):
            if channel.topic == "/enable":
                enables.append(msg.data)
            elif channel.topic == "/diagnostics":
                errors |= {f"{s.name}: {s.message}" for s in msg.status if s.level == 2}
            else:
                stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
                values = tuple(msg.effort) if channel.topic == "/motor_command" else (
                    tuple(msg.name), tuple(msg.position), tuple(msg.effort))
                out[channel.topic].setdefault(stamp, set()).add(values)
    # A message offered again (the plant's first sample, until the first write) counts
    # once: what is compared is what each stamp carried.
    return {"signals": out, "enables": enables, "errors": errors}


def assert_same_run(first: dict, second: dict, least: int) -> None:
    for topic in SIGNALS:
        a, b = first["signals"][topic], second["signals"][topic]
        common = sorted(set(a) & set(b))
        assert len(common) >= least, (topic, len(common))
        differing = [t for t in common if a[t] != b[t]]
        assert not differing, (topic, len(differing), differing[:3])
    # enable is latched with depth 1: a recorder that subscribes late sees only the
    # newest. What must hold in both runs: enabled, and never disabled after (no trip).
    for enables in (first["enables"], second["enables"]):
        assert True in enables and False not in enables[enables.index(True):], enables
    # No step taken on the wall clock (the plant's stall guard) in either run: the same
    # signals would then be luck.
    assert not first["errors"] and not second["errors"], (first["errors"], second["errors"])


def record_one_process_per_node(config, duration: float, bag, burners: int = 0) -> str:
    """Run ``config``'s graph one process per node (``scripts/dlr_graph.sh``) for
    ``duration`` simulated s into ``bag``, beside ``burners`` CPU-bound processes; assert
    that it ended well and return its stderr. Every process started here is stopped,
    also when the run fails."""
    loads = [subprocess.Popen([sys.executable, "-c", "while True: pass"])
             for _ in range(burners)]
    script = subprocess.Popen(["bash", str(SCRIPT), "--config", str(config), "--duration",
                               str(duration), "--output", str(bag)], cwd=ROOT,
                              stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                              start_new_session=True)
    try:
        _, stderr = script.communicate(timeout=600)
    finally:
        for load in loads:
            load.kill()
            load.wait()
        if script.poll() is None:                     # the script and every node it started
            os.killpg(script.pid, signal.SIGKILL)
            script.wait()
    assert script.returncode == 0, stderr[-2000:]
    return stderr


def _slowed(method, seconds):
    def slow(self, *args, **kwargs):
        time.sleep(seconds)
        return method(self, *args, **kwargs)
    return slow


CASES = {
    "dlr": (ROOT / "config" / "dlr_joint.yaml", 0.6),
    "hand": (ROOT / "config" / "ub_hand.yaml", 0.3),
    "rig": (ROOT / "config" / "tendon_rig.yaml", 0.6),
    "pendulum_swing_up": (ROOT / "config" / "pendulum_swing_up.yaml", 0.6),
}


@pytest.mark.parametrize("case", list(CASES))
def test_a_slowed_node_changes_nothing_in_process(case, tmp_path, monkeypatch):
    """Kinematics (the 4 ms set-points) and the supervisor (the verdicts) each sleep 3
    ms in every callback in the second run."""
    from supervisor.nodes.supervisor_node import SupervisorNode
    from ubhand_bringup.lockstep_graph import LockstepGraph
    from ubhand_control.nodes.kinematics_node import KinematicsNode

    monkeypatch.chdir(ROOT)
    config, duration = CASES[case]
    runs = []
    for slowed in (False, True):
        if slowed:
            for cls, name in ((KinematicsNode, "_on_setpoint"),
                              (KinematicsNode, "_on_hand_setpoint"),
                              (SupervisorNode, "_on_stream")):
                monkeypatch.setattr(cls, name, _slowed(getattr(cls, name), 0.003))
        bag = tmp_path / f"run-{slowed}"
        graph = LockstepGraph(config, overrides={"recorder": {"output": str(bag)}})
        try:
            graph.run_until(duration, wall_timeout=300.0)
            fault = graph.nodes["supervisor"].watchdog.fault
        finally:
            graph.close()
        assert fault is None, fault
        runs.append(control_signals(bag))
    assert_same_run(*runs, least=int(0.8 * duration * 1000))


@pytest.mark.skipif(not (ROOT / ".venv" / "bin" / "plant").exists(),
                    reason="needs the .venv made by 'make setup'")
@pytest.mark.parametrize("config", ["config/dlr_joint.yaml", "config/ub_hand.yaml"])
def test_the_separate_process_graph_records_the_same_run_beside_busy_processes(config,
                                                                              tmp_path):
    duration = 0.4
    runs = []
    for busy in (False, True):
        bag = tmp_path / f"run-{busy}"
        stderr = record_one_process_per_node(config, duration, bag, burners=2 if busy else 0)
        assert "outputs disabled" not in stderr, stderr[-2000:]
        runs.append(control_signals(bag))
    assert_same_run(*runs, least=int(0.9 * duration * 1000))
    samples = sorted(runs[0]["signals"]["/motor_states"])
    assert np.allclose(np.diff(samples), 1_000_000)       # every sample, once


@pytest.mark.skipif(not (ROOT / ".venv" / "bin" / "plant").exists(),
                    reason="needs the .venv made by 'make setup'")
def test_the_one_process_graph_records_the_run_of_one_process_per_node(tmp_path,
                                                                       monkeypatch):
    """In one process the bridge and the joint control task hand each other their 1 ms
    streams in the writer's call (``LockstepGraph``'s hand-over), one process per node
    they go through DDS: the same control signals at the same stamps."""
    from ubhand_bringup.lockstep_graph import LockstepGraph

    monkeypatch.chdir(ROOT)
    config, duration = ROOT / "config" / "dlr_joint.yaml", 0.4
    bag = tmp_path / "one-process"
    graph = LockstepGraph(config, overrides={"recorder": {"output": str(bag)}})
    try:
        handed = graph.nodes["daq_bridge"].streams.writers["motor_states"].direct_readers
        assert len(handed) == 2                     # joint control and robot_state
        graph.run_until(duration, wall_timeout=300.0)
    finally:
        graph.close()
    one_process = control_signals(bag)
    bag = tmp_path / "one-per-node"
    record_one_process_per_node(config, duration, bag)
    assert_same_run(one_process, control_signals(bag), least=int(0.9 * duration * 1000))
