"""Node parameters declared from a schema and validated when the node starts. At runtime
(the standard ``SetParameters`` service) a node's live parameters are checked by the same
schema and handed to the node; every other one is read-only in its descriptor, and a
change is refused."""
from __future__ import annotations

from typing import Any, Callable, Mapping

from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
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
                      live: Callable[[str, dict], bool] | None = None,
                      retune: Callable[[dict], None] | None = None) -> dict[str, Any]:
    """Declare the node's parameters from ``schema`` and validate what the user passed.

    The node must have been created with :func:`node_options`, so that every override
    (from ``--params-file``, ``-p`` or ``parameter_overrides``) is visible here. Every
    parameter not given is declared with its default, or only those for which
    ``declare(name, values)`` is true (a node whose parameters come in groups of which
    one applies).

    At runtime a change of parameters for which ``live(name, values)`` is true is validated
    against ``schema`` together with every other value; if it passes, ``retune(values)``
    gets the whole new configuration (it may refuse by raising ConfigError) and the
    change is accepted; one that fails is refused with the reason and changes nothing.
    Every other parameter is read-only in its descriptor (rclpy refuses a change of it,
    "Trying to set a read-only parameter"), and every descriptor carries the schema's doc.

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
    # What a restart needs is read-only in its descriptor, so that `ros2 param describe`,
    # rqt and a SetParameters client see it (rclpy then refuses a change before asking
    # this node); every descriptor carries the schema's doc.
    for name in sorted(n for n in read_at_start if node.has_parameter(n)):
        spec = schema.get(name)
        node.set_descriptor(name, ParameterDescriptor(
            description=spec.doc if spec is not None else "",
            read_only=live is None or not live(name, values), dynamic_typing=True))
    current = dict(given)

    def on_set(changes) -> SetParametersResult:
        # rclpy has refused the read-only ones: what reaches here is live or rclpy's own.
        changed = {p.name: p.value for p in changes if p.name in read_at_start}
        if not changed:
            return SetParametersResult(successful=True)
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


def is_lockstep(node: Node) -> bool:
    """A node runs in lockstep when it follows simulated time (``use_sim_time``)."""
    return bool(node.get_parameter("use_sim_time").value)
