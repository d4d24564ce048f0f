"""Identify the DLR joint's pulling element from a recording (thesis 5.6.1).

    dlr_identify RECORDING [--load joint|motor] [--description FILE] [--noise RAD]
                                [--window N] [--json FILE]

The recording is one the project's recorder made of a pull-up run (Fig. 5.9: the link
lifted against gravity by the alpha element alone, the beta element slack): its
``motor_states`` give theta and alpha [rad] at their stamps. ``--load joint`` (default,
the thesis's) reads the element's force from the link's balance: the link's mass,
inertia, friction, gravity and pulleys come from the description (``--description``;
packaged default, whose g = 0 must then be set to the joint's own). ``--load motor``
reads it at the motor from the commanded torques (``motor_command``'s alpha effort,
each answering the sample of its stamp and applied until the next): far less
sensitive to the encoders' counts (:func:`..core.identification.motor_side_load`).
Prints gamma, k, b, eps_0 and the fit's residual; exit code 2 with the reason on a bad
file.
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


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="dlr_identify", description=__doc__.splitlines()[0])
    parser.add_argument("recording", type=Path)
    parser.add_argument("--load", choices=("joint", "motor"), default="joint",
                        help="where the element's force is read (default: %(default)s)")
    parser.add_argument("--description", default=None,
                        help="DLR joint description YAML (default: the packaged one)")
    parser.add_argument("--noise", type=float, default=2 * np.pi / 16384,
                        help="joint encoder noise bound [rad] (default: one count of 14 bits)")
    parser.add_argument("--window", type=int, default=41,
                        help="Savitzky-Golay window for the link's acceleration [samples]")
    parser.add_argument("--json", type=Path, default=None, help="also write the estimate here")
    args = parser.parse_args(argv)
    from ubhand_description.core.dlr_joint import load_dlr_joint
    from ubhand_description.core.validation import ConfigError

    from .core.identification import identify_offline, motor_side_load

    try:
        params = load_dlr_joint(args.description).params
        if params.g <= 0.0:
            raise ValueError("the description's g is 0: the pull-up run needs gravity as its "
                             "load. Fix: give --description with the joint's g.")
        try:
            recording = bag_file(args.recording)
        except FileNotFoundError as error:
            raise ValueError(f"{error}. Fix: give the run's bag folder or .mcap file.") from None
        t, theta, alpha, torque = read_pull_up(recording)
        force = None
        if args.load == "motor":
            if np.isnan(torque[1:]).any():
                raise ValueError(f"{args.recording}: {int(np.isnan(torque[1:]).sum())} samples "
                                 f"have no motor_command naming alpha; --load motor needs "
                                 f"every one. Fix: record motor_command, or use --load joint.")
            torque[0] = torque[1]
            force = motor_side_load(t, alpha, torque, params, args.noise)
        estimate = identify_offline(t, theta, alpha, params, noise=args.noise,
                                    acceleration_window=args.window, force=force)
    except (ConfigError, ValueError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    result = {"k": estimate.k, "b": estimate.b, "gamma": estimate.gamma,
              "eps_0": estimate.eps_0, "residual_rms_N": estimate.rms, "samples": len(t)}
    print(f"k = {estimate.k:.3f} N, b = {estimate.b:.2f} N s/m, gamma = {estimate.gamma:.1f} 1/m, "
          f"eps_0 = {estimate.eps_0:.4f}; residual RMS {estimate.rms:.3f} N over {len(t)} samples")
    if args.json:
        args.json.write_text(json.dumps(result, indent=2), encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
