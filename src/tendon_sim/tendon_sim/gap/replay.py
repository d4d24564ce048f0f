"""Replaying an experiment through a model, with unmodelled effects or without.

Three ways, all batched over segments (x shape (B, n)) and integrated by RK4 with the
input held over each sample step, split into the model's ``substeps`` (the plant node's):

* ``open_loop``: one segment, started at the first sample's measured state, driven by
  the recorded inputs. Honest when the plant does not integrate its input.
* ``multiple_shooting``: the state is re-initialised from the measured outputs (and
  their rates: the table's ``<output>_dot`` or a derivative, both smoothed over
  ``smoothing`` seconds) every ``horizon`` seconds, so a plant that integrates its input
  cannot drift away; the recorded inputs drive it in between.
* ``closed_loop``: one segment; the declared controller (:class:`PidSpec`) computes the
  input it names from a recorded reference and the simulated measurement, as the real
  loop did; other inputs come from the recording. The commands it gave can be returned
  beside the outputs (``commands``): under a stiff loop an effect hardly moves the
  outputs and shows in the effort the loop had to spend instead.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.signal import savgol_filter

from ubhand_description.core.validation import ConfigError, Field, validate

from . import compiled
from .data import Experiment
from .effects import Combination, Effect
from .models import GapModel

METHODS = ("open_loop", "multiple_shooting", "closed_loop")
RATE_WINDOW = 0.02    # [s]: default Savitzky-Golay window of the state that starts a segment


@dataclass(frozen=True)
class PidSpec:
    """``controller: {type: pid, reference, measured, output, kp, ki, kd, derivative,
    u_min, u_max}``: u = kp e + ki integral(e) + kd d/dt(e or -measured), clipped to
    [u_min, u_max] with the integral frozen while clipped (conditional integration)."""

    reference: str
    measured: str
    output: str
    kp: float
    ki: float = 0.0
    kd: float = 0.0
    derivative: str = "measurement"
    u_min: float = -math.inf
    u_max: float = math.inf


PID_SCHEMA = {
    "type": Field("str", choices=("pid",)),
    "reference": Field("str"), "measured": Field("str"), "output": Field("str"),
    "kp": Field("float"), "ki": Field("float", default=0.0), "kd": Field("float", default=0.0),
    "derivative": Field("str", default="measurement", choices=("measurement", "error")),
    "u_min": Field("float", default=-math.inf), "u_max": Field("float", default=math.inf),
}


def pid_from_mapping(values, model: GapModel, source: str) -> PidSpec:
    """Validate a ``controller`` mapping against the model's signal names."""
    config = validate(source, values, PID_SCHEMA)
    config.pop("type")
    if config["measured"] not in model.outputs:
        raise ConfigError(f"{source}: controller.measured {config['measured']!r} is not an "
                          f"output of model {model.name} {list(model.outputs)}.")
    if config["output"] not in model.inputs:
        raise ConfigError(f"{source}: controller.output {config['output']!r} is not an "
                          f"input of model {model.name} {list(model.inputs)}.")
    if config["u_min"] >= config["u_max"]:
        raise ConfigError(f"{source}: controller.u_min must be below u_max.")
    return PidSpec(**config)


def stack(exp: Experiment, names) -> np.ndarray:
    """Named signals as columns, shape (m, len(names))."""
    return np.stack([exp.signals[n] for n in names], axis=1)


def smoothing_window(exp: Experiment, smoothing: float) -> int:
    """The Savitzky-Golay window of ``smoothing`` seconds in samples: odd, at least 5,
    at most the record."""
    window = max(5, int(round(smoothing / exp.dt)) | 1)
    if window > len(exp.t):
        window = len(exp.t) - (1 - len(exp.t) % 2)
    return window


def has_table_rates(model: GapModel, exp: Experiment, every: bool = False) -> bool:
    """Whether the table measured a rate ``<output>_dot`` of any (``every``: of each) of
    the model's outputs."""
    return (all if every else any)(f"{name}_dot" in exp.signals for name in model.outputs)


