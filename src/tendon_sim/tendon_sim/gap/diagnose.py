"""Sim-to-real gap diagnosis: where a recording departs from its nominal model, which
unmodelled effect closes the gap, and how much of it on data the effect was not fitted on.

Replay is short-horizon multiple shooting: the state is re-initialised from the measured
outputs (and their rates: the table's ``<output>_dot`` where it has one, else the
outputs' derivative) every ``horizon`` seconds and the recorded inputs drive the
model in between, so a plant that integrates its input cannot drift away. Residuals are
normalised per output by the measured output's standard deviation.

For each candidate of the effect library, its parameters are fitted (bounded nonlinear
least squares, scipy) on TRAIN; it is then replayed on HOLDOUT, and candidates are ranked
by ``holdout_gap_closed = 1 - RMS(residual with the effect) / RMS(nominal residual)``.
The verdict names the best one when it closes at least ``MIN_GAP_CLOSED`` of the holdout
gap, else ``none``; a candidate whose fit ended on a bound of a parameter's range is
listed with ``at_bound`` naming it and is never the verdict.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
from scipy.optimize import least_squares

from .data import Experiment
from .effects import Effect, library
from .models import GapModel

MIN_GAP_CLOSED = 0.1
REGIMES = ("velocity_reversal", "low_speed", "high_load", "steady_motion")


def _stack(exp: Experiment, names) -> np.ndarray:
    return np.stack([exp.signals[n] for n in names], axis=1)


def replay(model: GapModel, exp: Experiment, horizon: float, effect: Effect | None = None,
           theta=None) -> np.ndarray:
    """Outputs simulated by multiple shooting, shape (m, n_outputs).

    Each segment starts at the measured outputs (its first sample equals the measurement).
    """
    params = model.params
    u = _stack(exp, model.inputs)
    if effect is not None and effect.kind == "input":
        column = model.inputs.index(effect.location)
        u = u.copy()
        u[:, column] = effect.apply(theta, u[:, column], exp.t)
    if effect is not None and effect.kind == "parameter":
        params = effect.apply(theta, params)
    force = None
    if effect is not None and effect.kind == "force":
        joint = model.joints[effect.location]
        inertia = getattr(params, joint.inertia)

        def force(x, u_now):
            return effect.apply(theta, x[:, joint.position], x[:, joint.velocity], u_now) / inertia

    def f(x, u_now):
        dx = model.f(0.0, x, u_now, params)
        if force is not None:
            dx[:, joint.velocity] += force(x, u_now)
        return dx

    y = _stack(exp, model.outputs)
    # A measured rate (the table's <output>_dot) starts each segment better than the
    # derivative of quantized positions.
    y_dot = np.stack([exp.signals[f"{name}_dot"] if f"{name}_dot" in exp.signals
                      else np.gradient(y[:, i], exp.dt) for i, name in enumerate(model.outputs)],
                     axis=1)
    m = len(exp.t)
    steps = max(1, int(round(horizon / exp.dt)))
    starts = np.arange(0, m - 1, steps)
    x = model.initial_state(y[starts], y_dot[starts], params)
    simulated = y.copy()
    h = exp.dt
    for j in range(steps):
        index = starts + j
        live = index + 1 < m
        if not live.any():
            break
        u_now = u[np.minimum(index, m - 1)]
        k1 = f(x, u_now)
        k2 = f(x + 0.5 * h * k1, u_now)
        k3 = f(x + 0.5 * h * k2, u_now)
        k4 = f(x + h * k3, u_now)
        x = x + (h / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4)
        simulated[index[live] + 1] = model.output(x, params)[live]
    return simulated


def normalised_residual(model: GapModel, exp: Experiment, simulated: np.ndarray) -> np.ndarray:
    """(simulated - measured) / std(measured), per output, shape (m, n_outputs)."""
    y = _stack(exp, model.outputs)
    return (simulated - y) / np.maximum(y.std(axis=0), 1e-12)


def _rms(r: np.ndarray) -> float:
    finite = r[np.isfinite(r)]
    return float(np.sqrt(np.mean(finite ** 2))) if finite.size else float("inf")


@dataclass(frozen=True)
class Candidate:
    effect: Effect
    params: dict
    train_gap_closed: float
    holdout_gap_closed: float
    at_bound: tuple[str, ...] = ()


def _at_bound(effect: Effect, theta: np.ndarray) -> tuple[str, ...]:
    """Parameters the fit left on a bound of their range (within 0.1 % of it)."""
    lower, upper = np.array(effect.lower), np.array(effect.upper)
    slack = 1e-3 * np.maximum(upper - lower, 1e-300)
    edge = (np.asarray(theta) - lower < slack) | (upper - np.asarray(theta) < slack)
    return tuple(name for name, on in zip(effect.param_names, edge) if on)


def fit(model: GapModel, exp: Experiment, effect: Effect, horizon: float) -> np.ndarray:
    """The effect's parameters that best replay ``exp`` (bounded least squares)."""
    lower, upper = np.array(effect.lower), np.array(effect.upper)
    span = upper - lower

    def residual(z):
        r = normalised_residual(model, exp, replay(model, exp, horizon, effect, lower + z * span))
        return np.nan_to_num(r.ravel(), nan=1e3, posinf=1e3, neginf=-1e3)

    start = (np.clip(effect.initial, lower, upper) - lower) / np.where(span > 0, span, 1.0)
    result = least_squares(residual, start, bounds=(0.0, 1.0), x_scale=1.0, max_nfev=60)
    return lower + result.x * span


