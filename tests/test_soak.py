"""bench/soak.py, the realtime run `make demo` ends with, runs the chain layout to the end
and reports every process and its verdict. What it measures depends on the machine's
load: only that the run completes and says what it saw is asserted."""
import json
import os
import subprocess
import sys

import pytest

from conftest import ROOT
from graph_helpers import run_to_end

pytestmark = pytest.mark.skipif(not (ROOT / ".venv" / "bin" / "chain").exists(),
                                reason="needs the .venv made by 'make setup'")


def test_the_realtime_soak_runs_the_chain_and_reports_each_process(tmp_path):
    report = tmp_path / "soak.json"
    before = set((ROOT / "runs").glob("soak-*"))
    result = run_to_end([sys.executable, str(ROOT / "bench" / "soak.py"), "--config",
                         "config/dlr_joint.yaml", "--minutes", "0.15", "--json", str(report)],
                        timeout=300, cwd=ROOT)
    assert result.returncode == 0, result.stderr[-3000:]
    results = json.loads(report.read_text())
    assert results["layout"] == "chain"
    # One process for the chain and one for the 4 ms tasks, one relay for both, one for
    # each other node; the machine's total and what the host took from it beside them.
    assert {"chain", "tasks", "relay", "supervisor", "recorder",
            "machine (all processes)", "stolen by the host (steal)"} <= set(results["cpu"])
    assert not {"chain relay", "tasks relay"} & set(results["cpu"])
    assert not {"daq_bridge", "plant", "trajectory", "kinematics"} & set(results["cpu"])
    assert set(results["after_first_enable"]) == {"first_enable_s", "faults", "disables",
                                                  "first_fault"}
    assert {"priority", "count", "over_2_5ms", "max_ms", "total_ms"} <= set(
        results["machine_stalls"])
    assert "machine stalls" in result.stdout
    assert "motor_states" in result.stdout and "after the first enable" in result.stdout
    assert set((ROOT / "runs").glob("soak-*")) == before      # its bag is not left behind


def test_a_silence_is_the_machines_when_a_stall_spans_it():
    sys.path.insert(0, str(ROOT / "bench"))
    try:
        from soak import stall_during
    finally:
        sys.path.remove(str(ROOT / "bench"))
    reason = "motor_states: silent for 4.0 ms (limit 2.5 ms)"      # from 99.996 to 100.0
    stalls = {"stalls": [[99.990, 0.002], [99.997, 0.003], [100.5, 0.02]]}
    assert stall_during(100.0, reason, stalls) == pytest.approx(
        {"start_before_fault_ms": 3.0, "duration_ms": 3.0})
    assert stall_during(100.0, reason, {"stalls": [[99.990, 0.002], [100.001, 0.01]]}) is None
    assert stall_during(100.0, "setpoint: late: 10 messages in a row", stalls) is None


def test_a_gap_over_its_timeout_counts_as_the_machines_when_a_stall_overlaps_it():
    """motor_states at 1 kHz with two 4 ms gaps over the 2.5 ms timeout: a 3 ms stall of
    the machine inside the first, none in the second (one ends before it, one starts
    after it)."""
    import numpy as np

    sys.path.insert(0, str(ROOT / "bench"))
    try:
        from soak import timing_summary
    finally:
        sys.path.remove(str(ROOT / "bench"))
    stamps = np.concatenate([np.arange(0, 10) * 1e-3, 13e-3 + np.arange(0, 10) * 1e-3,
                             26e-3 + np.arange(0, 10) * 1e-3]) + 100.0
    recording = {"stamps": {"/motor_states": stamps}, "logged": {}}
    stalls = {"stalls": [[100.0095, 0.003], [100.0210, 0.0005], [100.0261, 0.002]]}
    row = timing_summary(recording, stalls)["/motor_states"]
    assert row["gaps_over_timeout"] == 2 and row["gaps_over_timeout_in_stall"] == 1
    assert "gaps_over_timeout_in_stall" not in timing_summary(recording)["/motor_states"]


