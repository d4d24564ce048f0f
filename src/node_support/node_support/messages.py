"""Message conversions: JointState to and from arrays (malformed ones refused with the
reason), board codes to int32 arrays, stamps to and from seconds."""
from __future__ import annotations

import array
import math
import time
from dataclasses import dataclass
from typing import Sequence

import numpy as np
from builtin_interfaces.msg import Time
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
            setattr(msg, field_name, doubles(values))
    return msg


def doubles(values) -> array.array:
    """Values as a ``float64[]`` field value: rclpy takes an ``array('d')`` as it is (a
    list it checks element by element)."""
    return array.array("d", np.asarray(values, dtype=float).tobytes())


class JointStateBuffer:
    """One JointState refilled for each message of a 1 ms stream: building a message
    costs rclpy as much as publishing it. Every reader takes the values when it is
    handed the message (DDS serializes them at publish; a reader in the same process
    must copy what it keeps), so the next fill cannot change what anyone read."""

    def __init__(self):
        self.msg = JointState()

    def fill(self, names: Sequence[str], stamp, position=None, velocity=None,
             effort=None) -> JointState:
        """The message with these names, stamp and fields (a field not given is empty)."""
        msg = self.msg
        msg.header.stamp = stamp
        if msg.name != list(names):
            msg.name = list(names)
        msg.position = _EMPTY if position is None else doubles(position)
        msg.velocity = _EMPTY if velocity is None else doubles(velocity)
        msg.effort = _EMPTY if effort is None else doubles(effort)
        return msg


_EMPTY = array.array("d")
_ORDERS: dict[tuple, tuple] = {}


def _order(given: tuple, wanted: tuple) -> tuple[np.ndarray | None, str]:
    """Where each of ``wanted`` is in a message naming ``given``, or why it cannot be
    read; remembered, since a stream names the same joints message after message."""
    key = (given, wanted)
    found = _ORDERS.get(key)
    if found is None:
        if len(set(given)) != len(given):
            found = None, f"names {list(given)} repeat"
        else:
            index = {name: i for i, name in enumerate(given)}
            missing = [n for n in wanted if n not in index]
            found = ((None, f"names {list(given)} lack {missing}") if missing
                     else (np.array([index[n] for n in wanted], dtype=np.intp), ""))
        if len(_ORDERS) >= 1024:             # bounded: a stream of ever new names
            _ORDERS.clear()
        _ORDERS[key] = found
    return found


def int32_codes(codes: np.ndarray) -> array.array:
    """Board codes, shape (n,), each in [0, 2**31) (a board's are: the DAC, ADC and
    counter widths are below 32 bits), as an ``Int32MultiArray.data`` value: rclpy takes
    an ``array('i')`` as it is (a list it checks element by element, ~6x slower at 22
    codes)."""
    return array.array("i", np.asarray(codes, dtype=np.int32).tobytes())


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
    order, reason = _order(tuple(msg.name), tuple(names))
    if order is None:
        return None, reason
    out = {}
    for field_name in fields:
        data = getattr(msg, field_name)
        if len(data) != len(msg.name):
            return None, (f"'{field_name}' has {len(data)} values for {len(msg.name)} names")
        values = np.asarray(data, dtype=float)[order]
        if not np.isfinite(values).all():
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


def stamp_nanoseconds(stamp) -> int:
    """A builtin_interfaces/Time as integer nanoseconds (exact, for comparing stamps)."""
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def stamp_from_seconds(seconds: float) -> Time:
    """A builtin_interfaces/Time for ``seconds`` (rounded to the nanosecond)."""
    return stamp_from_nanoseconds(round(seconds * 1e9))


def stamp_from_nanoseconds(nanoseconds: int) -> Time:
    """A builtin_interfaces/Time for ``nanoseconds``."""
    sec, nanosec = divmod(nanoseconds, 1_000_000_000)
    return Time(sec=sec, nanosec=nanosec)


def wall_stamp() -> Time:
    """Now on the system clock, which is a node's ROS clock when ``use_sim_time`` is
    false: ``node.get_clock().now().to_msg()`` at a fifth of its cost (~3 against
    ~15 us here, every sample of a realtime loop)."""
    return stamp_from_nanoseconds(time.time_ns())


def clock_nanoseconds(clock) -> int:
    """``clock.now().nanoseconds`` (an rclpy Clock: simulated time under ``use_sim_time``)
    without building a Time: 1.8 against 4.4 us here, for readers that stamp every
    message."""
    handle = clock.handle
    with handle:                # as Clock.now: the clock is not destroyed meanwhile
        return handle.get_now().nanoseconds
