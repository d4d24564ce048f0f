"""The fix fed back into the simulator: a diagnosis's effects as a corrected model.

``sim2real diagnose ... --export FILE`` writes a YAML document::

    model: dlr_joint              # a built-in model
    params: {J_j: ..., ...}       # the nominal parameters the diagnosis replayed
    controller: {...}             # the --params file's, if it declared one
    effects:                      # the nominal's own effects, then the verdict's
      - effect: coulomb_friction
        location: link
        params: {F_c: 0.0301}
        library: {scale, rates, spans, dt, input_peaks}   # what it was sized with

The same document is

* a nominal for a new diagnosis (``--params FILE``): :func:`corrected_model` makes the
  model with these effects fixed (:attr:`.models.GapModel.fixed`), so that a recording of
  the corrected simulator diagnosed against it finds ``none``;
* a "reality" for the plant node (its ``reality_file`` parameter): :class:`EffectPlant`
  steps the same model with the same effects, sample by sample, as the replays do.

Each effect is rebuilt from the effect library (:func:`.effects.library`) with the sizes
it was fitted with: a friction law's sign smoothing depends on them, so the rebuilt law is
the fitted one. A diagnosis against a corrected model exports its effects and the new
ones, each with its own sizes.
"""
from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import yaml

from ubhand_description.core.validation import ConfigError

from .effects import library
from .models import MODELS, GapModel
from .replay import JointForce, advance, composable

KEYS = ("model", "params", "effects", "controller")
ENTRY_KEYS = {"effect", "location", "params", "library"}
SIZES = ("scale", "rates", "spans", "dt", "input_peaks")
# [s]: the longest input history an online time delay looks back on (the library's bound).
DELAY_REACH = 0.1


def exported(result: dict, model: GapModel, controller: dict | None = None) -> dict:
    """The corrected-model document (module docstring) of a diagnosis ``result`` of
    ``model`` (with the ``--params`` file's ``controller`` mapping, kept for the next
    diagnosis); a result without a valid replay has no effects to give and is refused."""
    verdict = result["verdict"]
    if "library" not in result:
        raise ConfigError(f"--export: no valid replay ({verdict.get('reason', '')}): no "
                          f"effect was fitted, nothing to export.")
    if verdict.get("effects") and not result["library"]:
        raise ConfigError("--export: the effects were not built by the effect library "
                          "(no sizes to rebuild them from): nothing to export.")
    own = [{"effect": e.name, "location": e.location,
            "params": dict(zip(e.param_names, map(float, theta))), "library": e.sizes}
           for e, theta in model.fixed]
    found = [{"effect": e["effect"], "location": e["location"], "params": dict(e["params"]),
              "library": result["library"]} for e in verdict.get("effects", [])]
    document = {"model": model.name,
                "params": {k: float(v) for k, v in dataclasses.asdict(model.params).items()},
                "effects": own + found}
    if controller:
        document["controller"] = dict(controller)
    return document


