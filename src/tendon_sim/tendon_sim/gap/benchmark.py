"""Blind benchmark of the diagnosis: ``sim2real benchmark --cases N --seed S``.

Each case draws a model, one effect of its library (or, in a quarter of the cases, none)
with random parameters of a size that matters, and makes a TRAIN and a TEST run from the
nominal model plus that effect: open-loop runs from rest driven by smooth random inputs
(TEST's knots are spaced differently from TRAIN's, so the trajectories differ), sampled
at 1 kHz, with sensor noise and the board's quantization on every output. A closed-loop
scenario (``axis``) tracks a smooth random reference instead, under a PD or PID loop of
gains drawn per case, or in ``CASCADE_SHARE`` of the cases a position loop around a
velocity loop on a filtered derivative (:class:`CascadeLoop`, declared as a user's
``package.module:attr``), that reads the board (noise and quantization included) as a
real loop does; its commands are recorded as the input, and the loop is declared to the
diagnosis. Only the two runs, the nominal parameters and the declared loop reach
:func:`.diagnose.diagnose`; the case's truth is compared with its verdict afterwards.

In every ``WRONG_SIGN_EVERY``-th round of the models each case reads one of its signals
(an input or an output, drawn) with the other sign convention in both runs, as a user who
took the model's convention for an angle the wrong way round would: whatever effect it
was drawn with, the only right answer is "no valid replay", never a verdict.

Pair cases (``--pairs``) draw two effects of different names that a replay can run
together (:func:`.replay.composable`), each sized as a single one; the right answer names
both, at their places, in the verdict's effects (a third may come with them).

Unstable cases (``--unstable``) hold an arm upright (the drive with m_g < 0, its unstable
mode's rate drawn in ``UNSTABLE_RATES``), balanced by a PD loop the diagnosis is not told
of, the loop's commands recorded as the input, with an effect drawn as for a single case.
An open-loop replay of such a run falls over within the shortest segment the diagnosis
may choose (50 ms is 6-20 e-folds of the mode), so the only right answer is again "no
valid replay".
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .data import Experiment
from .diagnose import NO_VALID_REPLAY, diagnose, joint_rates
from .effects import Combination, library
from .models import MODELS, GapModel
from .replay import ObjectSpec, PidSpec, composable, replay

SAMPLE_STEP = 1e-3        # [s]
DURATION = 6.0            # [s] per run
NONE_SHARE = 0.25         # of the cases have no effect: enough to measure false alarms
WRONG_SIGN_EVERY = 10     # every 10th round of the models reads one signal with the other sign
RAMP_IN = 0.3             # [s] a closed-loop reference's start from the rest position
CASCADE_SHARE = 1 / 3     # of the closed-loop cases run a cascade (CascadeLoop), not a PID
UPRIGHT = "upright"       # the unstable cases' model name
UNSTABLE_RATES = (120.0, 400.0)   # [1/s] the upright arm's unstable mode, drawn per case
UPRIGHT_INERTIA = 0.002   # [kg m^2]
# The upright arm's torque noise [N m] per N m / rad of its gravity: 1 % of the gravity's
# torque at the reference's 0.1 rad. Without it the open-loop replay of a simulated run
# repeats the run's arithmetic exactly, and no unstable mode shows.
PROCESS_NOISE = 1e-3


@dataclass(frozen=True)
class Scenario:
    """A model set up for the benchmark: its nominal parameters, the input amplitude (with
    a ``controller``: the reference's), where it rests, and its sensors (noise standard
    deviation and board step per output); ``controller``, a loop whose gains each case
    draws around (:func:`_loop`)."""

    model: GapModel
    amplitude: tuple[float, ...]
    rest: tuple[float, ...]
    noise: tuple[float, ...]
    board_step: tuple[float, ...]
    bias: tuple[float, ...] = ()
    controller: PidSpec | None = None
    bound: float = 1e3        # a run whose outputs leave +-bound left the plant's range
    # Standard deviation of an unrecorded input noise per input (closed loop only).
    process_noise: tuple[float, ...] = ()


SCENARIOS = {
    # A pendulum on a motor shaft (the DFKI rig's sizes): encoder of 4096 counts per turn;
    # torques below m_g, so it swings and reverses in TRAIN as in TEST (a run that only
    # spins one way shows no play and no reversal for a fit to find).
    "drive": Scenario(
        MODELS["drive"].with_params({"J": 0.0626, "k_u": 1.0, "F_v": 0.047, "m_g": 1.0},
                                    "benchmark"),
        amplitude=(0.8,), rest=(0.0,), noise=(2e-4,), board_step=(2 * math.pi / 4096,)),
    # The Quanser pendulum of chapter 7, hanging (theta = pi), arm potentiometer on a
    # 16-bit ADC (P_s = 1.637 rad/V over +-10 V) and a 4096-count pendulum encoder.
    "pendulum": Scenario(
        MODELS["pendulum"], amplitude=(4.0,), rest=(0.0, math.pi), noise=(3e-4, 2e-4),
        board_step=(1.637 * 20 / 65536, 2 * math.pi / 4096)),
    # The tendon-sheath rig of chapter 3 around a 2 N working tension (f_act 0.2-3.8 N,
    # so a slack tendon shows): 1 um linear encoders on actuator and load, tensions from
    # load cells of +-50 N on a 16-bit ADC.
    "tendon_rig": Scenario(
        MODELS["tendon_rig"], amplitude=(1.8,),
        rest=(2.0 * (1 / 100.0 + 2 / 7500.0), 2.0 / 100.0, 2.0, 2.0),
        noise=(5e-7, 5e-7, 5e-3, 5e-3), board_step=(1e-6, 1e-6, 100 / 65536, 100 / 65536),
        bias=(2.0,)),
    # The DLR joint of chapter 5 open loop from rest: each motor at 0.12 N m of
    # pretension plus +-0.15 N m knots (the elements stay engaged, the link swings about
    # +-0.2 rad); 4096-line encoders with x4 decoding on the link and both motors (the
    # graph's channel map).
    "dlr_joint": Scenario(
        MODELS["dlr_joint"], amplitude=(0.15, 0.15), rest=(0.0, 0.0, 0.0),
        noise=(2e-5, 2e-5, 2e-5), board_step=(2 * math.pi / 16384,) * 3, bias=(0.12, 0.12)),
    # A position axis (the drive's sizes) tracking a reference of +-0.6 rad under a stiff
    # loop on a 16-bit absolute encoder: the loop holds the angle's error to a fraction of
    # an effect's, which shows in the commands it gives.
    "axis": Scenario(
        MODELS["drive"].with_params({"J": 0.0626, "k_u": 1.0, "F_v": 0.047, "m_g": 1.0},
                                    "benchmark"),
        amplitude=(0.6,), rest=(0.0,), noise=(2e-5,), board_step=(2 * math.pi / 65536,),
        controller=PidSpec(reference="r", measured="q", output="u", kp=200.0, kd=4.0)),
}


def _upright(rng) -> tuple[Scenario, float]:
    """An unstable case's scenario and its mode's rate [1/s]: the drive's arm upright
    (m_g = -rate^2 J), a 4096-count encoder, tracking +-0.1 rad under a PD loop of
    closed-loop stiffness 1-3 times the gravity's, damping 0.5-0.9."""
    rate = rng.uniform(*UNSTABLE_RATES)
    gravity = rate ** 2 * UPRIGHT_INERTIA                  # [N m / rad] about upright
    kp = gravity * (1.0 + rng.uniform(1.0, 3.0))
    kd = 2.0 * rng.uniform(0.5, 0.9) * math.sqrt((kp - gravity) * UPRIGHT_INERTIA)
    model = MODELS["drive"].with_params({"J": UPRIGHT_INERTIA, "k_u": 1.0, "F_v": 0.047,
                                         "m_g": -gravity}, "benchmark")
    scenario = Scenario(model, amplitude=(0.1,), rest=(0.0,), noise=(2e-4,),
                        board_step=(2 * math.pi / 4096,),
                        controller=PidSpec("r", "q", "u", kp=float(kp), kd=float(kd)),
                        bound=1.0,                         # still balanced
                        process_noise=(PROCESS_NOISE * gravity,))
    return scenario, float(rate)


