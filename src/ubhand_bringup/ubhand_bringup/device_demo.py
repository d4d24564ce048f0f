"""One command for every device's demo: ``demo DEVICE [options]``.

Each runs its graph in lockstep in this process, records a bag, and prints a summary
computed from the recording: ``hand`` (the grasp sequence, ``hand_demo``), ``glove``
(the hand driven by the CyberGlove emulator on a pseudo-terminal through the kinematics
task, ``hand_demo --glove emulated``; a recorded session: ``--glove FILE.csv``), ``dlr``
(position and stiffness tracking, then the sim-to-real diagnosis of the recording,
``dlr_demo``), ``rig`` (the tendon-sheath rig's tension tracking), ``pendulum`` (the
rotary pendulum swung up and balanced), ``two_link`` (the chapter 4 and chapter 6 arms,
simulated without a graph, ``two_link_demo``). The options after DEVICE are that demo's own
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
}
# Named by the thesis, not runnable as a graph here: what there is instead.
NOT_YET = {
    "identification": "the DLR identification runs on a recording: dlr_identify BAG "
                      "(chapter 5.6.1); no pull-up experiment config yet",
}


def _parse(argv):
    parser = argparse.ArgumentParser(
        prog="demo", description=" ".join(__doc__.split("\n\n")[1].split()),
        epilog="not runnable yet: " + "; ".join(f"{d}: {why}" for d, why in NOT_YET.items()))
    parser.add_argument("device", choices=[*DEVICES, *NOT_YET], help="the device to run")
    parser.add_argument("options", nargs=argparse.REMAINDER,
                        help="the device demo's own options (demo DEVICE --help)")
    return parser.parse_args(argv)


def main(argv=None) -> int:
    args = _parse(argv)
    if args.device in NOT_YET:
        print(f"error: demo {args.device}: not runnable yet: {NOT_YET[args.device]}. "
              f"Runnable: {', '.join(DEVICES)}.", file=sys.stderr)
        return 2
    runner, start = DEVICES[args.device]
    if runner == "hand":
        from .hand_demo import main as run
    elif runner == "two_link":
        from .two_link_demo import main as run
    else:
        from .demo import main as run
    return run(start + args.options)


if __name__ == "__main__":
    sys.exit(main())
