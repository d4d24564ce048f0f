"""Sim-to-real gap diagnosis: where a recording departs from its nominal model, which
unmodelled effect closes the gap, and how much of it on data the effect was not fitted on.

The replay (:mod:`.replay`) is closed-loop when a controller is declared, open-loop when
the nominal model replayed open-loop misses no output of the training data by more than
``OPEN_LOOP_RATIO`` times what it misses it by in multiple shooting (the plant neither
integrates its input nor amplifies a small error in its initial state), multiple
shooting otherwise. Residuals are normalised per output by
the measured output's standard deviation.

A replay is vouched for before anything is ranked on it (:func:`replay_fault`): it must
stay finite, miss no output by more than ``VALID_NRMSE`` times its spread (an upright
pendulum that falls over inside a segment has NRMSE 20-30), and move no output against
the measurement (a sign convention or a swapped signal), nor replay it far better with an
input, or one output, reversed. The multiple-shooting horizon, unless given, grows from
the shortest of ``HORIZONS`` while TRAIN's nominal replay passes and its error grows no
faster than the square of the horizon (an unmodelled force's drift; an unstable mode
diverges exponentially, and only short segments track it). Where TRAIN's or HOLDOUT's
nominal replay does not pass, the diagnosis says why and names no effect.

The data have three roles. A ``validation`` share of TRAIN, in blocks of
``VALIDATION_BLOCK`` seconds spread evenly over it (so that it sees every regime the run
has), is held out of the fits (the validation part) and chooses the verdict; HOLDOUT
takes no part in any choice and gives the figure the verdict reports. For each candidate
of the effect library, its parameters are fitted on the rest of TRAIN: a coarse grid
over each parameter's range (logarithmic for those spanning decades) picks a start for
bounded nonlinear least squares (scipy), so a friction law or a delay is not caught in
the local minimum next to zero. Each is scored by ``gap_closed = 1 - RMS(residual with
the effect) / RMS(nominal residual)`` on the part fitted, the validation part and
HOLDOUT, and ranked by the validation figure. The verdict names the best one when it
closes at least ``MIN_GAP_CLOSED`` of the validation gap (an effect that only fits the
noise closes none of data it was not fitted on) and the nominal replay misses the
validation part by at least ``MIN_NOMINAL_GAP`` (normalised RMS), the one with fewer
parameters when two come within ``PARSIMONY`` of each other (Coulomb friction and the
Stribeck curve that degenerates to it; among as many parameters, the one best on the
part fitted), else ``none``; the chosen effect is then fitted again on the whole of
TRAIN, and its HOLDOUT figure is ``verdict.gap_closed`` (the validation figure that
chose it is ``verdict.selection_gap_closed``); ``verdict.confirmed`` says whether
HOLDOUT bears it out (closes at least ``MIN_GAP_CLOSED`` there too);
``verdict.confidence`` is the share of ``RESAMPLES`` bootstrap resamplings of the
validation blocks (each candidate's fit kept) that choose the same verdict,
``verdict.confident`` whether it reaches ``CONFIDENCE``. Ranking on HOLDOUT and
reporting HOLDOUT would report the best of many draws, an optimistic figure by
construction.

Forward selection then adds effects, up to ``MAX_EFFECTS`` in all, while what the
chosen ones leave of the validation part is above ``MIN_NOMINAL_GAP``: every candidate
a replay can run with them (:func:`.replay.composable`) is fitted with them held, the
``REFINED`` best on validation and on the part fitted, and the ``REFINED`` best of the
first round (each effect fitted by itself), are each fitted again together with them,
and the one that closes most (at least ``MIN_GAP_CLOSED``) of the gap they leave on
TRAIN cross-validated in ``FOLDS`` folds of blocks (:func:`cross_validated`; one split's
few validation blocks may miss the only ones where a second effect shows), at a size
that is not negligible, is added. Of several, each is then replaced in
turn by every effect that may stand in for it (another force law at its joint, another
parameter's mismatch), fitted jointly with the others, and the set with the fewest
parameters within ``PARSIMONY`` of the best on validation is kept, until none replaces
it: the first was chosen alone and took up what the second explains. When the first
round's choice is not confident (below ``CONFIDENCE``), forward selection also starts
from the next ``REFINED - 1`` that may be the verdict, and a set of several effects one
of them ends with is kept when the same rule prefers it (two effects that replay nothing
alone are reached only so). All are fitted together on the whole of TRAIN at the end;
``verdict.effects`` lists them in the order found, and the confidence of several is how
often resampling keeps them against their replacements.

A candidate whose fit ended on a bound of a parameter's range is flagged ``at_bound``
and is never the verdict: its size was not found; nor is one whose size is
``negligible`` (a 0.1 % inertia mismatch that absorbs an integration error).
"""
from __future__ import annotations

import dataclasses
import functools
import itertools
from dataclasses import dataclass
from typing import Callable

import numpy as np
from scipy.optimize import least_squares
from scipy.signal import savgol_filter

from .data import Experiment
from .effects import Combination, Effect, library
from .models import GapModel
from .replay import (RATE_WINDOW, ObjectSpec, PidSpec, composable, effect_pairs, has_table_rates,
                     measured_rates, replay, smoothing_window, stack)

MIN_GAP_CLOSED = 0.1
NO_VALID_REPLAY = "no_valid_replay"   # the verdict's effect when no replay can be vouched for
MIN_NOMINAL_GAP = 0.005   # a nominal replay within 0.5 % of the signals leaves nothing to explain
PARSIMONY = 0.03          # relative: within 3 % of the best's gap closed is a tie
VALIDATION = 0.3          # share of TRAIN that chooses the verdict
VALIDATION_BLOCK = 0.5    # [s]: TRAIN is cut into blocks this long; every third-ish validates
OPEN_LOOP_RATIO = 1.5
# A nominal replay that misses an output by more than three times the output's spread
# tells nothing of the gap: the model has fallen over or drifted away inside its segment
# (an upright pendulum falling: 20-30). A large real effect misses it by about its spread
# (a pendulum's joint friction of 0.17 N m held it nearly still: 1.3).
VALID_NRMSE = 3.0
# Increments of the replay and of the measurement this anti-correlated: the model moves
# the output against the data (a sign convention, a swapped signal).
SIGN_CORRELATION = -0.3
SIGN_WINDOW = 0.1         # [s]: increments over this window where the replay is one segment
# An input whose reversal replays the data this much better (NRMSE ratio) acts on the
# model with the wrong sign; an output, the data measured it with the other sign.
SIGN_RATIO = 0.5
# Confidence: how often the verdict survives resampling the validation blocks (bootstrap,
# the fits kept); below CONFIDENCE it is reported as a verdict of low confidence.
RESAMPLES = 200
CONFIDENCE = 0.8
HORIZONS = (0.05, 0.1, 0.25, 0.5)   # [s] auto: chosen among these (choose_replay)
# A nominal replay's error that grows faster than this power of the horizon is an unstable
# mode's divergence: an unmodelled force drifts a replay by the square of the time.
GROWTH_EXPONENT = 2.5
SMOOTHINGS = (0.01, RATE_WINDOW, 0.04, 0.08)   # [s]
GRID_POINTS = 5           # per decade-scaled parameter of a multi-parameter effect
LINEAR_GRID = (0.1, 0.3)  # per other parameter, as shares of its range
SCAN_POINTS = 15          # per pass of a one-parameter effect's scan
FIT_SEGMENTS = 16         # multiple-shooting segments a fit replays (8 s at a 0.5 s horizon)
MAX_EFFECTS = 3           # forward selection: at most this many effects in a verdict
# Forward selection: an effect added must close at least this share of the nominal
# validation gap, besides a MIN_GAP_CLOSED share of what the chosen ones leave. On the
# DLR demo's recording (link friction alone) a 1 ms delay of one motor's torque closed
# 41 % of the 5 % of the gap the friction left on validation (2.2 % of the nominal gap)
# and nothing on HOLDOUT; run as part of the plant, it made the joint's stiffness
# tracking 28 % off.
MIN_STEP_SHARE = 0.05
# Forward selection judges an added effect on TRAIN cross-validated in this many folds
# (:func:`cross_validated`): a 6 s TRAIN has 12 blocks and 3 validate, and whether the
# one or two blocks where a second effect shows are among them is luck.
FOLDS = 4
REFINED = 3               # forward selection: candidates of a step fitted again jointly
REGIMES = ("velocity_reversal", "low_speed", "high_load", "slack", "input_saturation",
           "steady_motion")


