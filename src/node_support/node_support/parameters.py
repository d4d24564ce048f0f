"""Node parameters declared from a schema and validated when the node starts; changing
one at runtime is refused with the reason."""
from __future__ import annotations

from typing import Any, Callable, Mapping

from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node

from ubhand_description.core.validation import Field, validate

# Parameters rclpy declares on every node; they are not part of a node's schema.
ROS_PARAMETERS = ("use_sim_time", "start_type_description_service")


def node_options() -> dict:
    """Keyword arguments for ``Node.__init__`` that let :func:`declare_validated` see
    every parameter the user passed, known or not."""
    return {"automatically_declare_parameters_from_overrides": True}


def declare_validated(node: Node, schema: Mapping[str, Field],
                      declare: Callable[[str, dict], bool] | None = None) -> dict[str, Any]:
    """Declare the node's parameters from ``schema`` and validate what the user passed.

    The node must have been created with :func:`node_options`, so that every override
    (from ``--params-file``, ``-p`` or ``parameter_overrides``) is visible here. Every
    parameter not given is declared with its default, or only those for which
    ``declare(name, values)`` is true (a node whose parameters come in groups of which
    one applies).

    Raises
    ------
    ConfigError
        Naming the node, the parameter, what was expected and the fix.
    """
    given = {name: param.value for name, param in node.get_parameters_by_prefix("").items()
             if name not in ROS_PARAMETERS and not name.startswith("qos_overrides.")}
    values = validate(f"node '{node.get_name()}' parameters", given, schema)
    for name, value in values.items():
        if name not in given and value is not None and (declare is None
                                                        or declare(name, values)):
            node.declare_parameter(name, value)
    node.add_on_set_parameters_callback(
        lambda changes: refuse_runtime_changes(node.get_name(), set(values) | set(given),
                                               changes))
    return values


def refuse_runtime_changes(node_name: str, read_at_start: set, changes) -> SetParametersResult:
    """The answer to a runtime ``SetParameters`` on a node that reads its parameters once,
    validated, when it starts: any change to one of them is refused, with the reason
    (it was accepted, ``successful = True``, and never read)."""
    refused = sorted(p.name for p in changes if p.name in read_at_start)
    if not refused:
        return SetParametersResult(successful=True)
    return SetParametersResult(successful=False, reason=(
        f"node '{node_name}' reads {', '.join(refused)} when it starts, validated, and not "
        f"after. Fix: restart the node with the new value (-p {node_name}:{refused[0]}:=...)"))


def is_lockstep(node: Node) -> bool:
    """A node runs in lockstep when it follows simulated time (``use_sim_time``)."""
    return bool(node.get_parameter("use_sim_time").value)
