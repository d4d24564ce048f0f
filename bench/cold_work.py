"""What the same small piece of work costs right after a sleep, against back to back.

    .venv/bin/python bench/cold_work.py [--repeats 300] [--json FILE]

Each node of the realtime graph wakes for every message (some 1000-3000 a second per
process) and sleeps in between. This measures, on this machine, the CPU time
(``time.thread_time_ns``) and the wall time of three pieces of work, each run
``--repeats`` times after sleeping 0, 1 and 10 ms: a 200-step Python loop, building a
``std_msgs/Header``, and publishing one (no reader) from an rclpy node. Prints the
medians [us] and each one's ratio to the back-to-back figure. ROS discovery is kept to
this machine (``node_support.isolation.isolate``).

A benchmark, not a test: the figures go to docs/benchmarks.md with this command.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

SLEEPS = (0.0, 1e-3, 10e-3)     # [s]


def medians(work, sleep: float, repeats: int) -> tuple[float, float]:
    """Median CPU and wall time [us] of ``work()`` after sleeping ``sleep`` [s]."""
    cpu, wall = np.empty(repeats), np.empty(repeats)
    for i in range(repeats):
        if sleep:
            time.sleep(sleep)
        start_cpu, start_wall = time.thread_time_ns(), time.perf_counter_ns()
        work()
        cpu[i] = time.thread_time_ns() - start_cpu
        wall[i] = time.perf_counter_ns() - start_wall
    return 1e-3 * float(np.median(cpu)), 1e-3 * float(np.median(wall))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=300)
    parser.add_argument("--json", default=None, help="write the results here")
    args = parser.parse_args(argv)
    if args.repeats < 10:
        parser.error(f"--repeats {args.repeats}: give at least 10 for a median")

    from node_support.isolation import isolate
    isolate()
    import rclpy
    from std_msgs.msg import Header

    rclpy.init()
    node = rclpy.create_node("cold_work")
    try:
        publisher = node.create_publisher(Header, "cold_work", 10)
        message = Header(frame_id="enabled 0123456789abcdef")

        def python_loop():
            total = 0
            for i in range(200):
                total += i

        works = {"python loop, 200 steps": python_loop,
                 "std_msgs/Header built": lambda: Header(frame_id="enabled"),
                 "Header published (rclpy, no reader)": lambda: publisher.publish(message)}
        command = " ".join(["bench/cold_work.py"] + (argv if argv is not None else sys.argv[1:]))
        results = {"command": command, "repeats": args.repeats, "work": {}}
        print(f"cold work ({command}): median CPU / wall [us] after a sleep of")
        print(f"{'':38s}" + "".join(f"{1e3 * s:>24.0f} ms" for s in SLEEPS))
        for name, work in works.items():
            work()                                              # warm up
            rows = {f"{1e3 * s:g} ms": medians(work, s, args.repeats) for s in SLEEPS}
            results["work"][name] = {k: {"cpu_us": c, "wall_us": w} for k, (c, w) in rows.items()}
            base = rows["0 ms"][0]
            print(f"{name:38s}" + "".join(f"{c:9.1f} / {w:7.1f} ({c / base:4.1f}x)"
                                          for c, w in rows.values()))
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=2), encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
