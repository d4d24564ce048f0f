"""The fix fed back into the simulator (``sim2real diagnose --export``, the plant's
``reality_file``): a plant with link friction is diagnosed, the verdict exported as a
corrected model, the plant run as that corrected model, and a new run of it diagnosed
against it gives ``none``; the corrected model closes the first run's gap by the share
the verdict stated. The plants are the plant node's own (``board_from_params_file``,
the path the node takes), driven by the motor torques directly.
"""
import dataclasses

import numpy as np
import pytest
import yaml

from conftest import ROOT
from node_support import ConfigError
from tendon_sim.gap.data import Experiment
from tendon_sim.gap.diagnose import choose_replay, diagnose, normalised_residual
from tendon_sim.gap.export import EffectPlant, corrected_model, exported, write_export
from tendon_sim.gap.models import DLR_JOINT
from tendon_sim.gap.replay import replay
from tendon_sim.nodes.plant_node import board_from_params_file

CONFIG = ROOT / "config" / "dlr_joint.yaml"
FRICTION = 0.02     # [N m] on the link: the plant's reality profile
STEP = 1e-3
# The library's sizes for a hand-written corrected model (those of a demo run).
SIZES = {"scale": 0.5, "rates": {"link": 1.0, "alpha": 3.0, "beta": 3.0},
         "spans": [0.4, 1.8, 1.9], "dt": 2.5e-4, "input_peaks": [0.4, 0.5]}