def test_only_heartbeats_missed_once_the_outputs_are_enabled_count_against_the_bridge():
    """A 10 ms heartbeat with a 346 ms gap while the supervisor starts up, before its
    first enable at t = 2 s, and one of 90 ms after it: both are over the bridge's
    50 ms, but the bridge watches the heartbeat only while enabled."""
    import numpy as np

    sys.path.insert(0, str(ROOT / "bench"))
    try:
        from soak import heartbeat_summary
    finally:
        sys.path.remove(str(ROOT / "bench"))
    beats = np.concatenate([np.arange(0.0, 1.0, 0.01), np.arange(1.336, 3.0, 0.01),
                            np.arange(3.08, 4.0, 0.01)])
    summary = heartbeat_summary({"heartbeats": beats, "enable": [(0.5, False), (2.0, True)]})
    assert summary["missed"] == 2 and summary["missed_after_enable"] == 1
    assert summary["gap_max_ms"] == pytest.approx(346.0, abs=0.5)
    never = heartbeat_summary({"heartbeats": beats, "enable": [(0.5, False)]})
    assert never["missed_after_enable"] == 0


def test_a_machine_total_below_its_processes_own_sum_is_not_reported():
    """/proc/stat once gave 0.26 busy cores while the graph's processes' own counters added
    up to 1.21: an impossible total is left out, a possible one kept."""
    sys.path.insert(0, str(ROOT / "bench"))
    try:
        from soak import cpu_summary
    finally:
        sys.path.remove(str(ROOT / "bench"))
    cpu = {"span_s": 60.0, "stolen_s": 0.0, "processes": {"chain": 26.0, "supervisor": 19.0}}
    undercounted = cpu_summary({**cpu, "machine_s": 15.8}, 1000.0)
    assert undercounted["machine (all processes)"] == {"cpu_ms_per_simulated_ms": None,
                                                       "cores": None}
    assert undercounted["chain"]["cores"] == pytest.approx(26.0 / 60.0)
    counted = cpu_summary({**cpu, "machine_s": 96.0}, 1000.0)
    assert counted["machine (all processes)"]["cores"] == pytest.approx(1.6)
    assert counted["machine (all processes)"]["cpu_ms_per_simulated_ms"] == pytest.approx(1.6)


def test_two_processes_on_one_cpu_have_each_waited_while_the_other_ran():
    """Two processes that each need 0.3 s of CPU, both on one CPU: while both are
    runnable one waits whenever the other runs, so between them they wait at least
    about as long as the first to finish ran (the scheduler's slices only move it)."""
    sys.path.insert(0, str(ROOT / "bench"))
    try:
        from soak import _waited_seconds
    finally:
        sys.path.remove(str(ROOT / "bench"))
    cpu = min(os.sched_getaffinity(0))
    spin = "import time\nwhile time.process_time() < 0.3: pass"
    spinners = [subprocess.Popen([sys.executable, "-c", spin],
                                 preexec_fn=lambda: os.sched_setaffinity(0, {cpu}))
                for _ in range(2)]
    try:
        waited = [0.0, 0.0]
        while any(p.poll() is None for p in spinners):
            for k, process in enumerate(spinners):
                seen = _waited_seconds(process.pid)
                waited[k] = seen if seen is not None else waited[k]
    finally:
        for process in spinners:
            process.kill()
            process.wait()
    assert sum(waited) > 0.15
    assert _waited_seconds(spinners[0].pid) is None         # gone: nothing to read


def test_the_stalls_of_each_cpu_merge_into_the_spans_some_cpu_stood_still():
    sys.path.insert(0, str(ROOT / "bench"))
    try:
        from soak import merged_stalls
    finally:
        sys.path.remove(str(ROOT / "bench"))
    first = {"priority": 95, "threshold_s": 0.0015, "cpu": 0,
             "stalls": [[10.0, 0.002], [20.0, 0.003]]}
    second = {"priority": 95, "threshold_s": 0.0015, "cpu": 1,
              "stalls": [[10.001, 0.004], [30.0, 0.002]]}
    merged = merged_stalls([first, second])
    spans = [value for stall in merged["stalls"] for value in stall]
    assert spans == pytest.approx([10.0, 0.005, 20.0, 0.003, 30.0, 0.002])
    assert merged["priority"] == 95 and merged["cpus"] == [0, 1]
    assert merged_stalls([first, {**second, "priority": None}])["priority"] is None
