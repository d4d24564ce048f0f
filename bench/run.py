"""The benchmark suite: one command, one JSON, the README's table.

    .venv/bin/python bench/run.py [--quick] [--json bench/results.json]

* cost of one simulated millisecond of each plant model (median, p99 over repeated 1 ms
  steps): pendulum, DLR joint, three-mass tendon, lumped tendon at n = 15, 40, 160, the
  whole hand (free air and with its pads on a bottle);
* lockstep throughput: simulated seconds per wall second of the DLR and the hand graphs
  in one process (EventsExecutor), with what their recorders wrote per wall second and
  how many they dropped;
* sense to actuate in one process: the DLR graph's 1 kHz nodes (the plant in realtime,
  the DAQ bridge, joint control) with the trajectory and kinematics tasks in one process
  and one EventsExecutor, on the wall clock: the bridge's latency from a sample's reading
  to its command's DAC write (p50 / p99 / p99.9, share past 1 ms) and the samples it got
  per second (the separate-process figure is ``bench/soak.py``'s);
* the plant node alone in realtime (DLR joint, its own rclpy Context and EventsExecutor)
  on the deadline loop that ``run_node`` gives a 1 kHz node in its own process (sleep to
  50 us before the deadline, poll the callbacks, spin to the deadline): how late the
  loop wakes, and each step's completion against its deadline, both p50 / p99 / p99.9
  and the share past 1 ms, beside the bare-sleep floor below;
* the hardware path in one process: the DAQ bridge on the ``comedi`` backend, its board
  the comedilib stand-in backed by the DLR plant model in the same process (what a real
  Sensoray 626 would be), with joint control, kinematics and the trajectory in one
  EventsExecutor, the board read on rclpy's timer and then on the bridge's deadline loop
  (``loop: deadline``): sense to actuate, the loop's wake-up lateness, samples a second;
* the bare-sleep floor of this machine: a 1 kHz loop that sleeps to absolute deadlines,
  no ROS: lateness p50 / p99 / p99.9 and the share of periods late by more than 1 ms,
  the reference the 1 kHz nodes' loops are to be measured against.

Timing is noisy on a shared 2-core machine: compare ratios measured in the same run.
"""
from __future__ import annotations

import argparse
import json
import shutil
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def _cost(step, x, u, steps: int) -> dict:
    x = step(x, u)                                   # compile / warm up
    samples = np.empty(steps)
    for i in range(steps):
        start = time.perf_counter()
        x = step(x, u)
        samples[i] = time.perf_counter() - start
    return {"median_us": 1e6 * float(np.median(samples)),
            "p99_us": 1e6 * float(np.percentile(samples, 99))}


def model_costs(steps: int) -> dict:
    from ubhand_description.models import dlr_joint, hand, pendulum, tendon_lumped, three_mass
    from tendon_sim.core.plants import DEFAULT_SUBSTEPS
    from ubhand_description.core.dlr_joint import load_dlr_joint
    from ubhand_description.core.ub_hand import load_hand

    rows = {}
    pp = pendulum.PendulumParams()
    rows["pendulum (RK4, 2 steps)"] = _cost(
        lambda x, u: pendulum.advance(x, u, pp, 1e-3, 2),
        np.array([0.0, 0.1, 0.0, 0.0]), np.array([0.5]), steps)
    dp = load_dlr_joint().params
    rows["DLR joint (RK4, 4 steps)"] = _cost(
        lambda x, u: dlr_joint.advance(x, u, dp, 1e-3, DEFAULT_SUBSTEPS["dlr_joint"]),
        dlr_joint.rest_state(0.0, 0.2, 0.2), np.array([0.1, 0.1]), steps)
    tp = three_mass.ThreeMassParams()
    rows["three-mass tendon (RK4, 8 steps)"] = _cost(
        lambda x, u: three_mass.advance(x, u, tp, 1e-3, DEFAULT_SUBSTEPS["three_mass"]),
        three_mass.equilibrium(2.0, tp), np.array([5.0, 0.0]), steps)
    for n in (15, 40, 160):
        lp = tendon_lumped.LumpedTendonParams(n=n)
        rows[f"lumped tendon n={n} ({lp.size} states)"] = _cost(
            lambda x, u, lp=lp: tendon_lumped.advance(x, u, lp, 1e-3),
            tendon_lumped.equilibrium(2.0, lp), np.array([5.0, 0.0]), steps)
    description = load_hand()
    bottle = hand.Contact(point=(0.132, 0.0, 0.047), axis=(0.0, 1.0, 0.0), radius=0.046)
    for label, contact in (("hand, free air", None), ("hand, pads on a bottle", bottle)):
        hp = hand.hand_params(description, contact)
        u = np.zeros(hp.n_tendons + 3 * hp.n_fingers)
        u[:hp.n_tendons] = 0.006 * 8.0
        rows[f"{label} (16 tendons)"] = _cost(lambda x, u, hp=hp: hand.advance(x, u, hp, 1e-3),
                                              hand.rest_state(hp), u, steps)
    return rows