def _torques(seed: int, seconds: float = 3.0) -> np.ndarray:
    """0.12 N m of pretension on each motor plus random knots of +-0.15 N m every 0.2 s,
    at 1 kHz: shape (n, 2) [N m]."""
    rng = np.random.default_rng(seed)
    n = int(round(seconds / STEP))
    knots = rng.uniform(-0.15, 0.15, size=(n // 200 + 2, 2))
    return np.stack([np.interp(np.arange(n), np.arange(len(knots)) * 200, knots[:, j])
                     for j in range(2)], axis=1) + 0.12


def _driven(step, output, torque: np.ndarray, source: str) -> Experiment:
    """A plant (``step(t, x, u, dt)``, ``output(x)``) from rest under ``torque``, read
    before each step."""
    x = np.zeros(6)
    rows = np.empty((len(torque), 3))
    for i, u in enumerate(torque):
        rows[i] = output(x)
        x = step(i * STEP, x, u, STEP)
    signals = dict(zip(DLR_JOINT.outputs, rows.T))
    signals.update(tau_alpha=torque[:, 0], tau_beta=torque[:, 1])
    return Experiment(source, np.arange(len(torque)) * STEP, signals)


def _run(board, seed: int) -> Experiment:
    return _driven(board.model.step, board.model.output, _torques(seed), f"seed {seed}")


def test_diagnose_export_rerun_gives_none(tmp_path):
    real = board_from_params_file(CONFIG, {"reality": "link_friction",
                                           "reality_friction": FRICTION})
    train, holdout = _run(real, 1), _run(real, 2)
    first = diagnose(DLR_JOINT, train, holdout, jobs=2)
    verdict = first["verdict"]
    assert (verdict["effect"], verdict["location"]) == ("coulomb_friction", "link")
    path = write_export(exported(first, DLR_JOINT), tmp_path / "corrected.yaml")
    document = yaml.safe_load(path.read_text())
    assert [(e["effect"], e["location"]) for e in document["effects"]] == [
        (e["effect"], e["location"]) for e in verdict["effects"]]
    assert abs(document["effects"][0]["params"]["F_c"] / FRICTION - 1) < 0.10

    corrected = board_from_params_file(CONFIG, {"reality_file": str(path)})
    again = diagnose(corrected_model(str(path)), _run(corrected, 3), _run(corrected, 4),
                     jobs=2)
    assert again["verdict"]["effect"] == "none", again["candidates"][:3]

    # The corrected model against the first run, replayed as the first diagnosis replayed
    # it: its HOLDOUT gap closed by the share the verdict stated.
    setup = choose_replay(DLR_JOINT, train, "auto", None, None, holdout)
    fixed = corrected_model(str(path))
    nominal = normalised_residual(DLR_JOINT, holdout, setup.run(DLR_JOINT, holdout))
    with_fix = normalised_residual(fixed, holdout, setup.run(fixed, holdout))
    closed = 1 - np.sqrt(np.nanmean(with_fix ** 2)) / np.sqrt(np.nanmean(nominal ** 2))
    assert closed == pytest.approx(verdict["gap_closed"], abs=1e-6)
    assert closed > 0.8


def test_the_plant_steps_the_corrected_model_as_a_replay_does(tmp_path):
    """Every kind of effect at once (a force with memory, a delayed input, a sensor with
    memory, a parameter change): the plant's sample-by-sample run and an open-loop
    replay of its inputs agree to rounding."""
    document = {"model": "dlr_joint", "params": {}, "effects": [
        {"effect": "dahl_friction", "location": "link",
         "params": {"F_c": 0.02, "z_0": 0.002}, "library": SIZES},
        {"effect": "time_delay", "location": "tau_beta", "params": {"delay": 0.004},
         "library": SIZES},
        {"effect": "backlash", "location": "theta", "params": {"width": 0.002},
         "library": SIZES},
        {"effect": "parameter_mismatch", "location": "J_j", "params": {"factor": 1.3},
         "library": SIZES}]}
    path = tmp_path / "corrected.yaml"
    path.write_text(yaml.safe_dump(document))
    model = corrected_model(str(path))
    assert [e.name for e, _ in model.fixed] == [e["effect"] for e in document["effects"]]
    plant = EffectPlant(model, STEP)
    run = _driven(plant.step, plant.output, _torques(5, 1.5), "plant")
    rows = np.stack([run.signals[name] for name in DLR_JOINT.outputs], axis=1)
    simulated = replay(model, run, method="open_loop")
    assert np.abs(simulated - rows).max() < 1e-9 * np.ptp(rows)
    nominal = replay(dataclasses.replace(model, fixed=()), run, method="open_loop")
    assert np.abs(nominal - rows).max() > 1e-3       # the effects are there


@pytest.mark.parametrize("entry, words", [
    ({"effect": "coulomb_friction", "location": "wrist", "params": {"F_c": 0.1}},
     "no 'coulomb_friction' at 'wrist'"),
    ({"effect": "coulomb_friction", "location": "link", "params": {"mu": 0.1}},
     "expected ['F_c']"),
    ({"effect": "coulomb_friction", "location": "link", "params": {"F_c": float("nan")}},
     "non-finite"),
])
def test_a_bad_corrected_model_is_refused_by_name(tmp_path, entry, words):
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump({"model": "dlr_joint", "params": {},
                                    "effects": [{**entry, "library": SIZES}]}))
    with pytest.raises(ConfigError, match="reality_file") as error:
        board_from_params_file(CONFIG, {"reality_file": str(path)})
    assert words in str(error.value) and str(path) in str(error.value)


def test_a_corrected_model_of_another_device_or_on_the_hand_is_refused(tmp_path):
    path = tmp_path / "pendulum.yaml"
    path.write_text(yaml.safe_dump({"model": "pendulum", "params": {}, "effects": []}))
    with pytest.raises(ConfigError, match="a pendulum model, not the dlr_joint plant's"):
        board_from_params_file(CONFIG, {"reality_file": str(path)})
    with pytest.raises(ConfigError, match="only dlr_joint, pendulum"):
        board_from_params_file(ROOT / "config" / "ub_hand.yaml", {"reality_file": str(path)})


@pytest.mark.parametrize("config, device", [("dlr_joint.yaml", "dlr_joint"),
                                            ("pendulum.yaml", "pendulum")])
def test_a_corrected_model_without_effects_is_the_plant_itself(tmp_path, config, device):
    """The plant node's own model and its diagnosis model share states, inputs and
    outputs: a corrected model with no effect steps as the plant does."""
    path = tmp_path / "nominal.yaml"
    path.write_text(yaml.safe_dump({"model": device, "params": {}, "effects": []}))
    plant = board_from_params_file(ROOT / "config" / config).model
    corrected = board_from_params_file(ROOT / "config" / config,
                                       {"reality_file": str(path)}).model
    x = y = np.asarray(board_from_params_file(ROOT / "config" / config).x, dtype=float)
    u = np.full(len(plant.actuator_names), 0.1)
    for i in range(500):
        x, y = plant.step(i * STEP, x, u, STEP), corrected.step(i * STEP, y, u, STEP)
    assert np.allclose(plant.output(x), corrected.output(y), rtol=1e-9, atol=1e-12)
    assert np.ptp(plant.output(x)) > 1e-3 or np.abs(plant.output(x)).max() > 1e-3
