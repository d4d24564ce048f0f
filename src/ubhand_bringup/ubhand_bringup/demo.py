"""The DLR joint demo: the whole graph in lockstep through a position and stiffness
trajectory, recorded to a bag, then summarised from the recording itself.

The plant runs a "reality" profile (Coulomb friction on the link, which the thesis's
model neglects), and the demo ends with the sim-to-real diagnosis of its own recording
against the nominal model: chosen on the first half, checked on the second.

Run ``dlr_demo`` (or ``make demo``) from the repository root.
"""
from __future__ import annotations

import argparse
import datetime
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from node_support.core.bag import bag_file

from node_support.isolation import isolate


def demo_arguments(prog: str, description: str, config: str) -> argparse.ArgumentParser:
    """The options every demo has: --config, --duration, --name."""
    parser = argparse.ArgumentParser(prog=prog, description=description)
    parser.add_argument("--config", default=config,
                        help="ros__parameters file of the graph (default: %(default)s)")
    parser.add_argument("--duration", type=float, default=None,
                        help="simulated seconds (default: the trajectory's length)")
    parser.add_argument("--out", "--name", dest="name", default=None,
                        help="the bag folder: a path, or a name for runs/<name> (default: "
                             "runs/<device>-<date-time>)")
    return parser


def checked_config(path: str) -> Path | None:
    """The parameters file, or None after saying it is missing and how to fix that."""
    config = Path(path)
    if config.is_file():
        return config
    print(f"error: {config}: parameters file not found. Fix: run from the repository root "
          f"or pass --config PATH.", file=sys.stderr)
    return None


def recording_path(name: str | None, prefix: str) -> Path:
    """The bag folder runs/<name>, named <prefix>-<date-time> by default."""
    stamp = datetime.datetime.now().strftime("%Y%m%d-%H%M%S")
    return Path("runs") / (name or f"{prefix}-{stamp}")


@dataclass(frozen=True)
class DemoStart:
    """What every demo starts from: this process's ROS domain, the parameters file, its
    sections and the bag folder to write."""

    domain: int
    config: Path
    sections: dict
    output: Path


def start_demo(args, prefix: str) -> DemoStart | None:
    """Isolate this process's graph (localhost, a domain of its own unless the user set
    one), check ``args.config`` and read it, and name the bag (``args.name``, else
    runs/<prefix>-<date-time>); None after saying what is missing."""
    import yaml

    domain = isolate(keep_user_domain=True)
    config = checked_config(args.config)
    if config is None:
        return None
    return DemoStart(domain, config, yaml.safe_load(config.read_text()) or {},
                     recording_path(args.name, prefix))


@dataclass(frozen=True)
class DemoRun:
    """What a demo run leaves besides its recording."""

    wall: float
    fault: object
    counts: dict
    step_times: np.ndarray
    late: int
    missed: int

    def report(self, output: Path, gaps: int) -> str:
        """The summary's timing, supervisor and recording lines."""
        fault = self.fault
        return f"""  loop timing         wall time per 1 ms step: p50 {1e3 * np.percentile(self.step_times, 50):.2f} ms, p99 {1e3 * np.percentile(self.step_times, 99):.2f} ms; late commands {self.late}, missed commands {self.missed}
  supervisor          {'outputs enabled, no fault' if fault is None else f'FAULT at {fault.time:.3f} s: {fault.source}: {fault.reason}'}
  recording           {output}/ ({bag_file(output).stat().st_size / 1e6:.1f} MB, {sum(self.counts.values())} messages on {len(self.counts)} topics, {gaps} gaps in motor_states)"""


def run_graph(graph, duration: float) -> DemoRun:
    """Run ``graph`` to ``duration`` simulated seconds, then close it (its recorder
    finishes the file)."""
    wall_start = time.perf_counter()
    try:
        graph.run_until(duration)
    finally:
        wall = time.perf_counter() - wall_start
        run = DemoRun(wall=wall, fault=graph.nodes["supervisor"].watchdog.fault,
                      counts=dict(graph.nodes["recorder"].counts),
                      step_times=np.array(graph.step_wall_times),
                      late=graph.plant.late_commands if "plant" in graph.nodes else 0,
                      missed=graph.nodes["daq_bridge"].counters["missed_commands"])
        graph.close()
    return run


