"""The library of unmodelled effects: each a bounded, physical addition at one place.

Kinds:

* ``force``: a generalized force at a joint of the model (friction, offset), added to
  the joint's acceleration divided by its inertia;
* ``input``: a transformation of an input signal before the model sees it (saturation,
  delay);
* ``parameter``: one nominal parameter scaled (``parameter_mismatch:<name>``).

Each effect has named parameters with bounds and a starting value; ``scale`` (an input's
largest magnitude, in force units at the joint) sizes the bounds to the experiment.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Callable

import numpy as np

# Friction laws need sign(q') without a discontinuity for the integrator: tanh(q'/V_S).
V_S = 0.01    # [rad/s] (or m/s); far below the speeds that matter, far above noise


@dataclass(frozen=True)
class Effect:
    """One candidate: its name, where it acts, its parameters and their bounds.

    Attributes
    ----------
    kind : {"force", "input", "parameter"}
    location : str
        Joint, input name, or parameter name.
    apply : callable
        force: ``(theta, q, q_dot, u) -> tau`` (arrays over a batch);
        input: ``(theta, u, t) -> u`` (one input's whole series);
        parameter: ``(theta, params) -> params``.
    """

    name: str
    kind: str
    location: str
    param_names: tuple[str, ...]
    lower: tuple[float, ...]
    upper: tuple[float, ...]
    initial: tuple[float, ...]
    apply: Callable


def _coulomb(theta, q, qd, u):
    return -theta[0] * np.tanh(qd / V_S)


def _viscous(theta, q, qd, u):
    return -theta[0] * qd


def _stiction(theta, q, qd, u):
    f_c, f_s, v_s = theta
    return -(f_c + (f_s - f_c) * np.exp(-(qd / v_s) ** 2)) * np.tanh(qd / V_S)


def _offset(theta, q, qd, u):
    return np.full_like(qd, theta[0])


def _saturation(theta, u, t):
    return np.clip(u, -theta[0], theta[0])


def _delay(theta, u, t):
    return np.interp(t - theta[0], t, u, left=u[0])


def library(model, scale: float, rate_scale: float) -> list[Effect]:
    """Every candidate for ``model``.

    Parameters
    ----------
    scale : float
        Largest generalized force the inputs produce [N m or N]: bounds forces.
    rate_scale : float
        Largest measured rate [rad/s or m/s]: bounds viscous coefficients.
    """
    effects = []
    viscous_max = 2.0 * scale / max(rate_scale, 1e-6)
    for joint in model.joints:
        effects += [
            Effect("coulomb_friction", "force", joint, ("F_c",), (0.0,), (scale,),
                   (0.1 * scale,), _coulomb),
            Effect("stiction", "force", joint, ("F_c", "F_s", "v_s"), (0.0, 0.0, 1e-3),
                   (scale, 2 * scale, 1.0), (0.1 * scale, 0.2 * scale, 0.05), _stiction),
            Effect("viscous_friction", "force", joint, ("c",), (0.0,), (viscous_max,),
                   (0.1 * viscous_max,), _viscous),
            Effect("offset", "force", joint, ("tau_0",), (-scale,), (scale,), (0.0,), _offset),
        ]
    for name in model.inputs:
        effects += [
            Effect("saturation", "input", name, ("limit",), (0.01 * scale,), (scale,),
                   (0.5 * scale,), _saturation),
            Effect("time_delay", "input", name, ("delay",), (0.0,), (0.1,), (0.01,), _delay),
        ]
    for field in dataclasses.fields(model.params):
        if getattr(model.params, field.name) != 0.0:
            effects.append(Effect(
                "parameter_mismatch", "parameter", field.name, ("factor",), (0.5,), (2.0,),
                (1.0,), lambda theta, p, name=field.name: dataclasses.replace(
                    p, **{name: getattr(p, name) * theta[0]})))
    return effects
