"""Soak: a graph in realtime, with its recorder, for minutes.

    .venv/bin/python bench/soak.py [--config config/ub_hand.yaml] [--minutes 10]
                                   [--layout chain|distributed] [--json bench/soak.json]

Starts the graph with ``scripts/dlr_graph.sh --mode realtime`` (its own ROS domain,
localhost only; ``--layout chain``, the default: the 1 ms chain as one loop in one
process, the other nodes one process each), samples every process's resident memory
every 10 s, stops the graph with SIGTERM (so the recorder finishes its file) and reads
the recording:

* CPU: each process's CPU time over the measured span (after the start-up: 5 s, and in the
  chain layout until the relay serves both loops), per simulated ms (the plant's samples,
  ``motor_states``, count the simulated time), and the machine's total over the same
  span (all processes, this one's sleep loop too); each process's wait on a run queue
  (ms a second, its threads' together: runnable, kept from a CPU);
* memory: each process's resident set after the first minute and at the end, and its
  growth rate over that span (least-squares slope) [MiB/min];
* supervisor: every change of ``enable`` and the faults it reported; its own heartbeat
  (``supervisor/heartbeat``, by the stamps it gave it): gaps, and the gaps longer than
  the bridge's default ``heartbeat_timeout`` (missed heartbeats; ``missed_after_enable``
  those after the first enable, the only ones the bridge acts on), and the heartbeat
  silences the bridge itself reported on ``diagnostics`` (``bridge_reported``);
* timing of the 1 ms streams and the 4 ms set-points from their stamps (the plant's
  ``board/inputs``, which carries none, from the times the recorder logged it): rate,
  gap p50 / p99 / p99.9 / max, the share of gaps above 2 ms, the gaps longer than the
  supervisor's default timeout for the stream (each a miss, or a silence it faults on)
  and how many of those a machine stall (below) overlaps; the
  recorder's delivery (a ``motor_command`` stamp, which is its sample's, to the time the
  recorder logged it) p50 / p99 (how far behind the recording is: the sense to actuate
  is the bridge's own report, below);
* the recorder: ``motor_states`` the bridge says it published (its ``samples`` counter
  on diagnostics, first to last report) against those written in the same span;
* each 1 kHz node's own timing (its last report on diagnostics, over its last 1000
  cycles): the plant's step against its deadline, the joint control task's computation,
  the DAQ bridge's sense to actuate (a sample's reading to its command's DAC write):
  latency p50 / p99 / p99.9, |period error| p99, share of cycles past 1 ms; beside the
  bare-sleep floor this process measures meanwhile (a 1 kHz loop sleeping to absolute
  deadlines, no ROS: lateness p50 / p99 / p99.9, share late by more than 1 ms);
* the machine's own stalls (``bench/stall_watch.py``, a do-nothing 1 kHz loop under
  SCHED_FIFO above the chain's on each CPU, beside the graph): how often and how long
  a CPU could run nothing the guest schedules, and whether one spans the silence of the
  first fault after the first enable (then the machine, not a task, went silent).

A benchmark, not a test: the figures go to the README with the command that gave them.
"""
from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from collections import defaultdict
from pathlib import Path

import numpy as np

from run import lateness_summary, sleep_lateness      # bench/run.py, beside this file

ROOT = Path(__file__).resolve().parents[1]
# Stamped with their sample's (the 4 ms set-points: their period's) time.
STREAMS = ("/motor_states", "/motor_command", "/setpoint", "/actuator_setpoint")
STARTUP_WAIT = 30.0     # [s]: longest wait for the layout's every process after 5 s
MIN_SPAN = 5.0          # [s]: the shortest span measured once they run


