"""Validation of configuration mappings against a declared schema.

Every loader and every node of the project validates its configuration with
:func:`validate`: unknown keys, wrong types and out-of-range values are refused
with a message that names the source, the key, what was expected and the fix.
Nothing here imports rclpy; nodes feed it their parameter overrides.
"""
from __future__ import annotations

import math
import os
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Sequence

import yaml

REQUIRED = object()
KINDS = ("float", "int", "bool", "str", "float_list", "int_list", "str_list")


class ConfigError(ValueError):
    """A configuration value was refused; the message says which and how to fix it."""


@dataclass(frozen=True)
class Field:
    """Specification of one configuration key.

    Parameters
    ----------
    kind : {"float", "int", "bool", "str", "float_list", "int_list", "str_list"}
        Expected type. ``float`` accepts ints too (YAML writes ``1`` for ``1.0``).
    default : Any
        Value used when the key is absent; :data:`REQUIRED` makes the key mandatory.
    low, high : float, optional
        Inclusive bounds for numbers (element-wise for lists).
    positive : bool
        Strictly greater than zero.
    choices : sequence of str, optional
        Allowed values of a ``str`` key.
    length : int, optional
        Required length of a list.
    doc : str
        One line shown in error messages (meaning and unit).
    """

    kind: str
    default: Any = REQUIRED
    low: float | None = None
    high: float | None = None
    positive: bool = False
    choices: Sequence[str] | None = None
    length: int | None = None
    doc: str = ""

    def __post_init__(self):
        if self.kind not in KINDS:
            raise TypeError(f"Field kind {self.kind!r} is not one of {KINDS}")


def _describe(spec: Field) -> str:
    parts = [spec.kind.replace("_", " of ")]
    if spec.positive:
        parts.append("> 0")
    if spec.low is not None:
        parts.append(f">= {spec.low}")
    if spec.high is not None:
        parts.append(f"<= {spec.high}")
    if spec.choices is not None:
        parts.append("one of " + ", ".join(repr(c) for c in spec.choices))
    if spec.length is not None:
        parts.append(f"length {spec.length}")
    text = " ".join(parts)
    return f"{text} ({spec.doc})" if spec.doc else text


def _check_number(source: str, key: str, value: Any, spec: Field, integer: bool) -> float | int:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"{source}: '{key}' = {value!r} has type {type(value).__name__}; "
                          f"expected {_describe(spec)}. Fix: write a number.")
    if integer and not isinstance(value, int):
        if float(value).is_integer():
            value = int(value)
        else:
            raise ConfigError(f"{source}: '{key}' = {value!r} is not an integer; expected "
                              f"{_describe(spec)}. Fix: write a whole number.")
    if not math.isfinite(value):
        raise ConfigError(f"{source}: '{key}' = {value!r} is not finite; expected "
                          f"{_describe(spec)}. Fix: write a finite number.")
    if (spec.positive and value <= 0) or (spec.low is not None and value < spec.low) or (
            spec.high is not None and value > spec.high):
        raise ConfigError(f"{source}: '{key}' = {value!r} is out of range; expected "
                          f"{_describe(spec)}. Fix: choose a value in range.")
    return value if integer else float(value)


def check_value(source: str, key: str, value: Any, spec: Field) -> Any:
    """Return ``value`` converted to the kind of ``spec``, or raise :class:`ConfigError`."""
    kind = spec.kind
    if kind in ("float", "int"):
        return _check_number(source, key, value, spec, integer=kind == "int")
    if kind == "bool":
        if not isinstance(value, bool):
            raise ConfigError(f"{source}: '{key}' = {value!r} is not a boolean; expected "
                              f"{_describe(spec)}. Fix: write true or false.")
        return value
    if kind == "str":
        if not isinstance(value, str):
            raise ConfigError(f"{source}: '{key}' = {value!r} is not a string; expected "
                              f"{_describe(spec)}. Fix: quote the value.")
        if spec.choices is not None and value not in spec.choices:
            raise ConfigError(f"{source}: '{key}' = {value!r} is not allowed; expected "
                              f"{_describe(spec)}. Fix: pick one of the listed values.")
        return value
    if isinstance(value, (str, bytes)) or not isinstance(value, Sequence):
        raise ConfigError(f"{source}: '{key}' = {value!r} is not a list; expected "
                          f"{_describe(spec)}. Fix: write a YAML list, e.g. [1.0, 2.0].")
    if spec.length is not None and len(value) != spec.length:
        raise ConfigError(f"{source}: '{key}' has {len(value)} elements; expected "
                          f"{_describe(spec)}. Fix: give exactly {spec.length} values.")
    element = Field(kind=kind.split("_")[0], low=spec.low, high=spec.high,
                    positive=spec.positive, choices=spec.choices, doc=spec.doc)
    return [check_value(source, f"{key}[{i}]", v, element) for i, v in enumerate(value)]