@dataclass(frozen=True)
class ReplaySetup:
    method: str
    horizon: float
    controller: PidSpec | ObjectSpec | None = None
    smoothing: float = RATE_WINDOW
    segments: tuple | None = None
    table_rates: bool = True

    @property
    def scores_commands(self) -> bool:
        """Whether the controller's commands are scored beside the outputs (closed loop:
        an effect a stiff loop keeps out of the outputs shows in the command it had to
        give)."""
        return self.method == "closed_loop" and self.controller is not None

    def channels(self, model) -> tuple[str, ...]:
        """The signals a replay is scored on: the outputs, and when it
        :attr:`scores_commands` the inputs the controller drives."""
        if self.scores_commands:
            return (*model.outputs, *self.controller.drives)
        return tuple(model.outputs)

    def run(self, model, exp, effect=None, theta=None, scored: bool = False):
        """The replay's outputs, shape (m, n_outputs); ``scored``: its
        :meth:`channels`, shape (m, len(channels))."""
        return replay(model, exp, self.method, self.horizon, effect, theta, self.controller,
                      smoothing=self.smoothing, table_rates=self.table_rates,
                      segments=None if self.segments is None else np.array(self.segments),
                      commands=scored and self.scores_commands)

    def residual(self, model, exp, effect=None, theta=None) -> np.ndarray:
        """The normalised residual of the replay on its :meth:`channels`."""
        return self.scored(model, exp, self.run(model, exp, effect, theta, True))

    def scored(self, model, exp, simulated) -> np.ndarray:
        """The normalised residual of ``simulated`` (a replay run ``scored``), shape
        (m, len(channels)). The command's is smoothed over the state's window: the
        recorded command carries the sensors' noise through the controller's gains (its
        derivative term's kd / h most), which the replay, reading the model, has not."""
        residual = normalised_residual(model, exp, simulated, self.channels(model))
        if self.scores_commands:
            driven = len(self.controller.drives)
            commands = residual[:, -driven:]
            if np.all(np.isfinite(commands)):
                residual[:, -driven:] = savgol_filter(
                    commands, smoothing_window(exp, self.smoothing), 2, axis=0)
        return residual

    def for_fitting(self, exp) -> "ReplaySetup":
        """The setup a fit replays: in multiple shooting at most ``FIT_SEGMENTS``
        segments spread over the record, so a fit costs the same on a 60 s recording as
        on an 8 s one (the candidate is then scored on every segment)."""
        if self.method != "multiple_shooting":
            return self
        count = int(np.ceil((len(exp.t) - 1) / max(1, round(self.horizon / exp.dt))))
        if count <= FIT_SEGMENTS:
            return self
        chosen = np.unique(np.linspace(0, count - 1, FIT_SEGMENTS).round().astype(int))
        return dataclasses.replace(self, segments=tuple(int(i) for i in chosen))


def normalised_residual(model: GapModel, exp: Experiment, simulated: np.ndarray,
                        channels=None) -> np.ndarray:
    """(simulated - measured) / std(measured) per channel (default: the outputs), shape
    (m, len(channels))."""
    y = stack(exp, model.outputs if channels is None else channels)
    return (simulated - y) / np.maximum(y.std(axis=0), 1e-12)


def _rms(r: np.ndarray) -> float:
    finite = r[np.isfinite(r)]
    if finite.size < r.size:
        return float("inf")
    with np.errstate(over="ignore"):        # a replay run away: its RMS is inf
        return float(np.sqrt(np.mean(finite ** 2))) if finite.size else float("inf")


def _rms_per_output(r: np.ndarray) -> np.ndarray:
    return np.array([_rms(r[:, i]) for i in range(r.shape[1])])


def replay_fault(model: GapModel, exp: Experiment, setup: ReplaySetup,
                 simulated: np.ndarray, reversals: bool = True) -> str:
    """Why the nominal replay ``simulated`` of ``exp`` cannot be vouched for ('' when it
    can): it diverges (non-finite), misses a channel by more than ``VALID_NRMSE`` times
    its spread, drifts from one faster than its multiple-shooting horizon to
    ``GROWTH_EXPONENT`` (its NRMSE at the horizon against half of it: an unmodelled
    force drifts a replay as the square of the time, and faster is a mode of the model
    that grows within a segment, an unstable one that no segment this long can hold; the
    shortest of ``HORIZONS`` has no shorter one to be chosen against), or moves one
    against the measurement (its increments, within each
    multiple-shooting segment or over ``SIGN_WINDOW`` otherwise, correlated below
    ``SIGN_CORRELATION`` with the measured ones), or replays it ``SIGN_RATIO`` times
    better with an input's sign reversed (open loop and multiple shooting: a closed loop
    computes its input) or with one output's measurement reversed (and its measured rate:
    a swinging pendulum's own motion correlates with itself either way, and only the
    part the input drives shows the sign). ``reversals`` False skips those two and the
    drift, a replay per signal each and one more: the choices of method and horizon
    (which compare horizons themselves), which the replay finally chosen must pass with
    them. ``simulated`` run ``scored`` in closed loop holds the
    controller's commands too, which are checked as the outputs are (a command recorded
    with the other sign)."""
    if not np.all(np.isfinite(simulated)):
        return f"the nominal replay of {exp.source} diverges (non-finite values)"
    channels = setup.channels(model)[:simulated.shape[1]]
    nrmse = _rms_per_output(normalised_residual(model, exp, simulated, channels))
    worst = int(np.argmax(nrmse))
    if nrmse[worst] > VALID_NRMSE:
        return (f"the nominal replay of {exp.source} misses {channels[worst]} by "
                f"{nrmse[worst]:.1f} times its spread (NRMSE; a replay that tracks misses it by "
                f"at most {VALID_NRMSE:g})")
    if reversals and setup.method == "multiple_shooting":
        half = dataclasses.replace(setup, horizon=0.5 * setup.horizon)
        half_nrmse = _rms_per_output(normalised_residual(model, exp, half.run(model, exp),
                                                         channels))
        growth = _growth_power(half_nrmse, nrmse, 2.0)
        worst = int(np.argmax(growth))
        if growth[worst] > GROWTH_EXPONENT:
            return (f"the nominal replay of {exp.source} drifts from {channels[worst]} as "
                    f"the segments' length to the power {growth[worst]:.1f} between "
                    f"{1e3 * half.horizon:.0f} and {1e3 * setup.horizon:.0f} ms (an "
                    f"unmodelled force drifts it as the square, at most "
                    f"{GROWTH_EXPONENT:g}): the model has a mode, an unstable one, that "
                    f"grows within a segment")
    total = float(np.sum(nrmse[:len(model.outputs)]))
    reversed_signals = [(name, [name]) for name in model.inputs
                        if setup.method != "closed_loop"]
    reversed_signals += [(name, [name, f"{name}_dot"]) for name in model.outputs]
    for name, signals in reversed_signals if reversals else ():
        reversed_signal = exp.reversed(signals)
        reversed_nrmse = _rms_per_output(normalised_residual(
            model, reversed_signal, setup.run(model, reversed_signal)))
        if float(np.sum(reversed_nrmse)) < SIGN_RATIO * total:
            return (f"the nominal replay of {exp.source} tracks the measurement better "
                    f"with {name} reversed (NRMSE {np.sum(reversed_nrmse):.3f} against "
                    f"{total:.3f}): {name}, or the outputs it drives, has the other sign "
                    f"convention (sim2real models {model.name} gives the model's)")
    measured = stack(exp, channels)
    m = len(exp.t)
    if setup.method == "multiple_shooting":
        steps = max(1, int(round(setup.horizon / exp.dt)))
        origin = np.arange(m) // steps * steps
        later = np.arange(m) != origin
        d_sim = (simulated - simulated[origin])[later]
        d_meas = (measured - measured[origin])[later]
    else:
        w = max(1, int(round(SIGN_WINDOW / exp.dt)))
        d_sim, d_meas = simulated[w:] - simulated[:-w], measured[w:] - measured[:-w]
    for i, name in enumerate(channels):
        norm = np.sqrt(np.sum(d_sim[:, i] ** 2) * np.sum(d_meas[:, i] ** 2))
        correlation = float(np.sum(d_sim[:, i] * d_meas[:, i]) / norm) if norm > 0 else 0.0
        if correlation < SIGN_CORRELATION:
            return (f"the nominal replay of {exp.source} moves {name} against the "
                    f"measurement (correlation of their increments {correlation:.2f}): a "
                    f"sign convention or a swapped signal? (sim2real models {model.name} "
                    f"gives the model's)")
    return ""


