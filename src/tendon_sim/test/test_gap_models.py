"""The diagnosis on the models beyond the drive: the DLR joint's link friction and the
tendon rig's structural effects (in runs the plant's own integration made), and the
compiled replay against the Python one for every model.

The truth is the plant node's own integration (``tendon_sim.core``) with the effect in
its parameters, so what is tested is that the diagnosis finds in a recording of the
plant what the plant was given.
"""
import dataclasses

import numpy as np
import pytest

from ubhand_description.models import three_mass

from tendon_sim.gap.benchmark import dlr_link_friction_run
from tendon_sim.gap.data import Experiment
from tendon_sim.gap.diagnose import diagnose
from tendon_sim.gap.effects import Combination, library
from tendon_sim.gap.models import DLR_JOINT, MODELS, TENDON_RIG
from tendon_sim.gap.replay import PidSpec, replay

DT = 1e-3


def test_the_dlr_joints_link_friction_is_found_at_the_link():
    result = diagnose(DLR_JOINT, dlr_link_friction_run(3.0, 1, 0.02),
                      dlr_link_friction_run(3.0, 2, 0.02), jobs=2)
    verdict = result["verdict"]
    assert (verdict["effect"], verdict["location"]) == ("coulomb_friction", "link"), (
        result["candidates"][:3])
    assert abs(verdict["params"]["F_c"] / 0.02 - 1) < 0.10
    assert result["localization"]["block"] == "load"