def _input(rng, amplitude, spacing, n, bias=0.0):
    knots = rng.uniform(-amplitude, amplitude, size=int(n * SAMPLE_STEP / spacing) + 3)
    position = np.arange(n) * SAMPLE_STEP / spacing
    return bias + np.interp(position, np.arange(len(knots)), knots)


class CascadeLoop:
    """A position loop around a velocity loop on a filtered derivative, a drive's usual
    structure, which a PID cannot express: the velocity wanted is ``position_gain``
    [1/s] times the angle's error; the velocity, the reading's difference over a sample
    through a first-order filter of ``filter_time`` [s]; the command, ``velocity_gain``
    [command per rad/s] times the velocity's error plus ``integral_gain`` [command per
    rad] times its integral. ``update((q,), (r,), dt) -> (u,)``; reads no clock."""

    def __init__(self, position_gain: float, velocity_gain: float, filter_time: float,
                 integral_gain: float = 0.0):
        self.position_gain, self.velocity_gain = position_gain, velocity_gain
        self.filter_time, self.integral_gain = filter_time, integral_gain
        self.reset()

    def reset(self) -> None:
        self.previous, self.velocity, self.integral = None, 0.0, 0.0

    def update(self, measured, reference, dt: float) -> np.ndarray:
        q = float(measured[0])
        if self.previous is not None:
            self.velocity += dt / (self.filter_time + dt) * (
                (q - self.previous) / dt - self.velocity)
        self.previous = q
        error = self.position_gain * (float(reference[0]) - q) - self.velocity
        self.integral += error * dt
        return np.array([self.velocity_gain * error + self.integral_gain * self.integral])


