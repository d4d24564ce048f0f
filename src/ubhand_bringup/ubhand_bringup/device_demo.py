"""One command for every device's demo: ``demo DEVICE [options]``.

Each runs its graph in lockstep in this process, records a bag, and prints a summary
computed from the recording: ``hand`` (the grasp sequence, ``hand_demo``), ``glove``
(the hand driven by the CyberGlove emulator on a pseudo-terminal through the kinematics
task, ``hand_demo --glove emulated``; a recorded session: ``--glove FILE.csv``), ``dlr``
(position and stiffness tracking, then the sim-to-real diagnosis of the recording,
``dlr_demo``), ``rig`` (the tendon-sheath rig's tension tracking), ``pendulum`` (the
rotary pendulum swung up and balanced), ``two_link`` (the chapter 4 and chapter 6 arms,
simulated without a graph, ``two_link_demo``), ``identification`` (the DLR joint's
pull-up run of Fig. 5.9, identified offline from the recording and online while it
runs, ``identification_demo``). ``--realtime`` runs ``hand``, ``dlr``, ``rig`` or
``pendulum`` as deployed, in realtime, one process per task (``realtime_demo``). The
options after DEVICE are that demo's own
(``demo dlr --help``): ``--duration S``, ``--out DIR`` (the bag folder), ``--config
FILE``, and for the DLR joint ``--board sim|comedi-stub``.
"""
from __future__ import annotations

import argparse
import sys

# device -> (the demo that runs it, the arguments it starts from)
DEVICES = {
    "hand": ("hand", []),
    "glove": ("hand", ["--glove", "emulated"]),
    "dlr": ("dlr", ["--config", "config/dlr_joint.yaml"]),
    "rig": ("dlr", ["--config", "config/tendon_rig.yaml", "--reality-friction", "0"]),
    "pendulum": ("dlr", ["--config", "config/pendulum_swing_up.yaml",
                         "--reality-friction", "0"]),
    "two_link": ("two_link", []),
    "identification": ("identification", []),
}
# --realtime: the graph each device runs in realtime, and why the others do not.
REALTIME = {"hand": "config/ub_hand.yaml", "dlr": "config/dlr_joint.yaml",
            "rig": "config/tendon_rig.yaml", "pendulum": "config/pendulum_swing_up.yaml"}
NOT_REALTIME = {
    "glove": "the emulated glove is paced by the lockstep graph; a real glove in realtime: "
             "scripts/dlr_graph.sh --mode realtime with the glove node's port",
    "two_link": "it runs no graph",
    "identification": "its fits need every 1 ms sample, which realtime does not keep on this "
                      "machine (docs/benchmarks.md)",
}


def _parse(argv):
    parser = argparse.ArgumentParser(
        prog="demo", description=" ".join(__doc__.split("\n\n")[1].split()))
    parser.add_argument("device", choices=list(DEVICES), help="the device to run")
    parser.add_argument("options", nargs=argparse.REMAINDER,
                        help="the device demo's own options (demo DEVICE --help)")
    return parser.parse_args(argv)


def _realtime(device: str, options: list[str]) -> int:
    if device in NOT_REALTIME:
        print(f"error: demo {device} --realtime: {NOT_REALTIME[device]}. Realtime: "
              f"{', '.join(REALTIME)}.", file=sys.stderr)
        return 2
    parser = argparse.ArgumentParser(prog=f"demo {device} --realtime")
    parser.add_argument("--config", default=REALTIME[device])
    parser.add_argument("--duration", type=float, default=None,
                        help="wall seconds (default: the trajectory's and the start-up)")
    parser.add_argument("--out", default=None, help="the bag folder (default runs/<device>-"
                                                    "realtime-<date-time>)")
    args = parser.parse_args(options)
    from .demo import recording_path
    from .realtime_demo import run

    return run(device, args.config, args.duration,
               recording_path(args.out, f"{device}-realtime"))


def main(argv=None) -> int:
    args = _parse(argv)
    if "--realtime" in args.options:
        return _realtime(args.device, [o for o in args.options if o != "--realtime"])
    runner, start = DEVICES[args.device]
    if runner == "hand":
        from .hand_demo import main as run
    elif runner == "two_link":
        from .two_link_demo import main as run
    elif runner == "identification":
        from .identification_demo import main as run
    else:
        from .demo import main as run
    return run(start + args.options)


if __name__ == "__main__":
    sys.exit(main())
