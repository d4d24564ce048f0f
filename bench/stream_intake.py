"""What the supervisor pays to take a stream message: rclpy's message object against
the wire bytes decoded by ``node_support.core.cdr.JointStateDecoder``.

    .venv/bin/python bench/stream_intake.py [--rounds 3] [--seconds 10] [--json FILE]

Two processes on this machine, in a domain of their own (localhost only): one publishes
the supervisor's four streams as the hand graph carries them (16 names, three fields of
16 values; two at 1 kHz, two at 250 Hz, best effort), the other takes them on rclpy's
events executor, each message either as a ``JointState`` whose fields it turns into
tuples (what the supervisor's checks read) or as bytes decoded to the same tuples. The
rounds alternate between the two, so that both see the same machine; each prints the
reader process's CPU time per message taken [us] and per second [cores], and the pooled
medians their ratio. Everything the process spends counts: Fast DDS's receive
threads, the executor, the conversion.

A benchmark, not a test: the figures go to docs/benchmarks.md with this command.
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time

import numpy as np

WAYS = ("message", "bytes")
STREAMS = (("motor_states", 1), ("motor_command", 1), ("actuator_setpoint", 4),
           ("setpoint", 4))          # (topic, published every so many ms)
NAMES = [f"tendon_{k:02d}" for k in range(16)]
SETTLE = 2.0                         # [s] discovery, before either side measures


def _qos(depth: int):
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    return QoSProfile(depth=depth, history=HistoryPolicy.KEEP_LAST,
                      reliability=ReliabilityPolicy.BEST_EFFORT)


def publish(seconds: float) -> None:
    """Publish the streams on 1 ms absolute deadlines for ``seconds`` after SETTLE."""
    import rclpy
    from rclpy.node import Node
    from sensor_msgs.msg import JointState

    rclpy.init()
    node = Node("stream_intake_publisher")
    publishers = [(node.create_publisher(JointState, topic, _qos(1)), every)
                  for topic, every in STREAMS]
    message = JointState(name=NAMES, position=[0.1] * 16, velocity=[0.0] * 16,
                         effort=[10.0] * 16)
    time.sleep(SETTLE)
    start = time.monotonic()
    tick = 0
    while time.monotonic() - start < seconds + SETTLE:
        tick += 1
        for publisher, every in publishers:
            if tick % every == 0:
                publisher.publish(message)
        time.sleep(max(0.0, start + tick * 1e-3 - time.monotonic()))
    node.destroy_node()
    rclpy.shutdown()


def take(way: str, seconds: float) -> dict:
    """Take the streams ``way`` for ``seconds`` after SETTLE; the reader's CPU."""
    import rclpy
    from rclpy.experimental import EventsExecutor
    from rclpy.node import Node
    from sensor_msgs.msg import JointState

    from node_support.core.cdr import JointStateDecoder

    rclpy.init()
    node = Node("stream_intake_reader")
    taken = [0]

    def as_message(message):
        taken[0] += 1
        return (tuple(message.name), tuple(message.position), tuple(message.velocity),
                tuple(message.effort))

    for topic, _ in STREAMS:
        if way == "message":
            node.create_subscription(JointState, topic, as_message, _qos(200))
        else:
            decoder = JointStateDecoder()

            def as_bytes(data, decoder=decoder):
                taken[0] += 1
                return decoder.decode(data)
            node.create_subscription(JointState, topic, as_bytes, _qos(200), raw=True)
    executor = EventsExecutor()
    executor.add_node(node)
    start = time.monotonic()
    begin = None
    while (now := time.monotonic()) - start < seconds + 2 * SETTLE:
        executor.spin_once(timeout_sec=0.05)
        if begin is None and now - start >= 1.5 * SETTLE:
            begin = (now, time.process_time(), taken[0])
    end = (time.monotonic(), time.process_time(), taken[0])
    executor.remove_node(node)
    node.destroy_node()
    rclpy.shutdown()
    wall, cpu, messages = (b - a for a, b in zip(begin, end))
    return {"way": way, "messages_per_s": messages / wall, "cores": cpu / wall,
            "us_per_message": 1e6 * cpu / max(messages, 1)}


def round_of(way: str, seconds: float) -> dict:
    """One round: a publisher process and a reader process."""
    here = [sys.executable, __file__, "--seconds", str(seconds)]
    publisher = subprocess.Popen(here + ["--publish"])
    try:
        reader = subprocess.run(here + ["--take", way], capture_output=True, text=True,
                                timeout=seconds + 60, check=True)
    finally:
        publisher.terminate()
        publisher.wait(timeout=20)
    return json.loads(reader.stdout)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=3, help="rounds of each way")
    parser.add_argument("--seconds", type=float, default=10.0, help="measured per round")
    parser.add_argument("--json", help="write the figures here too")
    parser.add_argument("--publish", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--take", choices=WAYS, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.publish:
        publish(args.seconds)
        return
    if args.take:
        print(json.dumps(take(args.take, args.seconds)))
        return
    from node_support.isolation import isolate
    domain = isolate(seed=int(time.time()))
    command = "bench/stream_intake.py " + " ".join(sys.argv[1:])
    rounds = []
    for index in range(args.rounds):
        for way in WAYS:
            result = round_of(way, args.seconds)
            rounds.append(result)
            print(f"round {index + 1}, as {way:7s}: {result['us_per_message']:6.1f} us a "
                  f"message, {result['cores']:.3f} cores, {result['messages_per_s']:.0f} "
                  f"messages/s")
    medians = {way: float(np.median([r["us_per_message"] for r in rounds if r["way"] == way]))
               for way in WAYS}
    print(f"stream intake ({command}; ROS_DOMAIN_ID={domain}): median us a message taken "
          f"as a message {medians['message']:.1f}, as bytes decoded {medians['bytes']:.1f}, "
          f"ratio {medians['bytes'] / medians['message']:.2f}")
    if args.json:
        with open(args.json, "w") as handle:
            json.dump({"command": command, "rounds": rounds, "median_us": medians}, handle,
                      indent=1)


if __name__ == "__main__":
    main()
