"""Nominal models the sim-to-real diagnosis replays, behind one protocol.

A :class:`GapModel` is ``f(t, x, u, p)`` over a batch (x shape (B, n), u shape (B, m)),
an output map, a way to start the state from measured outputs, and the joints where an
unmodelled generalized force may act. A user's own model is any object with these
attributes, chosen with ``--model package.module:attr``.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Callable, Mapping

import numpy as np

from ubhand_description.core.validation import ConfigError, Field, validate


@dataclass(frozen=True)
class Joint:
    """Where a generalized force enters: position and velocity state indices, and the
    parameter holding its inertia (the force is divided by it)."""

    position: int
    velocity: int
    inertia: str


@dataclass(frozen=True)
class GapModel:
    """A nominal model; see the module docstring.

    Attributes
    ----------
    f : callable
        ``f(t, x, u, p) -> dx``, batched: x (B, n), u (B, m) -> (B, n).
    output : callable
        ``output(x, p) -> y``, (B, n) -> (B, n_outputs).
    initial_state : callable
        ``initial_state(y, y_dot, p) -> x``: the state at rest-consistent values from
        measured outputs and their rates, (B, n_outputs) each.
    joints : mapping of str to Joint
        Locations for the effect library.
    """

    name: str
    states: tuple[str, ...]
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    params: object
    f: Callable
    output: Callable
    initial_state: Callable
    joints: Mapping[str, Joint]

    def with_params(self, overrides: Mapping[str, float], source: str) -> "GapModel":
        """This model with some parameters replaced (validated: unknown names refused)."""
        fields = {f.name: Field("float") for f in dataclasses.fields(self.params)}
        values = validate(source, {**dataclasses.asdict(self.params), **overrides}, fields)
        return dataclasses.replace(self, params=type(self.params)(**values))


# -- drive: one rigid axis --------------------------------------------------------------
@dataclass(frozen=True)
class DriveParams:
    """``J q'' = k_u u - F_v q' - m_g sin(q)``: inertia [kg m^2], input gain, viscous
    friction [N m s/rad], gravity torque amplitude [N m] (0 for a linear axis)."""

    J: float = 1.0
    k_u: float = 1.0
    F_v: float = 0.0
    m_g: float = 0.0


def _drive_f(t, x, u, p):
    q, qd = x[:, 0], x[:, 1]
    return np.stack([qd, (p.k_u * u[:, 0] - p.F_v * qd - p.m_g * np.sin(q)) / p.J], axis=1)


DRIVE = GapModel(
    name="drive", states=("q", "q_dot"), inputs=("u",), outputs=("q",), params=DriveParams(),
    f=_drive_f, output=lambda x, p: x[:, :1],
    initial_state=lambda y, yd, p: np.stack([y[:, 0], yd[:, 0]], axis=1),
    joints={"joint": Joint(position=0, velocity=1, inertia="J")})


MODELS = {m.name: m for m in (DRIVE,)}


def resolve_model(name: str) -> GapModel:
    """A built-in model by name, or ``package.module:attr`` for a user's own."""
    if name in MODELS:
        return MODELS[name]
    if ":" in name:
        import importlib

        module, _, attr = name.partition(":")
        try:
            return getattr(importlib.import_module(module), attr)
        except (ImportError, AttributeError) as error:
            raise ConfigError(f"--model {name}: cannot load it ({error}). Fix: give "
                              f"package.module:attr of an importable model object.") from None
    raise ConfigError(f"--model {name}: unknown; built-in models are {sorted(MODELS)}, or give "
                      f"package.module:attr.")