def _children(pid: int) -> dict[int, str]:
    """Children of ``pid`` and theirs (the relay process the chain or the tasks
    spawned): pid -> executable name (a module run with ``python -m``: the module's; the
    relay: "relay")."""
    found = {}
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            if int(fields[1]) != pid:
                continue
            argv = (entry / "cmdline").read_bytes().split(b"\0")
        except (OSError, IndexError, ValueError):
            continue
        # A console script runs as "python .venv/bin/<exe> ...", a module as "python -m".
        program = argv[1] if Path(argv[0].decode()).name.startswith("python") else argv[0]
        if program == b"-m":
            program = argv[2]
        found[int(entry.name)] = Path(program.decode()).name
    for child in list(found):
        if found[child] not in ("sleep", "bash"):
            found.update({grandchild: "relay" if name == "node_support.relay" else name
                          for grandchild, name in _children(child).items()})
    return found


def _relayed_rings(pid: int) -> int:
    """How many loops' rings the relay among the children of ``pid`` holds (its
    descriptors of their shared memory, node_support.core.ring); 0 without a relay."""
    for child, name in _children(pid).items():
        if name == "relay":
            try:
                return sum(os.readlink(fd).startswith("/memfd:ubhand-ring")
                           for fd in Path(f"/proc/{child}/fd").iterdir())
            except OSError:
                return 0
    return 0


