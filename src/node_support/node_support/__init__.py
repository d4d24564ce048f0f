"""What every node of the graph shares, so that the conventions of DESIGN.md (QoS per
stream kind, parameters validated at start-up, bad messages rejected and counted, one
way to run a node) are written once. No module here holds a device's or a controller's
logic.

The names below are loaded on first use: ``node_support.core`` (loop timing, the bag
layout) stays importable without rclpy, for the tools that read recordings.
"""
from __future__ import annotations

import importlib

_HOMES = {
    "ConfigError": "ubhand_description.core.validation",
    "Field": "ubhand_description.core.validation",
    "DeadlineTask": ".loop", "next_deadline": ".loop", "run_deadline_loop": ".loop",
    "run_node": ".loop", "run_nodes": ".loop",
    "PartialState": ".messages", "JointStateBuffer": ".messages", "doubles": ".messages",
    "int32_codes": ".messages", "joint_state": ".messages", "read_joint_state": ".messages",
    "read_partial_joint_state": ".messages", "stamp_from_seconds": ".messages",
    "stamp_seconds": ".messages", "stamp_nanoseconds": ".messages",
    "stamp_from_nanoseconds": ".messages",
    "wall_stamp": ".messages", "clock_nanoseconds": ".messages",
    "ROS_PARAMETERS": ".parameters", "declare_validated": ".parameters",
    "is_lockstep": ".parameters", "node_options": ".parameters",
    "LOCKSTEP_WRITER_DEPTH": ".qos", "latched_qos": ".qos", "setpoint_qos": ".qos",
    "stream_qos": ".qos",
    "SimulatedTicks": ".simulated_ticks",
    "StatusReporter": ".status",
    "Streams": ".streams", "connect_streams": ".streams", "take_waiting": ".streams",
}
__all__ = sorted(_HOMES)


def __getattr__(name: str):
    home = _HOMES.get(name)
    if home is None:
        raise AttributeError(f"module 'node_support' has no attribute {name!r}")
    value = getattr(importlib.import_module(home, __name__), name)
    globals()[name] = value
    return value