def lockstep_run(config: str, seconds: float, nodes=None) -> dict:
    """One run of the one-process lockstep graph of ``config`` (``nodes``: default, all
    the file configures): 0.2 simulated s of start-up (JIT caches), then ``seconds``
    simulated seconds, measured: simulated s per wall s, the process's CPU time per
    simulated ms [us] (every thread: the executor, Fast DDS's) and, with a recorder,
    what it wrote per wall second and how many it dropped. The bag goes to a temporary
    folder, removed after."""
    import tempfile

    from ubhand_bringup.lockstep_graph import LockstepGraph

    folder = tempfile.mkdtemp(prefix="bench-lockstep-")
    graph = LockstepGraph(config, nodes=nodes,
                          overrides={"recorder": {"output": str(Path(folder) / "bag")}})
    try:
        graph.run_until(0.2)
        recorder = graph.nodes.get("recorder")
        written = recorder.status.counters["written"] if recorder is not None else 0
        start_sim, start_wall, start_cpu = (graph.board.time, time.perf_counter(),
                                            time.process_time())
        graph.run_until(start_sim + seconds)
        wall, simulated = time.perf_counter() - start_wall, graph.board.time - start_sim
        row = {"sim_s_per_wall_s": simulated / wall,
               "cpu_us_per_sim_ms": (time.process_time() - start_cpu) / simulated * 1e3}
        if recorder is not None:
            counters = recorder.status.counters
            row["recorder_msgs_per_wall_s"] = (counters["written"] - written) / wall
            row["recorder_dropped"] = counters["dropped"]
        return row
    finally:
        graph.close()
        shutil.rmtree(folder, ignore_errors=True)


def lockstep_throughput(seconds: float) -> dict:
    import os

    from node_support.isolation import isolate

    isolate()
    os.chdir(ROOT)
    return {label: lockstep_run(config, seconds)
            for label, config in (("DLR joint graph", "config/dlr_joint.yaml"),
                                  ("UB Hand graph", "config/ub_hand.yaml"))}


def one_process_realtime(seconds: float) -> dict:
    import os

    from node_support.isolation import isolate
    from ubhand_bringup.lockstep_graph import LockstepGraph

    isolate()
    os.chdir(ROOT)
    nodes = ("trajectory", "kinematics", "joint_control", "daq_bridge", "plant")
    overrides = {name: {"use_sim_time": False} for name in nodes}
    overrides["plant"]["mode"] = "realtime"
    overrides["daq_bridge"]["require_enable"] = False      # no supervisor in this process
    graph = LockstepGraph("config/dlr_joint.yaml", nodes=nodes, overrides=overrides)
    try:
        bridge = graph.nodes["daq_bridge"]
        row = _bridge_figures(bridge, lambda: graph.spin_until(lambda: False, seconds),
                              lambda: graph.spin_until(lambda: False, 2.0))
        row.update(row.pop("sense_to_actuate"))
    finally:
        graph.close()
    return row