def _cpu_seconds(pid: int) -> float | None:
    """User + system CPU time of ``pid`` so far [s]."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except (OSError, IndexError):
        return None
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _waited_seconds(pid: int) -> float | None:
    """How long the threads of ``pid`` have waited on a run queue so far, runnable but
    not running (their ``schedstat``'s second field) [s]: a process the scheduler keeps
    from a CPU, as opposed to one busy with its own work."""
    try:
        tasks = list(Path(f"/proc/{pid}/task").iterdir())
    except OSError:
        return None
    waited = 0
    for task in tasks:
        try:
            waited += int((task / "schedstat").read_text().split()[1])
        except (OSError, IndexError, ValueError):
            pass                            # a thread that ended meanwhile
    return 1e-9 * waited


def _cpu_totals() -> list[int]:
    """/proc/stat's first line: user nice system idle iowait irq softirq steal ... [ticks]."""
    return [int(v) for v in Path("/proc/stat").read_text().splitlines()[0].split()[1:]]


def _machine_busy_seconds() -> float:
    """CPU time the whole machine has spent busy (all cores, not idle or iowait) [s]."""
    values = _cpu_totals()
    return (sum(values) - values[3] - values[4]) / os.sysconf("SC_CLK_TCK")


def _machine_stolen_seconds() -> float:
    """CPU time the host ran something else while this machine's virtual CPUs had work
    (steal) [s]: a thread under SCHED_FIFO still waits then, and no scheduler here sees
    it."""
    return _cpu_totals()[7] / os.sysconf("SC_CLK_TCK")


def _rss_mib(pid: int) -> float | None:
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    except OSError:
        return None
    return None


def run_graph(config: str, seconds: float, output: Path, sample_every: float = 10.0,
              fifo: int | None = None, plant_loop: str = "timer", layout: str = "chain",
              robot_state: str = "off"):
    """Run the graph; return {executable: [(t, rss MiB), ...]}, the bare-sleep lateness
    measured meanwhile [s], the CPU use over the measured span:
    {"span_s", "machine_s", "processes": {executable: CPU s}, "waited": {executable: s on
    a run queue}}, and the machine's stalls
    (:func:`merged_stalls` of a ``bench/stall_watch.py`` on each CPU)."""
    command = ["bash", str(ROOT / "scripts" / "dlr_graph.sh"), "--mode", "realtime",
               "--layout", layout, "--config", config, "--output", str(output)]
    if fifo is not None:
        command += ["--fifo", str(fifo)]
    command += ["--plant-loop", plant_loop, "--robot-state", robot_state]
    process = subprocess.Popen(command, cwd=ROOT, stdout=subprocess.DEVNULL,
                               stderr=subprocess.PIPE, text=True)
    memory: dict[str, list] = defaultdict(list)
    floor = []
    start = time.monotonic()
    cpu_start, cpu_end, waited_start, waited_end = {}, {}, {}, {}
    watchers = []
    try:
        time.sleep(5.0)                         # the graph starting up
        # The chain and the tasks hand their rings to the relay once their nodes are
        # built, which on a busy machine can take longer: the span measured starts when
        # the relay holds both.
        loops = 2 if layout == "chain" else 0
        ready_by = time.monotonic() + STARTUP_WAIT
        while (_relayed_rings(process.pid) < loops
               and time.monotonic() < ready_by and process.poll() is None):
            time.sleep(0.2)
        seconds = max(seconds, time.monotonic() - start + MIN_SPAN)
        watchers = [subprocess.Popen(
            [sys.executable, str(ROOT / "bench" / "stall_watch.py"), "--seconds",
             str(max(0.1, seconds - (time.monotonic() - start))), "--cpu", str(cpu)],
            stdout=subprocess.PIPE, text=True) for cpu in sorted(os.sched_getaffinity(0))]
        span_start, machine_start = time.monotonic(), _machine_busy_seconds()
        stolen_start = _machine_stolen_seconds()
        for pid, name in _children(process.pid).items():
            cpu_start[(pid, name)] = _cpu_seconds(pid)
            waited_start[(pid, name)] = _waited_seconds(pid)
        while time.monotonic() - start < seconds:
            left = max(0.01, seconds - (time.monotonic() - start))
            floor.append(sleep_lateness(int(1e3 * min(sample_every, left))))
            now = time.monotonic() - start
            for pid, name in _children(process.pid).items():
                rss = _rss_mib(pid)
                if rss is not None and name not in ("sleep", "bash"):
                    memory[f"{name}"].append((now, rss))
            print(f"soak: {now:.0f} / {seconds:.0f} s", file=sys.stderr)
        span, machine = time.monotonic() - span_start, _machine_busy_seconds() - machine_start
        stolen = _machine_stolen_seconds() - stolen_start
        for key in cpu_start:
            cpu_end[key] = _cpu_seconds(key[0])
            waited_end[key] = _waited_seconds(key[0])
        stalls = merged_stalls([json.loads(w.communicate(timeout=30)[0]) for w in watchers])
    finally:
        for watcher in watchers:
            if watcher.poll() is None:
                watcher.kill()
                watcher.wait()
        process.send_signal(signal.SIGTERM)
        _, stderr = process.communicate(timeout=120)
    if process.returncode not in (0, 130):
        raise RuntimeError(f"the graph script failed ({process.returncode}): {stderr}")
    processes = {name: cpu_end[(pid, name)] - cpu_start[(pid, name)] for pid, name in cpu_end
                 if name not in ("sleep", "bash") and cpu_end[(pid, name)] is not None
                 and cpu_start[(pid, name)] is not None}
    waited = {name: max(0.0, waited_end[(pid, name)] - waited_start[(pid, name)])
              for pid, name in waited_end if name in processes
              and None not in (waited_end[(pid, name)], waited_start[(pid, name)])}
    return memory, np.concatenate(floor), {"span_s": span, "machine_s": machine,
                                           "stolen_s": stolen, "processes": processes,
                                           "waited": waited}, stalls


def cpu_summary(cpu: dict, samples_per_s: float) -> dict:
    """CPU ms per simulated ms, each process and the machine, from :func:`run_graph`'s
    CPU use and the plant's sample rate (realtime: simulated ms a wall second)."""
    simulated_ms = samples_per_s * cpu["span_s"]
    rows = {name: {"cpu_ms_per_simulated_ms": 1e3 * seconds / simulated_ms,
                   "cores": seconds / cpu["span_s"],
                   "waited_ms_per_s": (1e3 * cpu["waited"][name] / cpu["span_s"]
                                       if name in cpu.get("waited", {}) else None)}
            for name, seconds in cpu["processes"].items()}
    # /proc/stat's busy time can fall below what the processes' own counters add up to
    # (seen once: 0.26 cores beside processes of 1.21); such a total is left out (None).
    consistent = cpu["machine_s"] >= sum(cpu["processes"].values())
    rows["machine (all processes)"] = {
        "cpu_ms_per_simulated_ms": (1e3 * cpu["machine_s"] / simulated_ms if consistent
                                    else None),
        "cores": cpu["machine_s"] / cpu["span_s"] if consistent else None}
    rows["stolen by the host (steal)"] = {
        "cpu_ms_per_simulated_ms": 1e3 * cpu["stolen_s"] / simulated_ms,
        "cores": cpu["stolen_s"] / cpu["span_s"]}
    return rows


def memory_summary(memory: dict) -> dict:
    rows = {}
    for name, samples in memory.items():
        t, rss = np.array(samples).T
        span = t >= 60.0
        if span.sum() < 2:
            span = np.ones_like(t, dtype=bool)
        slope = np.polyfit(t[span] / 60.0, rss[span], 1)[0] if span.sum() >= 2 else 0.0
        rows[name] = {"rss_after_1_min_mib": float(rss[span][0]),
                      "rss_end_mib": float(rss[-1]), "growth_mib_per_min": float(slope)}
    return rows


def read_recording(path: Path) -> dict:
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    stamps, logged = defaultdict(list), defaultdict(list)
    counts: dict[str, int] = defaultdict(int)
    enable, faults, bridge_samples, heartbeats = [], [], [], []
    heartbeat_silences: dict[str, float] = {}     # the bridge's report -> when first logged
    node_timing: dict[str, dict] = {}
    from node_support.core.bag import bag_file

    with open(bag_file(path), "rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for _, channel, message, msg in reader.iter_decoded_messages():
            topic = channel.topic
            counts[topic] += 1
            log_time = message.log_time * 1e-9
            if topic in STREAMS:
                stamps[topic].append(msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec)
                logged[topic].append(log_time)
            elif topic == "/board/inputs":
                stamps[topic].append(log_time)
            elif topic == "/enable":
                enable.append((log_time, bool(msg.data)))
            elif topic == "/supervisor/heartbeat":
                heartbeats.append(msg.stamp.sec + 1e-9 * msg.stamp.nanosec)
            elif topic == "/diagnostics":
                for status in msg.status:
                    values = {kv.key: kv.value for kv in status.values}
                    if status.name.startswith("supervisor") and status.level == 2:
                        faults.append((log_time, status.message,
                                       float(values.get("fault_time", "nan"))))
                    if (status.name.startswith("daq_bridge") and status.level == 2
                            and "heartbeat silent" in status.message):
                        # Repeated in every report until the supervisor enables again.
                        heartbeat_silences.setdefault(status.message, log_time)
                    if status.name.startswith("daq_bridge") and "samples" in values:
                        bridge_samples.append((log_time, int(values["samples"])))
                    if "late_share" in values:
                        node_timing[status.name.split(":")[0]] = {
                            k: float(values[k]) for k in ("latency_p50_us", "latency_p99_us",
                                                          "latency_p999_us",
                                                          "period_error_p99_us",
                                                          "late_share")}
    return {"stamps": {k: np.array(v) for k, v in stamps.items()},
            "logged": {k: np.array(v) for k, v in logged.items()}, "counts": dict(counts),
            "enable": enable, "faults": faults, "bridge_samples": bridge_samples,
            "node_timing": node_timing, "heartbeats": np.array(heartbeats),
            "heartbeat_silences": sorted((t, m) for m, t in heartbeat_silences.items())}


def timing_summary(recording: dict, stalls: dict | None = None) -> dict:
    """Each stamped stream's rate and gaps, and how many gaps exceeded the supervisor's
    default timeout for the stream (each a miss, or a silence it faults on); with the
    machine's ``stalls`` (:func:`merged_stalls`), how many of those a stall overlaps
    (``gaps_over_timeout_in_stall``: the machine, not the task, was not running)."""
    from supervisor.nodes.supervisor_node import SCHEMA as SUPERVISOR_SCHEMA

    timeouts = dict(zip((f"/{s}" for s in SUPERVISOR_SCHEMA["streams"].default),
                        SUPERVISOR_SCHEMA["timeouts"].default))
    rows = {}
    for topic, stamps in recording["stamps"].items():
        stamps = np.sort(stamps)
        gaps = np.diff(stamps)
        if gaps.size == 0:
            continue
        rows[topic] = {"rate_hz": float(gaps.size / (stamps[-1] - stamps[0])),
                       "gap_p50_ms": 1e3 * float(np.percentile(gaps, 50)),
                       "gap_p99_ms": 1e3 * float(np.percentile(gaps, 99)),
                       "gap_p999_ms": 1e3 * float(np.percentile(gaps, 99.9)),
                       "gap_max_ms": 1e3 * float(gaps.max()),
                       "gaps_over_2ms_share": float(np.mean(gaps > 2e-3))}
        if topic in timeouts:
            rows[topic]["timeout_ms"] = 1e3 * timeouts[topic]
            over = gaps > timeouts[topic]
            rows[topic]["gaps_over_timeout"] = int(np.sum(over))
            if stalls is not None:
                rows[topic]["gaps_over_timeout_in_stall"] = sum(
                    bool(stalls_overlapping(stalls, begin, end))
                    for begin, end in zip(stamps[:-1][over], stamps[1:][over]))
    if "/motor_command" in recording["stamps"]:
        latency = recording["logged"]["/motor_command"] - recording["stamps"]["/motor_command"]
        rows["recorder_delivery"] = {"p50_ms": 1e3 * float(np.percentile(latency, 50)),
                                     "p99_ms": 1e3 * float(np.percentile(latency, 99))}
    return rows


def heartbeat_summary(recording: dict) -> dict:
    """The supervisor's heartbeat as it stamped it: gaps, and how many exceeded the
    bridge's ``heartbeat_timeout`` (its default; a missed heartbeat); and the silences the
    bridge itself reported (``bridge_reported``: what switched its outputs off)."""
    from daq_bridge.nodes.bridge_node import SCHEMA as BRIDGE_SCHEMA

    timeout = BRIDGE_SCHEMA["heartbeat_timeout"].default
    beats = np.sort(recording["heartbeats"])
    gaps = np.diff(beats)
    reported = len(recording.get("heartbeat_silences", ()))
    if gaps.size == 0:
        return {"beats": int(beats.size), "timeout_ms": 1e3 * timeout,
                "bridge_reported": reported}
    # The bridge watches the heartbeat only while enabled: a gap that ends before the
    # first enable (the supervisor starting up: 336-340 ms in hand soaks) switched
    # nothing off.
    first = first_enable(recording)
    after = gaps[beats[1:] > first] if first is not None else gaps[:0]
    return {"beats": int(gaps.size + 1), "timeout_ms": 1e3 * timeout,
            "bridge_reported": reported,
            "gap_p50_ms": 1e3 * float(np.percentile(gaps, 50)),
            "gap_p99_ms": 1e3 * float(np.percentile(gaps, 99)),
            "gap_max_ms": 1e3 * float(gaps.max()), "missed": int(np.sum(gaps > timeout)),
            "missed_after_enable": int(np.sum(after > timeout))}


def merged_stalls(reports: list[dict]) -> dict:
    """The stalls of one watch per CPU (``bench/stall_watch.py --cpu``'s reports) as one
    report: a stall is a span in which at least one CPU was not running, overlapping
    stalls of the CPUs one span. The priority is the lowest the watches got (None if one
    was refused SCHED_FIFO)."""
    spans = sorted((start, start + duration) for report in reports
                   for start, duration in report["stalls"])
    merged: list[list[float]] = []
    for start, end in spans:
        if merged and start <= merged[-1][1]:
            merged[-1][1] = max(merged[-1][1], end)
        else:
            merged.append([start, end])
    priorities = [report["priority"] for report in reports]
    return {"priority": None if None in priorities else min(priorities),
            "threshold_s": reports[0]["threshold_s"], "cpus": [r["cpu"] for r in reports],
            "stalls": [[start, end - start] for start, end in merged]}


def stall_summary(stalls: dict) -> dict:
    """The machine's stalls: how many (and past 2.5 ms, the 1 kHz streams' timeout),
    the longest and their total [ms], at the watcher's priority, and each stall
    (``stalls``: [wall-clock start, duration] [s])."""
    durations = np.array([d for _, d in stalls["stalls"]])
    return {"priority": stalls["priority"], "threshold_ms": 1e3 * stalls["threshold_s"],
            "count": int(durations.size), "over_2_5ms": int(np.sum(durations > 2.5e-3)),
            "max_ms": 1e3 * float(durations.max()) if durations.size else 0.0,
            "total_ms": 1e3 * float(durations.sum()), "stalls": stalls["stalls"]}


def stalls_overlapping(stalls: dict, begin: float, end: float) -> list[list[float]]:
    """The machine's stalls ([start, duration] [s]) that overlap the span ``begin`` to
    ``end`` [s, wall clock]."""
    return [stall for stall in stalls["stalls"]
            if stall[0] < end and stall[0] + stall[1] > begin]


def stall_during(fault_time: float, reason: str, stalls: dict) -> dict | None:
    """The machine's stall that overlaps a silence fault's silence (the ``silent for X
    ms`` of ``reason`` up to ``fault_time``, the supervisor's stamp clock: wall time in
    realtime), the longest if several: its start before the fault and its length [ms];
    None for another fault or when none does."""
    match = re.search(r"silent for ([0-9.]+) ms", reason)
    if match is None or not np.isfinite(fault_time):
        return None
    overlapping = stalls_overlapping(stalls, fault_time - 1e-3 * float(match.group(1)),
                                     fault_time)
    if not overlapping:
        return None
    start, duration = max(overlapping, key=lambda stall: stall[1])
    return {"start_before_fault_ms": 1e3 * (fault_time - start), "duration_ms": 1e3 * duration}


def first_enable(recording: dict) -> float | None:
    """When the supervisor first enabled the outputs (the recorder's time) [s], or None."""
    return next((t for t, value in recording["enable"] if value), None)


def after_first_enable(recording: dict, stalls: dict) -> dict:
    """What went wrong once the supervisor had first enabled the outputs: its fault
    reports, its disables and the first report's reason, with the machine's stall
    during its silence if there was one (``first_enable_s``: None when it never
    enabled)."""
    first = first_enable(recording)
    if first is None:
        return {"first_enable_s": None, "faults": None, "disables": None,
                "first_fault": None}
    after = [fault for fault in recording["faults"] if fault[0] > first]
    return {"first_enable_s": first, "faults": len(after),
            "disables": sum(1 for t, value in recording["enable"] if t > first and not value),
            "first_fault": None if not after else {
                "after_enable_s": after[0][0] - first, "reason": after[0][1],
                "machine_stall": stall_during(after[0][2], after[0][1], stalls)}}


def recorder_summary(recording: dict, path: Path) -> dict:
    reports = recording["bridge_samples"]
    from node_support.core.bag import bag_file

    row = {"file_mib": bag_file(path).stat().st_size / 2 ** 20,
           "messages_written": int(sum(recording["counts"].values()))}
    if len(reports) >= 2:
        (t0, n0), (t1, n1) = reports[0], reports[-1]
        logged = recording["logged"].get("/motor_states", np.array([]))
        written = int(np.sum((logged > t0) & (logged <= t1)))
        row.update({"motor_states_published": n1 - n0, "motor_states_written": written,
                    "motor_states_lost": (n1 - n0) - written,
                    "written_per_s": float(sum(recording["counts"].values())
                                           / (t1 - t0))})
    return row


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default="config/ub_hand.yaml")
    parser.add_argument("--minutes", type=float, default=10.0)
    parser.add_argument("--json", default=None, help="write the results here")
    parser.add_argument("--fifo", type=int, default=None,
                        help="SCHED_FIFO priority of the 1 kHz nodes (scripts/dlr_graph.sh --fifo)")
    parser.add_argument("--plant-loop", default="timer", choices=("timer", "deadline"),
                        help="distributed layout: the realtime plant's loop "
                             "(scripts/dlr_graph.sh --plant-loop)")
    parser.add_argument("--layout", default="chain", choices=("chain", "distributed"),
                        help="the process layout (scripts/dlr_graph.sh --layout)")
    parser.add_argument("--robot-state", default="off", choices=("on", "off"),
                        help="start the robot_state node too (scripts/dlr_graph.sh "
                             "--robot-state)")
    parser.add_argument("--keep", action="store_true",
                        help="keep the recording (runs/soak-TIME) instead of deleting it")
    args = parser.parse_args(argv)
    if not (ROOT / args.config).is_file():
        print(f"error: {args.config}: parameters file not found (relative to {ROOT}). "
              f"Fix: pass --config config/FILE.yaml.", file=sys.stderr)
        return 2
    if args.minutes <= 0:
        print(f"error: --minutes {args.minutes}: must be positive.", file=sys.stderr)
        return 2
    command = " ".join(["bench/soak.py"] + (argv if argv is not None else sys.argv[1:]))
    output = ROOT / "runs" / f"soak-{time.strftime('%Y%m%d-%H%M%S')}"
    os.makedirs(output.parent, exist_ok=True)
    memory, floor, cpu, stalls = run_graph(args.config, 60.0 * args.minutes, output, fifo=args.fifo,
                                   plant_loop=args.plant_loop, layout=args.layout,
                                   robot_state=args.robot_state)
    recording = read_recording(output)
    timing = timing_summary(recording, stalls)
    rate = timing.get("/motor_states", {}).get("rate_hz", float("nan"))
    results = {"command": command, "config": args.config, "minutes": args.minutes,
               "layout": args.layout, "fifo": args.fifo, "plant_loop": args.plant_loop,
               "robot_state": args.robot_state,
               "cpu": cpu_summary(cpu, rate),
               "memory": memory_summary(memory), "timing": timing,
               "recorder": recorder_summary(recording, output),
               "supervisor_heartbeat": heartbeat_summary(recording),
               "enable": recording["enable"], "faults": recording["faults"][:5],
               "fault_reports": len(recording["faults"]),
               "after_first_enable": after_first_enable(recording, stalls),
               "machine_stalls": stall_summary(stalls),
               "node_timing": recording["node_timing"],
               "sleep_floor": {**lateness_summary(floor), "periods": int(floor.size)}}
    print(f"soak ({command})")
    print(f"\n{'process':24s} {'CPU ms / sim ms':>16s} {'cores':>6s} "
          f"{'run queue ms/s':>15s}")
    for name, row in results["cpu"].items():
        if row["cores"] is None:
            print(f"{name:24s} {'n/a':>16s} {'n/a':>6s}  (/proc/stat below the processes' sum)")
        else:
            waited = row.get("waited_ms_per_s")
            print(f"{name:24s} {row['cpu_ms_per_simulated_ms']:16.3f} {row['cores']:6.2f} "
                  + (f"{waited:15.1f}" if waited is not None else ""))
    print(f"\n{'process':16s} {'RSS 1 min MiB':>14s} {'RSS end MiB':>12s} {'MiB/min':>8s}")
    for name, row in results["memory"].items():
        print(f"{name:16s} {row['rss_after_1_min_mib']:14.1f} {row['rss_end_mib']:12.1f} "
              f"{row['growth_mib_per_min']:8.3f}")
    print(f"\n{'stream':24s} {'rate Hz':>8s} {'gap p50':>8s} {'p99':>6s} {'p99.9':>6s} "
          f"{'max ms':>7s} {'>2 ms':>7s} {'> timeout':>10s} {'in a stall':>10s}")
    for name, row in results["timing"].items():
        if "rate_hz" in row:
            over = (f"{row['gaps_over_timeout']:4d} ({row['timeout_ms']:.1f} ms) "
                    f"{row.get('gaps_over_timeout_in_stall', 0):10d}"
                    if "timeout_ms" in row else "")
            print(f"{name:24s} {row['rate_hz']:8.0f} {row['gap_p50_ms']:8.2f} "
                  f"{row['gap_p99_ms']:6.2f} {row['gap_p999_ms']:6.2f} {row['gap_max_ms']:7.1f} "
                  f"{100 * row['gaps_over_2ms_share']:6.2f}% {over}")
    delivery = results["timing"].get("recorder_delivery")
    if delivery:
        print(f"recorder delivery (sample stamp to logged) p50 {delivery['p50_ms']:.2f} ms, "
              f"p99 {delivery['p99_ms']:.2f} ms")
    print(f"\n{'1 kHz node (own report)':24s} {'p50 us':>8s} {'p99 us':>8s} {'p99.9 us':>9s} "
          f"{'|period err| p99':>17s} {'> 1 ms':>7s}")
    for name, row in results["node_timing"].items():
        print(f"{name:24s} {row['latency_p50_us']:8.0f} {row['latency_p99_us']:8.0f} "
              f"{row['latency_p999_us']:9.0f} {row['period_error_p99_us']:17.0f} "
              f"{100 * row['late_share']:6.2f}%")
    floor = results["sleep_floor"]
    print(f"{'bare sleep (same run)':24s} {floor['lateness_p50_us']:8.0f} "
          f"{floor['lateness_p99_us']:8.0f} {floor['lateness_p999_us']:9.0f} {'':>17s} "
          f"{100 * floor['late_over_1ms_share']:6.2f}%")
    print(f"\nrecorder: {results['recorder']}")
    print(f"supervisor: enable {results['enable']}; {results['fault_reports']} fault "
          f"reports; first: {results['faults'][:1]}")
    print(f"supervisor heartbeat (missed: gaps over the bridge's timeout): "
          f"{results['supervisor_heartbeat']}")
    machine = results["machine_stalls"]
    print(f"machine stalls (a do-nothing loop on each CPU under SCHED_FIFO "
          f"{machine['priority']} late by "
          f"more than {machine['threshold_ms']:.1f} ms): {machine['count']}, "
          f"{machine['over_2_5ms']} past 2.5 ms, longest {machine['max_ms']:.1f} ms, "
          f"{machine['total_ms']:.0f} ms in all")
    after = results["after_first_enable"]
    first_fault = after["first_fault"]
    stall = first_fault and first_fault["machine_stall"]
    print(f"\nmotor_states {rate:.1f} Hz; after the first enable: "
          + ("never enabled" if after["first_enable_s"] is None else
             f"{after['faults']} fault reports, {after['disables']} disables"
             + ("" if first_fault is None else
                f"; the first {first_fault['after_enable_s']:.3f} s after it: "
                f"{first_fault['reason']}"
                + ("" if not stall else
                   f" (the machine itself stalled {stall['duration_ms']:.1f} ms in that "
                   f"silence, {stall['start_before_fault_ms']:.1f} ms before the fault)"))))
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=2), encoding="utf-8")
    if args.keep:
        print(f"recording kept: {output.relative_to(ROOT)}")
    else:
        shutil.rmtree(output)
    return 0


if __name__ == "__main__":
    sys.exit(main())
