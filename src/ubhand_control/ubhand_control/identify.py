"""Identify the DLR joint's pulling element from a recording (thesis 5.6.1).

    dlr_identify RECORDING [--load joint|motor] [--description FILE] [--noise RAD]
                           [--window N] [--skip S] [--json FILE]

The recording is one the project's recorder made of a pull-up run (Fig. 5.9: the link
lifted against gravity by the alpha element alone, the beta element slack): its
``motor_states`` give theta and alpha [rad] at their stamps. ``--load joint`` (the
thesis's) reads the element's force from the link's balance: the link's mass, inertia,
friction, gravity and pulleys come from the description (``--description``; packaged
default, whose g = 0 must then be set to the joint's own); its acceleration through a
Savitzky-Golay filter (``--window``). ``--load motor`` reads it at the motor from the
commanded torques (``motor_command``'s alpha effort, each answering the sample of its
stamp and applied until the next), smoothed, and fits through the same filter
(``--smoothing``; :func:`..core.identification.motor_side_load`). ``--load both``
(default): gamma and eps_0 from the link's balance, then k and b from the motor's, each
where it is best (:mod:`..core.identification`).
The first ``--skip`` seconds are left out. Prints gamma, k, b, eps_0 and the fit's
residual; exit code 2 with the reason on a bad file.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from node_support.core.bag import bag_file


def read_pull_up(path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Stamps [s], theta and alpha [rad] from ``motor_states`` of an MCAP recording, and
    per sample the alpha torque applied over the period that ends at it [N m] (NaN
    where ``motor_command`` has none)."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    rows, commands = [], {}
    with open(path, "rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for _, channel, _, msg in reader.iter_decoded_messages(
                topics=["/motor_states", "/motor_command"]):
            stamp = msg.header.stamp.sec * 10 ** 9 + msg.header.stamp.nanosec
            if channel.topic == "/motor_command":
                named = dict(zip(msg.name, msg.effort))
                if "alpha" in named:
                    commands[stamp] = named["alpha"]
                continue
            named = dict(zip(msg.name, msg.position))
            if "theta" in named and "alpha" in named:
                rows.append((stamp, named["theta"], named["alpha"]))
    if len(rows) < 200:
        raise ValueError(f"{path}: {len(rows)} motor_states samples with theta and alpha; "
                         f"a pull-up run needs at least 200. Fix: record the run with the "
                         f"project's recorder (motor_states naming theta and alpha).")
    rows.sort()
    stamps = [row[0] for row in rows]
    # The command answering sample k is applied until sample k + 1.
    torque = np.array([np.nan] + [commands.get(s, np.nan) for s in stamps[:-1]])
    data = np.array([row[1:] for row in rows])
    return np.array(stamps) * 1e-9, data[:, 0], data[:, 1], torque


COUNT = 2 * np.pi / 16384      # [rad]: one count of the 14-bit encoders


LOADS = ("both", "joint", "motor")


def load_pull_up(path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """:func:`read_pull_up` of a bag folder or ``.mcap`` file; ValueError (with the fix)
    when there is none."""
    try:
        recording = bag_file(path)
    except FileNotFoundError as error:
        raise ValueError(f"{error}. Fix: give the run's bag folder or .mcap file.") from None
    return read_pull_up(recording)


def identify_pull_up(run: tuple, params, load: str = "both", window: int = 41,
                     smoothing: int = 81, noise: float = COUNT, skip: float = 1.0,
                     source: str = "the run"):
    """The alpha element of a pull-up run read by :func:`read_pull_up` (the module
    docstring): its :class:`..core.identification.ElementEstimate` and the number of
    samples fitted.

    ``skip`` [s] of the start are left out (outputs enabled, the element taking up: the
    thesis starts at 1 s). Raises ValueError naming what is wrong with the run
    (``source``) or the options, and how to fix it.
    """
    from .core.identification import identify_offline, motor_side_load

    if params.g <= 0.0:
        raise ValueError("the description's g is 0: the pull-up run needs gravity as its "
                         "load. Fix: give --description with the joint's g.")
    t, theta, alpha, torque = run
    keep = t >= t[0] + skip
    t, theta, alpha, torque = t[keep], theta[keep], alpha[keep], torque[keep]
    checked = {"joint": [("--window", window)], "motor": [("--smoothing", smoothing)],
               "both": [("--window", window), ("--smoothing", smoothing)]}[load]
    for option, value in checked:
        if value < 5 or value % 2 == 0 or 3 * value >= len(t):
            raise ValueError(f"{option} {value}: expected an odd number of samples, at least "
                             f"5 and under a third of the run's {len(t)} after --skip "
                             f"{skip} s. Fix: give e.g. 41, or record a longer run.")
    estimate = None
    if load in ("joint", "both"):
        estimate = identify_offline(t, theta, alpha, params, noise=noise,
                                    acceleration_window=window)
    if load in ("motor", "both"):
        if np.isnan(torque).any():
            raise ValueError(f"{source}: {int(np.isnan(torque).sum())} samples have no "
                             f"motor_command naming alpha; --load {load} needs every one. "
                             f"Fix: record motor_command, or use --load joint.")
        estimate = identify_offline(
            t, theta, alpha, params, noise=noise,
            force=motor_side_load(t, alpha, torque, params, smoothing), smoothing=smoothing,
            shape=None if estimate is None else (estimate.gamma, estimate.eps_0))
    return estimate, len(t)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="dlr_identify", description=__doc__.splitlines()[0])
    parser.add_argument("recording", type=Path)
    parser.add_argument("--load", choices=LOADS, default="both",
                        help="where the element's force is read (default: %(default)s)")
    parser.add_argument("--description", default=None,
                        help="DLR joint description YAML (default: the packaged one)")
    parser.add_argument("--noise", type=float, default=COUNT,
                        help="joint encoder noise bound [rad] (default: one count of 14 bits)")
    parser.add_argument("--window", type=int, default=41,
                        help="Savitzky-Golay window of the link's acceleration [samples, "
                             "odd] (default: %(default)s)")
    parser.add_argument("--smoothing", type=int, default=81,
                        help="smoothing of the motor's balance and of the fit [samples, odd] "
                             "(default: %(default)s)")
    parser.add_argument("--skip", type=float, default=1.0,
                        help="seconds of the start left out (default: %(default)s)")
    parser.add_argument("--json", type=Path, default=None, help="also write the estimate here")
    args = parser.parse_args(argv)
    from ubhand_description.core.dlr_joint import load_dlr_joint
    from ubhand_description.core.validation import ConfigError

    try:
        params = load_dlr_joint(args.description).params
        estimate, samples = identify_pull_up(load_pull_up(args.recording), params, args.load,
                                             args.window, args.smoothing, args.noise,
                                             args.skip, source=str(args.recording))
    except (ConfigError, ValueError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    result = {"k": estimate.k, "b": estimate.b, "gamma": estimate.gamma,
              "eps_0": estimate.eps_0, "residual_rms_N": estimate.rms, "samples": samples}
    print(f"k = {estimate.k:.3f} N, b = {estimate.b:.2f} N s/m, gamma = {estimate.gamma:.1f} 1/m, "
          f"eps_0 = {estimate.eps_0:.4f}; residual RMS {estimate.rms:.3f} N over {samples} samples")
    if args.json:
        args.json.write_text(json.dumps(result, indent=2), encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