def _bridge_figures(bridge, spin, warm_up) -> dict:
    """The bridge's sense to actuate over what ``spin()`` runs (after ``warm_up()``: start-up,
    JIT caches), every cycle of it rather than the node's rolling window of 1000, with the
    samples it took per wall second and the share of them that got no command."""
    from node_support.core.timing import LoopTiming

    warm_up()
    bridge.timing = LoopTiming(bridge.timing.period, window=10 ** 7)
    before = dict(bridge.counters)
    start = time.perf_counter()
    spin()
    wall = time.perf_counter() - start
    samples = bridge.counters["samples"] - before["samples"]
    return {"sense_to_actuate": bridge.timing.summary(), "samples_per_s": samples / wall,
            "missed_commands_share": ((bridge.counters["missed_commands"]
                                       - before["missed_commands"]) / max(1, samples))}


def plant_deadline_loop(seconds: float) -> dict:
    import rclpy
    from rclpy.context import Context
    from rclpy.experimental import EventsExecutor
    from rclpy.parameter import Parameter

    from node_support.core.timing import LoopTiming
    from node_support.isolation import isolate
    from node_support import run_deadline_loop
    from tendon_sim.nodes.plant_node import PlantNode

    isolate()
    context = Context()
    rclpy.init(context=context)
    node = PlantNode(context=context, parameter_overrides=[
        Parameter("channel_map", value=str(ROOT / "config" / "dlr_joint_channels.yaml")),
        Parameter("mode", value="realtime"), Parameter("loop", value="deadline")])
    executor = EventsExecutor(context=context)
    executor.add_node(node)
    try:
        end = time.monotonic() + 1.0                         # start-up, JIT caches
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.1)
        node.timing = LoopTiming(node.timing.period, window=10 ** 7)
        task = node.deadline_task
        task.wake = LoopTiming(task.period, window=10 ** 7)
        end = time.monotonic() + seconds
        run_deadline_loop(executor, task, lambda: time.monotonic() < end)
        rows = {"wake": task.wake.summary(), "completion": node.timing.summary()}
    finally:
        executor.remove_node(node)
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()
        rclpy.try_shutdown(context=context)
    return rows


def hardware_path(seconds: float, loop: str) -> dict:
    import os
    import tempfile

    from daq_bridge import stub
    from node_support.core.timing import LoopTiming
    from node_support.isolation import isolate
    from node_support import run_deadline_loop
    from tendon_sim.nodes.plant_node import board_from_params_file
    from ubhand_bringup.lockstep_graph import LockstepGraph

    isolate()
    os.chdir(ROOT)
    config = "config/dlr_joint.yaml"
    with tempfile.TemporaryDirectory() as directory:
        stand_in = stub.Stub(stub.build(Path(directory)))
        device = Path(directory) / "comedi0"
        device.touch()
        board = board_from_params_file(config)
        stand_in.attach(board)
        nodes = ("trajectory", "kinematics", "joint_control", "daq_bridge")
        overrides = {name: {"use_sim_time": False} for name in nodes}
        overrides["daq_bridge"].update(backend="comedi", device=str(device),
                                       comedi_library=stand_in.path, require_enable=False,
                                       loop=loop)
        graph = LockstepGraph(config, nodes=nodes, overrides=overrides, board=board)
        try:
            bridge = graph.nodes["daq_bridge"]
            task = getattr(bridge, "deadline_task", None)

            def spin():
                if task is None:
                    graph.spin_until(lambda: False, seconds)
                    return
                task.wake = LoopTiming(task.period, window=10 ** 7)
                end = time.perf_counter() + seconds
                run_deadline_loop(graph.executor, task, lambda: time.perf_counter() < end)

            row = _bridge_figures(bridge, spin, lambda: graph.spin_until(lambda: False, 2.0))
            if task is not None:
                row["wake"] = task.wake.summary()
        finally:
            graph.close()
            stand_in.lib.stub_reset()
    return row