def choose_replay(model: GapModel, train: Experiment, method: str, horizon: float | None,
                  controller: PidSpec | ObjectSpec | None,
                  holdout: Experiment | None = None) -> ReplaySetup:
    """The replay ``method`` names, or for ``auto`` the one the module docstring says
    (open loop must hold on the holdout too: nothing is fitted in choosing). ``horizon``
    None: :func:`choose_horizon`."""
    if method != "auto" or controller is not None:
        name = "closed_loop" if method == "auto" else method
        setup = ReplaySetup(name, HORIZONS[-1] if horizon is None else horizon, controller)
        if name == "multiple_shooting" and horizon is None:
            setup, _ = choose_horizon(model, train, setup)
        return setup
    shooting, shooting_rms = _best_smoothing(model, train,
                                             HORIZONS[-1] if horizon is None else horizon)
    if horizon is None:
        shooting, shooting_rms = choose_horizon(model, train, shooting)
    open_loop = dataclasses.replace(shooting, method="open_loop")
    for exp in (train, holdout) if holdout is not None else (train,):
        open_replay = open_loop.run(model, exp)
        open_rms = _rms_per_output(normalised_residual(model, exp, open_replay))
        if exp is not train:
            shooting_rms = _rms_per_output(normalised_residual(model, exp,
                                                               shooting.run(model, exp)))
        if (np.any(~(open_rms <= OPEN_LOOP_RATIO * shooting_rms + 1e-9))
                or replay_fault(model, exp, open_loop, open_replay, reversals=False)):
            return shooting
    return open_loop


def _growth_power(shorter: np.ndarray, longer: np.ndarray, ratio: float) -> np.ndarray:
    """The power of the horizon at which each output's NRMSE grows from ``shorter`` to
    ``longer``, replayed at horizons ``ratio`` apart (errors floored at 1e-12)."""
    with np.errstate(all="ignore"):
        return (np.log(np.maximum(longer, 1e-12) / np.maximum(shorter, 1e-12))
                / np.log(ratio))


def choose_horizon(model: GapModel, train: Experiment, setup: ReplaySetup
                   ) -> tuple[ReplaySetup, np.ndarray]:
    """``setup`` at the longest of ``HORIZONS`` reached from the shortest while each
    longer one's nominal replay of TRAIN passes :func:`replay_fault` and its error grows
    no faster than the horizon to ``GROWTH_EXPONENT``; with its NRMSE per output."""
    ordered = sorted(HORIZONS)
    runs = [dataclasses.replace(setup, horizon=h) for h in ordered]
    replays = [run.run(model, train) for run in runs]
    errors = [_rms_per_output(normalised_residual(model, train, r)) for r in replays]
    chosen = 0
    for i in range(1, len(ordered)):
        growth = _growth_power(errors[i - 1], errors[i], ordered[i] / ordered[i - 1])
        if not np.all(growth <= GROWTH_EXPONENT) or replay_fault(
                model, train, runs[i], replays[i], reversals=False):
            break
        chosen = i
    return runs[chosen], errors[chosen]


def _best_smoothing(model: GapModel, train: Experiment, horizon: float
                    ) -> tuple[ReplaySetup, np.ndarray]:
    """The multiple-shooting setup at ``horizon`` that replays TRAIN best, and its NRMSE
    per output."""
    # The smoothing of the state each segment starts from: the shortest that keeps the
    # sensors' noise and quantization out of the starting rates, as the nominal replay
    # of TRAIN tells; so does it whether a table's own rates (a drive's velocity
    # estimate can be noisier than a derivative of its positions) are the better start.
    shootings = [ReplaySetup("multiple_shooting", horizon, smoothing=s, table_rates=table)
                 for table in ((True, False) if has_table_rates(model, train) else (True,))
                 for s in SMOOTHINGS]
    scores = [_rms_per_output(normalised_residual(model, train, s.run(model, train)))
              for s in shootings]
    best = int(np.argmin([np.sum(score) for score in scores]))
    return shootings[best], scores[best]


@dataclass(frozen=True)
class Candidate:
    effect: Effect
    params: dict
    train_gap_closed: float
    validation_gap_closed: float
    holdout_gap_closed: float
    at_bound: tuple[str, ...] = ()
    negligible: bool = False
    block_sse: tuple[float, ...] = ()     # its squared residuals in each validation block


def _at_bound(effect: Effect, theta: np.ndarray) -> tuple[str, ...]:
    """Parameters the fit left on a bound of their range (within 0.1 % of it)."""
    lower, upper = np.array(effect.lower), np.array(effect.upper)
    slack = 1e-3 * np.maximum(upper - lower, 1e-300)
    edge = (np.asarray(theta) - lower < slack) | (upper - np.asarray(theta) < slack)
    return tuple(name for name, on in zip(effect.param_names, edge) if on)


class _Scaling:
    """Each parameter mapped to [0, 1] over its range, logarithmically where flagged."""

    def __init__(self, effect: Effect):
        self.lower, self.upper = np.array(effect.lower), np.array(effect.upper)
        flags = effect.log_scale or (False,) * len(self.lower)
        self.log = np.array(flags) & (self.lower > 0)

    def theta(self, z):
        z = np.asarray(z, dtype=float)
        linear = self.lower + z * (self.upper - self.lower)
        with np.errstate(divide="ignore", invalid="ignore"):
            logarithmic = self.lower * (self.upper / self.lower) ** z
        return np.where(self.log, logarithmic, linear)

    def z(self, theta):
        theta = np.clip(np.asarray(theta, dtype=float), self.lower, self.upper)
        span = np.where(self.upper > self.lower, self.upper - self.lower, 1.0)
        linear = (theta - self.lower) / span
        with np.errstate(divide="ignore", invalid="ignore"):
            logarithmic = np.log(theta / self.lower) / np.log(self.upper / self.lower)
        return np.where(self.log, logarithmic, linear)


def _cost(residual, z) -> float:
    return float(np.sum(residual(np.asarray(z, dtype=float)) ** 2))


def block_sse(residual: np.ndarray, blocks: np.ndarray, count: int) -> np.ndarray:
    """Sum of the squared normalised residuals (m, n_outputs) in each of ``count`` blocks
    (``blocks``: each sample's block, -1 outside them), shape (count,); inf for a block
    with a non-finite residual."""
    inside = blocks >= 0
    squares = np.sum(residual[inside] ** 2, axis=1)
    with np.errstate(invalid="ignore"):
        sums = np.bincount(blocks[inside], weights=np.where(np.isfinite(squares), squares,
                                                            0.0), minlength=count)
    broken = np.bincount(blocks[inside], weights=~np.isfinite(squares), minlength=count)
    return np.where(broken > 0, np.inf, sums)


def _resampled(sse: np.ndarray, nominal_sse: np.ndarray, resamples: int, seed: int):
    """Bootstrap resamplings of the validation blocks, drawn with replacement: for each,
    the blocks' weights (count,), the nominal replay's squared residuals under them, and
    the gap each of ``sse``'s rows (one per fit, (count,) squared residuals) closes
    under them (0 where the weights leave no nominal residual: nothing to close)."""
    rng = np.random.default_rng(seed)
    count = len(nominal_sse)
    for _ in range(resamples):
        weights = np.bincount(rng.integers(0, count, count), minlength=count)
        nominal = float(weights @ nominal_sse)
        with np.errstate(all="ignore"):
            gaps = (1.0 - np.sqrt((sse @ weights) / nominal) if nominal > 0
                    else np.zeros(len(sse)))
        yield weights, nominal, gaps


def confidence(candidates: list[Candidate], nominal_sse: np.ndarray, samples: np.ndarray,
               verdict: Candidate | None, resamples: int = RESAMPLES, seed: int = 0
               ) -> float:
    """The share of bootstrap resamplings of the validation blocks (drawn with
    replacement, each candidate's fit kept) in which :func:`_pick` chooses the same
    verdict (``None``: ``none``). ``nominal_sse``, ``samples``: the nominal replay's
    squared residuals and the residual entries (samples x outputs) in each block."""
    chosen = None if verdict is None else (verdict.effect.name, verdict.effect.location)
    sse = np.array([c.block_sse for c in candidates]).reshape(len(candidates),
                                                              len(nominal_sse))
    agree = 0
    for weights, nominal, gaps in _resampled(sse, nominal_sse, resamples, seed):
        drawn = _ranked(dataclasses.replace(c, validation_gap_closed=float(g))
                        for c, g in zip(candidates, gaps))
        pick = _pick(drawn, np.sqrt(nominal / max(float(weights @ samples), 1.0)))
        agree += (None if pick is None else (pick.effect.name, pick.effect.location)) == chosen
    return agree / resamples


