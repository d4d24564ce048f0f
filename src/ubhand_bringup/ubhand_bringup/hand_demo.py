"""The UB Hand 3 demo: the whole hand graph in lockstep through the grasp sequences of
thesis 2.7, recorded to a bag, then summarised from the recording itself.

Run ``hand_demo`` (or ``make demo``) from the repository root.
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from .demo import demo_arguments, run_graph, start_demo


def _parse(argv):
    parser = demo_arguments("hand_demo", " ".join(__doc__.split("\n\n")[0].split()), "config/ub_hand.yaml")
    parser.add_argument("--mode", choices=("joint", "fingertip", "impedance"), default=None,
                        help="the kinematics task's set-point space (default: the config's)")
    parser.add_argument("--trajectory", default=None,
                        help="set-point trajectory YAML (default: the config's)")
    parser.add_argument("--glove", default=None, metavar="emulated|SESSION.csv",
                        help="set-points from the data glove instead of the trajectory: "
                             "'emulated' (the CyberGlove emulator on a pseudo-terminal, "
                             "glove_emulator) or a recorded session CSV")
    parser.add_argument("--calibration", default="config/glove_calibration.yaml",
                        help="the glove user's calibration (with --glove)")
    return parser.parse_args(argv)


def hand_tracking_summary(path: Path, description) -> dict:
    """Tracking errors of the hand computed from a recording.

    Joint set-points: the plant's true hinge angle (``plant/state``) minus the latest
    ``setpoint``, for every independent joint [rad]. Fingertip set-points: the true
    fingertip (forward kinematics of the true hinge angles) minus the latest target, for
    every finger that has one [m]. Tensions from ``motor_states`` (the actuators' load
    cells).
    """
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    from node_support import stamp_seconds
    from node_support.core.bag import bag_file
    from ubhand_control.core.hand_kinematics import HandModel

    model = HandModel(description)
    truth, setpoints, tensions, gaps, last = [], [], [], 0, None
    with open(bag_file(path), "rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for _, channel, _, msg in reader.iter_decoded_messages(
                topics=["/plant/state", "/setpoint", "/motor_states"]):
            t = stamp_seconds(msg.header.stamp)
            if channel.topic == "/setpoint":
                setpoints.append((t, dict(zip(msg.name, msg.position))))
            elif channel.topic == "/plant/state":
                named = dict(zip(msg.name, msg.position))
                truth.append((t, np.array([named[n] for n in model.joint_names])))
            else:
                tensions.append(max(msg.effort))
                gaps += int(last is not None and abs(t - last - 1e-3) > 1e-6)
                last = t
    names = sorted(setpoints[0][1])
    fingertip = names[0].endswith(("_tip_x", "_tip_y", "_tip_z"))
    fingers = sorted({n[:-len("_tip_x")] for n in names}) if fingertip else []
    set_t = np.array([s[0] for s in setpoints])
    index = np.searchsorted(set_t, [t for t, _ in truth], side="right") - 1
    errors, labels = [], fingers if fingertip else model.joint_names
    for (t, q), i in zip(truth, index):
        if i < 0:
            continue
        target = setpoints[i][1]
        if fingertip:
            errors.append([np.linalg.norm(model.fingertip(f, q)[0] - [
                target[f"{f}_tip_{a}"] for a in "xyz"]) for f in fingers])
        else:
            errors.append(q - [target.get(n, 0.0) for n in model.joint_names])
    error = np.array(errors)
    valid_t = [t for (t, _), i in zip(truth, index) if i >= 0]
    per_label = np.sqrt(np.mean(error ** 2, axis=0))
    worst = int(np.argmax(per_label))
    return {"space": "fingertip" if fingertip else "joint", "count": len(labels),
            "duration": float(valid_t[-1] - valid_t[0]),
            "rms": float(np.sqrt(np.mean(error ** 2))), "max": float(np.max(np.abs(error))),
            "final": float(np.max(np.abs(error[-1]))), "worst": labels[worst],
            "worst_rms": float(per_label[worst]), "tension_max": float(max(tensions)),
            "gaps": gaps}


def _tracking_line(s: dict) -> str:
    if s["space"] == "joint":
        d = np.degrees
        return (f"joint tracking      {s['count']} joints: RMS {d(s['rms']):.2f} deg, max "
                f"{d(s['max']):.1f} deg, final {d(s['final']):.2f} deg (worst joint "
                f"{s['worst']}, RMS {d(s['worst_rms']):.2f} deg)")
    return (f"fingertip tracking  {s['count']} fingertips: RMS {1e3 * s['rms']:.2f} mm, max "
            f"{1e3 * s['max']:.1f} mm, final {1e3 * s['final']:.2f} mm (worst {s['worst']}, "
            f"RMS {1e3 * s['worst_rms']:.2f} mm)")


def _glove_source(args):
    """The glove node's parameters for ``--glove``, the emulator serving it (None for a
    recorded session) and the run's duration [s]: the session's, or two close-and-open
    cycles of the emulated hand."""
    from ubhand_control.core.glove import load_calibration, load_glove_csv
    from ubhand_control.glove_emulator import emulator_for, serve_pty

    calibration = load_calibration(args.calibration)
    parameters = {"calibration_file": str(args.calibration)}
    if args.glove != "emulated":
        times, _ = load_glove_csv(args.glove, calibration.sensors)
        parameters["csv_file"] = str(args.glove)
        return parameters, None, args.duration or float(times[-1]) + 0.5
    port, stop, thread = serve_pty(emulator_for(calibration))
    parameters["port"] = port
    return parameters, (stop, thread), args.duration or 4.0


def _stop(emulator) -> None:
    if emulator is not None:
        stop, thread = emulator
        stop.set()
        thread.join()


def main(argv=None) -> int:
    args = _parse(argv)
    start = start_demo(args, "glove" if args.glove else "hand")
    if start is None:
        return 2
    domain, config, params, output = start.domain, start.config, start.sections, start.output
    from ubhand_description.core.ub_hand import load_hand
    from ubhand_description.core.validation import ConfigError

    from ubhand_control.core.trajectory import load_trajectory
    from .lockstep_graph import LockstepGraph, configured_nodes

    emulator = None
    try:
        description = load_hand(params["plant"]["ros__parameters"].get("description_file")
                                or None)
        overrides = {"recorder": {"output": str(output)}}
        if args.mode:
            overrides["kinematics"] = {"mode": args.mode}
        if args.glove:
            overrides["glove"], emulator, duration = _glove_source(args)
            nodes = [n for n in configured_nodes(config) if n != "trajectory"] + ["glove"]
        else:
            trajectory_file = (args.trajectory
                               or params["trajectory"]["ros__parameters"]["trajectory_file"])
            trajectory = load_trajectory(trajectory_file)
            duration = args.duration or trajectory.duration
            overrides["trajectory"] = {"trajectory_file": str(trajectory_file)}
            if trajectory.channels[0].endswith(("_tip_x", "_tip_y", "_tip_z")):
                overrides["trajectory"]["frame_id"] = f"{description.name}_palm"
            nodes = None
        graph = LockstepGraph(config, nodes=nodes, overrides=overrides)
    except (ConfigError, KeyError, TypeError, RuntimeError) as error:
        _stop(emulator)
        print(f"error: {error}", file=sys.stderr)
        return 2
    source = f"the glove ({args.glove})" if args.glove else "the trajectory"
    print(f"UB Hand 3 graph, lockstep, set-points from {source}, ROS_DOMAIN_ID={domain} "
          f"(localhost only): {duration:.1f} s of simulated time ...", file=sys.stderr)
    try:
        run = run_graph(graph, duration)
    finally:
        _stop(emulator)
    s = hand_tracking_summary(output, description)
    print(f"""
UB Hand 3, lockstep simulation (sim board, 4-slot multiplexer): {s['duration']:.2f} s simulated in {run.wall:.1f} s wall ({s['duration'] / run.wall:.2f}x realtime)
  {_tracking_line(s)}
  tendon tension      largest {s['tension_max']:.1f} N of the {description.actuation['tendon_force_max']:.0f} N the actuators can pull
{run.report(output, s['gaps'])}""")
    return 0 if run.fault is None else 1


if __name__ == "__main__":
    sys.exit(main())
