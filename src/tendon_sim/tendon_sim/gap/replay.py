"""Replaying an experiment through a model, with unmodelled effects or without.

Three ways, all batched over segments (x shape (B, n)) and integrated by RK4 with the
input held over each sample step, split into the model's ``substeps`` (the plant node's):

* ``open_loop``: one segment, started at the first sample's measured state, driven by
  the recorded inputs. Honest when the plant does not integrate its input.
* ``multiple_shooting``: the state is re-initialised from the measured outputs (and
  their rates: the table's ``<output>_dot`` or a derivative, both smoothed over
  ``smoothing`` seconds) every ``horizon`` seconds, so a plant that integrates its input
  cannot drift away; the recorded inputs drive it in between.
* ``closed_loop``: one segment; the declared controller computes the inputs it drives
  from recorded references and the simulated measurement, as the real loop did; other
  inputs come from the recording. The controller is the textbook PID (:class:`PidSpec`,
  compiled) or any object with ``reset()`` and ``update(measured, reference, dt)``
  (:class:`ObjectSpec`, ``package.module:attr``: a user's, or the project's own through
  :mod:`ubhand_control.core.replayed`). The commands it gave can be returned beside the
  outputs (``commands``): under a stiff loop an effect hardly moves the outputs and
  shows in the effort the loop had to spend instead.
"""
from __future__ import annotations

import importlib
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
TRIAL_STEP = 1e-3     # [s]: the step of the sample an object controller answers when declared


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

    @property
    def drives(self) -> tuple[str, ...]:
        """The model inputs the controller gives."""
        return (self.output,)

    @property
    def reads(self) -> tuple[str, ...]:
        """The recorded signals it follows, beside the measurement."""
        return (self.reference,)


@dataclass(frozen=True)
class ObjectSpec:
    """``controller: {type: object, object: package.module:attr, parameters: {...},
    measured: [...], reference: [...], output: [...]}``: ``attr(**parameters)`` builds
    the controller, one per replayed segment: an object with ``reset()`` and
    ``update(measured, reference, dt) -> command``, where ``measured`` (n_measured,) is
    the named outputs as the board reads them [SI], ``reference`` (n_reference,) the named
    recorded signals at that sample, ``dt`` the sample step [s], and ``command``
    (n_output,) the named inputs until the next sample. It must read no clock: the
    replay calls it on recorded time, once a sample, between steps of the compiled plant
    (a built-in model) or of the Python loop."""

    target: str
    measured: tuple[str, ...]
    reference: tuple[str, ...]
    output: tuple[str, ...]
    parameters: tuple[tuple[str, object], ...] = ()

    @property
    def drives(self) -> tuple[str, ...]:
        return self.output

    @property
    def reads(self) -> tuple[str, ...]:
        return self.reference

    def build(self):
        """A new controller, reset."""
        controller = load_object(self.target, "controller.object")(**dict(self.parameters))
        controller.reset()
        return controller


def load_object(target: str, source: str):
    """``package.module:attr`` imported."""
    module, _, attr = target.partition(":")
    if not module or not attr:
        raise ConfigError(f"{source} {target!r} is not package.module:attr. Fix: name the "
                          f"module and the attribute, e.g. my_rig.control:PositionLoop.")
    try:
        return getattr(importlib.import_module(module), attr)
    except (ImportError, AttributeError) as error:
        raise ConfigError(f"{source} {target!r}: cannot load it ({error}). Fix: give "
                          f"package.module:attr of something importable from here.") from None


PID_SCHEMA = {
    "type": Field("str", choices=("pid",)),
    "reference": Field("str"), "measured": Field("str"), "output": Field("str"),
    "kp": Field("float"), "ki": Field("float", default=0.0), "kd": Field("float", default=0.0),
    "derivative": Field("str", default="measurement", choices=("measurement", "error")),
    "u_min": Field("float", default=-math.inf), "u_max": Field("float", default=math.inf),
}


OBJECT_SCHEMA = {
    "type": Field("str", choices=("object",)), "object": Field("str"),
    "measured": Field("str_list"), "reference": Field("str_list", default=[]),
    "output": Field("str_list"),
}