def _block_index(t: np.ndarray, block: float) -> np.ndarray:
    """Each sample's block of ``block`` seconds from the first sample, shape of t."""
    return np.floor((t - t[0]) / block).astype(int)


def validation_blocks(t: np.ndarray, share: float, block: float = VALIDATION_BLOCK
                      ) -> np.ndarray:
    """Which samples of times ``t`` [s] validate: whole blocks of ``block`` seconds, the
    share ``share`` of them spread evenly (block i when floor((i + 1) share) > floor(i
    share)), the first block always fitted. Shape of t, bool."""
    index = _block_index(t, block)
    return np.floor((index + 1) * share) > np.floor(index * share)


def numbered_blocks(t: np.ndarray, validating: np.ndarray,
                    block: float = VALIDATION_BLOCK) -> tuple[np.ndarray, int]:
    """The validation blocks of :func:`validation_blocks`'s mask numbered 0, 1, ... in
    order: each sample's number (-1 for a fitted sample), and how many there are."""
    index = _block_index(t, block)
    numbers = np.where(validating, np.searchsorted(np.unique(index[validating]), index), -1)
    return numbers, int(numbers.max()) + 1


def fit(model: GapModel, exp: Experiment, effect: Effect, setup: ReplaySetup,
        samples: np.ndarray | None = None) -> np.ndarray:
    """The effect's parameters that best replay ``exp`` on ``samples`` (a boolean mask;
    default all): grid start, then bounded least squares on the normalised residual.
    The replay runs over all of ``exp``; only the residual is masked, so nothing of the
    other samples' measurements enters (open and closed loop replay the model, and a
    shooting segment starts from its own first sample)."""
    scaling = _Scaling(effect)
    setup = setup.for_fitting(exp)
    single = effect.single if isinstance(effect, Combination) else effect

    def residual(z):
        r = setup.residual(model, exp, effect, scaling.theta(z))
        if samples is not None:
            r = r[samples]
        # A replay that diverges is a bad fit, not a failure: its residual is capped.
        return np.clip(np.nan_to_num(r.ravel(), nan=1e3, posinf=1e3, neginf=-1e3), -1e3, 1e3)

    initial = scaling.z(effect.initial)
    if len(initial) == 1:
        # A coarse scan, then a fine one around its best point: a quantizer's step or a
        # play's width has a narrow minimum with flat ground around it.
        coarse = np.linspace(0.0, 1.0, SCAN_POINTS)
        centres = [(coarse[int(np.argmin([_cost(residual, [z]) for z in coarse]))], coarse[1])]
        if single.estimate is not None:
            # The data's own estimate is close: a tenth of the coarse spacing around it.
            centres.append((float(scaling.z(single.estimate(exp.signals[single.location]))[0]),
                            0.1 * coarse[1]))
        fine = np.concatenate([np.linspace(max(0.0, c - w), min(1.0, c + w), SCAN_POINTS)
                               for c, w in centres])
        start = np.array([fine[int(np.argmin([_cost(residual, [z]) for z in fine]))]])
        if single.kind == "sensor":
            return scaling.theta(start)
        result = least_squares(residual, start, bounds=(0.0, 1.0), diff_step=1e-3,
                               max_nfev=10)
        return scaling.theta(result.x if _cost(residual, result.x) < _cost(residual, start)
                             else start)
    if isinstance(effect, Combination) and not effect.grid:
        # The joint refit: each part was fitted in its turn, least squares moves them all.
        result = least_squares(residual, np.clip(initial, 0.0, 1.0), bounds=(0.0, 1.0),
                               diff_step=1e-3, max_nfev=25)
        return scaling.theta(result.x if _cost(residual, result.x) <= _cost(residual, initial)
                             else initial)
    # A grid over every parameter (decades for those scaled so, the lower part of the
    # range for the others: an effect's size is mostly a fraction of the largest force)
    # picks where least squares starts.
    axes = [np.linspace(0.1, 0.9, GRID_POINTS) if flag else LINEAR_GRID
            for flag in scaling.log]
    starts = [np.array(z) for z in itertools.product(*axes)] + [initial]
    costs = [_cost(residual, z) for z in starts]
    start = starts[int(np.argmin(costs))]
    result = least_squares(residual, np.clip(start, 0.0, 1.0), bounds=(0.0, 1.0),
                           diff_step=1e-3, max_nfev=25)
    return scaling.theta(result.x)


def joint_rates(model: GapModel, exp: Experiment, table_rates: bool = True) -> dict:
    """The largest rate of each joint [rad/s or m/s], from the measured outputs (and the
    table's rates where ``table_rates``, see :func:`.replay.measured_rates`)."""
    y = stack(exp, model.outputs)
    x = model.initial_state(y, measured_rates(model, exp, table_rates=table_rates),
                            model.params)
    return {name: float(np.abs(x[:, j.velocity]).max()) for name, j in model.joints.items()}


def regimes(model: GapModel, exp: Experiment, residual: np.ndarray,
            table_rates: bool = True) -> list[dict]:
    """Time share and residual share of each operating regime.

    Motion is the first output's; load the inputs' magnitude; slack the model's
    ``slack_signal`` (least tension or compression) where it has one.
    """
    energy = np.nansum(residual ** 2, axis=1)
    total = max(energy.sum(), 1e-300)
    return [{"name": name, "time_share": float(mask.mean()),
             "residual_share": float(energy[mask].sum() / total)}
            for name, mask in regime_masks(model, exp, table_rates).items()]


def regime_masks(model: GapModel, exp: Experiment, table_rates: bool = True) -> dict:
    """Each sample's regime (see :func:`regimes`) as boolean masks, shape (m,) each."""
    rate = measured_rates(model, exp, table_rates=table_rates)[:, 0]
    u = np.abs(stack(exp, model.inputs))
    load = (u / np.maximum(u.max(axis=0), 1e-300)).max(axis=1)
    window = max(1, int(round(0.02 / exp.dt)))
    moving = np.abs(rate) > 0.05 * np.abs(rate).max()
    reversal = np.zeros(len(rate), dtype=bool)
    signs = np.sign(rate)
    for i in np.nonzero(np.diff(signs) != 0)[0]:
        reversal[max(0, i - window):i + window + 1] = True
    reversal &= np.convolve(moving, np.ones(2 * window + 1), "same") > 0
    low = ~moving & ~reversal
    saturated = (load > 0.98) & ~reversal & ~low
    slack = np.zeros_like(low)
    slack_signal = getattr(model, "slack_signal", None)
    if slack_signal is not None:
        tension = slack_signal(stack(exp, model.outputs), model.params)
        slack = (tension < 0.05 * np.abs(tension).max()) & ~reversal & ~low & ~saturated
    high = (load > 0.8) & ~(reversal | low | saturated | slack)
    steady = ~(reversal | low | high | slack | saturated)
    return dict(zip(REGIMES, (reversal, low, high, slack, saturated, steady)))