def _loop(scenario: Scenario, rng, filter_time: float | None = None
          ) -> PidSpec | ObjectSpec | None:
    """The case's loop: the scenario's, its natural frequency sqrt(kp k_u / J) drawn in
    0.6-1.4 times the scenario's, its damping in 0.4-0.9, and in half the cases an
    integral term (ki = kp times 1-5 1/s). With ``filter_time`` [s], the same gains as
    a :class:`CascadeLoop` (velocity gain kd, position gain kp / kd, the integral on the
    velocity's error) whose velocity is filtered with that time constant."""
    base = scenario.controller
    if base is None:
        return None
    p = scenario.model.params
    kp = base.kp * rng.uniform(0.6, 1.4) ** 2
    kd = 2.0 * rng.uniform(0.4, 0.9) * math.sqrt(kp * p.J / p.k_u)
    ki = kp * rng.uniform(1.0, 5.0) if rng.random() < 0.5 else 0.0
    if filter_time is not None:
        parameters = {"position_gain": kp / kd, "velocity_gain": kd,
                      "integral_gain": ki * kd / kp, "filter_time": filter_time}
        return ObjectSpec(f"{__name__}:CascadeLoop", (base.measured,), (base.reference,),
                          (base.output,),
                          tuple(sorted((k, float(v)) for k, v in parameters.items())))
    return PidSpec(base.reference, base.measured, base.output, kp=float(kp), ki=float(ki),
                   kd=float(kd))


def _template(scenario: Scenario, rng, spacing) -> Experiment:
    model = scenario.model
    n = int(round(DURATION / SAMPLE_STEP))
    t = np.arange(n) * SAMPLE_STEP
    if scenario.controller is not None:
        # The reference leaves the rest position over RAMP_IN seconds, as a rig's
        # trajectory starts where the axis is; the loop computes the commands (zeros
        # until a run records them).
        share = np.minimum(t / RAMP_IN, 1.0)
        ramp = share ** 2 * (3.0 - 2.0 * share)             # smoothstep: no jerk at its ends
        reference = scenario.rest[0] + ramp * _input(rng, scenario.amplitude[0], spacing, n)
        signals = {scenario.controller.reference: reference,
                   **{name: np.zeros(n) for name in model.inputs}}
    else:
        signals = {name: _input(rng, a, spacing, n, scenario.bias[i] if scenario.bias else 0.0)
                   for i, (name, a) in enumerate(zip(model.inputs, scenario.amplitude))}
    signals.update({name: np.full(n, r) for name, r in zip(model.outputs, scenario.rest)})
    return Experiment("benchmark", t, signals)


