"""What a live retune costs the thread that runs the 1 ms chain: joint control's
controller rebuilt from a validated configuration (what ``SetParameters`` on
``actuator_pid.kp`` or ``hand.kp`` does, between two periods), the device description
unchanged since it was loaded, beside the same build reading its description file again
(the first build at start-up, or an edited file).

    .venv/bin/python bench/retune_cost.py [--repeat N]

Median and p99 [ms] over N builds each; compare the two columns of one run (the machine
is shared and noisy).
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]


def _values(config: str) -> dict:
    """joint_control's validated configuration from a parameters file."""
    from ubhand_control.core.controllers import flat_parameters
    from ubhand_control.nodes.joint_control_node import SCHEMA
    from ubhand_description.core.validation import validate

    params = yaml.safe_load((ROOT / config).read_text())["joint_control"]["ros__parameters"]
    return validate(config, flat_parameters(params), SCHEMA)


def _times_ms(build, repeat: int, before=lambda: None) -> dict:
    samples = []
    for _ in range(repeat):
        before()
        start = time.perf_counter()
        build()
        samples.append(1e3 * (time.perf_counter() - start))
    return {"median_ms": float(np.median(samples)), "p99_ms": float(np.percentile(samples, 99))}


def main(argv=None) -> int:
    from ubhand_control.core.controllers import build
    from ubhand_description.core import dlr_joint, ub_hand

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=50)
    args = parser.parse_args(argv)

    def forget():
        ub_hand._cached_hand.cache_clear()
        dlr_joint._cached_dlr_joint.cache_clear()

    print(f"controller rebuild ({' '.join(['bench/retune_cost.py'] + (argv or sys.argv[1:]))})")
    print(f"{'':32s} {'unchanged file':>22s} {'file read again':>22s}")
    for label, config in (("DLR joint (actuator_pid)", "config/dlr_joint.yaml"),
                          ("UB Hand (hand, 16 tendons)", "config/ub_hand.yaml")):
        values = _values(config)
        build(values)
        cached = _times_ms(lambda: build(values), args.repeat)
        read = _times_ms(lambda: build(values), args.repeat, before=forget)
        print(f"{label:32s} {cached['median_ms']:9.2f} / {cached['p99_ms']:6.2f} ms  "
              f"{read['median_ms']:9.2f} / {read['p99_ms']:6.2f} ms   (median / p99)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