def residual_tests(model: GapModel, exp: Experiment, residual: np.ndarray) -> dict:
    """Whiteness of each output's residual (share of autocorrelations at lags 1-20
    outside the 95 % band of white noise) and the lag of the largest residual-input
    cross-correlation within 0.1 s (a peak away from zero points to a delay)."""
    n = len(residual)
    band = 1.96 / np.sqrt(n)
    max_lag = max(1, min(n // 4, int(round(0.1 / exp.dt))))
    u = stack(exp, model.inputs)
    out = {}
    for i, name in enumerate(model.outputs):
        r = residual[:, i] - residual[:, i].mean()
        denominator = max(float(r @ r), 1e-300)
        autocorrelation = np.array([r[:-k] @ r[k:] / denominator for k in range(1, 21)])
        best = {"input": None, "lag": 0.0, "correlation": 0.0}
        for j, input_name in enumerate(model.inputs):
            v = np.gradient(u[:, j])
            v = v - v.mean()
            scale = max(float(np.sqrt((r @ r) * (v @ v))), 1e-300)
            correlation = np.array([r[k:] @ v[:n - k] / scale for k in range(max_lag)])
            k = int(np.argmax(np.abs(correlation)))
            if abs(correlation[k]) > abs(best["correlation"]):
                best = {"input": input_name, "lag": k * exp.dt,
                        "correlation": float(correlation[k])}
        out[name] = {"autocorrelation_outside_band": float(np.mean(np.abs(autocorrelation)
                                                                   > band)),
                     "white": bool(np.mean(np.abs(autocorrelation) > band) <= 0.1),
                     "input_cross_correlation": best}
    return out


def chain_block(model: GapModel, residual: np.ndarray) -> str:
    """The block of the chain where the sensors start to disagree with the model: going
    from the actuator to the load, the first output whose normalised residual reaches
    half of the largest one's (the ones after it inherit the error)."""
    chain = getattr(model, "chain", None) or {name: "load" for name in model.outputs}
    rms = np.sqrt(np.nanmean(residual ** 2, axis=0))
    order = ("actuator", "transmission", "load")
    for block in order:
        for i, name in enumerate(model.outputs):
            if chain.get(name) == block and rms[i] >= 0.5 * rms.max():
                return block
    return "load"


def _ranked(candidates) -> list[Candidate]:
    """``candidates`` best first by their validation figure (a non-finite one last)."""
    return sorted(candidates, key=lambda c: c.validation_gap_closed
                  if np.isfinite(c.validation_gap_closed) else -np.inf, reverse=True)


def _eligible(candidates: list[Candidate]) -> list[Candidate]:
    """Those that may be the verdict: a size found (no parameter on a bound, not
    negligible) and a finite validation figure, in their order."""
    return [c for c in candidates if not c.at_bound and not c.negligible
            and np.isfinite(c.validation_gap_closed)]


def why_none(candidates: list[Candidate], nominal_nrmse: float, closed_loop: bool) -> str:
    """Why :func:`_pick` found no verdict among ``candidates`` (ranked by their
    validation figure), in words: a nominal model with no gap to explain is not the same
    finding as a gap no candidate explains."""
    if nominal_nrmse < MIN_NOMINAL_GAP:
        scored = ("the outputs' and the controller's commands' spread" if closed_loop
                  else "the outputs' spread")
        return (f"the nominal model replays TRAIN's validation part within "
                f"{100 * nominal_nrmse:.2f} % of {scored} (under the "
                f"{100 * MIN_NOMINAL_GAP:.1f} % floor): there is no gap to explain")
    eligible = _eligible(candidates)
    if not eligible:
        return ("every candidate's fit ended on a bound of its range or changed the replay "
                "by nothing: none has a size the data tell")
    best = eligible[0]
    return (f"the best candidate, {best.effect.name} at {best.effect.location}, closes "
            f"{100 * best.validation_gap_closed:.0f} % of the validation gap, under the "
            f"{100 * MIN_GAP_CLOSED:.0f} % an effect must close to earn its parameters")


def _pick(candidates: list[Candidate], nominal_nrmse: float) -> Candidate | None:
    """The verdict among ``candidates`` (ranked by their validation figure), from what
    the validation part shows only."""
    if nominal_nrmse < MIN_NOMINAL_GAP:
        return None
    eligible = _eligible(candidates)
    if not eligible or eligible[0].validation_gap_closed < MIN_GAP_CLOSED:
        return None
    best = eligible[0]
    ties = [c for c in eligible
            if c.validation_gap_closed >= best.validation_gap_closed * (1.0 - PARSIMONY)]
    # Among those the validation part cannot tell apart, the fewest parameters, then what
    # the fitted part says (a friction at the link and its share at a motor validate alike
    # on a short run; the data fitted on still tell them apart, HOLDOUT must not).
    return min(ties, key=lambda c: (len(c.effect.param_names), -c.train_gap_closed))


@dataclass(frozen=True)
class _Fitting:
    """One diagnosis's candidate fits: effect ``index`` fitted on the fitting part of
    TRAIN (``validating`` False) and scored there, on the validation part and on HOLDOUT
    (in that order).

    Both parts of TRAIN come from one replay of TRAIN whole, scored on each part's own
    samples, so a validation block starts from the state the replay reached, not from one
    estimated from the measurements mid-motion (quantized positions' rates would not
    replay). ``nominal_rms``: the nominal replay's RMS residual on the three parts."""

    model: GapModel
    train: Experiment
    validating: np.ndarray
    holdout: Experiment
    setup: ReplaySetup
    effects: list
    nominal_rms: tuple[float, float, float]
    blocks: np.ndarray          # each TRAIN sample's validation block, -1 if it is fitted
    block_count: int

    def gaps_closed(self, effect: Effect, theta: np.ndarray) -> tuple[list[float], tuple]:
        """1 - RMS(residual with the effect) / RMS(nominal residual) on each part (0 where
        the nominal replay is exact: there is no gap to close), and the squared residuals
        in each validation block."""
        r_train = self.setup.residual(self.model, self.train, effect, theta)
        r_holdout = self.setup.residual(self.model, self.holdout, effect, theta)
        parts = (r_train[~self.validating], r_train[self.validating], r_holdout)
        return ([1.0 - _rms(r) / rms if rms > 0.0 else 0.0
                 for r, rms in zip(parts, self.nominal_rms)],
                tuple(map(float, block_sse(r_train, self.blocks, self.block_count))))

    def fitted(self, index: int, base: tuple = ()) -> tuple:
        """What a worker sends back (plain values: effects hold closures): effect
        ``index`` fitted on top of ``base``, the effects already chosen as (index,
        parameters) pairs held at their values; its own parameters, and the figures of
        all of them together."""
        effect = self.effects[index]
        acting = effect
        if base:
            acting = Combination(tuple(self.effects[i] for i, _ in base) + (effect,),
                                 tuple(values for _, values in base) + (effect.initial,),
                                 (False,) * len(base) + (True,))
        with np.errstate(all="ignore"):
            theta = fit(self.model, self.train, acting, self.setup, ~self.validating)
            closed, sse = self.gaps_closed(acting, theta)
        return (_named(effect, theta), *closed,
                _at_bound(effect, theta), bool(effect.negligible and effect.negligible(theta)),
                sse)

    def scored(self, index: int, fitted: tuple) -> Candidate:
        return Candidate(self.effects[index], *fitted)


# A forked worker's fitting, set by the pool's initializer: fork hands the worker the
# parent's objects without pickling them (effects hold closures, which do not pickle).
_worker_fitting: _Fitting | None = None


def _start_worker(fitting: _Fitting) -> None:
    global _worker_fitting
    _worker_fitting = fitting


def _fitted_in_worker(task: tuple) -> tuple:
    return _worker_fitting.fitted(*task)


def _in_worker(work: Callable, task: tuple):
    return work(_worker_fitting, task)


def _mapped(work: Callable, fitting: _Fitting, tasks: list, pool) -> list:
    """``work(fitting, task)`` for each of ``tasks``, in order; in ``pool``'s workers
    (each holding its fork's copy of ``fitting``) when there is one."""
    if pool is None:
        return [work(fitting, task) for task in tasks]
    return pool.map(functools.partial(_in_worker, work), tasks)


def _fit_candidates(fitting: _Fitting, indices: list[int], base: tuple, pool,
                    progress: Callable[[str], None], label: str) -> list[Candidate]:
    """Effects ``indices`` each fitted on top of ``base`` (:meth:`_Fitting.fitted`), in
    ``pool``'s workers when there is one; ranked by their validation figure."""
    tasks = [(i, base) for i in indices]
    results = (pool.imap(_fitted_in_worker, tasks) if pool is not None
               else (fitting.fitted(*task) for task in tasks))
    candidates = []
    for n, (i, fitted) in enumerate(zip(indices, results), start=1):
        effect = fitting.effects[i]
        progress(f"{label}[{n}/{len(indices)}] fitted {effect.name} at {effect.location}")
        candidates.append(fitting.scored(i, fitted))
    return _ranked(candidates)


@dataclass(frozen=True)
class _Step:
    """An effect forward selection chose: its parameters fitted on TRAIN's fitted part
    together with those chosen before it, and the validation and HOLDOUT figures of all
    of them up to it."""

    effect: Effect
    values: tuple[float, ...]
    selection: float
    holdout: float
    block_sse: tuple[float, ...] = ()     # all of them up to it: squared residuals per block


def _refit_together(fitting: _Fitting, steps: list[_Step]) -> list[_Step]:
    """``steps``' effects fitted again together on TRAIN's fitted part, from their
    values; each step's figures are those of the effects up to it, at the new values."""
    together = Combination(tuple(s.effect for s in steps), tuple(s.values for s in steps),
                           (True,) * len(steps))
    with np.errstate(all="ignore"):
        theta = fit(fitting.model, fitting.train, together, fitting.setup, ~fitting.validating)
    values = [tuple(map(float, v)) for _, v in together.pairs(theta)]
    out = []
    for k, step in enumerate(steps):
        prefix = Combination(tuple(s.effect for s in steps[:k + 1]), tuple(values[:k + 1]),
                             (False,) * (k + 1))
        with np.errstate(all="ignore"):
            (_, selection, holdout), sse = fitting.gaps_closed(prefix, ())
        out.append(_Step(step.effect, values[k], selection, holdout, sse))
    return out


def _next_effect(fitting: _Fitting, chosen: list[_Step], step: list[Candidate],
                 progress: Callable[[str], None], alone: list[Candidate] = (), pool=None
                 ) -> list[_Step] | None:
    """Forward selection's next step: of ``step`` (each candidate fitted with the effects
    ``chosen`` held at their values), the best ``REFINED`` that may be chosen on
    validation and the best ``REFINED`` on the part fitted (where the few blocks that
    show the effect sought are all fitted, validation ranks it low), and of ``alone``
    (the first round: each effect fitted by itself, ranked on validation) the best
    ``REFINED`` that ``step`` offers, at their values alone and whether their fit found
    a size or not, are each fitted again together with ``chosen`` (a held effect has
    absorbed part of the one sought, and moves once that is there: a saturation fitted
    alone takes up a Dahl friction beside it, and with the saturation held at that size
    the friction only makes things worse, while the two fitted together find both). Of
    those whose joint fit found a size (no parameter on a bound) that still matters,
    the one that closes most of the gap ``chosen`` leave on TRAIN cross-validated
    (:func:`cross_validated`, ``chosen`` fitted in the same folds) is added if that is
    at least ``MIN_GAP_CLOSED`` of it and ``MIN_STEP_SHARE`` of the nominal gap (of
    those within ``PARSIMONY`` of the best, the one with fewest parameters). Returns the
    steps with it (each at the joint fit's values), or None."""
    previous = chosen[-1].selection
    offered = {id(c.effect) for c in step}
    eligible = _eligible(step)
    starts = []
    for c in [*eligible[:REFINED],
              *sorted(eligible, key=lambda c: -c.train_gap_closed)[:REFINED],
              *[c for c in alone if id(c.effect) in offered][:REFINED]]:
        if all(c.effect is not effect for effect, _ in starts):
            starts.append((c.effect, c.params))
    trials = []
    for effect, params in starts:
        together = _refit_together(fitting, chosen + [_Step(
            effect, tuple(params.values()), 0.0, 0.0)])
        added = together[-1]
        # Against the better of what the chosen ones closed before and close at the
        # joint fit's values without it (a quantizer's step moved onto its lattice).
        before = max(previous, together[-2].selection)
        small = added.effect.negligible is not None and added.effect.negligible(
            np.array(added.values))
        # As in the first round: a fit that ended on a bound did not find a size.
        bound = _at_bound(added.effect, np.array(added.values))
        progress(f"together with {added.effect.name} at {added.effect.location}: "
                 f"{100 * (added.selection - before):.1f} % of the nominal validation "
                 f"gap closed" + (" (its size: negligible)" if small else "")
                 + (f" ({', '.join(bound)} on a bound)" if bound else ""))
        if not small and not bound:
            trials.append(together)
    if not trials:
        return None
    base, *figures = cross_validated(fitting, [chosen] + trials, pool)
    kept = []
    for together, figure in zip(trials, figures):
        gain = (figure - base) / max(1.0 - base, 1e-12)
        progress(f"cross-validated, with {together[-1].effect.name} at "
                 f"{together[-1].effect.location}: {100 * gain:.0f} % of the gap left "
                 f"closed, {100 * (figure - base):.1f} % of the nominal one")
        if gain >= MIN_GAP_CLOSED and figure - base >= MIN_STEP_SHARE:
            kept.append((gain, together))
    if not kept:
        return None
    top = max(gain for gain, _ in kept)
    return min((t for gain, t in kept if gain >= top * (1.0 - PARSIMONY)),
               key=lambda t: len(t[-1].effect.param_names))


def _standing_in(effects: list, chosen: list[_Step], k: int, fixed: list,
                 controller: PidSpec | ObjectSpec | None) -> list[int]:
    """The effects that may take the place of ``chosen[k]``: of its kind, at its place
    (another force law at its joint, another transformation of its input or reading;
    for a parameter's mismatch, any other parameter's), not chosen already, and that a
    replay can run with the others."""
    held = chosen[k].effect
    others = [s.effect for i, s in enumerate(chosen) if i != k]
    return [i for i, e in enumerate(effects)
            if e.kind == held.kind and (e.kind == "parameter" or e.location == held.location)
            and all(e is not s.effect for s in chosen)
            and not composable([*fixed, *others, e], controller)]


def _refit_indexed(fitting: _Fitting, task: tuple) -> list[tuple]:
    """:func:`_refit_together` of effects given by their index in ``fitting.effects``
    and their starting values (what a worker can be sent), its steps as plain values."""
    indices, values = task
    steps = _refit_together(fitting, [_Step(fitting.effects[i], v, 0.0, 0.0)
                                      for i, v in zip(indices, values)])
    return [(s.values, s.selection, s.holdout, s.block_sse) for s in steps]


def held_out_folds(t: np.ndarray, folds: int = FOLDS, block: float = VALIDATION_BLOCK
                   ) -> np.ndarray:
    """Each sample's fold of TRAIN's cross-validation (blocks of ``block`` seconds dealt
    to ``folds`` folds in turn), -1 for the first block, which every fold fits. Shape of
    t, int."""
    index = _block_index(t, block)
    return np.where(index > 0, (index - 1) % folds, -1)


def _fold_sse(fitting: _Fitting, task: tuple) -> float:
    """Effects given by their index in ``fitting.effects`` (``task``: indices, their
    starting values, a fold) fitted jointly on TRAIN without the fold: the squared
    normalised residual on the fold's samples (inf when the replay broke)."""
    indices, values, fold = task
    together = Combination(tuple(fitting.effects[i] for i in indices), tuple(values),
                           (True,) * len(indices))
    held = held_out_folds(fitting.train.t) == fold
    with np.errstate(all="ignore"):
        theta = fit(fitting.model, fitting.train, together, fitting.setup, ~held)
        sse = float(np.sum(fitting.setup.residual(fitting.model, fitting.train, together,
                                                  theta)[held] ** 2))
    return sse if np.isfinite(sse) else np.inf


def cross_validated(fitting: _Fitting, sets: list[list[_Step]], pool=None) -> list[float]:
    """The gap each set of effects closes on TRAIN cross-validated: fitted jointly
    (from its values) on TRAIN without each fold of :func:`held_out_folds` in turn and
    scored on that fold, ``1 - sqrt(sum of the folds' squared residuals / the nominal
    replay's)``. Every block but the first is scored once, by a fit that did not see
    it, so no one split's luck (the few blocks where a second effect shows all fitted)
    decides; one per set, -inf where a replay broke."""
    nominal = fitting.setup.residual(fitting.model, fitting.train)
    folds = held_out_folds(fitting.train.t)
    nominal_sse = float(np.sum(nominal[folds >= 0] ** 2))
    tasks = [([fitting.effects.index(s.effect) for s in steps],
              [s.values for s in steps], fold)
             for steps in sets for fold in range(FOLDS)]
    sse = np.array(_mapped(_fold_sse, fitting, tasks, pool)).reshape(len(sets), FOLDS)
    totals = sse.sum(axis=1)
    with np.errstate(all="ignore"):
        return [float(1.0 - np.sqrt(total / nominal_sse)) if np.isfinite(total)
                else -np.inf for total in totals]


def _simplest(options: list[list[_Step]], figures: np.ndarray | None = None) -> int:
    """Of sets of effects, the index of the one with the fewest parameters among those
    whose validation figure (all of them together; ``figures``, one per set, in place
    of theirs) comes within ``PARSIMONY`` of the best, then the best of those."""
    if figures is None:
        figures = np.array([o[-1].selection for o in options])
    figures = np.where(np.isfinite(figures), figures, -np.inf)
    top = figures.max()
    ties = [i for i in range(len(options)) if figures[i] >= top * (1.0 - PARSIMONY)]
    return min(ties, key=lambda i: (sum(len(s.effect.param_names) for s in options[i]),
                                    -figures[i]))


def set_confidence(options: list[list[_Step]], kept: int, nominal_sse: np.ndarray,
                   resamples: int = RESAMPLES, seed: int = 0) -> float:
    """The share of bootstrap resamplings of the validation blocks (as
    :func:`confidence`, each set's fit kept) in which :func:`_simplest` still chooses
    set ``kept`` among ``options``: a verdict of several effects against the sets with
    one of them replaced by another that may stand in for it."""
    sse = np.array([o[-1].block_sse for o in options]).reshape(len(options),
                                                               len(nominal_sse))
    return sum(_simplest(options, figures) == kept
               for _, _, figures in _resampled(sse, nominal_sse, resamples, seed)) / resamples


def _swaps(fitting: _Fitting, chosen: list[_Step], pool, progress: Callable[[str], None],
           alone: list[Candidate] = ()) -> tuple[list[_Step], list[list[_Step]]]:
    """``chosen`` with each effect in turn replaced by those that may stand in for it
    (:func:`_standing_in`), each set fitted jointly from the first round's values of
    the one put in; the set :func:`_simplest` prefers is kept (with a size found for
    the one put in), and the search goes on from it until ``chosen`` stays. Returns
    the set kept and the sets of the last round, the kept one among them.

    The first effect was chosen alone, and took up what its neighbours left: a stiction
    fitted beside a length's mismatch degenerates to the Coulomb friction it was chosen
    for (its breakaway under its sliding level), and a Coulomb friction chosen for a
    stiction keeps the wrong parameter's mismatch beside it."""
    effects = fitting.effects
    fixed = [e for e, _ in fitting.model.fixed]
    starts = {id(c.effect): tuple(c.params.values()) for c in alone}
    # Each round keeps a set preferred to the last; the cap guards against a cycle
    # among sets the parsimony rule calls ties.
    for _ in range(MAX_EFFECTS * len(chosen)):
        held = [effects.index(s.effect) for s in chosen]
        trials = []
        for k in range(len(chosen)):
            for i in _standing_in(effects, chosen, k, fixed, fitting.setup.controller):
                indices, values = list(held), [s.values for s in chosen]
                indices[k], values[k] = i, starts.get(id(effects[i]), effects[i].initial)
                trials.append((k, tuple(indices), tuple(values)))
        tasks = [(indices, values) for _, indices, values in trials]
        results = _mapped(_refit_indexed, fitting, tasks, pool)
        options = [chosen]
        for (k, indices, _), steps in zip(trials, results):
            put_in = effects[indices[k]]
            size = np.array(steps[k][0])
            if _at_bound(put_in, size) or (put_in.negligible and put_in.negligible(size)):
                continue
            options.append([_Step(effects[i], *step) for i, step in zip(indices, steps)])
        kept = options[_simplest(options)]
        if kept is chosen:
            break
        progress(f"in place of {' + '.join(s.effect.name for s in chosen)}: "
                 f"{' + '.join(f'{s.effect.name} at {s.effect.location}' for s in kept)}, "
                 f"{100 * kept[-1].selection:.0f} % of the validation gap closed against "
                 f"{100 * chosen[-1].selection:.0f} %")
        chosen = kept
    return chosen, options


def _forward_selection(fitting: _Fitting, best: Candidate, pool,
                       progress: Callable[[str], None], alone: list[Candidate] = ()
                       ) -> tuple[list[_Step], list[list[_Step]]]:
    """The effects of the verdict (module docstring): ``best`` first, every further
    effect fitted with those chosen held at their fits, the best few of those and of
    ``alone`` (the first round) fitted again together with them (:func:`_next_effect`),
    up to ``MAX_EFFECTS``; of several, each then replaced in turn by those that may
    stand in for it (:func:`_swaps`). Returns them and the sets they were last
    compared with (:func:`set_confidence`), themselves among them."""
    effects = fitting.effects
    chosen = [_Step(best.effect, tuple(best.params.values()), best.validation_gap_closed,
                    best.holdout_gap_closed)]
    while len(chosen) < MAX_EFFECTS:
        left = fitting.nominal_rms[1] * (1.0 - chosen[-1].selection)
        if left < MIN_NOMINAL_GAP:
            # What the chosen ones leave is under the floor a gap must reach at all.
            progress(f"left on validation: {100 * left:.2f} % of the outputs' spread, "
                     f"under the {100 * MIN_NOMINAL_GAP:.1f} % floor: nothing to add")
            break
        parts = [c.effect for c in chosen]
        fixed = [e for e, _ in fitting.model.fixed]
        options = [i for i, e in enumerate(effects)
                   if not composable(fixed + parts + [e], fitting.setup.controller)]
        base = tuple((effects.index(c.effect), c.values) for c in chosen)
        step = _fit_candidates(fitting, options, base, pool, progress,
                               f"with {' + '.join(e.name for e in parts)}: ")
        following = _next_effect(fitting, chosen, step, progress, alone, pool)
        if following is None:
            break
        chosen = following
    return _swaps(fitting, chosen, pool, progress, alone) if len(chosen) > 1 else (
        chosen, [chosen])


def _selected(fitting: _Fitting, best: Candidate, survives: float,
              candidates: list[Candidate], pool, progress: Callable[[str], None]
              ) -> tuple[list[_Step], list[list[_Step]]]:
    """:func:`_forward_selection` from ``best``; when the first round's choice is not
    confident (``survives`` under ``CONFIDENCE``), also from each of the next
    ``REFINED - 1`` that may be the verdict, and of the sets of several effects these
    end with, the one :func:`_simplest` prefers beside ``best``'s. Two effects that
    each replay nothing alone (a saturation of an input and a mismatch of its gain)
    are reached only from the one of them ranked below the best."""
    selections = [_forward_selection(fitting, best, pool, progress, candidates)]
    if survives < CONFIDENCE:
        for seed in [c for c in _eligible(candidates) if c is not best][:REFINED - 1]:
            progress(f"the first round's choice is not confident ({survives:.2f}): "
                     f"also from {seed.effect.name} at {seed.effect.location}")
            chosen, compared = _forward_selection(fitting, seed, pool, progress, candidates)
            # A runner-up by itself is the first round's to judge (:func:`_pick`).
            if len(chosen) > 1:
                selections.append((chosen, compared))
    return selections[_simplest([chosen for chosen, _ in selections])]


def _named(effect: Effect, theta) -> dict:
    return dict(zip(effect.param_names, map(float, theta)))


def _intervals(t: np.ndarray, mask: np.ndarray) -> list[list[float]]:
    """The [start, end] times [s] of the runs of True in ``mask``."""
    edges = np.flatnonzero(np.diff(np.concatenate([[0], mask.astype(int), [0]])))
    return [[float(t[a]), float(t[b - 1])] for a, b in zip(edges[::2], edges[1::2])]


def diagnose(model: GapModel, train: Experiment, holdout: Experiment,
             horizon: float | None = None,
             progress: Callable[[str], None] = lambda message: None, method: str = "auto",
             controller: PidSpec | ObjectSpec | None = None,
             effects: list[Effect] | None = None,
             series: dict | None = None, jobs: int = 1, validation: float = VALIDATION
             ) -> dict:
    """The diagnosis as the ``diagnosis.json`` mapping (see the issue's fixed keys).

    ``horizon`` [s]: the multiple-shooting horizon; None chooses it (:func:`choose_replay`).
    When the nominal replay of TRAIN or HOLDOUT cannot be vouched for
    (:func:`replay_fault`), nothing is fitted: the verdict's effect is
    ``NO_VALID_REPLAY``, with the reason, and ``localization`` is None.
    ``series``, when given, is filled with what the report plots: the holdout's time,
    measured outputs and inputs, the nominal and the verdict's replays, and the regimes.
    ``jobs`` > 1 fits the candidates in that many forked processes. ``validation``
    (0 < share < 1) is the share of TRAIN held out of the fits, in blocks
    (:func:`validation_blocks`), to choose the verdict.
    """
    if not 0.0 < validation < 1.0:
        raise ValueError(f"validation = {validation}: expected a share of TRAIN in (0, 1).")
    validating = validation_blocks(train.t, validation)
    if validating.sum() < 10 or (~validating).sum() < 10:
        raise ValueError(f"{train.source}: {train.t[-1]:.2f} s is too short to hold out "
                         f"{validation:.0%} of it in {VALIDATION_BLOCK} s blocks.")
    setup = choose_replay(model, train, method, horizon, controller, holdout)
    progress(f"replay: {setup.method}" + (f", horizon {setup.horizon} s"
                                          if setup.method == "multiple_shooting" else ""))
    channels = setup.channels(model)
    outputs = len(model.outputs)
    train_scored = setup.run(model, train, scored=True)
    nominal_train = setup.scored(model, train, train_scored)
    holdout_scored = setup.run(model, holdout, scored=True)
    nominal_holdout = setup.scored(model, holdout, holdout_scored)
    holdout_replay = holdout_scored[:, :outputs]
    rms_train, rms_holdout = _rms(nominal_train), _rms(nominal_holdout)
    progress(f"state smoothing {setup.smoothing * 1e3:.0f} ms"
             + ("" if setup.table_rates else ", rates from the positions' derivative")
             + f"; nominal NRMSE train "
             f"{rms_train:.4f}, holdout {rms_holdout:.4f}")
    nominal = {"holdout_nrmse": dict(zip(channels,
                                         map(float, _rms_per_output(nominal_holdout)))),
               "train_nrmse": dict(zip(channels,
                                       map(float, _rms_per_output(nominal_train))))}
    replay_record = {"method": setup.method, "horizon": setup.horizon,
                     "smoothing": setup.smoothing,
                     "rates": ("table" if setup.table_rates and has_table_rates(model, train)
                               else "derivative")}
    roles = {"validation_share": float(validating.mean()),
             "validation_block": VALIDATION_BLOCK,
             "folds": FOLDS,      # forward selection's cross-validation
             "validation": _intervals(train.t, validating)}     # TRAIN's time [s]
    fault = (replay_fault(model, train, setup, train_scored)
             or replay_fault(model, holdout, setup, holdout_scored))
    if fault:
        progress(f"no valid replay: {fault}")
        return {"model": model.name, "nominal": nominal, "localization": None,
                "candidates": [],
                "verdict": {"effect": NO_VALID_REPLAY, "location": "", "gap_closed": 0.0,
                            "selection_gap_closed": 0.0, "reason": fault},
                "roles": roles, "replay": {**replay_record, "valid": False,
                                           "reason": fault}}
    gain = np.broadcast_to(np.asarray(model.input_gain(model.params), dtype=float),
                           (len(model.inputs),))
    peaks = np.abs(stack(train, model.inputs)).max(axis=0)
    scale = float((peaks * gain).max())
    spans = np.ptp(stack(train, model.outputs), axis=0)
    if effects is None:
        effects = library(model, max(scale, 1e-9), joint_rates(model, train, setup.table_rates),
                          spans, train.dt / model.substeps, peaks)
    sizes = effects[0].sizes if effects else None
    # A corrected model's own effects are in every replay: a candidate that cannot run
    # beside them (the same effect again, a second force law) is not offered.
    fixed = [e for e, _ in model.fixed]
    effects = [e for e in effects if not composable([*fixed, e], controller)]
    blocks, block_count = numbered_blocks(train.t, validating)
    fitting = _Fitting(model, train, validating, holdout, setup, effects,
                       (_rms(nominal_train[~validating]), _rms(nominal_train[validating]),
                        rms_holdout), blocks, block_count)
    pool = None
    if jobs > 1 and len(effects) > 1:
        import multiprocessing

        pool = multiprocessing.get_context("fork").Pool(jobs, initializer=_start_worker,
                                                        initargs=(fitting,))
    samples_per_block = np.bincount(blocks[validating], minlength=block_count) * len(
        channels)
    nominal_sse = block_sse(nominal_train, blocks, block_count)
    try:
        candidates = _fit_candidates(fitting, list(range(len(effects))), (), pool, progress,
                                     "")
        best = _pick(candidates, fitting.nominal_rms[1])
        survives = confidence(candidates, nominal_sse, samples_per_block, best)
        chosen, compared = ([], []) if best is None else _selected(
            fitting, best, survives, candidates, pool, progress)
    finally:
        if pool is not None:
            pool.close()
            pool.join()
    if len(chosen) > 1:
        survives = set_confidence(compared, next(i for i, o in enumerate(compared)
                                                 if o is chosen), nominal_sse)
    progress(f"confidence {survives:.2f}: the share of {RESAMPLES} resamplings of the "
             f"validation blocks that choose the same verdict")
    verdict_pairs = verdict_replay = None
    first = chosen[0].effect if chosen else None
    if first is not None:
        acting = first
        if len(chosen) > 1:
            # Interactions (a friction with an offset, a saturation with a delay): the
            # effects are fitted together, from their values on TRAIN's fitted part.
            acting = Combination(tuple(c.effect for c in chosen),
                                 tuple(c.values for c in chosen), (True,) * len(chosen))
        progress(f"chosen on validation: {' + '.join(c.effect.name for c in chosen)}; "
                 f"fitted again on all of TRAIN" + (", together" if len(chosen) > 1 else ""))
        with np.errstate(all="ignore"):
            verdict_theta = fit(model, train, acting, setup)
            verdict_replay = setup.run(model, holdout, acting, verdict_theta, scored=True)
            verdict_gap = 1.0 - _rms(setup.scored(model, holdout, verdict_replay)
                                     ) / fitting.nominal_rms[2]
            verdict_replay = verdict_replay[:, :outputs]
        verdict_pairs = effect_pairs(acting, verdict_theta)
    if series is not None:
        series.update(
            t=holdout.t, outputs=model.outputs, inputs=model.inputs,
            measured=stack(holdout, model.outputs), input_values=stack(holdout, model.inputs),
            nominal=holdout_replay,
            best=verdict_replay,
            regimes=regime_masks(model, holdout, setup.table_rates),
            rates=measured_rates(model, holdout, setup.smoothing, setup.table_rates))
    channel_energy = np.nansum(nominal_holdout ** 2, axis=0)
    return {
        "model": model.name,
        "nominal": nominal,
        "localization": {
            "channels": sorted(({"name": name, "share": float(e / max(channel_energy.sum(),
                                                                      1e-300))}
                                for name, e in zip(channels, channel_energy)),
                               key=lambda c: c["share"], reverse=True),
            "regimes": regimes(model, holdout, nominal_holdout, setup.table_rates),
            "block": first.block if first is not None else chain_block(
                model, nominal_holdout[:, :outputs]),
            "chain_block": chain_block(model, nominal_holdout[:, :outputs]),
            "residual_tests": residual_tests(model, holdout, nominal_holdout[:, :outputs]),
        },
        "candidates": [{"effect": c.effect.name, "location": c.effect.location,
                        "params": c.params, "train_gap_closed": c.train_gap_closed,
                        "validation_gap_closed": c.validation_gap_closed,
                        "holdout_gap_closed": c.holdout_gap_closed,
                        "at_bound": list(c.at_bound), "negligible": c.negligible}
                       for c in candidates],
        "verdict": ({"effect": first.name, "location": first.location,
                     "gap_closed": float(verdict_gap),
                     "selection_gap_closed": chosen[-1].selection,
                     "confirmed": bool(verdict_gap >= MIN_GAP_CLOSED),
                     "params": _named(*verdict_pairs[0]),
                     "effects": [{"effect": c.effect.name, "location": c.effect.location,
                                  "params": _named(part, values),
                                  "selection_gap_closed": c.selection,
                                  "gap_closed": c.holdout}
                                 for c, (part, values) in zip(chosen, verdict_pairs)],
                     "confidence": survives, "confident": survives >= CONFIDENCE}
                    if first is not None else
                    {"effect": "none", "location": "", "gap_closed": 0.0,
                     "selection_gap_closed": 0.0, "confidence": survives,
                     "confident": survives >= CONFIDENCE,
                     "reason": why_none(candidates, fitting.nominal_rms[1],
                                        setup.method == "closed_loop")}),
        "roles": roles,
        "replay": {**replay_record, "valid": True, "reason": ""},
        # What the library was sized with: an exported effect is rebuilt from it
        # (:mod:`.export`), its law's smoothing included.
        "library": sizes,
    }