def regimes(model: GapModel, exp: Experiment, residual: np.ndarray) -> list[dict]:
    """Time share and residual share of each operating regime (first output's motion)."""
    y = exp.signals[model.outputs[0]]
    rate = np.gradient(y, exp.dt)
    load = np.abs(_stack(exp, model.inputs)).max(axis=1)
    window = max(1, int(round(0.02 / exp.dt)))
    sign = np.sign(rate)
    reversal = np.zeros(len(y), dtype=bool)
    flips = np.nonzero(np.diff(sign) != 0)[0]
    for i in flips:
        reversal[max(0, i - window):i + window + 1] = True
    low = (np.abs(rate) < 0.05 * np.abs(rate).max()) & ~reversal
    high = (load > 0.8 * load.max()) & ~reversal & ~low
    steady = ~(reversal | low | high)
    energy = np.nansum(residual ** 2, axis=1)
    total = max(energy.sum(), 1e-300)
    return [{"name": name, "time_share": float(mask.mean()),
             "residual_share": float(energy[mask].sum() / total)}
            for name, mask in zip(REGIMES, (reversal, low, high, steady))]


def diagnose(model: GapModel, train: Experiment, holdout: Experiment, horizon: float = 0.5,
             progress: Callable[[str], None] = lambda message: None) -> dict:
    """The diagnosis as the ``diagnosis.json`` mapping (see the issue's fixed keys)."""
    nominal_train = normalised_residual(model, train, replay(model, train, horizon))
    nominal_holdout = normalised_residual(model, holdout, replay(model, holdout, horizon))
    rms_train, rms_holdout = _rms(nominal_train), _rms(nominal_holdout)
    scale = float(np.abs(_stack(train, model.inputs)).max() * getattr(model.params, "k_u", 1.0))
    rate = float(np.abs(np.gradient(train.signals[model.outputs[0]], train.dt)).max())
    candidates = []
    effects = library(model, max(scale, 1e-9), rate)
    for i, effect in enumerate(effects, start=1):
        progress(f"[{i}/{len(effects)}] fitting {effect.name} at {effect.location}")
        theta = fit(model, train, effect, horizon)
        r_train = normalised_residual(model, train, replay(model, train, horizon, effect, theta))
        r_hold = normalised_residual(model, holdout, replay(model, holdout, horizon, effect,
                                                            theta))
        candidates.append(Candidate(effect, dict(zip(effect.param_names, map(float, theta))),
                                    1.0 - _rms(r_train) / rms_train,
                                    1.0 - _rms(r_hold) / rms_holdout, _at_bound(effect, theta)))
    candidates.sort(key=lambda c: c.holdout_gap_closed, reverse=True)
    # A fit that ends on the edge of its range has not found the effect's size: listed,
    # flagged, never the verdict.
    eligible = [c for c in candidates if not c.at_bound]
    best = eligible[0] if eligible else None
    found = best is not None and best.holdout_gap_closed >= MIN_GAP_CLOSED
    channel_energy = np.nansum(nominal_holdout ** 2, axis=0)
    blocks = {"force": "load", "input": "actuator", "parameter": "model"}
    return {
        "model": model.name,
        "nominal": {"holdout_nrmse": {name: _rms(nominal_holdout[:, i])
                                      for i, name in enumerate(model.outputs)},
                    "train_nrmse": {name: _rms(nominal_train[:, i])
                                    for i, name in enumerate(model.outputs)}},
        "localization": {
            "channels": sorted(({"name": name, "share": float(e / max(channel_energy.sum(),
                                                                      1e-300))}
                                for name, e in zip(model.outputs, channel_energy)),
                               key=lambda c: c["share"], reverse=True),
            "regimes": regimes(model, holdout, nominal_holdout),
            "block": blocks[best.effect.kind] if found else "none",
        },
        "candidates": [{"effect": c.effect.name, "location": c.effect.location,
                        "params": c.params, "train_gap_closed": c.train_gap_closed,
                        "holdout_gap_closed": c.holdout_gap_closed,
                        "at_bound": list(c.at_bound)} for c in candidates],
        "verdict": ({"effect": best.effect.name, "location": best.effect.location,
                     "gap_closed": best.holdout_gap_closed} if found else
                    {"effect": "none", "location": "", "gap_closed": 0.0}),
        "replay": {"method": "multiple_shooting", "horizon": horizon},
    }