def controller_from_mapping(values, model: GapModel, source: str) -> "PidSpec | ObjectSpec":
    """Validate a ``controller`` mapping against the model's signal names; an object
    controller is built once, so that a wrong target or parameter shows here."""
    kind = values.get("type") if isinstance(values, dict) else None
    if kind not in ("pid", "object"):
        raise ConfigError(f"{source}: controller.type {kind!r}: expected pid (the textbook "
                          f"PID), object (package.module:attr of your own) or recorded "
                          f"(alone: the joint control a graph recording was made with).")
    if kind == "pid":
        return pid_from_mapping(values, model, source)
    values = dict(values)
    parameters = values.pop("parameters", None) or {}
    if not isinstance(parameters, dict) or not all(isinstance(k, str) for k in parameters):
        raise ConfigError(f"{source}: controller.parameters: expected a mapping of the "
                          f"constructor's keyword arguments to values, got {parameters!r}.")
    config = validate(source, values, OBJECT_SCHEMA)
    for key, names, kind in (("measured", model.outputs, "output"),
                             ("output", model.inputs, "input")):
        for name in config[key]:
            if name not in names:
                raise ConfigError(f"{source}: controller.{key} {name!r} is not an {kind} "
                                  f"of model {model.name} {list(names)}.")
    if len(set(config["output"])) != len(config["output"]) or not config["output"]:
        raise ConfigError(f"{source}: controller.output {config['output']}: expected one or "
                          f"more different inputs of model {model.name}.")
    spec = ObjectSpec(config["object"], tuple(config["measured"]), tuple(config["reference"]),
                      tuple(config["output"]), tuple(sorted(parameters.items())))
    try:
        command = np.asarray(spec.build().update(np.zeros(len(spec.measured)),
                                                 np.zeros(len(spec.reference)), TRIAL_STEP))
    except ConfigError:
        raise
    except Exception as error:    # a user's code: whatever it raises is a refusal
        raise ConfigError(f"{source}: controller.object {spec.target} (parameters "
                          f"{dict(spec.parameters)}) failed to build or to answer a first "
                          f"sample of zeros: {error}") from None
    if command.shape != (len(spec.output),):
        raise ConfigError(f"{source}: controller.object {spec.target} answers a sample with "
                          f"{command.size} values; controller.output names "
                          f"{len(spec.output)} ({', '.join(spec.output)}). Fix one of them.")
    return spec


def pid_from_mapping(values, model: GapModel, source: str) -> PidSpec:
    """Validate a ``controller: {type: pid, ...}`` mapping against the model's signal
    names."""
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
           controller: "PidSpec | ObjectSpec | None" = None, engine: str = "compiled",
           smoothing: float = RATE_WINDOW, segments=None, table_rates: bool = True,
           commands: bool = False, board=None, disturbance=None) -> np.ndarray:
    """Outputs simulated by ``method``, shape (m, n_outputs); each segment's first sample
    equals the measurement; its rates are the table's where ``table_rates`` (see
    :func:`measured_rates`). ``segments`` (indices into the multiple-shooting segments)
    replays only those; the others' samples stay the measurement. ``engine`` "compiled"
    runs a built-in model's compiled loop (:mod:`.compiled`), "python" the loop below,
    which any model of the protocol can use. ``commands`` with a ``controller``:
    a column more for each input it drives, the command it gave at each sample (before
    any effect on that input acts; the last sample's, which drives nothing, is the
    recorded one), shape (m, n_outputs + n_driven). ``board(readings, index)``, python
    engine only: what a
    board reads of the outputs (B, n_outputs) at samples ``index`` (B,), noise and
    quantization, which the controller then sees and the replay returns (a rig made
    from the model, as the blind benchmark makes its closed-loop runs);
    ``disturbance(index)``, python engine only: what the plant gets (B, n_inputs) beside
    its inputs at samples ``index``, recorded nowhere (a real actuator's torque noise)."""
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
    loop_columns = ([model.inputs.index(name) for name in controller.drives]
                    if controller is not None else [])
    in_loop = None
    for part, values in pairs:
        if part.kind != "input":
            continue
        column = model.inputs.index(part.location)
        if column in loop_columns:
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
    commanded = (u[:, loop_columns].copy() if commands and controller is not None
                 else None)
    if (board is not None or disturbance is not None) and engine != "python":
        raise ValueError("a board reading the outputs or a disturbance needs engine='python'")
    if getattr(model, "compiled", None) is not None and engine == "compiled":
        if isinstance(controller, ObjectSpec):
            simulated = _run_stepped(model, params, u, y, x, starts, steps, h, forces,
                                     memories, sensors, in_loop, controller, exp, commanded)
            return simulated if commanded is None else np.column_stack([simulated, commanded])
        recorded = None if commanded is None else np.ascontiguousarray(commanded[:, 0])
        simulated = _run_compiled(model, params, u, y, x, starts, steps, h, forces,
                                  memories, sensors, in_loop, controller, exp, recorded)
        return simulated if recorded is None else np.column_stack([simulated, recorded])
    applied = [JointForce(model, part, values, params, memory)
               for (part, values), memory in zip(forces, memories)]
    sensor_columns = [model.outputs.index(part.location) for part, _ in sensors]
    sensor_memories = [part.memory(values, y[starts, column], None)
                       for (part, values), column in zip(sensors, sensor_columns)]
    if isinstance(controller, ObjectSpec):
        loop = _ObjectLoop(controller, model, exp, starts)
    else:
        loop = _Pid(controller, model, exp, starts) if controller is not None else None
    history = _InputHistory(*in_loop, t) if in_loop is not None else None
    delayed = (controller.drives.index(in_loop[0].location) if in_loop is not None
               else None)

    simulated = y.copy()
    reading = y[starts].copy()
    for j in range(steps):
        index = starts + j
        live = index + 1 < m
        if not live.any():
            break
        u_now = u[np.minimum(index, m - 1)].copy()
        if loop is not None:
            command = loop.command(index, reading)         # (B, n_driven)
            if commanded is not None:
                commanded[index[live]] = command[live]
            if history is not None:
                command = command.copy()
                command[:, delayed] = history.applied(index, command[:, delayed])
            u_now[:, loop_columns] = command
        if disturbance is not None:
            u_now += disturbance(index)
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


