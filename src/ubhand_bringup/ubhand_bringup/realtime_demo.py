"""A device's graph in realtime: ``demo DEVICE --realtime``.

The graph runs as it is deployed, through ``scripts/dlr_graph.sh --mode realtime`` (the
1 ms chain as one loop in one process, every other task a process of its own, this run's
own ROS domain, localhost discovery), for ``--duration`` wall seconds after it started;
then the device's summary is computed from the recording as in lockstep, with what
realtime adds: how many readings a second the chain kept, the gaps in them, and whether
the supervisor kept the outputs enabled. On this 2-core machine the chain does not hold
1 kHz (docs/benchmarks.md), which the summary shows.
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np

from node_support.core.bag import bag_file

SCRIPT = Path("scripts/dlr_graph.sh")     # from the repository root, as the configs
STARTUP = 8.0           # [s]: start-up before the first reading (measured: 8 s on 2 busy cores)


def _realtime_record(path: Path) -> tuple[np.ndarray, list[bool], str]:
    """From a recording, in one pass: the stamps [s] of ``motor_states`` (sorted), the
    supervisor's ``enable`` announcements in order, and the first reason it gave for a
    fault on ``diagnostics`` ('' if none)."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    from node_support import stamp_seconds

    stamps, enables, reason = [], [], ""
    with open(bag_file(path), "rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for _, channel, _, msg in reader.iter_decoded_messages(
                topics=["/motor_states", "/enable", "/diagnostics"]):
            if channel.topic == "/motor_states":
                stamps.append(stamp_seconds(msg.header.stamp))
            elif channel.topic == "/enable":
                enables.append(msg.data)
            elif not reason:
                reason = next((status.message for status in msg.status
                               if status.name.startswith("supervisor")
                               and status.level >= 2), "")
    return np.sort(stamps), enables, reason


def run(device: str, config: str, duration: float | None, output: Path) -> int:
    """Run ``config``'s graph in realtime for ``duration`` wall seconds (default: its
    trajectory's length and the start-up), print the summary; 0 when the outputs stayed
    enabled, 1 after a fault, 2 when it could not start."""
    import yaml

    from ubhand_control.core.trajectory import load_trajectory

    from .demo import SUMMARIES, TITLES

    if not SCRIPT.is_file() or not Path(config).is_file():
        print(f"error: --realtime runs {SCRIPT} on {config}; one of them is not here. Fix: "
              f"run from the repository root.", file=sys.stderr)
        return 2
    sections = yaml.safe_load(Path(config).read_text(encoding="utf-8"))
    if duration is None:
        duration = STARTUP + load_trajectory(
            sections["trajectory"]["ros__parameters"]["trajectory_file"]).duration
    if output.exists():
        print(f"error: {output} exists. Fix: give another --out.", file=sys.stderr)
        return 2
    command = ["bash", str(SCRIPT), "--mode", "realtime", "--config", config,
               "--duration", f"{duration:g}", "--output", str(output)]
    print(f"{' '.join(command)}", file=sys.stderr)
    env = {k: v for k, v in os.environ.items() if k != "ROS_DOMAIN_ID"}   # one of its own
    process = subprocess.Popen(command, env=env)
    try:
        process.wait()
    except KeyboardInterrupt:
        process.send_signal(signal.SIGINT)
        process.wait()
    if process.returncode != 0 or not output.exists():
        print(f"error: the graph script ended with {process.returncode} and no recording "
              f"at {output}.", file=sys.stderr)
        return 2
    stamps, enables, reason = _realtime_record(output)
    if len(stamps) < 100:
        print(f"error: {len(stamps)} readings recorded in {duration:g} s: the chain started "
              f"too late for a summary. Fix: a longer --duration (start-up here: some "
              f"{STARTUP:g} s).", file=sys.stderr)
        return 2
    device_kind = sections.get("plant", {}).get("ros__parameters", {}).get("device",
                                                                           "dlr_joint")
    if device_kind == "ub_hand":
        from ubhand_description.core.ub_hand import load_hand

        from .hand_demo import _tracking_line, hand_tracking_summary

        summary = hand_tracking_summary(output, load_hand(
            sections["plant"]["ros__parameters"].get("description_file") or None))
        title, lines = "UB Hand 3", [f"  {_tracking_line(summary)}"]
    else:
        summary, lines = SUMMARIES[device_kind](output)
        title = TITLES[device_kind]
    span = stamps[-1] - stamps[0]
    gaps = int(np.sum(np.diff(stamps) > 1.5e-3))
    faulted = bool(enables) and not enables[-1]
    supervisor = ("outputs enabled to the end" if enables and enables[-1] else
                  f"outputs disabled: {reason or 'a fault'}" if enables else
                  "never enabled the outputs")
    print(f"""
{title}, realtime ({device}): {span:.1f} s of readings in {duration:g} s of wall time
""" + "\n".join(lines) + f"""
  realtime            {len(stamps) / max(span, 1e-9):.0f} readings a second (1000 asked), {gaps} gaps over 1.5 ms
  supervisor          {supervisor}
  recording           {output}/""")
    return 1 if faulted or not enables else 0

