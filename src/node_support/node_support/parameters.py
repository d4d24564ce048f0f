"""Node parameters declared from a schema and validated when the node starts."""
from __future__ import annotations

from typing import Any, Callable, Mapping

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
    return values


def is_lockstep(node: Node) -> bool:
    """A node runs in lockstep when it follows simulated time (``use_sim_time``)."""
    return bool(node.get_parameter("use_sim_time").value)