# A fit replays one experiment some 50 times with the same smoothing: its filtered
# outputs and rates (30 ms of Savitzky-Golay for 60 s at 1 kHz) are kept for the last few
# sets of output columns, by identity (the columns held so that no id is reused): an
# experiment with an input reversed (replay_fault) shares its outputs' filtering too.
_FILTERED: dict[tuple, tuple[tuple, np.ndarray]] = {}
_FILTERED_KEPT = 16


def _filtered(kind: str, model: GapModel, exp: Experiment, smoothing: float,
              table_rates: bool, compute) -> np.ndarray:
    names = [*model.outputs, *(f"{n}_dot" for n in model.outputs
                               if table_rates and f"{n}_dot" in exp.signals)]
    columns = tuple(exp.signals[n] for n in names)
    key = (kind, tuple(names), tuple(map(id, columns)), exp.dt, smoothing, table_rates)
    kept = _FILTERED.get(key)
    if kept is not None and all(a is b for a, b in zip(kept[0], columns)):
        return kept[1]
    value = compute()
    value.setflags(write=False)
    if len(_FILTERED) >= _FILTERED_KEPT:
        _FILTERED.pop(next(iter(_FILTERED)))
    _FILTERED[key] = (columns, value)
    return value


def measured_rates(model: GapModel, exp: Experiment, smoothing: float = RATE_WINDOW,
                   table_rates: bool = True) -> np.ndarray:
    """Each output's rate: the table's ``<output>_dot`` where it has one and
    ``table_rates`` is set, else a Savitzky-Golay derivative over ``smoothing`` seconds
    (a plain difference of quantized positions is mostly noise), shape (m, n_outputs),
    read-only."""
    return _filtered("rates", model, exp, smoothing, table_rates,
                     lambda: _rates(model, exp, smoothing, table_rates))


def _rates(model: GapModel, exp: Experiment, smoothing: float, table_rates: bool
           ) -> np.ndarray:
    window = smoothing_window(exp, smoothing)
    rates = []
    for name in model.outputs:
        if table_rates and f"{name}_dot" in exp.signals:
            rates.append(exp.signals[f"{name}_dot"])
        else:
            rates.append(savgol_filter(exp.signals[name], window, 2, deriv=1, delta=exp.dt))
    return np.stack(rates, axis=1)


def smoothed_outputs(model: GapModel, exp: Experiment, smoothing: float = RATE_WINDOW
                     ) -> np.ndarray:
    """The outputs through the same Savitzky-Golay filter, shape (m, n_outputs),
    read-only: a state started there is off by a fraction of a quantizer's step, not by up
    to half of it."""
    return _filtered("outputs", model, exp, smoothing, False, lambda: savgol_filter(
        stack(exp, model.outputs), smoothing_window(exp, smoothing), 2, axis=0))