def _measured(scenario: Scenario, template: Experiment, effect, theta, rng,
              controller: PidSpec | ObjectSpec | None = None) -> Experiment:
    model = scenario.model
    signals = dict(template.signals)
    if controller is not None:
        noise, step = np.array(scenario.noise), np.array(scenario.board_step)

        def board(readings, index):
            noisy = readings + rng.normal(0.0, noise, readings.shape)
            return step * np.floor(noisy / step + 0.5)

        disturbance = _unrecorded_noise(scenario, rng, len(template.t))
        with np.errstate(over="ignore", invalid="ignore"):   # a fallen arm: drawn again
            truth = replay(model, template, "closed_loop", effect=effect, theta=theta,
                           controller=controller, engine="python", commands=True,
                           board=board, disturbance=disturbance)
        signals.update(dict(zip(model.outputs, truth[:, :-1].T)))
        signals[controller.drives[0]] = truth[:, -1]
        return Experiment("benchmark", template.t, signals)
    truth = replay(model, template, "open_loop", effect=effect, theta=theta)
    for i, name in enumerate(model.outputs):
        noisy = truth[:, i] + rng.normal(0.0, scenario.noise[i], len(truth))
        signals[name] = scenario.board_step[i] * np.floor(noisy / scenario.board_step[i] + 0.5)
    return Experiment("benchmark", template.t, signals)


def _unrecorded_noise(scenario: Scenario, rng, n: int):
    """``disturbance(index)`` for :func:`.replay.replay`: the scenario's input noise
    over a run of ``n`` samples, or None without one."""
    if not scenario.process_noise:
        return None
    noise = rng.normal(0.0, scenario.process_noise, (n, len(scenario.process_noise)))
    return lambda index: noise[np.minimum(index, n - 1)]


def _true_parameters(effect, rng, scale, u_max, spans) -> np.ndarray:
    """A size of the effect that a user would want found (not lost in the noise)."""
    name = effect.name
    if name == "coulomb_friction":
        return np.array([rng.uniform(0.05, 0.25) * scale])
    if name == "stiction":
        f_c = rng.uniform(0.05, 0.2) * scale
        return np.array([f_c, f_c * rng.uniform(1.8, 3.0),
                         effect.upper[2] * rng.uniform(0.1, 0.3)])
    if name == "dahl_friction":
        return np.array([rng.uniform(0.1, 0.25) * scale, rng.uniform(0.01, 0.05)])
    if name == "viscous_friction":
        return np.array([effect.upper[0] * rng.uniform(0.05, 0.15)])
    if name == "offset":
        return np.array([rng.choice([-1, 1]) * rng.uniform(0.05, 0.2) * scale])
    if name == "saturation":
        return np.array([rng.uniform(0.4, 0.7) * u_max])
    if name == "time_delay":
        return np.array([rng.uniform(0.005, 0.04)])
    if name == "parameter_mismatch":
        return np.array([rng.choice([rng.uniform(0.6, 0.8), rng.uniform(1.25, 1.6)])])
    if name == "quantization":
        return np.array([rng.uniform(0.01, 0.03) * spans[effect.location]])
    if name == "backlash":
        return np.array([rng.uniform(0.01, 0.04) * spans[effect.location]])
    lower, upper = np.array(effect.lower), np.array(effect.upper)
    return lower + rng.uniform(0.3, 0.7, size=len(lower)) * (upper - lower)