def _parse(argv):
    parser = demo_arguments("dlr_demo", " ".join(__doc__.split("\n\n")[0].split()), "config/dlr_joint.yaml")
    parser.add_argument("--board", choices=("sim", "comedi-stub"), default="sim",
                        help="sim: the plant node behind the sim backend; comedi-stub: the "
                             "comedi backend on a comedilib stand-in built here with cc, "
                             "whose board is the same simulated plant (default: %(default)s)")
    parser.add_argument("--reality-friction", type=float, default=REALITY_FRICTION,
                        help="Coulomb friction on the link of the plant's reality profile "
                             "[N m]; 0 runs the nominal model (default: %(default)s)")
    parser.add_argument("--reality-file", default=None, metavar="FILE",
                        help="run the plant as this corrected model (the corrected.yaml a "
                             "diagnosis writes) instead of the reality profile, and diagnose "
                             "the recording against it: the fix fed back into the simulator")
    return parser.parse_args(argv)


REALITY_FRICTION = 0.03   # [N m]: a tenth of the link's peak torque in the demo's moves
CORRECTED = "corrected.yaml"   # beside the diagnosis: the nominal plus the effects found
SETTLE = 0.5              # [s]: the start-up (outputs enabled, pretension reached) is not data


def reality_check(recording: Path, split: float | None = None, model=None
                  ) -> tuple[dict, Path]:
    """The sim-to-real diagnosis of a DLR recording against ``model`` (default the
    nominal dlr_joint; a corrected model of :mod:`tendon_sim.gap.export`): fitted on
    [SETTLE, split), checked on [split, end]; written beside the recording, with the
    corrected model it leads to (``corrected.yaml``, the plant's ``reality_file``)."""
    from tendon_sim.gap.data import load_mcap
    from tendon_sim.gap.diagnose import diagnose
    from tendon_sim.gap.export import exported, write_export
    from tendon_sim.gap.models import DLR_JOINT
    from tendon_sim.gap.report import write_diagnosis

    model = model or DLR_JOINT
    run = load_mcap(recording, [*model.outputs, *model.inputs], model.recording)
    split = split if split is not None else 0.5 * (SETTLE + run.t[-1])
    series = {}
    result = diagnose(model, run.window(SETTLE, split), run.window(split, run.t[-1] + 1.0),
                      series=series, jobs=2)
    result["windows"] = {"train": [SETTLE, split], "holdout": [split, float(run.t[-1])]}
    out = recording.with_name(recording.name + "-diagnosis")
    write_diagnosis(result, series, out)
    if "library" in result:
        write_export(exported(result, model), out / CORRECTED)
    return result, out


def _comedi_stub_setup(config: Path, directory: Path, plant_overrides: dict):
    """Build the comedilib stand-in in ``directory``, back it with the config's plant
    (with ``plant_overrides``), and return the board and the bridge's overrides."""
    from daq_bridge import stub
    from tendon_sim.nodes.plant_node import board_from_params_file

    stand_in = stub.Stub(stub.build(directory))
    device = directory / "comedi0"
    device.touch()
    board = board_from_params_file(config, plant_overrides)
    stand_in.attach(board)
    return stand_in, board, {"backend": "comedi", "device": str(device),
                             "comedi_library": stand_in.path}


def tracking_summary(path: Path, params, settle: float = 0.5) -> dict:
    """Tracking errors computed from a recording of the DLR graph.

    Position: measured theta (``motor_states``) minus the latest ``setpoint`` theta.
    Stiffness: eq. (5.8) on the measured positions against the commanded stiffness after
    the slack-free floor of eq. (5.31). ``final`` values average the last ``settle`` s.
    """
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    from node_support import stamp_seconds
    from ubhand_description.models.dlr_joint import stiffness as model_stiffness
    from ubhand_control.core.dlr_inverse import minimum_stiffness

    measured, setpoints = [], []
    with open(bag_file(path), "rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for _, channel, _, msg in reader.iter_decoded_messages(
                topics=["/motor_states", "/setpoint"]):
            t = stamp_seconds(msg.header.stamp)
            (measured if channel.topic == "/motor_states" else setpoints).append(
                (t, *msg.position))
    measured, setpoints = np.array(measured), np.array(setpoints)
    index = np.searchsorted(setpoints[:, 0], measured[:, 0], side="right") - 1
    valid = index >= 0
    t, theta, alpha, beta = measured[valid].T
    theta_d = setpoints[index[valid], 1]
    floor = minimum_stiffness(params.params, params.limits.stiffness_threshold)
    s_d = np.maximum(setpoints[index[valid], 2], floor)
    s = np.array([model_stiffness(a, b, c, params.params) for a, b, c in zip(theta, alpha, beta)])
    e_theta, e_s = theta - theta_d, (s - s_d) / s_d
    tail = t >= t[-1] - settle
    return {"samples": int(valid.sum()), "duration": float(t[-1] - t[0]),
            "theta_rms": float(np.sqrt(np.mean(e_theta ** 2))),
            "theta_max": float(np.max(np.abs(e_theta))),
            "theta_final": float(np.mean(np.abs(e_theta[tail]))),
            "stiffness_rms": float(np.sqrt(np.mean(e_s ** 2))),
            "stiffness_final": float(np.mean(np.abs(e_s[tail]))),
            "gaps": sample_gaps(measured[:, 0])}