def replay(model: GapModel, exp: Experiment, method: str = "multiple_shooting",
           horizon: float = 0.5, effect: Effect | None = None, theta=None,
           controller: PidSpec | None = None, engine: str = "compiled",
           smoothing: float = RATE_WINDOW, segments=None, table_rates: bool = True,
           commands: bool = False, board=None) -> np.ndarray:
    """Outputs simulated by ``method``, shape (m, n_outputs); each segment's first sample
    equals the measurement; its rates are the table's where ``table_rates`` (see
    :func:`measured_rates`). ``segments`` (indices into the multiple-shooting segments)
    replays only those; the others' samples stay the measurement. ``engine`` "compiled"
    runs a built-in model's compiled loop (:mod:`.compiled`), "python" the loop below,
    which any model of the protocol can use. ``commands`` with a ``controller``: one
    more column, the command the controller gave at each sample (before any effect on
    its input acts; the last sample's, which drives nothing, is the recorded one),
    shape (m, n_outputs + 1). ``board(readings, index)``, python engine only: what a
    board reads of the outputs (B, n_outputs) at samples ``index`` (B,), noise and
    quantization, which the controller then sees and the replay returns (a rig made
    from the model, as the blind benchmark makes its closed-loop runs)."""
    params = model.params
    t = exp.t
    m, h = len(t), exp.dt
    u = stack(exp, model.inputs).copy()
    pairs = [*model.fixed, *effect_pairs(effect, theta)]
    problem = composable([e for e, _ in pairs], controller)
    if problem:
        raise ValueError(problem)
    for part, values in pairs:
        if part.kind == "parameter":
            params = part.apply(values, params)
    loop_column = model.inputs.index(controller.output) if controller is not None else None
    in_loop = None
    for part, values in pairs:
        if part.kind != "input":
            continue
        column = model.inputs.index(part.location)
        if column == loop_column:
            in_loop = (part, values)
        else:
            u[:, column] = part.apply(values, u[:, column], t)
    forces = [(part, values) for part, values in pairs if part.kind == "force"]
    sensors = [(part, values) for part, values in pairs if part.kind == "sensor"]
    y = stack(exp, model.outputs)
    y_dot = measured_rates(model, exp, smoothing, table_rates)
    if method == "multiple_shooting":
        steps = max(1, int(round(horizon / h)))
    else:
        steps = m - 1
    starts = np.arange(0, m - 1, steps)
    if segments is not None and method == "multiple_shooting":
        starts = starts[segments]
    smoothed = smoothed_outputs(model, exp, smoothing)
    start_outputs, start_rates = smoothed[starts], y_dot[starts]
    if method != "multiple_shooting":
        # One segment starts at rest at the first sample's measured outputs (the issue's
        # convention for an experiment), with the table's rates if it measured them: a
        # smoothing or a derivative at the record's edge is one-sided, and a fast element
        # (the rig's tendon mass) turns its error into a transient that outweighs the
        # effect sought.
        start_outputs = y[starts]
        if not (table_rates and has_table_rates(model, exp, every=True)):
            start_rates = np.zeros_like(start_rates)
    x = model.initial_state(start_outputs, start_rates, params)
    memories = []
    for part, values in forces:
        if part.memory is None:
            memories.append(None)
            continue
        history = model.initial_state(smoothed, y_dot, params)
        memories.append(part.memory(values, history[:, model.joints[part.location].position]
                                    )[starts])
    # The recorded command where the loop gives none (the last sample).
    commanded = (u[:, loop_column].copy() if commands and controller is not None
                 else None)
    if board is not None and engine != "python":
        raise ValueError("a board reading the outputs needs engine='python'")
    if getattr(model, "compiled", None) is not None and engine == "compiled":
        simulated = _run_compiled(model, params, u, y, x, starts, steps, h, forces,
                                  memories, sensors, in_loop, controller, exp, commanded)
        return simulated if commanded is None else np.column_stack([simulated, commanded])
    applied = [JointForce(model, part, values, params, memory)
               for (part, values), memory in zip(forces, memories)]
    sensor_columns = [model.outputs.index(part.location) for part, _ in sensors]
    sensor_memories = [part.memory(values, y[starts, column], None)
                       for (part, values), column in zip(sensors, sensor_columns)]
    loop = _Pid(controller, model, exp, starts) if controller is not None else None
    history = _InputHistory(*in_loop, t) if in_loop is not None else None

    simulated = y.copy()
    reading = y[starts].copy()
    for j in range(steps):
        index = starts + j
        live = index + 1 < m
        if not live.any():
            break
        u_now = u[np.minimum(index, m - 1)].copy()
        if loop is not None:
            command = loop.command(index, reading)
            if commanded is not None:
                commanded[index[live]] = command[live]
            u_now[:, loop_column] = history.applied(index, command) if history else command
        x = advance(model, params, applied, x, u_now, h)
        out = np.array(model.output(x, params), dtype=float)
        for k, ((part, values), column) in enumerate(zip(sensors, sensor_columns)):
            out[:, column], sensor_memories[k] = part.apply(values, out[:, column],
                                                            sensor_memories[k])
        if board is not None:
            out = board(out, np.minimum(index + 1, m - 1))
        reading = out
        simulated[index[live] + 1] = out[live]
    return simulated if commanded is None else np.column_stack([simulated, commanded])


