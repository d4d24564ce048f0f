"""Cost of one simulated millisecond of the tendon-sheath models (median and p99 over
repeated 1 ms steps), compiled lumped model at several n and the three-mass model.

    .venv/bin/python bench/tendon_cost.py [--steps 2000] [--json out.json]
"""
from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np

from tendon_sim.core import tendon_lumped, three_mass
from tendon_sim.core.integrators import rk4
from tendon_sim.core.plants import DEFAULT_SUBSTEPS


def time_steps(step, x, steps):
    u = np.array([5.0, 0.0])
    x = step(x, u)                          # compile / warm up
    samples = np.empty(steps)
    for i in range(steps):
        start = time.perf_counter()
        x = step(x, u)
        samples[i] = time.perf_counter() - start
    return {"median_us": 1e6 * float(np.median(samples)),
            "p99_us": 1e6 * float(np.percentile(samples, 99)),
            "max_us": 1e6 * float(samples.max())}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--json", default=None)
    args = parser.parse_args(argv)
    results = {}
    for n in (15, 40, 160):
        p = tendon_lumped.LumpedTendonParams(n=n)
        row = time_steps(lambda x, u, p=p: tendon_lumped.advance(x, u, p, 1e-3),
                         tendon_lumped.equilibrium(2.0, p), args.steps)
        row["substeps"] = tendon_lumped.stable_substeps(p, 1e-3)
        results[f"lumped n={n} ({p.size} states)"] = row
    p3 = three_mass.ThreeMassParams()
    row = time_steps(lambda x, u: rk4(three_mass.f, 0.0, x, u, p3, 1e-3,
                                      DEFAULT_SUBSTEPS["three_mass"]),
                     three_mass.equilibrium(2.0, p3), args.steps)
    row["substeps"] = DEFAULT_SUBSTEPS["three_mass"]
    results["three-mass (numpy RK4)"] = row
    print(f"cost of one simulated millisecond ({args.steps} steps; command: "
          f"{' '.join(['bench/tendon_cost.py'] + (argv or sys.argv[1:]))})")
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
