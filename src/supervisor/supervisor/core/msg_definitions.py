"""Full ``ros2msg`` schema text of a message type, as rosbag2 writes it into MCAP.

The text is the type's own ``.msg`` file followed by every type it uses, each after a
line of 80 '=' and a ``MSG: pkg/Type`` line. The ``.msg`` files come from the installed
interface packages (``<prefix>/share/<pkg>/msg/``), searched along AMENT_PREFIX_PATH and
then the running interpreter's prefix (where the PyPI wheels install them).
"""
from __future__ import annotations

import os
import re
import sys
from pathlib import Path

PRIMITIVES = {"bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
              "int32", "uint32", "int64", "uint64", "string", "wstring"}
SEPARATOR = "=" * 80


def _prefixes() -> list[Path]:
    paths = [Path(p) for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    return paths + [Path(sys.prefix)]


def msg_file(type_name: str) -> Path:
    """Path of the ``.msg`` file of ``pkg/msg/Type`` (or ``pkg/Type``)."""
    package, _, name = type_name.replace("/msg/", "/").partition("/")
    for prefix in _prefixes():
        candidate = prefix / "share" / package / "msg" / f"{name}.msg"
        if candidate.is_file():
            return candidate
    raise FileNotFoundError(f"no {package}/msg/{name}.msg under {[str(p) for p in _prefixes()]}")


def _dependencies(text: str, package: str) -> list[str]:
    found = []
    for line in text.splitlines():
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        if re.match(r"^\S+\s+\w+\s*=", line):
            continue                                   # a constant
        field_type = line.split()[0]
        base = re.sub(r"\[.*?\]$", "", field_type)
        base = re.sub(r"<=\d+$", "", base)
        if base in PRIMITIVES:
            continue
        if base == "Header":
            base = "std_msgs/Header"
        elif "/" not in base:
            base = f"{package}/{base}"
        found.append(base.replace("/msg/", "/"))
    return found


def full_definition(type_name: str) -> str:
    """Concatenated definition of ``type_name`` (e.g. ``sensor_msgs/msg/JointState``)."""
    root = type_name.replace("/msg/", "/")
    text = msg_file(root).read_text(encoding="utf-8")
    parts = [text.rstrip("\n")]
    seen = {root}
    queue = _dependencies(text, root.split("/")[0])
    while queue:
        dep = queue.pop(0)
        if dep in seen:
            continue
        seen.add(dep)
        dep_text = msg_file(dep).read_text(encoding="utf-8")
        parts.append(f"{SEPARATOR}\nMSG: {dep}\n{dep_text.rstrip()}")
        queue.extend(_dependencies(dep_text, dep.split("/")[0]))
    return "\n".join(parts) + "\n"