def advance(model: GapModel, params, forces: list["JointForce"], x: np.ndarray,
            u: np.ndarray, h: float) -> np.ndarray:
    """The batch of states ``x`` (B, n) one sample step ``h`` [s] on, ``u`` (B, m) held:
    ``model.substeps`` RK4 steps of ``model.f`` with ``forces`` added at their joints,
    each force's memory advanced by the step's travel."""
    def f(state):
        dx = model.f(0.0, state, u, params)
        for force in forces:
            force.add(dx, state)
        return dx

    dt = h / model.substeps
    for _ in range(model.substeps):
        for force in forces:
            force.hold(x, dt)
        k1 = f(x)
        k2 = f(x + 0.5 * dt * k1)
        k3 = f(x + 0.5 * dt * k2)
        k4 = f(x + dt * k3)
        x_next = x + (dt / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4)
        for force in forces:
            force.moved(x, x_next)
        x = x_next
    return x


def effect_pairs(effect, theta) -> list[tuple[Effect, np.ndarray]]:
    """``effect`` (an :class:`.effects.Effect`, a :class:`.effects.Combination` or None)
    with ``theta`` as (effect, parameters) pairs, one per effect acting."""
    if effect is None:
        return []
    if isinstance(effect, Combination):
        return effect.pairs(theta)
    return [(effect, np.asarray(theta, dtype=float))]


def composable(effects, controller: "PidSpec | None" = None) -> str:
    """Why a replay cannot run ``effects`` together ('' when it can): each at most once;
    besides constant offsets, at most one force (the compiled loop has one force law);
    one sensor effect; one effect on the input a declared controller drives."""
    seen = set()
    for e in effects:
        if (e.name, e.location) in seen:
            return f"{e.name} at {e.location} twice"
        seen.add((e.name, e.location))
    laws = [e for e in effects if e.kind == "force" and e.name != "offset"]
    if len(laws) > 1:
        return (f"two force laws ({laws[0].name} at {laws[0].location}, {laws[1].name} at "
                f"{laws[1].location}): a replay adds one besides offsets")
    if sum(e.kind == "sensor" for e in effects) > 1:
        return "two sensor effects: a replay passes the outputs through one"
    if controller is not None and sum(
            e.kind == "input" and e.location == controller.output for e in effects) > 1:
        return f"two effects on {controller.output}, the input the controller drives"
    return ""


class JointForce:
    """A generalized force at one joint, turned into accelerations of every joint."""

    def __init__(self, model, effect, theta, params, memory0):
        self.model, self.effect, self.theta, self.params = model, effect, theta, params
        self.names = list(model.joints)
        self.joint = model.joints[effect.location]
        self.column = self.names.index(effect.location)
        self.velocities = [model.joints[n].velocity for n in self.names]
        self.memory = memory0

    def hold(self, x, dt):
        """The memory the force uses over a step (Dahl's: half a step of travel ahead)."""
        self.held = self.memory
        if self.effect.advance is not None:
            self.held = self.effect.advance(self.theta, self.memory,
                                            0.5 * dt * x[:, self.joint.velocity])

    def add(self, dx, x):
        tau = self.effect.apply(self.theta, x[:, self.joint.position],
                                x[:, self.joint.velocity], self.held)
        if self.model.inverse_mass is None:
            dx[:, self.joint.velocity] += tau / getattr(self.params, self.joint.inertia)
        else:
            gains = self.model.inverse_mass(x, self.params)[:, :, self.column]
            dx[:, self.velocities] += gains * tau[:, None]

    def moved(self, x, x_next):
        if self.effect.advance is not None:
            position = self.joint.position
            self.memory = self.effect.advance(self.theta, self.memory,
                                              x_next[:, position] - x[:, position])