def validate(source: str, data: Mapping[str, Any] | None,
             schema: Mapping[str, Field]) -> dict[str, Any]:
    """Validate ``data`` against ``schema`` and fill in defaults.

    Parameters
    ----------
    source : str
        What the data came from (a file, a node's parameters), quoted in errors.
    data : mapping or None
        The raw key/value pairs.
    schema : mapping of str to Field
        The allowed keys.

    Returns
    -------
    dict
        Every key of ``schema``, with validated values.

    Raises
    ------
    ConfigError
        On an unknown key, a missing required key, a wrong type or an out-of-range value.
    """
    data = {} if data is None else data
    if not isinstance(data, Mapping):
        raise ConfigError(f"{source}: expected a mapping of keys to values, got "
                          f"{type(data).__name__}. Fix: write 'key: value' lines.")
    unknown = sorted(set(data) - set(schema))
    if unknown:
        raise ConfigError(f"{source}: unknown key(s) {', '.join(map(repr, unknown))}; allowed "
                          f"keys are {', '.join(sorted(schema))}. Fix: remove or correct them.")
    result = {}
    for key, spec in schema.items():
        if key in data:
            result[key] = check_value(source, key, data[key], spec)
        elif spec.default is REQUIRED:
            raise ConfigError(f"{source}: required key '{key}' is missing; expected "
                              f"{_describe(spec)}. Fix: add it.")
        else:
            result[key] = spec.default
    return result


# The package whose share folder holds the installed configs (config/*.yaml), where a
# relative path not found from the working directory is looked up.
CONFIG_PACKAGE = "ubhand_bringup"


def config_search_roots() -> list[Path]:
    """Where a relative config path is looked up after the working directory: the
    ``share/ubhand_bringup`` folder of every prefix on AMENT_PREFIX_PATH (a sourced colcon
    workspace), then of the running interpreter's prefix (a pip install)."""
    prefixes = [Path(p) for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    return [prefix / "share" / CONFIG_PACKAGE for prefix in [*prefixes, Path(sys.prefix)]]


def resolve_config(path) -> Path:
    """``path`` as given when it exists (or is absolute), else the first installed copy
    under :func:`config_search_roots` (``config/dlr_joint.yaml`` ->
    ``<prefix>/share/ubhand_bringup/config/dlr_joint.yaml``), else ``path`` as given."""
    path = Path(path)
    if path.exists() or path.is_absolute():
        return path
    for root in config_search_roots():
        if (root / path).exists():
            return root / path
    return path


def file_identity(path) -> tuple[str, int, int] | None:
    """What tells one version of a description file from another: its absolute path (a
    relative one resolved as :func:`load_yaml_file` does), modification time [ns] and
    size [bytes]; None when there is no such file. Loaders of immutable descriptions key
    their caches on it, so an edited file is read again."""
    resolved = resolve_config(path)
    try:
        status = resolved.stat()
    except OSError:
        return None
    return str(resolved.resolve()), status.st_mtime_ns, status.st_size


def load_yaml_file(path, what: str, fix: str):
    """Parse a YAML file, refusing a missing file or bad syntax with a clear message. A
    relative path not found from the working directory is looked up among the installed
    configs (:func:`resolve_config`).

    Parameters
    ----------
    path : str or Path
        The file.
    what : str
        What the file is, for the message ("channel map").
    fix : str
        How to give a right file, for the message.

    Raises
    ------
    ConfigError
        On a missing file or invalid YAML.
    """
    path = resolve_config(path)
    if not path.is_file():
        raise ConfigError(f"{path}: {what} not found (cwd {Path.cwd()}, nor under "
                          f"share/{CONFIG_PACKAGE} of AMENT_PREFIX_PATH or {sys.prefix}). "
                          f"Fix: {fix}")
    with open(path, encoding="utf-8") as stream:
        try:
            # libyaml's parser where PyYAML has it: the hand's description takes 0.27 s
            # in the pure-Python one, and a live retune of its controllers reloads it.
            return yaml.load(stream, Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader))
        except yaml.YAMLError as error:
            raise ConfigError(f"{path}: not valid YAML ({error}). Fix the syntax.") from None