def _rig_run(truth, seed, seconds=3.0, mean=1.2, amplitude=1.8):
    """The rig as the plant node integrates it (``three_mass.advance``, its 8 sub-steps
    per 1 ms sample), from rest at the tension ``mean`` [N] the environment spring holds;
    then f_act steps every 100 ms to a level drawn from mean +- amplitude (a held DAC
    command), so the tendon nearly goes slack and its fast mode rings at each step."""
    rng = np.random.default_rng(seed)
    n = round(seconds / DT)
    levels = rng.uniform(mean - amplitude, mean + amplitude, size=n // 100 + 1)
    levels[0] = mean
    f_act = np.repeat(levels, 100)[:n]
    stiffness = truth.k / (1.0 + truth.k * truth.sheath_compliance)
    x = three_mass.equilibrium(mean, dataclasses.replace(truth, k=stiffness))
    if truth.unilateral:
        x[[0, 4]] += [truth.slack, 0.5 * truth.slack]   # each half takes up its slack
    y = np.empty((n, 4))
    for i in range(n):
        y[i] = three_mass.output(x, truth)
        x = three_mass.advance(x, np.array([f_act[i], 0.0]), truth, DT,
                               TENDON_RIG.substeps)
    return Experiment("rig", np.arange(n) * DT,
                      {"f_act": f_act, **dict(zip(three_mass.OUTPUTS, y.T))})


@pytest.mark.parametrize("effect, location, truth, name, value", [
    # 0.3 mm of slack in each half of the tendon before it carries load
    ("cable_slack", "tendon", {"unilateral": 1.0, "slack": 3e-4}, "slack", 3e-4),
    # a sheath as compliant as the tendon itself: the series stiffness halves
    ("sheath_compliance", "sheath", {"sheath_compliance": 1 / 7500}, "sheath_compliance",
     1 / 7500),
    # a tendon damping of 0.3 N s/m, c_t / m3 = 2000 1/s on its 1.6 kHz mode
    ("elastic_damping", "c_t", {"c_t": 0.3}, "c_t", 0.3),
])
def test_the_tendon_rigs_structural_effects_are_found(effect, location, truth, name, value):
    real = dataclasses.replace(three_mass.ThreeMassParams(), **truth)
    result = diagnose(TENDON_RIG, _rig_run(real, 1), _rig_run(real, 2), jobs=2)
    verdict = result["verdict"]
    assert (verdict["effect"], verdict["location"]) == (effect, location), (
        result["candidates"][:3])
    assert abs(verdict["params"][name] / value - 1) < 0.10
    assert verdict["gap_closed"] > 0.7
    assert result["localization"]["block"] == "transmission"


def _experiment(model, seed, n=600):
    """Outputs the nominal model gives for smooth inputs around a working point, each a
    sine of 1.5-5 Hz: within 0.17 s every input's rate reverses, and with it the joints'
    (the friction laws' sign)."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * DT
    base = {"drive": [0.0], "pendulum": [0.0], "dlr_joint": [0.12, 0.12],
            "tendon_rig": [2.0]}[model.name]
    scale = {"drive": 0.8, "pendulum": 2.0, "dlr_joint": 0.1, "tendon_rig": 1.5}[model.name]
    signals = {name: b + scale * np.sin(2 * np.pi * rng.uniform(1.5, 5.0) * t)
               for name, b in zip(model.inputs, base)}
    rest = {"drive": [0.0], "pendulum": [0.0, np.pi], "dlr_joint": [0.0, 0.2, 0.2],
            "tendon_rig": [0.0 + 2 * 2.0 / 7500 + 0.02, 0.02, 2.0, 2.0]}[model.name]
    signals.update({name: np.full(n, r) for name, r in zip(model.outputs, rest)})
    exp = Experiment("x", t, signals)
    y = replay(model, exp, "open_loop")
    signals.update(dict(zip(model.outputs, y.T)))
    return Experiment("x", t, signals)


@pytest.mark.parametrize("name", sorted(MODELS))
def test_the_compiled_replay_is_the_python_replay(name):
    """Every effect, open loop and multiple shooting, and the closed loop: the compiled
    loop and the loop any user model runs give the same outputs."""
    model = MODELS[name]
    # 0.3 s: two multiple-shooting segments and every rate reversed; the Python loop over
    # each effect of the library is what this test's time goes to.
    exp = _experiment(model, 3, n=300)
    y = np.stack([exp.signals[o] for o in model.outputs], axis=1)
    span = np.ptp(y, axis=0) + 1e-6
    effects = library(model, 1.0, {j: 1.0 for j in model.joints}, span, DT / model.substeps,
                      [1.0] * len(model.inputs))
    for effect in effects:
        theta = np.array(effect.initial)
        for method in ("open_loop", "multiple_shooting"):
            fast = replay(model, exp, method, 0.2, effect, theta)
            slow = replay(model, exp, method, 0.2, effect, theta, engine="python")
            assert np.allclose(fast, slow, rtol=0, atol=1e-4 * span.max(), equal_nan=True), (
                effect.name, effect.location, method)
    # Effects together: a force law with a memory (Dahl's) at the first joint, offsets at
    # every joint, a sensor, an input transformed and a parameter changed, at once.
    def first(name, location=None):
        return next(e for e in effects if e.name == name
                    and (location is None or e.location == location))

    together = [first("dahl_friction"), *(first("offset", j) for j in model.joints),
                first("backlash"), first("saturation"),
                next(e for e in effects if e.kind == "parameter")]
    combination = Combination(tuple(together), tuple(e.initial for e in together),
                              (True,) * len(together))
    theta = np.array(combination.initial)
    for method in ("open_loop", "multiple_shooting"):
        fast = replay(model, exp, method, 0.2, combination, theta)
        slow = replay(model, exp, method, 0.2, combination, theta, engine="python")
        assert np.allclose(fast, slow, rtol=0, atol=1e-4 * span.max(), equal_nan=True), method
    controller = PidSpec(reference=model.outputs[0], measured=model.outputs[0],
                         output=model.inputs[0], kp=2.0, ki=1.0, kd=0.05, u_min=-1.0,
                         u_max=1.0)
    for effect in [None] + [e for e in effects if e.kind == "input"]:
        theta = None if effect is None else np.array(effect.initial)
        fast = replay(model, exp, "closed_loop", effect=effect, theta=theta,
                      controller=controller, commands=True)
        slow = replay(model, exp, "closed_loop", effect=effect, theta=theta,
                      controller=controller, engine="python", commands=True)
        assert fast.shape == (len(exp.t), len(model.outputs) + 1)
        assert np.allclose(fast[:, :-1], slow[:, :-1], rtol=0, atol=1e-4 * span.max(),
                           equal_nan=True)
        # The commands, within [u_min, u_max] = [-1, 1]: they differ by what the
        # outputs do, through kd / h.
        assert np.allclose(fast[:, -1], slow[:, -1], rtol=0, atol=1e-3)
        assert np.abs(fast[:-1, -1]).max() <= 1.0


def test_a_replay_refuses_what_it_cannot_run_together_and_says_why():
    model = MODELS["drive"]
    exp = _experiment(model, 4)
    effects = library(model, 1.0, {"joint": 1.0}, [1.0], DT / model.substeps, [1.0])
    laws = [e for e in effects if e.name in ("coulomb_friction", "viscous_friction")]
    both = Combination(tuple(laws), tuple(e.initial for e in laws), (True, True))
    with pytest.raises(ValueError, match="two force laws"):
        replay(model, exp, "open_loop", effect=both, theta=np.array(both.initial))


def test_an_offset_adds_to_a_force_law_as_the_two_forces_summed():
    """Coulomb friction F_c and an offset tau_0 together are the force law
    -F_c sign(q') + tau_0: the same replay as one force with both terms."""
    model = MODELS["drive"]
    exp = _experiment(model, 5)
    effects = library(model, 1.0, {"joint": 1.0}, [1.0], DT / model.substeps, [1.0])
    coulomb = next(e for e in effects if e.name == "coulomb_friction")
    offset = next(e for e in effects if e.name == "offset")
    pair = Combination((coulomb, offset), ((0.2,), (0.1,)), (True, True))
    summed = dataclasses.replace(coulomb, apply=lambda theta, q, qd, memory: (
        coulomb.apply(theta[:1], q, qd, memory) + theta[1]), param_names=("F_c", "tau_0"))
    for engine in ("compiled", "python"):
        together = replay(model, exp, "open_loop", effect=pair, theta=np.array([0.2, 0.1]),
                          engine=engine)
        one_law = replay(model, exp, "open_loop", effect=summed, theta=np.array([0.2, 0.1]),
                         engine="python")
        assert np.allclose(together, one_law, rtol=0, atol=1e-9), engine
