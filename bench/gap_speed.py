"""How long the sim-to-real diagnosis takes on a 60 s, 1 kHz recording, every candidate.

    .venv/bin/python bench/gap_speed.py [--seconds 60] [--jobs 2] [--repeats 1]
                                        [--json bench/gap_speed.json]

The recording is the DLR joint (the largest built-in model: 36 candidates) driven by
random motor torques around a pretension, integrated by the plant's own code with 0.02 N m
of Coulomb friction on the link, its three angles read through 14-bit encoders; TRAIN and
HOLDOUT are two such runs of ``--seconds`` each. The target is 60 s of wall time.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

from tendon_sim.gap.benchmark import SAMPLE_STEP, dlr_link_friction_run
from tendon_sim.gap.diagnose import diagnose
from tendon_sim.gap.models import DLR_JOINT

ENCODER_STEP = 2 * math.pi / 2 ** 14


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=60.0)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--repeats", type=int, default=1)
    parser.add_argument("--json", default=None)
    args = parser.parse_args(argv)
    train, holdout = (dlr_link_friction_run(args.seconds, seed, 0.02, ENCODER_STEP)
                      for seed in (1, 2))
    diagnose(DLR_JOINT, train.window(0.0, 2.0), holdout.window(0.0, 2.0),
             effects=[], jobs=1)                    # compile the loops once, not timed
    walls, result = [], None
    for _ in range(args.repeats):
        start = time.perf_counter()
        result = diagnose(DLR_JOINT, train, holdout, jobs=args.jobs)
        walls.append(time.perf_counter() - start)
    command = "bench/gap_speed.py " + " ".join(argv if argv is not None else sys.argv[1:])
    figures = {
        "command": command.strip(), "seconds": args.seconds, "sample_rate_hz": 1 / SAMPLE_STEP,
        "candidates": len(result["candidates"]), "jobs": args.jobs,
        "wall_s": walls, "wall_median_s": float(np.median(walls)),
        "verdict": result["verdict"], "replay": result["replay"],
    }
    print(json.dumps(figures, indent=2))
    if args.json:
        Path(args.json).write_text(json.dumps(figures, indent=2) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