def write_export(document: dict, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(yaml.safe_dump(document, sort_keys=False), encoding="utf-8")
    return path


def read_document(path: str, source: str | None = None) -> dict:
    """A corrected-model (or ``--params``) document, its keys checked; errors name
    ``source`` (default: the path)."""
    source = source or path
    if not Path(path).is_file():
        raise ConfigError(f"{source}: file not found.")
    try:
        data = yaml.safe_load(Path(path).read_text(encoding="utf-8")) or {}
    except yaml.YAMLError as error:
        raise ConfigError(f"{source}: not YAML ({error}).") from None
    if not isinstance(data, dict):
        raise ConfigError(f"{source}: expected a mapping with keys {list(KEYS)}.")
    unknown = sorted(set(data) - set(KEYS))
    if unknown:
        raise ConfigError(f"{source}: unknown key(s) {unknown}; allowed: {', '.join(KEYS)}.")
    return data


def fixed_effects(model: GapModel, data: dict, source: str) -> tuple:
    """The document's effects for ``model`` as (effect, parameters) pairs, each rebuilt
    from the library with the document's sizes; unknown effects, locations or parameter
    names, non-finite values and effects a replay cannot run together are refused."""
    entries = data.get("effects") or []
    pairs = []
    for k, entry in enumerate(entries):
        if not isinstance(entry, dict) or set(entry) != ENTRY_KEYS:
            raise ConfigError(f"{source}: effects[{k}] = {entry!r}: expected "
                              f"{{{', '.join(sorted(ENTRY_KEYS))}}}, as sim2real diagnose "
                              f"--export writes.")
        sizes = entry["library"]
        missing = [key for key in SIZES if key not in (sizes or {})]
        if missing:
            raise ConfigError(f"{source}: effects[{k}]: library lacks {missing}; expected "
                              f"{list(SIZES)}.")
        candidates = {(e.name, e.location): e for e in library(model, **sizes)}
        effect = candidates.get((entry["effect"], entry["location"]))
        if effect is None:
            raise ConfigError(f"{source}: effects[{k}]: no {entry['effect']!r} at "
                              f"{entry['location']!r} in the {model.name} library (sim2real "
                              f"models {model.name} lists its signals and joints).")
        params = entry["params"] or {}
        if set(params) != set(effect.param_names):
            raise ConfigError(f"{source}: effects[{k}] ({effect.name}): params "
                              f"{sorted(params)}; expected {list(effect.param_names)}.")
        theta = np.array([params[name] for name in effect.param_names], dtype=float)
        if not np.all(np.isfinite(theta)):
            raise ConfigError(f"{source}: effects[{k}] ({effect.name}): non-finite "
                              f"parameters {params}.")
        pairs.append((effect, theta))
    problem = composable([e for e, _ in pairs])
    if problem:
        raise ConfigError(f"{source}: effects: {problem}.")
    return tuple(pairs)


def corrected_model(path: str) -> GapModel:
    """The built-in model a document names, with its parameters and effects fixed."""
    data = read_document(path)
    name = data.get("model")
    if name not in MODELS:
        raise ConfigError(f"{path}: model {name!r}: expected one of {sorted(MODELS)}.")
    model = MODELS[name].with_params(data.get("params") or {}, path)
    return dataclasses.replace(model, fixed=fixed_effects(model, data, path))


class EffectPlant:
    """A model with effects, advanced one sample at a time: the plant node's "reality".

    The same integration as a replay's (:func:`.replay.advance`), inputs through the
    input effects (a time delay looks back on the commands given), outputs through the
    sensor effects. ``x`` has the model's states, shape (n,); ``u`` its inputs, (m,).
    Stateful: :meth:`output` is to be called once a sample (a play keeps its position).
    """

    def __init__(self, model: GapModel, period: float):
        params = model.params
        for effect, theta in model.fixed:
            if effect.kind == "parameter":
                params = effect.apply(theta, params)
        self.model, self.params, self.period = model, params, period
        self.forces = [JointForce(model, effect, theta, params,
                              np.zeros(1) if effect.memory is not None else None)
                       for effect, theta in model.fixed if effect.kind == "force"]
        self.inputs = [(model.inputs.index(e.location), e, theta)
                       for e, theta in model.fixed if e.kind == "input"]
        self.sensors = [[model.outputs.index(e.location), e, theta, None]
                        for e, theta in model.fixed if e.kind == "sensor"]
        reach = int(math.ceil(DELAY_REACH / period)) + 2
        self._times = np.full(reach, -np.inf)
        self._commands = np.zeros((reach, len(model.inputs)))

    def _applied(self, t: float, u: np.ndarray) -> np.ndarray:
        self._times = np.roll(self._times, -1)
        self._commands = np.roll(self._commands, -1, axis=0)
        self._times[-1], self._commands[-1] = t, u
        u = u.copy()
        known = np.isfinite(self._times)
        for column, effect, theta in self.inputs:
            u[column] = effect.apply(theta, self._commands[known, column],
                                     self._times[known])[-1]
        return u

    def step(self, t: float, x: np.ndarray, u: np.ndarray, dt: float) -> np.ndarray:
        u_now = self._applied(t, np.asarray(u, dtype=float))[None, :]
        return advance(self.model, self.params, self.forces,
                       np.asarray(x, dtype=float)[None, :], u_now, dt)[0]

    def output(self, x: np.ndarray) -> np.ndarray:
        y = np.array(self.model.output(np.asarray(x, dtype=float)[None, :], self.params),
                     dtype=float)
        for sensor in self.sensors:
            column, effect, theta, memory = sensor
            if memory is None:
                memory = effect.memory(theta, y[:, column], None)
            y[:, column], sensor[3] = effect.apply(theta, y[:, column], memory)
        return y[0]
