"""A node's status on ``diagnostics``."""
from __future__ import annotations

from typing import Sequence

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node

class StatusReporter:
    """Publishes a node's counters on ``diagnostics`` once a second.

    The level is ERROR while ``error`` is true, WARN while a counter whose name starts
    with one of ``warn_prefixes`` is non-zero (the message, when none is set, names those
    counters), OK otherwise; :meth:`publish` may also be
    called at once to report a change. ``clock`` times the period (default: the node's
    clock; a node that owns simulated time reports on the wall clock). ``timing``, a
    :class:`.core.timing.LoopTiming`, adds its summary (``latency_p50_us`` ...
    ``late_share``) to the values of every report.
    """

    def __init__(self, node: Node, component: str, counters: dict, hardware_id: str = "",
                 warn_prefixes: Sequence[str] = ("rejected",), clock=None, timing=None):
        self._node = node
        self._name = f"{node.get_name()}: {component}"
        self.counters = counters
        self.hardware_id = hardware_id
        self.warn_prefixes = tuple(warn_prefixes)
        self.message = ""
        self.error = False
        self.timing = timing
        self.publisher = node.create_publisher(DiagnosticArray, "diagnostics", 10)
        node.create_timer(1.0, self.publish, clock=clock)

    def publish(self) -> None:
        warned = any(v for k, v in self.counters.items() if k.startswith(self.warn_prefixes))
        level = (DiagnosticStatus.ERROR if self.error else
                 DiagnosticStatus.WARN if warned else DiagnosticStatus.OK)
        message = self.message
        if warned and not message:          # a WARN says what it warns of
            message = "counted: " + ", ".join(
                f"{k} {v}" for k, v in self.counters.items()
                if v and k.startswith(self.warn_prefixes))
        status = DiagnosticStatus(level=level, name=self._name, message=message,
                                  hardware_id=self.hardware_id)
        values = dict(self.counters)
        if self.timing is not None:
            values.update({k: round(v, 4) for k, v in self.timing.summary().items()})
        status.values = [KeyValue(key=k, value=str(v)) for k, v in values.items()]
        array = DiagnosticArray(status=[status])
        array.header.stamp = self._node.get_clock().now().to_msg()
        self.publisher.publish(array)
