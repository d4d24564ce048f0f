"""sim2real models and sim2real init: every signal and parameter described, the
descriptions' conventions true of the models, a parameter the dynamics never read
warned about, and a nominal file that reads back as the defaults."""
import dataclasses

import numpy as np
import pytest

from tendon_sim.gap import cli
from tendon_sim.gap.descriptions import DESCRIPTIONS, effect_units, unused_params
from tendon_sim.gap.effects import library
from tendon_sim.gap.models import MODELS
from ubhand_description.models import dlr_joint, pendulum


@pytest.mark.parametrize("name", sorted(MODELS))
def test_models_describes_every_signal_and_parameter_with_its_unit(name, capsys):
    model, description = MODELS[name], DESCRIPTIONS[name]
    assert set(description.signals) == {*model.inputs, *model.outputs}
    assert set(description.params) == {f.name for f in dataclasses.fields(model.params)}
    assert cli.main(["models", name]) == 0
    listing = capsys.readouterr().out
    for signal, quantity in description.signals.items():
        assert f"{signal} [{quantity.unit}]" in listing
    for param, quantity in description.params.items():
        assert f"{param} = {getattr(model.params, param):g} [{quantity.unit}]" in listing


@pytest.mark.parametrize("name", sorted(MODELS))
def test_every_effect_parameter_has_a_unit_for_the_report(name):
    model = MODELS[name]
    effects = library(model, 1.0, {j: 1.0 for j in model.joints}, [1.0] * len(model.outputs),
                      1e-4, [1.0] * len(model.inputs))
    for effect in effects:
        units = effect_units(model, effect.name, effect.location)
        assert all(units.get(p) for p in effect.param_names), (effect.name, effect.location)


def test_effect_units_follow_the_joint_and_the_signal():
    dlr, rig, pend = MODELS["dlr_joint"], MODELS["tendon_rig"], MODELS["pendulum"]
    # A torque at a revolute joint, a force at a prismatic one; a viscous coefficient is
    # force per rate; a sensor's step is in its output's unit even where an output and a
    # joint share a name (the pendulum's theta); a delay is a time.
    assert effect_units(dlr, "coulomb_friction", "link") == {"F_c": "N m"}
    assert effect_units(rig, "stiction", "load") == {"F_c": "N", "F_s": "N", "v_s": "m/s"}
    assert effect_units(rig, "viscous_friction", "actuator") == {"c": "N s/m"}
    assert effect_units(pend, "quantization", "theta") == {"step": "rad"}
    assert effect_units(pend, "saturation", "v") == {"limit": "V"}
    assert effect_units(dlr, "time_delay", "tau_alpha") == {"delay": "s"}
    assert effect_units(rig, "cable_slack", "tendon") == {"slack": "m"}


def test_unused_parameters_are_those_the_equations_leave_out():
    # (7.5)-(7.9) take the arm's inertia I1, never its mass; (5.40)-(5.42) take motor
    # torques (no torque constant) and the centre of mass l_c (not the link's length).
    assert unused_params(MODELS["pendulum"]) == ("m1",)
    assert set(unused_params(MODELS["dlr_joint"])) == {"l", "K_m"}
    assert unused_params(MODELS["drive"]) == unused_params(MODELS["tendon_rig"]) == ()


def test_the_stated_sign_conventions_hold_in_the_models():
    # pendulum: a positive voltage turns the arm positive and tips the upright pendulum
    # towards positive theta.
    p = pendulum.PendulumParams()
    x = pendulum.advance(np.zeros(4), np.array([2.0]), p, 0.02, 40)
    assert x[0] > 0.0 and x[1] > 0.0
    # dlr_joint: a positive tau_alpha compresses element a, which pulls the link negative;
    # tau_beta through element b pulls it positive.
    params = MODELS["dlr_joint"].params
    for torques, sign in (([0.3, 0.0], -1.0), ([0.0, 0.3], 1.0)):
        x = dlr_joint.advance(dlr_joint.rest_state(0.0, 0.02, 0.02), np.array(torques),
                              params, 0.05, 200)
        assert sign * x[0] > 0.0


def test_init_writes_a_file_diagnose_reads_back_as_the_defaults(tmp_path, capsys):
    out = tmp_path / "nominal.yaml"
    assert cli.main(["init", "--model", "dlr_joint", "--out", str(out)]) == 0
    overrides, controller, _ = cli._params(str(out), "dlr_joint")
    model = MODELS["dlr_joint"]
    assert controller is None
    assert model.with_params(overrides, str(out)).params == model.params
    written = out.read_text()
    assert cli.main(["init", "--model", "dlr_joint", "--out", str(out)]) == 2
    assert "never overwrites" in capsys.readouterr().err and out.read_text() == written


def test_a_parameter_the_dynamics_never_read_is_warned_about(tmp_path, capsys):
    params = tmp_path / "params.yaml"
    params.write_text("model: pendulum\nparams: {m1: 0.2, I1: 0.005}\n")
    code = cli.main(["diagnose", str(tmp_path / "missing_train.csv"), "--holdout",
                     str(tmp_path / "missing_holdout.csv"), "--model", "pendulum",
                     "--params", str(params)])
    err = capsys.readouterr().err
    assert code == 2                          # the missing tables, after the warning
    assert "m1 does not enter the pendulum model's dynamics" in err
    assert "I1" not in err.split("error:")[0]
