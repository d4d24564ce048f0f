"""The library of unmodelled effects: each a bounded, physical addition at one place.

Kinds:

* ``force``: a generalized force at a joint of the model (friction, offset), turned
  into accelerations by the model's inverse mass. A force may carry a memory updated
  from the joint's displacement after each step (Dahl's friction state: its law is
  rate-independent, ``dF/dq = sigma (1 - sgn(q') F / F_c)``, and is advanced by its
  exact solution over the step's displacement, so a stiff bristle cannot destabilise
  the integrator);
* ``input``: a transformation of an input signal before the model sees it (saturation,
  delay);
* ``sensor``: a transformation of a simulated output before it is compared with the
  measurement (quantization; backlash, the play between a joint and its sensor, which
  carries the sensor's position as memory);
* ``parameter``: a change of the nominal parameters (``parameter_mismatch`` of one named
  parameter, an elastic damping the nominal leaves at zero, a structural variant the
  model declares).

Each effect has named parameters with bounds and a starting value; the bounds are sized
to the experiment (the largest generalized force the inputs produce, the largest rate,
the span of each output).
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Callable

import numpy as np

from .compiled import dahl_history

# Friction laws need sign(q') without a discontinuity for the integrator: tanh(q'/v),
# v this share of the experiment's largest rate (far below the speeds that matter), and
# at least F h / J, which keeps the law's slope F / v within what RK4 at step h
# integrates on an inertia J (h F / (J v) <= 1): a sharper sign only chatters.
SIGN_SMOOTHING = 2e-3
MAX_READINGS = 5000       # readings a lattice estimate looks at
EFFECT_NAMES = ("coulomb_friction", "stiction", "dahl_friction", "viscous_friction",
                "backlash", "saturation", "time_delay", "quantization", "offset",
                "parameter_mismatch", "elastic_damping", "sheath_compliance", "cable_slack")
BLOCKS = {"force": "load", "input": "actuator", "sensor": "sensor", "parameter": "model"}


@dataclass(frozen=True)
class Effect:
    """One candidate: its name, where it acts, its parameters and their bounds.

    Attributes
    ----------
    kind : {"force", "input", "sensor", "parameter"}
    location : str
        Joint, input, output or parameter name.
    apply : callable
        force: ``(theta, q, q_dot, memory) -> tau`` over a batch (B,);
        input: ``(theta, u, t) -> u`` (one input's whole series);
        sensor: ``(theta, y, memory) -> (y, memory)`` for one output over a batch;
        parameter: ``(theta, params) -> params``.
    memory : callable, optional
        force: ``(theta, positions) -> memory`` along the joint's measured positions (m,),
        read at each segment's start; sensor: ``(theta, y, y_dot) -> memory`` at the
        segment's start, (B,).
    advance : callable, optional
        force: ``(theta, memory, dq) -> memory`` after a step that moved the joint by dq.
    log_scale : tuple of bool
        Parameters searched on a logarithmic grid (their range spans decades).
    estimate : callable, optional
        ``(y) -> theta``: a start read off the measured output itself (a quantizer's
        step from the lattice its readings sit on), for a sensor effect.
    negligible : callable, optional
        ``(theta) -> bool``: the fitted size is too small to matter physically (1 % of
        the experiment's largest force, 2 % of a parameter), so the candidate cannot be
        the verdict however much of a tiny gap it closes.
    constants : tuple of float
        Fixed numbers of the law the compiled replay needs (the sign smoothing).
    sizes : mapping, optional
        The arguments of :func:`library` that built it (its bounds and its law depend on
        them): the same call rebuilds the same effect (:mod:`.export`).
    """

    name: str
    kind: str
    location: str
    param_names: tuple[str, ...]
    lower: tuple[float, ...]
    upper: tuple[float, ...]
    initial: tuple[float, ...]
    apply: Callable
    memory: Callable | None = None
    advance: Callable | None = None
    log_scale: tuple[bool, ...] = ()
    constants: tuple[float, ...] = ()
    estimate: Callable | None = None
    negligible: Callable | None = None
    sizes: dict | None = dataclasses.field(default=None, compare=False, hash=False)

    @property
    def block(self) -> str:
        """The block of the chain it belongs to: actuator, load, sensor or model."""
        if self.name in ("elastic_damping", "sheath_compliance", "cable_slack"):
            return "transmission"
        return BLOCKS[self.kind]


@dataclass(frozen=True)
class Combination:
    """Effects acting together (the diagnosis's forward selection): ``parts`` in the
    order they were chosen, ``values`` the parameters of each, and ``free`` which of
    them a fit moves (the others held at their values). It offers a fit the free parts'
    parameters as one vector, in the parts' order, with their bounds; with more than
    one part free (the joint refit) a fit starts from ``values``, not from a grid.

    A replay applies the parameter changes in order, then the inputs' transformations,
    sums the forces, and passes the outputs through the sensors in order
    (:func:`.replay.composable` says which sets a replay can run)."""

    parts: tuple[Effect, ...]
    values: tuple[tuple[float, ...], ...]
    free: tuple[bool, ...]

    def _free_parts(self) -> list[Effect]:
        return [p for p, f in zip(self.parts, self.free) if f]

    def _joined(self, field: str) -> tuple:
        joined = ()
        for part in self._free_parts():
            values = getattr(part, field)
            joined += tuple(values) if values else (False,) * len(part.param_names)
        return joined

    @property
    def param_names(self) -> tuple[str, ...]:
        return self._joined("param_names")

    @property
    def lower(self) -> tuple[float, ...]:
        return self._joined("lower")

    @property
    def upper(self) -> tuple[float, ...]:
        return self._joined("upper")

    @property
    def log_scale(self) -> tuple[bool, ...]:
        return self._joined("log_scale")

    @property
    def initial(self) -> tuple[float, ...]:
        if sum(self.free) == 1:
            return self._free_parts()[0].initial
        return tuple(v for values, f in zip(self.values, self.free) if f for v in values)

    @property
    def grid(self) -> bool:
        """Whether a fit searches a grid for its start (one part free) or starts at
        ``values`` (the joint refit of parts already fitted one by one)."""
        return sum(self.free) == 1

    @property
    def single(self) -> Effect | None:
        """The one free part, when there is one."""
        free = self._free_parts()
        return free[0] if len(free) == 1 else None

    def pairs(self, theta) -> list[tuple[Effect, np.ndarray]]:
        """Every part with its parameters, the free ones taken in turn from ``theta``."""
        theta = np.asarray(theta, dtype=float)
        out, used = [], 0
        for part, values, free in zip(self.parts, self.values, self.free):
            if free:
                n = len(part.param_names)
                out.append((part, theta[used:used + n]))
                used += n
            else:
                out.append((part, np.asarray(values, dtype=float)))
        return out


def _smooth_sign(rate, v):
    return np.tanh(rate / v)


def library(model, scale: float, rates, spans, dt: float, input_peaks=None) -> list[Effect]:
    """Every candidate for ``model``.

    Parameters
    ----------
    scale : float
        Largest generalized force the inputs produce [N m or N]: bounds forces.
    rates : mapping of str to float
        Largest rate of each joint [rad/s or m/s]: bounds viscous coefficients, sets the
        friction laws' sign smoothing.
    spans : sequence of float
        Range of each output over the experiment: bounds sensor effects.
    dt : float
        Integration step of the replay [s]: bounds the friction laws' stiffness.
    input_peaks : sequence of float, optional
        Largest magnitude of each input, in its own unit: bounds saturation limits
        (default: ``scale``, for inputs that are forces).
    """
    effects = []
    for name, joint in model.joints.items():
        inertia = float(getattr(model.params, joint.inertia))
        effects += _friction(name, scale, max(float(rates[name]), 1e-9), dt / inertia)
    peaks = list(input_peaks) if input_peaks is not None else [scale] * len(model.inputs)
    for name, peak in zip(model.inputs, peaks):
        peak = max(float(peak), 1e-12)
        effects += [
            Effect("saturation", "input", name, ("limit",), (0.01 * peak,), (peak,),
                   (0.5 * peak,), lambda theta, u, t: np.clip(u, -theta[0], theta[0]),
                   negligible=lambda theta, peak=peak: theta[0] > 0.99 * peak),
            Effect("time_delay", "input", name, ("delay",), (0.0,), (0.1,), (0.01,),
                   lambda theta, u, t: np.interp(t - theta[0], t, u, left=u[0]),
                   negligible=lambda theta: theta[0] < 0.5 * dt),
        ]
    for name, span in zip(model.outputs, spans):
        span = max(float(span), 1e-12)
        effects += [
            Effect("quantization", "sensor", name, ("step",), (1e-5 * span,), (0.05 * span,),
                   (1e-3 * span,), lambda theta, y, memory: (
                       theta[0] * np.floor(y / theta[0] + 0.5), memory),
                   memory=lambda theta, y, y_dot: y, log_scale=(True,),
                   estimate=lambda y, lo=1e-5 * span, hi=0.05 * span: (lattice_step(y, lo, hi),)),
            Effect("backlash", "sensor", name, ("width",), (1e-5 * span,), (0.1 * span,),
                   (1e-2 * span,), _play, memory=lambda theta, y, y_dot: y,
                   log_scale=(True,)),
        ]
    names = getattr(model, "mismatch", None) or [f.name for f in dataclasses.fields(model.params)]
    dampings = {getattr(joint, "damping", None) for joint in model.joints.values()}
    for name in names:
        value = getattr(model.params, name)
        if not isinstance(value, float) or value == 0.0 or name in dampings:
            continue
        effects.append(Effect(
            "parameter_mismatch", "parameter", name, ("factor",), (0.5,), (2.0,), (1.0,),
            lambda theta, p, name=name: dataclasses.replace(
                p, **{name: getattr(p, name) * theta[0]}),
            negligible=lambda theta: abs(theta[0] - 1.0) < 0.02))
    effects += _structural(model, dt)
    sizes = {"scale": float(scale), "rates": {k: float(v) for k, v in rates.items()},
             "spans": [float(v) for v in spans], "dt": float(dt),
             "input_peaks": None if input_peaks is None else [float(v) for v in input_peaks]}
    return [dataclasses.replace(e, sizes=sizes) for e in effects]


def _friction(joint: str, scale: float, rate_scale: float, step_per_inertia: float
              ) -> list[Effect]:
    """The friction laws and a constant offset force at one joint; ``step_per_inertia``
    is h / J [s / (kg m^2)]."""
    v = SIGN_SMOOTHING * rate_scale
    # A viscous coefficient c beyond J / h would make RK4's step unstable.
    viscous_max = min(2.0 * scale / rate_scale, 1.0 / step_per_inertia)

    def coulomb(theta, q, qd, memory):
        return -theta[0] * _smooth_sign(qd, max(v, theta[0] * step_per_inertia))

    def stiction(theta, q, qd, memory):
        f_c, f_s, v_s = theta
        width = max(v, max(f_c, f_s) * step_per_inertia)
        return -(f_c + (f_s - f_c) * np.exp(-(qd / v_s) ** 2)) * _smooth_sign(qd, width)

    def viscous(theta, q, qd, memory):
        return -theta[0] * qd

    def offset(theta, q, qd, memory):
        return np.full_like(qd, theta[0])

    def dahl(theta, q, qd, memory):
        return -memory

    def dahl_start(theta, positions):
        return dahl_history(np.ascontiguousarray(positions, dtype=float), float(theta[0]),
                            float(theta[1]))

    def dahl_advance(theta, memory, dq):
        f_c, presliding = theta
        direction = np.sign(dq)
        return direction * f_c + (memory - direction * f_c) * np.exp(-np.abs(dq) / presliding)

    small = 0.01 * scale

    return [
        Effect("coulomb_friction", "force", joint, ("F_c",), (0.0,), (scale,), (0.1 * scale,),
               coulomb, constants=(v, step_per_inertia),
               negligible=lambda theta: theta[0] < small),
        Effect("stiction", "force", joint, ("F_c", "F_s", "v_s"),
               (0.0, 0.0, 1e-3 * rate_scale), (scale, 2 * scale, 0.5 * rate_scale),
               (0.1 * scale, 0.2 * scale, 0.05 * rate_scale), stiction,
               log_scale=(False, False, True), constants=(v, step_per_inertia),
               negligible=lambda theta: max(theta[0], theta[1]) < small),
        Effect("dahl_friction", "force", joint, ("F_c", "z_0"), (0.0, 1e-6), (scale, 0.1),
               (0.1 * scale, 1e-3), dahl, memory=dahl_start, advance=dahl_advance,
               log_scale=(False, True), constants=(v, step_per_inertia),
               negligible=lambda theta: theta[0] < small),
        Effect("viscous_friction", "force", joint, ("c",), (0.0,), (viscous_max,),
               (0.1 * viscous_max,), viscous,
               negligible=lambda theta: theta[0] * rate_scale < small),
        Effect("offset", "force", joint, ("tau_0",), (-scale,), (scale,), (0.0,), offset,
               negligible=lambda theta: abs(theta[0]) < small),
    ]


def lattice_step(y: np.ndarray, lower: float, upper: float, strength: float = 0.5) -> float:
    """The coarsest step in [lower, upper] whose lattice the readings ``y`` sit on.

    For each candidate step the readings' phases on its lattice are averaged as unit
    vectors: readings on the lattice give a mean of length 1, readings spread over it 0.
    Every sub-multiple of a quantizer's step scores as high as the step, so the answer is
    the peak of the largest step scoring at least ``strength`` of the best. At most
    ``MAX_READINGS`` readings, drawn at random, keep the cost bounded. The steps are
    searched 0.35 % apart, which resolves the lattice of a quantizer coarse enough to
    matter (a few tens of levels over the record); a fine one (an encoder's hundreds of
    levels) is beyond it, and there the replay's own scan decides.
    """
    y = np.asarray(y, dtype=float)
    if len(y) > MAX_READINGS:
        y = np.random.default_rng(0).choice(y, MAX_READINGS, replace=False)
    values, counts = np.unique(np.round(y, 12), return_counts=True)
    weights = counts / counts.sum()
    steps = np.geomspace(lower, upper, 2500)
    score = np.abs(np.exp(2j * np.pi * values[None, :] / steps[:, None]) @ weights)
    i = int(np.nonzero(score >= strength * score.max())[0][-1])
    while i > 0 and score[i - 1] >= score[i]:
        i -= 1
    return float(steps[i])


def _play(theta, y, memory):
    """The sensor's reading through a play of ``width``: it follows the joint only when
    the joint pushes it from one side of the gap."""
    half = 0.5 * theta[0]
    reading = np.clip(memory, y - half, y + half)
    return reading, reading


def _structural(model, dt: float) -> list[Effect]:
    """Elastic damping where the nominal has none, and the model's declared variants."""
    effects = []
    for name, upper_bound in getattr(model, "elastic", {}).items():
        if getattr(model.params, name) != 0.0:
            continue
        upper = upper_bound(model.params, dt)
        effects.append(Effect(
            "elastic_damping", "parameter", name, (name,), (0.0,), (upper,), (0.1 * upper,),
            lambda theta, p, name=name: dataclasses.replace(p, **{name: float(theta[0])})))
    for effect_name, (location, spec) in getattr(model, "variants", {}).items():
        fixed = spec.get("set", {})
        names = tuple(k for k in spec if k != "set")
        effects.append(Effect(
            effect_name, "parameter", location, names,
            tuple(spec[k][0] for k in names), tuple(spec[k][1] for k in names),
            tuple(spec[k][2] for k in names),
            lambda theta, p, names=names, fixed=fixed: dataclasses.replace(
                p, **fixed, **{k: float(value) for k, value in zip(names, theta)})))
    return effects
