"""Wake-up latency of a 1 kHz loop, with and without its hold on the CPUs' idle states.

    .venv/bin/python bench/wakeup_latency.py [--rounds 3] [--seconds 8] [--json FILE]

A loop sleeping to absolute deadlines as the realtime loops do (``bench/stall_watch.py``'s:
slept to 50 us before each deadline, the rest spun), under SCHED_FIFO at the chain's
priority, doing nothing else, for ``--seconds`` a round; the rounds alternate
between holding ``hold_wakeup_latency`` (no CPU idles in a state slower to leave than
``WAKEUP_LATENCY_LIMIT``) and not, so that both see the same machine. Prints the
lateness after each deadline (p50 / p99 / p99.9 / max [us], share of periods late by
more than 1 ms) of each round, and pooled for each condition. No ROS.

A benchmark, not a test: the figures go to docs/benchmarks.md with this command.
"""
from __future__ import annotations

import argparse
import json
import os
import sys

import numpy as np

from node_support.loop import WAKEUP_LATENCY_LIMIT, _set_timer_slack, hold_wakeup_latency
from stall_watch import watch          # bench/stall_watch.py, beside this file
from ubhand_bringup.chain import LOOP_PRIORITY

PERIOD = 1e-3    # [s]


def lateness(seconds: float) -> np.ndarray:
    """Each deadline's wake-up lateness [s] over ``seconds`` of the stall watch's loop
    (every wake-up kept, however early)."""
    return np.array([late for _, late in watch(seconds, threshold=-1.0, period=PERIOD)])


def summary(late: np.ndarray) -> dict:
    p50, p99, p999 = 1e6 * np.percentile(late, [50, 99, 99.9])
    return {"periods": int(late.size), "p50_us": float(p50), "p99_us": float(p99),
            "p999_us": float(p999), "max_us": float(1e6 * late.max()),
            "late_over_1ms_share": float(np.mean(late > 1e-3)),
            "late_over_2_5ms_per_min": float(np.sum(late > 2.5e-3) / (late.size * PERIOD / 60))}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=3, help="rounds of each condition")
    parser.add_argument("--seconds", type=float, default=8.0, help="length of a round [s]")
    parser.add_argument("--json", default=None, help="write the results here")
    args = parser.parse_args(argv)
    if args.rounds < 1 or args.seconds <= 0:
        print("error: --rounds must be at least 1 and --seconds positive.", file=sys.stderr)
        return 2
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(LOOP_PRIORITY))
        priority = LOOP_PRIORITY
    except (PermissionError, OSError):
        priority = None
    _set_timer_slack(1)
    command = " ".join(["bench/wakeup_latency.py"] + (argv if argv is not None
                                                      else sys.argv[1:]))
    rounds, pooled = [], {"held": [], "free": []}
    for _ in range(args.rounds):
        for condition in ("free", "held"):
            request, refused = (hold_wakeup_latency() if condition == "held"
                                else (None, ""))
            if refused:
                print(f"error: {refused}", file=sys.stderr)
                return 1
            try:
                late = lateness(args.seconds)
            finally:
                if request is not None:
                    os.close(request)
            pooled[condition].append(late)
            rounds.append({"condition": condition, **summary(late)})
    results = {"command": command, "priority": priority,
               "limit_us": WAKEUP_LATENCY_LIMIT, "rounds": rounds,
               **{condition: summary(np.concatenate(parts))
                  for condition, parts in pooled.items()}}
    print(f"wake-up latency ({command}), SCHED_FIFO {priority}, "
          f"held = idle states within {WAKEUP_LATENCY_LIMIT} us\n")
    print(f"{'round':14s} {'p50 us':>8s} {'p99 us':>8s} {'p99.9 us':>9s} {'max us':>8s}"
          f" {'> 1 ms':>7s} {'> 2.5 ms a min':>15s}")
    for number, row in enumerate(rounds):
        label = f"{number // 2 + 1} {row['condition']}"
        print(f"{label:14s} {row['p50_us']:8.0f} {row['p99_us']:8.0f} {row['p999_us']:9.0f}"
              f" {row['max_us']:8.0f} {100 * row['late_over_1ms_share']:6.2f}%"
              f" {row['late_over_2_5ms_per_min']:15.1f}")
    for condition in ("free", "held"):
        row = results[condition]
        print(f"{'all ' + condition:14s} {row['p50_us']:8.0f} {row['p99_us']:8.0f} "
              f"{row['p999_us']:9.0f} {row['max_us']:8.0f} "
              f"{100 * row['late_over_1ms_share']:6.2f}% {row['late_over_2_5ms_per_min']:15.1f}")
    if args.json:
        with open(args.json, "w", encoding="utf-8") as stream:
            json.dump(results, stream, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
