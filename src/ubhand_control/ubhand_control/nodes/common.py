"""Small pieces the control-package nodes share."""
from __future__ import annotations

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node


class StatusReporter:
    """Publishes a node's counters on ``diagnostics`` once a second (wall or ROS time).

    A counter whose name starts with ``rejected`` raises the level to WARN; ``error`` set
    true makes it ERROR (and :meth:`publish` can be called at once to say so).
    """

    def __init__(self, node: Node, component: str, counters: dict[str, int]):
        self._node = node
        self._name = f"{node.get_name()}: {component}"
        self.counters = counters
        self.message = ""
        self.error = False
        self._pub = node.create_publisher(DiagnosticArray, "diagnostics", 10)
        node.create_timer(1.0, self.publish)

    def publish(self) -> None:
        rejected = sum(v for k, v in self.counters.items() if k.startswith("rejected"))
        level = (DiagnosticStatus.ERROR if self.error else
                 DiagnosticStatus.WARN if rejected else DiagnosticStatus.OK)
        status = DiagnosticStatus(level=level, name=self._name, message=self.message)
        status.values = [KeyValue(key=k, value=str(v)) for k, v in self.counters.items()]
        array = DiagnosticArray(status=[status])
        array.header.stamp = self._node.get_clock().now().to_msg()
        self._pub.publish(array)