def composable(effects, controller: "PidSpec | ObjectSpec | None" = None) -> str:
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
            e.kind == "input" and e.location in controller.drives for e in effects) > 1:
        return (f"two effects on the inputs the controller drives "
                f"({', '.join(controller.drives)}): a replay applies one")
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
        return command[:, None]


class _ObjectLoop:
    """An :class:`ObjectSpec` controller per segment, reading the simulated measurement."""

    def __init__(self, spec: ObjectSpec, model: GapModel, exp: Experiment, starts):
        self.spec, self.h = spec, exp.dt
        self.controllers = [spec.build() for _ in starts]
        self.columns = [model.outputs.index(name) for name in spec.measured]
        # This loop's own copy: a row handed to a controller is never read again.
        self.reference = (stack(exp, spec.reference) if spec.reference
                          else np.zeros((len(exp.t), 0)))
        self.last = len(exp.t) - 1

    def command(self, index, reading):
        """The commands (B, n_output) at samples ``index`` (B,) for ``reading`` (B,
        n_outputs), one segment's controller each."""
        return np.stack([self.command_one(b, i, reading[b]) for b, i in enumerate(index)])

    def command_one(self, segment: int, index: int, reading) -> np.ndarray:
        """Segment ``segment``'s command (n_output,) at sample ``index``."""
        command = np.asarray(self.controllers[segment].update(
            reading[self.columns], self.reference[min(index, self.last)], self.h),
            dtype=float)
        if command.shape != (len(self.spec.output),):
            raise ValueError(f"controller {self.spec.target} returned a command of shape "
                             f"{command.shape}; expected ({len(self.spec.output)},), one "
                             f"value for each of {list(self.spec.output)}")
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


