"""The nodes' parameter reference, generated from the schemas the nodes validate against
(``python -m ubhand_bringup.parameter_docs > docs/parameters.md``)."""
from __future__ import annotations

import importlib
import sys

from ubhand_description.core.validation import REQUIRED, Field

# (package, executable, module holding SCHEMA), in the graph's order.
NODES = (
    ("tendon_sim", "plant", "tendon_sim.nodes.plant_node"),
    ("daq_bridge", "daq_bridge", "daq_bridge.nodes.bridge_node"),
    ("ubhand_control", "joint_control", "ubhand_control.nodes.joint_control_node"),
    ("ubhand_control", "kinematics", "ubhand_control.nodes.kinematics_node"),
    ("ubhand_control", "trajectory", "ubhand_control.nodes.trajectory_node"),
    ("ubhand_control", "glove", "ubhand_control.nodes.glove_node"),
    ("supervisor", "supervisor", "supervisor.nodes.supervisor_node"),
    ("supervisor", "recorder", "supervisor.nodes.recorder_node"),
    ("ubhand_control", "robot_state", "ubhand_control.nodes.robot_state_node"),
    ("ubhand_control", "element_identification",
     "ubhand_control.nodes.element_identification_node"),
)


def _allowed(spec: Field) -> str:
    parts = []
    if spec.choices:
        parts.append(" \\| ".join(f"`{c}`" if c else "`''`" for c in spec.choices))
    if spec.positive:
        parts.append("> 0")
    if spec.low is not None:
        parts.append(f">= {spec.low:g}")
    if spec.high is not None:
        parts.append(f"<= {spec.high:g}")
    if spec.length is not None:
        parts.append(f"{spec.length} elements")
    return ", ".join(parts)


def _default(spec: Field) -> str:
    if spec.default is REQUIRED:
        return "required"
    return f"`{spec.default!r}`"


def table(schema) -> list[str]:
    """Markdown rows of one schema: name, type, default, allowed, meaning."""
    rows = ["| parameter | type | default | allowed | meaning |", "|---|---|---|---|---|"]
    for name, spec in schema.items():
        doc = spec.doc.replace("|", "\\|")
        rows.append(f"| `{name}` | {spec.kind} | {_default(spec)} | {_allowed(spec)} | {doc} |")
    return rows


def document() -> str:
    lines = ["# Node parameters", "",
             "Generated from the schemas each node validates its parameters against at start-up",
             "(unknown keys, wrong types and out-of-range values are refused with the fix). "
             "Regenerate:", "", "```sh",
             ".venv/bin/python -m ubhand_bringup.parameter_docs > docs/parameters.md", "```", "",
             "Parameters of the joint control task's controllers are grouped by controller: "
             "`actuator_pid.kp`,", "in a parameters YAML nested under `actuator_pid:`; only the "
             "group of the chosen `controller` is used.", ""]
    for package, executable, module in NODES:
        schema = importlib.import_module(module).SCHEMA
        lines += [f"## `{executable}` ({package})", ""] + table(schema) + [""]
    return "\n".join(lines)


def main() -> None:
    sys.stdout.write(document())


if __name__ == "__main__":
    main()
