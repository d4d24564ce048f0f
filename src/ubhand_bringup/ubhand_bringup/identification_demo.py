"""The identification of the DLR joint's elastic element (thesis 5.6): the pull-up run of
Fig. 5.9 in lockstep, recorded; the offline fit of the recording (5.6.1) and the online
estimates the graph published while it ran (5.6.2), against the simulated element.

The graph is ``config/dlr_pull_up.yaml``: the joint standing vertical, the alpha motor
lifting the link against gravity on a PD servo, the beta element slack, and the
``element_identification`` node publishing ``element_estimate``. The summary gives k, b,
gamma of each estimate with its error against the plant's element (Table 5.3's values)
and Table 5.2's for comparison; the plot (the force and the fitted model, as Fig. 5.10;
the online estimates over time, as Fig. 5.12) goes beside the bag.
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from node_support.core.bag import bag_file

from .demo import demo_arguments, run_graph, sample_gaps, start_demo

SPREADS = {"k": 0.10, "b": 0.10, "gamma": 0.01}      # Table 5.2's percent errors
OFFLINE = (("both", "offline, both loads"), ("joint", "offline, link side"),
           ("motor", "offline, motor side"))


def _parse(argv):
    parser = demo_arguments("identification_demo", " ".join(__doc__.split("\n\n")[0].split()),
                            "config/dlr_pull_up.yaml")
    return parser.parse_args(argv)


def read_estimates(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """Stamps [s] and the estimates (k, b, gamma, eps_0), shape (m, 4), of the
    recording's ``element_estimate``."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    from node_support import stamp_seconds

    stamps, values = [], []
    with open(bag_file(path), "rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for _, _, _, msg in reader.iter_decoded_messages(topics=["/element_estimate"]):
            named = dict(zip(msg.name, msg.position))
            stamps.append(stamp_seconds(msg.header.stamp))
            values.append([named[n] for n in ("k", "b", "gamma", "eps_0")])
    return np.array(stamps), np.array(values).reshape(-1, 4)


def _row(label: str, values, truth) -> str:
    cells = [f"{v:9.3f} ({100 * (v / t - 1):+6.1f} %)" for v, t in zip(values, truth)]
    within = all(abs(v / t - 1) <= s for v, t, s in zip(values, truth, SPREADS.values()))
    return f"  {label:<20}" + "  ".join(cells) + ("   within Table 5.2's spread" if within
                                                   else "")


def _plot(path: Path, run: tuple, params, estimate, online) -> None:
    """The run (:func:`ubhand_control.identify.read_pull_up`'s arrays) with the offline
    ``estimate`` and the ``online`` estimates, as a PNG at ``path``."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib import pyplot as plt

    from ubhand_control.core.identification import compression, motor_side_load, smooth

    t, theta, alpha, torque = run
    torque = torque.copy()
    torque[0] = torque[1]
    force = motor_side_load(t, alpha, torque, params, 81)
    eps = compression(theta, alpha, params)
    z = np.maximum(estimate.gamma * eps - estimate.eps_0, 0.0)
    model = smooth(estimate.k * np.expm1(z) + estimate.b * np.gradient(eps, t) * np.exp(z), 81)
    figure, axes = plt.subplots(3, 1, figsize=(9, 9), sharex=True)
    axes[0].plot(t, force, label="read at the motor (smoothed)")
    axes[0].plot(t, model, "--", label="model, offline estimate (both loads)")
    axes[0].set_ylabel("element force [N]")
    axes[0].legend()
    axes[1].plot(t, model - force)
    axes[1].set_ylabel("model - read [N]")
    stamps, values = online
    for index, (name, true) in enumerate((("k", params.k), ("b", params.b),
                                          ("gamma", params.gamma))):
        axes[2].plot(stamps, 100 * (values[:, index] / true - 1), label=name)
    axes[2].axhline(0.0, color="k", linewidth=0.5)
    axes[2].set_ylabel("online estimate - element [%]")
    axes[2].set_xlabel("t [s]")
    axes[2].legend()
    figure.tight_layout()
    figure.savefig(path, dpi=100)
    plt.close(figure)


def main(argv=None) -> int:
    args = _parse(argv)
    start = start_demo(args, "identification")
    if start is None:
        return 2
    domain, config, sections, output = start.domain, start.config, start.sections, start.output
    from ubhand_control.core.trajectory import load_trajectory
    from ubhand_control.identify import identify_pull_up, load_pull_up
    from ubhand_description.core.dlr_joint import load_dlr_joint
    from ubhand_description.core.validation import ConfigError

    from .lockstep_graph import LockstepGraph

    try:
        description = load_dlr_joint(
            sections["plant"]["ros__parameters"].get("description_file") or None)
        if "element_identification" not in sections:
            raise ConfigError(f"{config}: no element_identification section; the demo shows "
                              f"its online estimates. Fix: use config/dlr_pull_up.yaml.")
        duration = args.duration or load_trajectory(
            sections["trajectory"]["ros__parameters"]["trajectory_file"]).duration
        graph = LockstepGraph(config, overrides={"recorder": {"output": str(output)}})
    except (ConfigError, KeyError, TypeError, RuntimeError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    print(f"DLR joint identification graph, lockstep, ROS_DOMAIN_ID={domain} (localhost "
          f"only): {duration:.1f} s of simulated time ...", file=sys.stderr)
    run = run_graph(graph, duration)
    plant, table = description.params, description.params_offline
    truth = (plant.k, plant.b, plant.gamma)
    lines = [_row("Table 5.2 (offline)", (table.k, table.b, table.gamma), truth)]
    estimates, samples = {}, 0
    try:
        recorded, unread = load_pull_up(output), ""   # read once: the fits and the plot
    except ValueError as error:
        recorded, unread = None, str(error)
    for load, label in OFFLINE:
        try:
            if recorded is None:
                raise ValueError(unread)
            estimates[load], samples = identify_pull_up(recorded, plant, load,
                                                        source=str(output))
            e = estimates[load]
            lines.append(_row(label, (e.k, e.b, e.gamma), truth))
        except ValueError as error:
            lines.append(f"  {label:<20} not identified: {error}")
    online = read_estimates(output)
    if len(online[0]):
        k, b, gamma, _ = online[1][-1]
        lines.append(_row("online (5.6.2), end", (k, b, gamma), truth))
    else:
        lines.append(f"  {'online (5.6.2)':<20}no estimate: it starts 1 s after the outputs "
                     f"are enabled")
    plot = output.with_name(output.name + "-identification") / "identification.png"
    if "both" in estimates and len(online[0]):
        plot.parent.mkdir(parents=True, exist_ok=True)
        _plot(plot, recorded, plant, estimates["both"], online)
    settings = sections["element_identification"].get("ros__parameters", {})
    initial = settings.get("initial")
    start = (f"from k {initial[0]}, b {initial[1]}, gamma {initial[2]}" if initial
             else "from Table 5.2's values")
    method = settings.get("method", "two_stage")
    gaps = sample_gaps(recorded[0]) if recorded is not None else 0
    print(f"""
DLR joint identification (thesis 5.6), lockstep simulation: {duration:.2f} s simulated in {run.wall:.1f} s wall ({duration / run.wall:.2f}x realtime)
  simulated element   k {plant.k} N, b {plant.b} N s/m, gamma {plant.gamma} 1/m (Table 5.3); errors against it
                            k [N]               b [N s/m]           gamma [1/m]
""" + "\n".join(lines) + f"""
  offline fits        {samples} samples of motor_states and motor_command, the first second left out
  online              {method}, {start}, learning {settings.get('start', 1.0)} s after the enable: {len(online[0])} estimates on element_estimate
{run.report(output, gaps)}
  plot                {plot if plot.is_file() else 'none (no estimate to plot)'}""")
    return 0 if run.fault is None else 1


if __name__ == "__main__":
    sys.exit(main())
