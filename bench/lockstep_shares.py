"""What one node costs the one-process lockstep graph: the graph with every node of its
parameters file, against the same graph without one of them.

    .venv/bin/python bench/lockstep_shares.py [--config config/dlr_joint.yaml]
        [--without recorder robot_state] [--rounds 3] [--seconds 3] [--json FILE]

Each round builds the graph of ``ubhand_bringup.lockstep_graph`` once whole and once
without each node of ``--without`` (in that order, so that every variant sees the same
minutes of this shared machine), runs 0.2 simulated s of start-up, then ``--seconds``
simulated seconds, and prints the simulated seconds per wall second and the process's
CPU time per simulated millisecond [us] (every thread: the executor, Fast DDS's). The
medians over the rounds close the printout, with each variant's CPU against the whole
graph's in the same round (median and range: the host's speed moves between rounds).
Only nodes the graph can run without may be left out: the recorder, ``robot_state``,
``element_identification``; without the supervisor, say, the bridge never writes.
ROS discovery is kept to this machine (``node_support.isolation.isolate``).

A benchmark, not a test: the figures go to docs/benchmarks.md with this command.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
OPTIONAL = ("recorder", "robot_state", "element_identification")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--config", default="config/dlr_joint.yaml")
    parser.add_argument("--without", nargs="+", default=["recorder", "robot_state"],
                        choices=OPTIONAL)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--seconds", type=float, default=3.0)
    parser.add_argument("--json", type=Path)
    args = parser.parse_args(argv)
    from node_support.isolation import isolate
    from ubhand_bringup.lockstep_graph import configured_nodes

    from run import lockstep_run        # bench/run.py: the same run, measured the same way

    isolate()
    os.chdir(ROOT)
    variants = {"whole": None, **{f"without {name}": name for name in args.without}}
    rows = {label: [] for label in variants}
    for round_index in range(args.rounds):
        for label, without in variants.items():
            row = lockstep_run(args.config, args.seconds,
                               [n for n in configured_nodes(args.config) if n != without])
            rows[label].append(row)
            print(f"round {round_index + 1}  {label:26s}"
                  f"  {row['sim_s_per_wall_s']:5.2f} sim s/wall s"
                  f"  {row['cpu_us_per_sim_ms']:6.0f} us CPU/sim ms", flush=True)
    command = "bench/lockstep_shares.py " + " ".join(argv if argv is not None else sys.argv[1:])
    summary = {}
    whole = np.array([r["cpu_us_per_sim_ms"] for r in rows["whole"]])
    print(f"\n{command}\nmedians over {args.rounds} rounds ({args.config}):")
    for label in variants:
        cpu = np.array([r["cpu_us_per_sim_ms"] for r in rows[label]])
        rate = float(np.median([r["sim_s_per_wall_s"] for r in rows[label]]))
        ratio = cpu / whole
        summary[label] = {"sim_s_per_wall_s": rate, "cpu_us_per_sim_ms": float(np.median(cpu)),
                          "cpu_of_whole_median": float(np.median(ratio)),
                          "cpu_of_whole_range": [float(ratio.min()), float(ratio.max())]}
        print(f"  {label:26s} {rate:5.2f} sim s/wall s  {np.median(cpu):6.0f} us CPU/sim ms"
              f"  {np.median(ratio):.2f} ({ratio.min():.2f}-{ratio.max():.2f}) of the whole"
              f" graph's in its round")
    if args.json:
        args.json.write_text(json.dumps({"command": command, "config": args.config,
                                         "rounds": rows, "medians": summary}, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
