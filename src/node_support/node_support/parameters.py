"""Node parameters declared from a schema and validated when the node starts. At runtime
(the standard ``SetParameters`` service) a node's live parameters are checked by the same
schema and handed to the node; any other change is refused with the reason."""
from __future__ import annotations

from typing import Any, Callable, Mapping

from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node

from ubhand_description.core.validation import ConfigError, Field, validate

# Parameters rclpy declares on every node; they are not part of a node's schema.
ROS_PARAMETERS = ("use_sim_time", "start_type_description_service")


def node_options() -> dict:
    """Keyword arguments for ``Node.__init__`` that let :func:`declare_validated` see
    every parameter the user passed, known or not."""
    return {"automatically_declare_parameters_from_overrides": True}


def declare_validated(node: Node, schema: Mapping[str, Field],
                      declare: Callable[[str, dict], bool] | None = None,
                      live: Callable[[str], bool] | None = None,
                      retune: Callable[[dict], None] | None = None) -> dict[str, Any]:
    """Declare the node's parameters from ``schema`` and validate what the user passed.

    The node must have been created with :func:`node_options`, so that every override
    (from ``--params-file``, ``-p`` or ``parameter_overrides``) is visible here. Every
    parameter not given is declared with its default, or only those for which
    ``declare(name, values)`` is true (a node whose parameters come in groups of which
    one applies).

    At runtime a change of parameters for which ``live(name)`` is true is validated
    against ``schema`` together with every other value; if it passes, ``retune(values)``
    gets the whole new configuration (it may refuse by raising ConfigError) and the
    change is accepted. A change that fails, or that touches any other parameter, is
    refused with the reason and changes nothing.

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
    read_at_start = set(values) | set(given)
    current = dict(given)

    def on_set(changes) -> SetParametersResult:
        changed = {p.name: p.value for p in changes if p.name in read_at_start}
        fixed = [name for name in changed if live is None or not live(name)]
        if fixed or not changed:
            return refuse_runtime_changes(node.get_name(), set(fixed), changes)
        try:
            checked = validate(f"node '{node.get_name()}' parameters (runtime change)",
                               {**current, **changed}, schema)
            retune(checked)
        except ConfigError as error:
            return SetParametersResult(successful=False, reason=str(error))
        current.update(changed)
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(on_set)
    return values


def refuse_runtime_changes(node_name: str, read_at_start: set, changes) -> SetParametersResult:
    """The answer to a runtime ``SetParameters`` that touches parameters the node reads
    once, validated, when it starts: refused, with the reason (it was once accepted,
    ``successful = True``, and never read)."""
    refused = sorted(p.name for p in changes if p.name in read_at_start)
    if not refused:
        return SetParametersResult(successful=True)
    return SetParametersResult(successful=False, reason=(
        f"node '{node_name}' reads {', '.join(refused)} when it starts, validated, and not "
        f"after. Fix: restart the node with the new value (-p {node_name}:{refused[0]}:=...)"))


def is_lockstep(node: Node) -> bool:
    """A node runs in lockstep when it follows simulated time (``use_sim_time``)."""
    return bool(node.get_parameter("use_sim_time").value)
