"""Cost of one simulated millisecond of the UB Hand 3 plant (16 tendons, 15 joints;
median, p99 and max over repeated 1 ms steps, compiled with numba), in free air and with
the fingertip pads on an object.

    .venv/bin/python bench/hand_cost.py [--steps 2000] [--json out.json]
"""
from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np

from tendon_sim.core import hand
from ubhand_description.core.ub_hand import load_hand


def time_steps(params, steps: int) -> dict:
    T = params.n_tendons
    u = np.zeros(T + 3 * params.n_fingers)
    u[:T] = 0.006 * 8.0                     # 8 N on every tendon: the fingers curl
    x = hand.advance(hand.rest_state(params), u, params, 1e-3)      # compile / warm up
    samples = np.empty(steps)
    for i in range(steps):
        start = time.perf_counter()
        x = hand.advance(x, u, params, 1e-3)
        samples[i] = time.perf_counter() - start
    return {"median_us": 1e6 * float(np.median(samples)),
            "p99_us": 1e6 * float(np.percentile(samples, 99)),
            "max_us": 1e6 * float(samples.max()), "substeps": hand.DEFAULT_SUBSTEPS}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--json", default=None)
    args = parser.parse_args(argv)
    description = load_hand()
    bottle = hand.Contact(point=(0.132, 0.0, 0.047), axis=(0.0, 1.0, 0.0), radius=0.046)
    results = {"hand, free air": time_steps(hand.hand_params(description), args.steps),
               "hand, pads on a bottle": time_steps(hand.hand_params(description, bottle),
                                                    args.steps)}
    print(f"cost of one simulated millisecond ({args.steps} steps; command: "
          f"{' '.join(['bench/hand_cost.py'] + (argv or sys.argv[1:]))})")
    print(f"{'model':32s} {'substeps':>8s} {'median us':>10s} {'p99 us':>8s} {'max us':>8s}")
    for name, row in results.items():
        print(f"{name:32s} {row['substeps']:8d} {row['median_us']:10.1f} {row['p99_us']:8.1f} "
              f"{row['max_us']:8.1f}")
    if args.json:
        with open(args.json, "w", encoding="utf-8") as stream:
            json.dump(results, stream, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
