"""Message conversions: JointState to and from arrays (malformed ones refused with the
reason), stamps to and from seconds."""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np
from rclpy.node import Node
from sensor_msgs.msg import JointState

def joint_state(node: Node, names: Sequence[str], position=None, velocity=None, effort=None,
                stamp=None) -> JointState:
    """Build a JointState; ``stamp`` defaults to the node's clock."""
    msg = JointState()
    msg.header.stamp = stamp if stamp is not None else node.get_clock().now().to_msg()
    msg.name = list(names)
    for field_name, values in (("position", position), ("velocity", velocity),
                               ("effort", effort)):
        if values is not None:
            setattr(msg, field_name, [float(v) for v in values])
    return msg


def read_joint_state(msg: JointState, names: Sequence[str], fields: Sequence[str]) -> (
        tuple[dict[str, np.ndarray] | None, str]):
    """Extract ``fields`` of a JointState, reordered to ``names``.

    Returns
    -------
    values : dict of field name to ndarray, or None
        None when the message is malformed.
    reason : str
        Why it was refused ('' when accepted).
    """
    if len(set(msg.name)) != len(msg.name):
        return None, f"names {list(msg.name)} repeat"
    index = {name: i for i, name in enumerate(msg.name)}
    missing = [n for n in names if n not in index]
    if missing:
        return None, f"names {list(msg.name)} lack {missing}"
    out = {}
    for field_name in fields:
        data = getattr(msg, field_name)
        if len(data) != len(msg.name):
            return None, (f"'{field_name}' has {len(data)} values for {len(msg.name)} names")
        values = np.array([data[index[n]] for n in names], dtype=float)
        if not np.all(np.isfinite(values)):
            return None, f"'{field_name}' holds a non-finite value {values.tolist()}"
        out[field_name] = values
    return out, ""


@dataclass(frozen=True)
class PartialState:
    """What :func:`read_partial_joint_state` read: ``present`` (bool, one per requested
    name), ``values`` (field -> array, one per requested name, 0 where absent) and the
    names the message had that were not requested, in its order."""

    present: np.ndarray
    values: dict[str, np.ndarray]
    unknown: list[str]


def read_partial_joint_state(msg: JointState, names: Sequence[str], fields: Sequence[str],
                             optional: Sequence[str] = ()) -> tuple[PartialState | None, str]:
    """Read a JointState that may name only some of ``names`` (a multiplexed board's
    cycle, a set-point for a few joints).

    Refused (None and why): repeated names; a field of ``fields`` without one value per
    name (an ``optional`` one may be empty: zeros then); any non-finite value in them.
    """
    if len(set(msg.name)) != len(msg.name):
        return None, f"names {list(msg.name)} repeat"
    data = {}
    for field_name in fields:
        values = list(getattr(msg, field_name))
        if not values and field_name in optional:
            values = [0.0] * len(msg.name)
        if len(values) != len(msg.name):
            return None, f"'{field_name}' has {len(values)} values for {len(msg.name)} names"
        if not all(math.isfinite(v) for v in values):
            return None, f"'{field_name}' holds a non-finite value"
        data[field_name] = values
    index = {name: i for i, name in enumerate(msg.name)}
    present = np.array([n in index for n in names], dtype=bool)
    out = {f: np.array([data[f][index[n]] if n in index else 0.0 for n in names])
           for f in fields}
    known = set(names)
    return PartialState(present, out, [n for n in msg.name if n not in known]), ""


def stamp_seconds(stamp) -> float:
    """A builtin_interfaces/Time as seconds."""
    return stamp.sec + 1e-9 * stamp.nanosec


def stamp_from_seconds(seconds: float):
    """A builtin_interfaces/Time for ``seconds`` (rounded to the nanosecond)."""
    from builtin_interfaces.msg import Time

    sec, nanosec = divmod(round(seconds * 1e9), 1_000_000_000)
    return Time(sec=sec, nanosec=nanosec)