def _read_streams(path: Path) -> dict[str, tuple[np.ndarray, list[str], dict]]:
    """Per topic of ``motor_states`` and ``setpoint``: stamps [s], the names (of the
    first message) and each field as an array (messages x names)."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    from node_support import stamp_seconds

    rows: dict[str, list] = {"/motor_states": [], "/setpoint": []}
    with open(bag_file(path), "rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for _, channel, _, msg in reader.iter_decoded_messages(topics=list(rows)):
            rows[channel.topic].append(msg)
    streams = {}
    for topic, messages in rows.items():
        if not messages:
            continue
        names = list(messages[0].name)
        same = [m for m in messages if list(m.name) == names]
        fields = {f: np.array([list(getattr(m, f)) for m in same])
                  for f in ("position", "effort") if len(getattr(same[0], f)) == len(names)}
        streams[topic[1:]] = (np.array([stamp_seconds(m.header.stamp) for m in same]), names,
                              fields)
    return streams


def sample_gaps(stamps: np.ndarray) -> int:
    """How many intervals between consecutive 1 ms readings (stamps [s], shape (m,))
    are not 1 ms."""
    return int(np.sum(np.abs(np.diff(stamps) - 1e-3) > 1e-6))


def rig_summary(path: Path, settle: float = 0.5) -> tuple[dict, list[str]]:
    """The tendon rig: the load-side tension T_out (``motor_states`` effort of
    ``x_load``) against the ``tension`` set-point (the latest at each sample)."""
    streams = _read_streams(path)
    t, names, fields = streams["motor_states"]
    t_set, set_names, set_fields = streams["setpoint"]
    index = np.searchsorted(t_set, t, side="right") - 1
    valid = index >= 0
    t_out = fields["effort"][valid, names.index("x_load")]
    target = set_fields["position"][index[valid], set_names.index("tension")]
    error, tail = t_out - target, t[valid] >= t[valid][-1] - settle
    summary = {"duration": float(t[-1] - t[0]), "gaps": sample_gaps(t)}
    return summary, [
        f"  tension tracking    T_out against the set-point: RMS {np.sqrt(np.mean(error ** 2)):.3f} N, "
        f"max {np.max(np.abs(error)):.3f} N, final {np.mean(np.abs(error[tail])):.4f} N"]


def pendulum_summary(path: Path, caught: float = 0.2, settle: float = 0.5
                     ) -> tuple[dict, list[str]]:
    """The rotary pendulum (theta = 0 upright): when it was caught (from then on within
    ``caught`` rad of upright, to the end) and its final angle; the arm's excursion."""
    t, names, fields = _read_streams(path)["motor_states"]
    theta = np.angle(np.exp(1j * fields["position"][:, names.index("theta")]))
    alpha = fields["position"][:, names.index("alpha")]
    outside = np.flatnonzero(np.abs(theta) >= caught)
    if outside.size == 0:
        caught_at = f"upright throughout (within {caught} rad)"
    elif outside[-1] + 1 < len(t):
        caught_at = f"caught at {t[outside[-1] + 1] - t[0]:.2f} s (within {caught} rad from then on)"
    else:
        caught_at = f"not caught (|theta| {abs(theta[-1]):.2f} rad at the end)"
    tail = t >= t[-1] - settle
    summary = {"duration": float(t[-1] - t[0]), "gaps": sample_gaps(t)}
    return summary, [
        f"  pendulum            {caught_at}; final |theta| {np.mean(np.abs(theta[tail])):.4f} rad",
        f"  arm                 largest |alpha| {np.max(np.abs(alpha)):.2f} rad"]


def dlr_summary(path: Path) -> tuple[dict, list[str]]:
    """The DLR joint: :func:`tracking_summary` as summary lines."""
    from ubhand_description.core.dlr_joint import load_dlr_joint

    summary = tracking_summary(path, load_dlr_joint())
    return summary, [
        f"  position tracking   RMS {1e3 * summary['theta_rms']:.2f} mrad, max {1e3 * summary['theta_max']:.1f} mrad, final {1e3 * summary['theta_final']:.3f} mrad",
        f"  stiffness tracking  RMS {100 * summary['stiffness_rms']:.2f} %, final {100 * summary['stiffness_final']:.3f} % of the commanded stiffness"]


