"""The one-process lockstep graph of this tree against the same graph of an earlier commit,
run after run in turn: how much faster (or slower) a change made it.

    .venv/bin/python bench/lockstep_ab.py --base REV [--config config/dlr_joint.yaml]
        [--pairs 8] [--seconds 3] [--json FILE]

``git archive REV`` unpacks the commit's packages into a temporary folder. Each pair runs
``bench/run.py``'s :func:`lockstep_run` first on them (the folder's ``src/*`` ahead of the
installed packages on ``PYTHONPATH``), then on this tree's, each in a fresh process:
0.2 simulated s of start-up, then ``--seconds`` simulated seconds, measured. This
host's speed moves by up to a factor of two within minutes, more than a change does, so
the figure is the median of the ratios of neighbouring runs (each run of this tree
against the base's run before it and after it), with its quartiles; every run's rate
is printed too. ROS discovery is kept to this machine (``node_support.isolation``).

A benchmark, not a test: the figures go to docs/benchmarks.md with this command.
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
# One run in a fresh process: the tree is whatever PYTHONPATH puts first.
RUN = ("import json, os, sys; sys.path.insert(0, {bench!r}); "
       "from node_support.isolation import isolate; isolate(); os.chdir({root!r}); "
       "from run import lockstep_run; "
       "print('RESULT ' + json.dumps(lockstep_run({config!r}, {seconds!r})))")


def run_once(config: str, seconds: float, packages: list[str] | None) -> dict:
    """One :func:`lockstep_run` in a new interpreter; ``packages``: folders put ahead
    of the installed packages (None: this tree's)."""
    env = dict(os.environ)
    if packages:
        env["PYTHONPATH"] = os.pathsep.join(packages + [env.get("PYTHONPATH", "")])
    code = RUN.format(bench=str(ROOT / "bench"), root=str(ROOT), config=config,
                      seconds=seconds)
    done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                          text=True, timeout=600)
    for line in done.stdout.splitlines():
        if line.startswith("RESULT "):
            return json.loads(line[len("RESULT "):])
    raise RuntimeError(f"a lockstep run failed (exit {done.returncode}):\n{done.stderr}")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--base", required=True, help="the commit to compare with")
    parser.add_argument("--config", default="config/dlr_joint.yaml")
    parser.add_argument("--pairs", type=int, default=8)
    parser.add_argument("--seconds", type=float, default=3.0)
    parser.add_argument("--json", type=Path)
    args = parser.parse_args(argv)
    folder = Path(tempfile.mkdtemp(prefix="bench-ab-"))
    try:
        archive = subprocess.run(["git", "-C", str(ROOT), "archive", args.base],
                                 capture_output=True, check=True).stdout
        subprocess.run(["tar", "-x", "-C", str(folder)], input=archive, check=True)
        packages = sorted(str(p) for p in (folder / "src").iterdir() if p.is_dir())
        base, this = [], []
        for pair in range(args.pairs):
            base.append(run_once(args.config, args.seconds, packages)["sim_s_per_wall_s"])
            this.append(run_once(args.config, args.seconds, None)["sim_s_per_wall_s"])
            print(f"pair {pair + 1}  base {base[-1]:5.2f}  this tree {this[-1]:5.2f} "
                  f"sim s/wall s", flush=True)
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    ratios = [t / b for t, b in zip(this, base)] + [t / b for t, b in zip(this, base[1:])]
    quartiles = [float(q) for q in np.percentile(ratios, [25, 50, 75])]
    command = "bench/lockstep_ab.py " + " ".join(argv if argv is not None else sys.argv[1:])
    print(f"\n{command}\n{args.config}: this tree against {args.base}, neighbouring runs: "
          f"median {quartiles[1]:.2f} (quartiles {quartiles[0]:.2f}-{quartiles[2]:.2f}); "
          f"median rate {np.median(this):.2f} against {np.median(base):.2f} sim s/wall s")
    if args.json:
        args.json.write_text(json.dumps(
            {"command": command, "config": args.config, "base": args.base,
             "seconds": args.seconds, "base_sim_s_per_wall_s": base,
             "sim_s_per_wall_s": this, "ratio_quartiles": quartiles}, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