def dlr_link_friction_run(seconds: float, seed: int, friction: float,
                          encoder_step: float = 0.0) -> Experiment:
    """A DLR joint run integrated by the plant's own code with Coulomb friction on the
    link: motor torques of 0.12 N m pretension plus random knots of +-0.15 N m every
    0.2 s, sampled at 1 kHz, the angles read through encoders of ``encoder_step`` [rad]
    (0: exact)."""
    from ubhand_description.models import dlr_joint

    model = MODELS["dlr_joint"]
    rng = np.random.default_rng(seed)
    n = int(round(seconds / SAMPLE_STEP))
    knots = rng.uniform(-0.15, 0.15, size=(n // 200 + 2, 2))
    torque = np.stack([np.interp(np.arange(n), np.arange(len(knots)) * 200, knots[:, j])
                       for j in range(2)], axis=1) + 0.12
    x = dlr_joint.rest_state(0.0, 0.0, 0.0)
    rows = np.empty((n, 3))
    for i in range(n):
        rows[i] = dlr_joint.output(x)
        x = dlr_joint.advance_with_link_friction(x, torque[i], model.params, SAMPLE_STEP,
                                                 model.substeps, friction)
    if encoder_step:
        rows = encoder_step * np.floor(rows / encoder_step + 0.5)
    signals = dict(zip(model.outputs, rows.T))
    signals.update(tau_alpha=torque[:, 0], tau_beta=torque[:, 1])
    return Experiment("dlr_joint", np.arange(n) * SAMPLE_STEP, signals)


def _runs(scenario: Scenario, templates, effect, rng, draw,
          controller: PidSpec | ObjectSpec | None = None) -> tuple:
    """TRAIN and TEST made from ``templates`` with ``effect`` (None: the nominal plant)
    at parameters ``draw()`` gives, drawn again while a run leaves the plant's range (an
    arm spun up without friction), at most 20 times: (train, test, theta)."""
    theta = None
    for _ in range(20):
        if effect is not None:
            theta = draw()
        train, test = (_measured(scenario, template, effect, theta, rng, controller)
                       for template in templates)
        if _within(scenario, (train, test)):
            break
    return train, test, theta


def _within(scenario: Scenario, runs) -> bool:
    """Every output of ``runs`` finite and inside the scenario's bound."""
    return all(np.all(np.isfinite(e.signals[n])) and np.abs(e.signals[n]).max() < scenario.bound
               for e in runs for n in scenario.model.outputs)


def run_case(model_name: str, seed: int, wrong_sign: bool = False, pair: bool = False
             ) -> dict:
    """One blind case: its truth, the verdict, and the diagnosis's gap closed; with
    ``wrong_sign`` one signal, drawn, read with the other sign in both runs (truth: no
    valid replay, at that signal); with ``pair`` two effects at once; ``model_name``
    ``UPRIGHT``, an unstable case (truth: no valid replay)."""
    rng = np.random.default_rng(seed)
    unstable = model_name == UPRIGHT
    scenario, rate = _upright(rng) if unstable else (SCENARIOS[model_name], None)
    model = scenario.model
    train_template = _template(scenario, rng, spacing=0.2)
    test_template = _template(scenario, rng, spacing=0.3)
    # Drawn apart, so that a case's other draws do not depend on its loop's kind.
    style = np.random.default_rng([seed, 1])
    cascade = style.random() < CASCADE_SHARE
    controller = (scenario.controller if unstable
                  else _loop(scenario, rng, style.uniform(0.001, 0.004) if cascade else None))
    if controller is None:
        nominal = replay(model, train_template, "open_loop")
        inputs = train_template.signals
    else:
        # Effects sized by the commands the loop gives the nominal plant.
        nominal = replay(model, train_template, "closed_loop", controller=controller,
                         commands=True)
        inputs = {controller.drives[0]: nominal[:, -1]}
        nominal = nominal[:, :-1]
    spans = dict(zip(model.outputs, np.ptp(nominal, axis=0)))
    rates = joint_rates(model, Experiment("nominal", train_template.t, {
        **train_template.signals, **dict(zip(model.outputs, nominal.T))}))
    u_max = float(max(np.abs(inputs[n]).max() for n in model.inputs))
    gain = float(np.max(model.input_gain(model.params)))
    peaks = [float(np.abs(inputs[n]).max()) for n in model.inputs]
    effects = library(model, u_max * gain, rates, list(spans.values()),
                      SAMPLE_STEP / model.substeps, peaks)
    names = sorted({e.name for e in effects})
    if pair:
        return _run_pair(model_name, effects, rng, train_template, test_template, seed,
                         (u_max * gain, u_max, spans), controller)
    # An unstable case draws again an effect its loop cannot balance (a delay of
    # several e-folds of the mode): a fallen arm is a different run.
    for _ in range(20 if unstable else 1):
        drawn = "none" if rng.random() < NONE_SHARE else names[int(rng.integers(len(names)))]
        effect = None
        if drawn != "none":
            choices = [e for e in effects if e.name == drawn]
            effect = choices[int(rng.integers(len(choices)))]
        train, test, theta = _runs(scenario, (train_template, test_template), effect, rng,
                                   lambda: _true_parameters(effect, rng, u_max * gain, u_max,
                                                            spans), controller)
        if _within(scenario, (train, test)):
            break
    truth = {"effect": drawn, "location": effect.location if effect else "",
             "params": dict(zip(effect.param_names, map(float, theta))) if effect else {}}
    if wrong_sign:
        signals = [*model.inputs, *model.outputs]
        flipped = signals[int(rng.integers(len(signals)))]
        reading = (flipped, f"{flipped}_dot")
        train, test = train.reversed(reading), test.reversed(reading)
        truth = {"effect": NO_VALID_REPLAY, "location": flipped, "params": {},
                 "drawn_with": drawn}
    if unstable:
        truth = {"effect": NO_VALID_REPLAY, "location": "", "params": {},
                 "drawn_with": drawn, "unstable_rate": rate}
    # The unstable cases' loop is not declared: the runs look open loop.
    result = diagnose(model, train, test, controller=None if unstable else controller)
    verdict = result["verdict"]
    if wrong_sign or unstable:
        correct = verdict["effect"] == NO_VALID_REPLAY
    else:
        correct = verdict["effect"] == drawn and (effect is None
                                                  or verdict["location"] == effect.location)
    error = None
    if correct and truth["params"]:
        error = float(np.mean([abs(verdict["params"][k] / v - 1.0)
                               for k, v in truth["params"].items() if v != 0.0]))
    return {"seed": seed, "model": model_name,
            "loop": "pid, not declared" if unstable else _kind(controller), "truth": truth,
            "verdict": {k: verdict[k] for k in ("effect", "location", "gap_closed")},
            "correct": bool(correct), "param_error": error,
            "gap_closed": (float(verdict["gap_closed"])
                           if verdict["effect"] == truth["effect"] else 0.0)}


def _kind(controller) -> str | None:
    """The case's loop, as its record names it."""
    if controller is None:
        return None
    return "cascade" if isinstance(controller, ObjectSpec) else "pid"


def _run_pair(model_name: str, effects, rng, train_template, test_template, seed,
              sizes, controller: PidSpec | ObjectSpec | None = None) -> dict:
    """A pair case of :func:`run_case`: two effects drawn until a replay can run them
    together, sized as single ones (``sizes``: the largest force, input and the outputs'
    spans), both runs made with them."""
    scenario = SCENARIOS[model_name]
    model = scenario.model
    while True:
        first, second = (effects[int(i)] for i in rng.choice(len(effects), 2, replace=False))
        if first.name != second.name and not composable([first, second], controller):
            break
    parts = (first, second)
    together = Combination(parts, tuple(e.initial for e in parts), (True, True))
    train, test, theta = _runs(scenario, (train_template, test_template), together, rng,
                               lambda: np.concatenate([_true_parameters(e, rng, *sizes)
                                                       for e in parts]), controller)
    truth = [{"effect": e.name, "location": e.location,
              "params": dict(zip(e.param_names, map(float, v)))}
             for e, v in together.pairs(theta)]
    verdict = diagnose(model, train, test, controller=controller)["verdict"]
    named = [(e["effect"], e["location"]) for e in verdict.get("effects", [])]
    found = [(t["effect"], t["location"]) in named for t in truth]
    return {"seed": seed, "model": model_name, "loop": _kind(controller), "pair": True,
            "truth": {"effect": " + ".join(t["effect"] for t in truth),
                      "location": " + ".join(t["location"] for t in truth), "effects": truth},
            "verdict": {"effect": verdict["effect"], "location": verdict["location"],
                        "gap_closed": verdict["gap_closed"], "effects": named},
            "correct": all(found), "found": sum(found), "param_error": None,
            "gap_closed": float(verdict["gap_closed"]) if any(found) else 0.0}


def summarize(cases: list[dict]) -> dict:
    """Confusion matrix (every case), and over the cases read with the model's sign
    conventions: top-1 accuracy, false alarms on ``none`` (an effect named where there
    is none; ``no_valid_replay`` names none), the share refused as without a valid replay,
    gap closed, error; over those read with a wrong sign, the share refused (the right
    answer); over the unstable cases, the share refused (the right answer too); over the
    pair cases, the share with both effects found and the mean of the verdict's holdout
    gap closed where both were."""
    pairs = [c for c in cases if c.get("pair")]
    cases = [c for c in cases if not c.get("pair")]
    unstable = [c for c in cases if "unstable_rate" in c["truth"]]
    labels = sorted({c["truth"]["effect"] for c in cases} | {c["verdict"]["effect"]
                                                             for c in cases})
    confusion = {a: {b: 0 for b in labels} for a in labels}
    for c in cases:
        confusion[c["truth"]["effect"]][c["verdict"]["effect"]] += 1
    wrong_sign = [c for c in cases if c["truth"]["effect"] == NO_VALID_REPLAY
                  and "unstable_rate" not in c["truth"]]
    cases = [c for c in cases if c["truth"]["effect"] != NO_VALID_REPLAY]
    effect_cases = [c for c in cases if c["truth"]["effect"] != "none"]
    none_cases = [c for c in cases if c["truth"]["effect"] == "none"]
    errors = [c["param_error"] for c in effect_cases if c["param_error"] is not None]
    return {
        "cases": len(cases),
        "top1_accuracy": float(np.mean([c["correct"] for c in cases])) if cases else 0.0,
        "false_alarm_rate": (float(np.mean([c["verdict"]["effect"] not in (
            "none", NO_VALID_REPLAY) for c in none_cases])) if none_cases else 0.0),
        "no_valid_replay_share": (float(np.mean([c["verdict"]["effect"] == NO_VALID_REPLAY
                                                 for c in cases])) if cases else 0.0),
        "wrong_sign_cases": len(wrong_sign),
        "wrong_sign_refused": (float(np.mean([c["correct"] for c in wrong_sign]))
                               if wrong_sign else None),
        "unstable_cases": len(unstable),
        "unstable_refused": (float(np.mean([c["correct"] for c in unstable]))
                             if unstable else None),
        "none_cases": len(none_cases),
        "mean_holdout_gap_closed": (float(np.mean([c["verdict"]["gap_closed"]
                                                   if c["correct"] else 0.0
                                                   for c in effect_cases]))
                                    if effect_cases else 0.0),
        "median_param_error": float(np.median(errors)) if errors else None,
        "confusion": confusion,
        "pair_cases": len(pairs),
        "pairs_both_found": float(np.mean([c["correct"] for c in pairs])) if pairs else None,
        "pairs_one_found": (float(np.mean([c["found"] == 1 for c in pairs]))
                            if pairs else None),
        "pairs_mean_holdout_gap_closed": (float(np.mean([
            c["verdict"]["gap_closed"] if c["correct"] else 0.0 for c in pairs]))
            if pairs else None),
    }


def benchmark(cases: int, seed: int, models=("drive", "pendulum"), jobs: int = 1,
              progress=lambda message: None, pairs: int = 0, unstable: int = 0) -> dict:
    """Run ``cases`` blind cases and ``pairs`` pair cases (models in turn), then
    ``unstable`` unstable cases, ``jobs`` processes at a time."""
    # Models in turn; the wrong sign in every WRONG_SIGN_EVERY-th round of them, so each
    # model has its share. Pair cases come after, on seeds of their own.
    plan = [(models[i % len(models)], seed * 100003 + i,
             i // len(models) % WRONG_SIGN_EVERY == WRONG_SIGN_EVERY - 1, False)
            for i in range(cases)]
    plan += [(models[i % len(models)], seed * 100003 + 50000 + i, False, True)
             for i in range(pairs)]
    plan += [(UPRIGHT, seed * 100003 + 70000 + i, False, False) for i in range(unstable)]
    cases = len(plan)
    results = []
    if jobs > 1:
        import multiprocessing

        with multiprocessing.get_context("fork").Pool(jobs) as pool:
            for i, result in enumerate(pool.imap(_run_planned, plan), start=1):
                results.append(result)
                progress(_line(i, cases, result))
    else:
        for i, item in enumerate(plan, start=1):
            results.append(_run_planned(item))
            progress(_line(i, cases, results[-1]))
    return {"summary": summarize(results), "cases": results,
            "seed": seed, "models": list(models)}


def _run_planned(item):
    return run_case(*item)


def _line(i, n, result):
    mark = "ok " if result["correct"] else "MISS"
    truth, verdict = result["truth"], result["verdict"]
    if "unstable_rate" in truth:
        truth = {**truth, "effect": f"{truth['drawn_with']}, upright (unstable mode "
                                    f"{truth['unstable_rate']:.0f} 1/s, loop not declared)"}
    elif "drawn_with" in truth:
        truth = {**truth, "effect": f"{truth['drawn_with']}, {truth['location']} reversed",
                 "location": ""}
    model = result["model"] + (" (cascade)" if result.get("loop") == "cascade" else "")
    return (f"[{i}/{n}] {mark} {model}: {truth['effect']} {truth['location']} -> "
            f"{verdict['effect']} {verdict['location']} ({verdict['gap_closed']:.2f})")

