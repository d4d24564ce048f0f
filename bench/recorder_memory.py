"""Where the recorder's memory goes: a RecorderNode fed serialized JointStates straight
into its write path (no middleware), RSS and the Python heap sampled as it goes.

    .venv/bin/python bench/recorder_memory.py [--messages 2000000] [--channels 12]
        [--chunk-size 262144] [--json FILE]

The MCAP writer keeps one chunk index per finished chunk (the file's summary, written at
close, needs them), so a recording's memory grows with its number of chunks; this prints
that growth beside the count of chunks and the Python heap that ``tracemalloc`` sees
(run once with and once without tracing: tracing itself costs memory).
"""
from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
import tracemalloc
from pathlib import Path


def _rss_mib() -> float:
    with open("/proc/self/status", encoding="ascii") as status:
        for line in status:
            if line.startswith("VmRSS"):
                return int(line.split()[1]) / 1024
    return float("nan")


def run(messages: int, channels: int, chunk_size: int, trace: bool) -> dict:
    import rclpy
    from mcap.reader import make_reader
    from rclpy.context import Context
    from rclpy.parameter import Parameter
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState

    from node_support.isolation import isolate
    from supervisor.nodes.recorder_node import RecorderNode

    isolate()
    context = Context()
    rclpy.init(context=context)
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "memory"
        node = RecorderNode(context=context, parameter_overrides=[
            Parameter("output", value=str(path)),
            Parameter("chunk_size", value=chunk_size)])
        topics = [f"/stream_{i}" for i in range(channels)]
        for topic in topics:
            node._subscribe(topic, "sensor_msgs/msg/JointState", [])
        n = 16                                   # a hand-sized JointState: 16 joints
        data = serialize_message(JointState(name=[f"joint_{i}" for i in range(n)],
                                            position=[0.1] * n, velocity=[0.2] * n,
                                            effort=[0.3] * n))
        if trace:
            tracemalloc.start()
        start_rss, start = _rss_mib(), time.perf_counter()
        for i in range(messages):
            node._write(topics[i % channels], data)
        heap = tracemalloc.get_traced_memory()[0] / 2 ** 20 if trace else None
        row = {"messages": messages, "channels": channels, "chunk_size": chunk_size,
               "message_bytes": len(data), "traced": trace,
               "rss_growth_mib": _rss_mib() - start_rss, "python_heap_growth_mib": heap,
               "messages_per_s": messages / (time.perf_counter() - start)}
        if trace:
            tracemalloc.stop()
        node.destroy_node()                      # closes the file: its summary is written
        with open(node.path, "rb") as stream:
            row["chunks"] = len(make_reader(stream).get_summary().chunk_indexes)
    rclpy.try_shutdown(context=context)
    return row


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--messages", type=int, default=2_000_000)
    parser.add_argument("--channels", type=int, default=12)
    parser.add_argument("--chunk-size", type=int, default=262144)
    parser.add_argument("--json", default=None)
    args = parser.parse_args(argv)
    if args.messages < 1 or args.channels < 1 or args.chunk_size < 4096:
        print("error: --messages and --channels must be >= 1 and --chunk-size >= 4096.",
              file=sys.stderr)
        return 2
    command = " ".join(["bench/recorder_memory.py"] + (argv if argv is not None
                                                        else sys.argv[1:]))
    rows = [run(args.messages, args.channels, args.chunk_size, trace) for trace in (False, True)]
    print(f"recorder memory ({command})")
    for row in rows:
        heap = ("" if row["python_heap_growth_mib"] is None
                else f", Python heap +{row['python_heap_growth_mib']:.2f} MiB (traced)")
        print(f"{row['messages']} messages of {row['message_bytes']} B on {row['channels']} "
              f"channels, {row['chunks']} chunks of {row['chunk_size']} B: RSS "
              f"+{row['rss_growth_mib']:.1f} MiB{heap}; {row['messages_per_s']:.0f} messages/s")
    if args.json:
        Path(args.json).write_text(json.dumps({"command": command, "runs": rows}, indent=2),
                                   encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