@dataclass(frozen=True)
class _CompiledPlant:
    """A built-in model's compiled loop's view of the plant and its effects: the force
    law, the offsets as a bias, the sensor effect (:func:`.compiled.run`'s arguments)."""

    rhs: object
    outputs: object
    q: np.ndarray
    substeps: int
    n_joints: int
    bias: np.ndarray
    force_code: int
    joint: int
    position: int
    velocity: int
    force_theta: np.ndarray
    constants: np.ndarray
    memory0: np.ndarray
    sensor_code: int
    sensor_column: int
    sensor_theta: np.ndarray
    pad_inputs: int

    @classmethod
    def of(cls, model, params, forces, memories, sensors) -> "_CompiledPlant":
        code = model.compiled
        names = list(model.joints)
        bias = np.zeros(len(names))
        law, memory0 = None, None
        for (part, values), memory in zip(forces, memories):
            if part.name == "offset":
                bias[names.index(part.location)] += values[0]
            else:
                law, memory0 = (part, values), memory
        joint = model.joints[law[0].location] if law else None
        sensor = sensors[0] if sensors else None
        return cls(
            code.rhs, code.outputs, code.pack(params), int(model.substeps), len(names), bias,
            compiled.FORCE_CODES[law[0].name] if law else 0,
            names.index(law[0].location) if law else 0,
            joint.position if joint else 0, joint.velocity if joint else 0,
            np.asarray(law[1], dtype=float) if law else _EMPTY,
            np.array(law[0].constants if law and law[0].constants else (1.0, 0.0)),
            np.ascontiguousarray(memory0, dtype=float) if memory0 is not None else _EMPTY,
            compiled.SENSOR_CODES[sensor[0].name] if sensor else 0,
            model.outputs.index(sensor[0].location) if sensor else 0,
            np.asarray(sensor[1], dtype=float) if sensor else _EMPTY, code.pad_inputs)

    def padded(self, u: np.ndarray) -> np.ndarray:
        if self.pad_inputs:
            u = np.concatenate([u, np.zeros((len(u), self.pad_inputs))], axis=1)
        return np.ascontiguousarray(u, dtype=float)


def _run_compiled(model, params, u, y, x0, starts, steps, h, forces, memories, sensors,
                  in_loop, controller, exp, commanded=None):
    p = _CompiledPlant.of(model, params, forces, memories, sensors)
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
        p.rhs, p.outputs, np.ascontiguousarray(x0, dtype=float), p.padded(u),
        starts.astype(np.int64), int(steps), float(h), p.substeps, p.q, p.n_joints, p.bias,
        p.force_code, p.joint, p.position, p.velocity, p.force_theta, p.constants, p.memory0,
        p.sensor_code, p.sensor_column, p.sensor_theta,
        np.ascontiguousarray(y[starts], dtype=float),
        np.array(y, dtype=float), pid, reference, pid_input, pid_measured, input_code,
        np.asarray(in_loop[1], dtype=float) if in_loop else _EMPTY,
        commanded if commanded is not None else _EMPTY)


def _run_stepped(model, params, u, y, x0, starts, steps, h, forces, memories, sensors,
                 in_loop, controller, exp, commanded=None):
    """:func:`_run_compiled` for an :class:`ObjectSpec` controller: the compiled plant
    advanced one sample at a time, the controller called in between."""
    p = _CompiledPlant.of(model, params, forces, memories, sensors)
    u = p.padded(u)
    m = len(u)
    simulated = np.array(y, dtype=float)
    loop = _ObjectLoop(controller, model, exp, starts)
    columns = [model.inputs.index(name) for name in controller.drives]
    delayed = controller.drives.index(in_loop[0].location) if in_loop else None
    input_code = compiled.INPUT_CODES[in_loop[0].name] if in_loop else 0
    input_theta = np.asarray(in_loop[1], dtype=float) if in_loop else _EMPTY
    tau = np.zeros(p.n_joints)
    step = compiled.stepper(p.rhs, p.outputs)
    h = float(h)
    for b, start in enumerate(starts):
        x = np.ascontiguousarray(x0[b], dtype=float)
        memory = p.memory0[b] if p.memory0.size else 0.0
        reading = simulated[start].copy()
        sensor_memory = reading[p.sensor_column] if p.sensor_code else 0.0
        history = np.zeros(m)
        for i in range(start, min(start + steps, m - 1)):
            command = loop.command_one(b, i, reading)
            if commanded is not None:
                commanded[i] = command
            u_now = u[i].copy()
            u_now[columns] = command
            if delayed is not None:
                history[i] = command[delayed]
                u_now[columns[delayed]] = compiled.loop_input(input_code, input_theta,
                                                              history, i, h)
            x, memory, reading, sensor_memory = step(
                x, u_now, h, p.substeps, p.q, tau, p.bias, p.force_code, p.joint, p.position,
                p.velocity, p.force_theta, p.constants, memory, p.sensor_code, p.sensor_theta,
                p.sensor_column, sensor_memory)
            simulated[i + 1] = reading
    return simulated