class _Pid:
    """The declared PID, batched over segments, reading the simulated measurement."""

    def __init__(self, spec: PidSpec, model: GapModel, exp: Experiment, starts):
        self.spec, self.h = spec, exp.dt
        self.reference = exp.signals[spec.reference]
        self.column = model.outputs.index(spec.measured)
        self.integral = np.zeros(len(starts))
        self.previous = None

    def command(self, index, reading):
        s = self.spec
        measured = reading[:, self.column]
        error = self.reference[index] - measured
        signal = -measured if s.derivative == "measurement" else error
        rate = (np.zeros_like(error) if self.previous is None
                else (signal - self.previous) / self.h)
        self.previous = signal
        unclipped = s.kp * error + s.ki * (self.integral + error * self.h) + s.kd * rate
        command = np.clip(unclipped, s.u_min, s.u_max)
        self.integral = np.where(command == unclipped, self.integral + error * self.h,
                                 self.integral)
        return command


class _InputHistory:
    """An input effect on the controller's output, applied causally: the effect sees the
    recent history of commands (a delay reaches at most 0.1 s back)."""

    def __init__(self, effect, theta, t):
        self.effect, self.theta, self.t = effect, theta, t
        self.commands = np.zeros(len(t))
        self.reach = int(math.ceil(0.1 / (t[1] - t[0]))) + 2

    def applied(self, index, command):
        i = int(index[0])
        self.commands[i] = command[0]
        first = max(0, i - self.reach)
        window = self.effect.apply(self.theta, self.commands[first:i + 1], self.t[first:i + 1])
        return np.full_like(command, window[-1])


_EMPTY = np.zeros(0)


def _run_compiled(model, params, u, y, x0, starts, steps, h, forces, memories, sensors,
                  in_loop, controller, exp, commanded=None):
    code = model.compiled
    if code.pad_inputs:
        u = np.concatenate([u, np.zeros((len(u), code.pad_inputs))], axis=1)
    names = list(model.joints)
    bias = np.zeros(len(names))
    law, memory0 = None, None
    for (part, values), memory in zip(forces, memories):
        if part.name == "offset":
            bias[names.index(part.location)] += values[0]
        else:
            law, memory0 = (part, values), memory
    force_code = compiled.FORCE_CODES[law[0].name] if law else 0
    joint = model.joints[law[0].location] if law else None
    sensor = sensors[0] if sensors else None
    sensor_code = compiled.SENSOR_CODES[sensor[0].name] if sensor else 0
    input_code = compiled.INPUT_CODES[in_loop[0].name] if in_loop else 0
    if controller is not None:
        s = controller
        pid = np.array([s.kp, s.ki, s.kd, 1.0 if s.derivative == "measurement" else 0.0,
                        s.u_min, s.u_max])
        reference = np.asarray(exp.signals[s.reference], dtype=float)
        pid_input, pid_measured = model.inputs.index(s.output), model.outputs.index(s.measured)
    else:
        pid, reference, pid_input, pid_measured = _EMPTY, _EMPTY, 0, 0
    return compiled.run(
        code.rhs, code.outputs, np.ascontiguousarray(x0, dtype=float),
        np.ascontiguousarray(u, dtype=float), starts.astype(np.int64), int(steps), float(h),
        int(model.substeps),
        code.pack(params), len(model.joints), bias, force_code,
        names.index(law[0].location) if law else 0,
        joint.position if joint else 0, joint.velocity if joint else 0,
        np.asarray(law[1], dtype=float) if law else _EMPTY,
        np.array(law[0].constants if law and law[0].constants else (1.0, 0.0)),
        np.ascontiguousarray(memory0, dtype=float) if memory0 is not None else _EMPTY,
        sensor_code, model.outputs.index(sensor[0].location) if sensor else 0,
        np.asarray(sensor[1], dtype=float) if sensor else _EMPTY,
        np.ascontiguousarray(y[starts], dtype=float),
        np.array(y, dtype=float), pid, reference, pid_input, pid_measured, input_code,
        np.asarray(in_loop[1], dtype=float) if in_loop else _EMPTY,
        commanded if commanded is not None else _EMPTY)