def sleep_lateness(periods: int) -> np.ndarray:
    """Lateness [s] of each period of a 1 kHz loop sleeping to absolute deadlines, no ROS."""
    period = 1e-3
    lateness = np.empty(periods)
    deadline = time.perf_counter() + period
    for i in range(periods):
        remaining = deadline - time.perf_counter()
        if remaining > 0:
            time.sleep(remaining)
        lateness[i] = time.perf_counter() - deadline
        deadline += period
    return lateness


def lateness_summary(lateness: np.ndarray) -> dict:
    """p50 / p99 / p99.9 [us] and the share of periods late by more than 1 ms."""
    return {"lateness_p50_us": 1e6 * float(np.percentile(lateness, 50)),
            "lateness_p99_us": 1e6 * float(np.percentile(lateness, 99)),
            "lateness_p999_us": 1e6 * float(np.percentile(lateness, 99.9)),
            "late_over_1ms_share": float(np.mean(lateness > 1e-3))}


def sleep_floor(periods: int) -> dict:
    return lateness_summary(sleep_lateness(periods))


def _quartet(row: dict) -> str:
    """A LoopTiming summary as printed: p50 / p99 / p99.9 and the share past the deadline."""
    return (f"p50 {row['latency_p50_us']:.0f} us, p99 {row['latency_p99_us']:.0f} us, "
            f"p99.9 {row['latency_p999_us']:.0f} us, past 1 ms {100 * row['late_share']:.2f} %")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repetitions")
    parser.add_argument("--json", default=None, help="write the results here")
    args = parser.parse_args(argv)
    command = " ".join(["bench/run.py"] + (argv if argv is not None else sys.argv[1:]))
    steps, seconds, periods = (300, 1.0, 2000) if args.quick else (2000, 3.0, 10000)
    results = {"command": command, "models": model_costs(steps),
               "lockstep": lockstep_throughput(seconds),
               "one_process_realtime": one_process_realtime(5 * seconds),
               "plant_deadline_loop": plant_deadline_loop(3 * seconds),
               "hardware_path": {loop: hardware_path(3 * seconds, loop)
                                 for loop in ("timer", "deadline")},
               "sleep_floor": sleep_floor(periods)}
    print(f"benchmarks ({command})")
    print(f"\n{'cost of one simulated ms':40s} {'median us':>10s} {'p99 us':>8s}")
    for name, row in results["models"].items():
        print(f"{name:40s} {row['median_us']:10.1f} {row['p99_us']:8.1f}")
    print(f"\n{'lockstep, one process':40s} {'sim s/wall s':>12s} {'rec msg/s':>10s} "
          f"{'dropped':>8s}")
    for name, row in results["lockstep"].items():
        print(f"{name:40s} {row['sim_s_per_wall_s']:12.2f} "
              f"{row['recorder_msgs_per_wall_s']:10.0f} {row['recorder_dropped']:8d}")
    one = results["one_process_realtime"]
    print(f"\nsense to actuate, DLR 1 kHz nodes in one process (realtime): {_quartet(one)}; "
          f"{one['samples_per_s']:.0f} samples/s, "
          f"{100 * one['missed_commands_share']:.1f} % of them without a command")
    loop = results["plant_deadline_loop"]
    print(f"\nplant alone in realtime on the deadline loop: wake-up {_quartet(loop['wake'])}; "
          f"step completion {_quartet(loop['completion'])}")
    for loop, row in results["hardware_path"].items():
        wake = f"; wake-up {_quartet(row['wake'])}" if "wake" in row else ""
        print(f"\nhardware path in one process (comedi stand-in), board read on the {loop}: "
              f"sense to actuate {_quartet(row['sense_to_actuate'])}{wake}; "
              f"{row['samples_per_s']:.0f} samples/s, "
              f"{100 * row['missed_commands_share']:.1f} % of them without a command")
    floor = results["sleep_floor"]
    print(f"\nbare 1 kHz sleep loop, {periods} periods: lateness p50 "
          f"{floor['lateness_p50_us']:.0f} us, p99 {floor['lateness_p99_us']:.0f} us, p99.9 "
          f"{floor['lateness_p999_us']:.0f} us; late > 1 ms: "
          f"{100 * floor['late_over_1ms_share']:.2f} %")
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=2), encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
