"""A careless user against the DLR graph of ``scripts/dlr_graph.sh`` in lockstep.

    .venv/bin/python bench/foreign_enable.py [--duration 3]

Starts the graph node by node (its own ROS domain, localhost only), and from this
process, on the graph's simulated clock: at 1.0 s a NaN set-point (the supervisor latches
a fault and the outputs go to the safe state), at 1.2 s ``enable: true`` on ``enable``, then
for 1 s a verdict "enabled" with a token of its own on ``supervisor/heartbeat`` every
time this process wakes up. When the graph has stopped it reads the recording: every
change of ``enable`` and every DAC write after the fault, by its codes. The safe state of
the DLR joint is each motor's least pretension; what the DAC wrote while the graph
controlled is printed beside it.

A check, not a test: it prints the figures and the command that gave them.
"""
from __future__ import annotations

import argparse
import collections
import math
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
FAULT_AT, ENABLE_AT, FORGE_FOR = 1.0, 1.2, 1.0       # [s] simulated


def meddle(node, clock, until_wall: float) -> list[str]:
    """Publish the fault, the foreign enable and the forged verdicts; what was done."""
    import rclpy
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Bool, Header

    from node_support import latched_qos, setpoint_qos, stream_qos
    from node_support.core.verdicts import new_token, verdict_frame

    setpoints = node.create_publisher(JointState, "setpoint", setpoint_qos(True))
    enable = node.create_publisher(Bool, "enable", latched_qos())
    verdicts = node.create_publisher(Header, "supervisor/heartbeat",
                                     stream_qos(True, writer=True))
    done, forged = [], 0
    while time.monotonic() < until_wall:
        rclpy.spin_once(node, timeout_sec=0.01)
        t = clock[0]
        if not done and t > FAULT_AT:
            setpoints.publish(JointState(name=["theta", "stiffness"],
                                         position=[math.nan, 100.0], velocity=[0.0, 0.0]))
            done.append(f"NaN set-point at t = {t:.3f} s")
        elif len(done) == 1 and t > ENABLE_AT:
            enable.publish(Bool(data=True))
            done.append(f"enable: true at t = {t:.3f} s")
        elif len(done) == 2:
            verdicts.publish(Header(stamp=node.get_clock().now().to_msg(),
                                    frame_id=verdict_frame(True, new_token())))
            forged += 1
            if t > ENABLE_AT + FORGE_FOR:
                done.append(f"{forged} forged verdicts 'enabled <token>' until t = {t:.3f} s")
                break
    return done


def read(bag: Path) -> dict:
    from mcap_ros2.reader import read_ros2_messages

    from node_support.core.bag import bag_file

    dac, enable = [], []
    for m in read_ros2_messages(str(bag_file(bag)), topics=["/board/dac", "/enable"]):
        if m.channel.topic == "/board/dac":
            dac.append((m.log_time_ns * 1e-9, tuple(m.ros_msg.data[:2])))
        else:
            enable.append((round(m.log_time_ns * 1e-9, 3), m.ros_msg.data))
    return {"dac": dac, "enable": enable}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--duration", type=float, default=3.0, help="simulated seconds")
    args = parser.parse_args(argv)
    from node_support.isolation import isolate

    domain = isolate(seed=int(time.time()))
    output = ROOT / "runs" / time.strftime("foreign-enable-%Y%m%d-%H%M%S")
    command = ["bash", str(ROOT / "scripts" / "dlr_graph.sh"), "--mode", "lockstep",
               "--duration", str(args.duration), "--output", str(output)]
    import rclpy
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    from rosgraph_msgs.msg import Clock

    process = subprocess.Popen(command, cwd=ROOT, stdout=subprocess.DEVNULL,
                               stderr=subprocess.PIPE, text=True)
    rclpy.init()
    node = Node("careless_user", parameter_overrides=[Parameter("use_sim_time", value=True)])
    clock = [0.0]
    node.create_subscription(Clock, "/clock", lambda m: clock.__setitem__(
        0, m.clock.sec + 1e-9 * m.clock.nanosec), 10)
    try:
        done = meddle(node, clock, time.monotonic() + 600.0)
        _, stderr = process.communicate(timeout=600)
    finally:
        if process.poll() is None:
            process.terminate()
            process.wait(30)
        node.destroy_node()
        rclpy.shutdown()
    recording = read(output)
    after = collections.Counter(c for t, c in recording["dac"] if t > FAULT_AT + 0.003)
    before = collections.Counter(c for t, c in recording["dac"] if 0.5 < t < FAULT_AT)
    print(f"$ .venv/bin/python bench/foreign_enable.py --duration {args.duration:g}"
          f"   (ROS_DOMAIN_ID={domain}, graph exit {process.returncode})")
    for line in done:
        print(f"  {line}")
    print(f"  enable on the recording (t, value): {recording['enable']}")
    print(f"  DAC writes 3 ms after the fault to the end: {sum(after.values())}, by codes "
          f"(alpha, beta): {dict(after.most_common())}")
    print(f"  DAC codes while controlling (0.5 s to the fault): {dict(before.most_common(3))}")
    print(f"  recording: {output}")
    supervisor_lines = [line for line in stderr.splitlines() if "[supervisor]" in line]
    for line in supervisor_lines[:6]:
        print(f"  {line}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