SUMMARIES = {"dlr_joint": dlr_summary, "tendon_rig": rig_summary, "pendulum": pendulum_summary}
TITLES = {"dlr_joint": "DLR antagonistic joint", "tendon_rig": "tendon-sheath rig",
          "pendulum": "rotary inverted pendulum"}

def main(argv=None) -> int:
    args = _parse(argv)
    start = start_demo(args, "dlr")
    if start is None:
        return 2
    domain, config, sections, output = start.domain, start.config, start.sections, start.output
    from ubhand_control.core.trajectory import load_trajectory
    from ubhand_description.core.validation import ConfigError

    from .lockstep_graph import LockstepGraph, configured_nodes

    try:
        traj_file = sections["trajectory"]["ros__parameters"]["trajectory_file"]
        device = sections.get("plant", {}).get("ros__parameters", {}).get("device", "dlr_joint")
        if device not in SUMMARIES:
            raise ConfigError(f"{config}: plant device {device!r} has no demo summary here "
                              f"(devices: {', '.join(SUMMARIES)}). Fix: use hand_demo for "
                              f"ub_hand.")
        duration = args.duration or load_trajectory(traj_file).duration
        overrides = {"recorder": {"output": str(output)}}
        corrected = None
        if args.reality_file:
            from tendon_sim.gap.export import corrected_model

            corrected = corrected_model(args.reality_file)
            overrides["plant"] = {"reality_file": args.reality_file}
        reality = args.reality_friction > 0.0 and device == "dlr_joint" and not corrected
        if reality:
            overrides["plant"] = {"reality": "link_friction",
                                  "reality_friction": args.reality_friction}
        options = {}
        if args.board == "comedi-stub":
            # Beside the bag, as the diagnosis is: the stand-in library and its device file.
            stand_in, board, overrides["daq_bridge"] = _comedi_stub_setup(
                config, output.with_name(output.name + "-comedi-stub"),
                overrides.pop("plant", {}))
            options = {"board": board,
                       "nodes": [n for n in configured_nodes(config) if n != "plant"]}
        graph = LockstepGraph(config, overrides=overrides, **options)
    except (ConfigError, KeyError, TypeError, RuntimeError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    print(f"{TITLES[device]} graph, lockstep, board {args.board}, ROS_DOMAIN_ID={domain} (localhost only): "
          f"{duration:.1f} s of simulated time ...", file=sys.stderr)
    run = run_graph(graph, duration)
    summary, lines = SUMMARIES[device](output)
    print(f"""
{TITLES[device]}, lockstep simulation ({args.board} board): {summary['duration']:.2f} s simulated in {run.wall:.1f} s wall ({summary['duration'] / run.wall:.2f}x realtime)
""" + "\n".join(lines) + f"""
{run.report(output, summary['gaps'])}""")
    if device != "dlr_joint":
        print("  diagnosis           (the demo's sim-to-real check is the DLR joint's)")
    elif run.fault is None:
        print("sim-to-real diagnosis of the recording against the "
              + ("corrected" if corrected else "nominal") + " model ...", file=sys.stderr)
        diagnosis, folder = reality_check(output, model=corrected)
        verdict = diagnosis["verdict"]
        train, holdout = diagnosis["windows"]["train"], diagnosis["windows"]["holdout"]
        roles = diagnosis["roles"]
        found = ("none" if verdict["effect"] == "none" else
                 f"{verdict['effect']} at the {verdict['location']} ("
                 + ", ".join(f"{k} = {v:.4f}" for k, v in verdict["params"].items())
                 + f"), closes {100 * verdict['gap_closed']:.0f} % of the holdout gap"
                 + ("" if verdict["confirmed"] else " (not confirmed)"))
        profile = (f"the corrected model {args.reality_file}, diagnosed against itself"
                   if corrected else
                   f"Coulomb friction {args.reality_friction:.3f} N m on the link"
                   if reality else "none (the nominal model)")
        print(f"""  reality profile     {profile}
  diagnosis           fitted on {train[0]:.2f}-{train[1]:.2f} s but {100 * roles['validation_share']:.0f} % of it in {roles['validation_block']} s blocks, chosen on those, checked on {holdout[0]:.2f}-{holdout[1]:.2f} s: {found}
  report              {folder / 'report.html'}""")
        if (folder / CORRECTED).is_file():
            print(f"  corrected model     {folder / CORRECTED} (the simulator with the effects "
                  f"found: dlr_demo --reality-file {folder / CORRECTED})")
    return 0 if run.fault is None else 1


if __name__ == "__main__":
    sys.exit(main())
