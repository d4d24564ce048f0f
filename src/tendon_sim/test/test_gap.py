"""The sim-to-real diagnosis on clean simulated data and on bad tables."""
import dataclasses
import json
import math

import numpy as np
import pytest

from tendon_sim.gap import cli
from tendon_sim.gap.data import DataError, Experiment, load_csv
from tendon_sim.gap.diagnose import VALIDATION, diagnose, validation_blocks
from tendon_sim.gap.models import DRIVE

NOMINAL = DRIVE.with_params({"J": 0.0626, "k_u": 1.0, "F_v": 0.047, "m_g": 1.0}, "test")


def simulate(true_accel, seconds, seed, dt=1e-3, every=5, delay=0.0, sensor=None,
             friction_state=None, amplitude=1.2):
    """A pendulum run driven by a random torque, integrated at 1 ms (RK4) and sampled
    every 5 ms; the torque is a command held between samples (a DAC at the sample rate);
    ``true_accel(q, qd, u)`` is the real plant's acceleration.

    ``delay`` [s]: the plant sees the recorded torque that late. ``sensor(q)`` maps the
    true angle series to the reading. ``friction_state = (F_c, sigma)`` adds Dahl's
    friction F, F' = sigma (q' - |q'| F / F_c), as a third state acting as -F.
    ``amplitude`` [N m] of the torque: above m_g = 1 N m the pendulum goes over the top;
    a function of the time [s] gives each knot (every 0.2 s) its own.
    """
    rng = np.random.default_rng(seed)
    n = round(seconds / dt)
    count = n // 200 + 2
    knots = (rng.uniform(-1.0, 1.0, size=count) * amplitude(np.arange(count) * 0.2)
             if callable(amplitude) else rng.uniform(-amplitude, amplitude, size=count))
    u = np.repeat(np.interp(np.arange(0, n, every), np.arange(len(knots)) * 200, knots),
                  every)[:n]
    applied = np.interp(np.arange(n) * dt - delay, np.arange(n) * dt, u, left=u[0])
    x = np.zeros(3)
    q = np.empty(n)
    f_c, sigma = friction_state or (1.0, 0.0)
    p = NOMINAL.params

    def f(x, ui):
        dahl = x[2] if friction_state else 0.0
        return np.array([x[1], true_accel(x[0], x[1], ui) - dahl / p.J,
                         sigma * (x[1] - abs(x[1]) * x[2] / f_c)])

    for i in range(n):
        q[i] = x[0]
        k1 = f(x, applied[i])
        k2 = f(x + 0.5 * dt * k1, applied[i])
        k3 = f(x + 0.5 * dt * k2, applied[i])
        k4 = f(x + dt * k3, applied[i])
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    t = np.arange(n)[::every] * dt
    reading = q[::every] if sensor is None else sensor(q[::every])
    return Experiment("simulated", t - t[0], {"u": u[::every], "q": reading})


def quantized(step):
    return lambda q: step * np.floor(q / step + 0.5)


def through_play(width):
    """A sensor behind a play of ``width``: it moves only when the joint pushes it."""
    def reading(q):
        out, position = np.empty_like(q), q[0]
        for i, value in enumerate(q):
            position = min(max(position, value - width / 2), value + width / 2)
            out[i] = position
        return out
    return reading


def plant(extra=lambda q, qd, u: 0.0, u_map=lambda u: u, p=NOMINAL.params):
    return lambda q, qd, u: (p.k_u * u_map(u) - p.F_v * qd - p.m_g * math.sin(q)
                             + extra(q, qd, u)) / p.J


CASES = {
    "coulomb_friction": (plant(lambda q, qd, u: -0.15 * math.tanh(qd / 0.01)), {"F_c": 0.15}),
    "offset": (plant(lambda q, qd, u: 0.08), {"tau_0": 0.08}),
    "viscous_friction": (plant(lambda q, qd, u: -0.1 * qd), {"c": 0.1}),
    "saturation": (plant(u_map=lambda u: max(-0.7, min(0.7, u))), {"limit": 0.7}),
    "parameter_mismatch": (plant(p=dataclasses.replace(NOMINAL.params, J=1.3 * 0.0626)),
                           {"factor": 1.3}),
}
# Effects that need the simulation itself changed, not only the acceleration.
RUNS = {
    # Stribeck: 0.3 N m breakaway falling to 0.12 N m of sliding over ~0.3 rad/s, sampled
    # at 1 kHz (at 5 ms, RK4's stability would smooth the law's sign over 0.03 rad/s).
    "stiction": (dict(every=1, accel=plant(lambda q, qd, u: -(
        0.12 + 0.18 * math.exp(-(qd / 0.3) ** 2)) * math.tanh(qd / 0.01))),
        {"F_c": 0.12, "F_s": 0.3, "v_s": 0.3}),
    "time_delay": (dict(delay=0.02), {"delay": 0.02}),
    # Swinging below the top, so the model replays the run closely enough for a
    # quantized replay to land on the same steps as the reading.
    "quantization": (dict(sensor=quantized(0.05), amplitude=0.6), {"step": 0.05}),
    "backlash": (dict(sensor=through_play(0.08)), {"width": 0.08}),
    # 0.15 N m of sliding friction reached over a presliding angle of 0.02 rad.
    "dahl_friction": (dict(friction_state=(0.15, 0.15 / 0.02)), {"F_c": 0.15, "z_0": 0.02}),
}


@pytest.mark.parametrize("effect", list(CASES) + list(RUNS))
def test_a_single_effect_is_named_and_its_parameters_recovered(effect):
    if effect in CASES:
        accel, truth = CASES[effect]
        options = {}
    else:
        options, truth = dict(RUNS[effect][0]), RUNS[effect][1]
        accel = options.pop("accel", plant())
    result = diagnose(NOMINAL, simulate(accel, 20.0, seed=1, **options),
                      simulate(accel, 20.0, seed=2, **options))
    verdict = result["verdict"]
    assert verdict["effect"] == effect, result["candidates"][:3]
    assert verdict["gap_closed"] > 0.7
    for name, value in truth.items():
        assert abs(verdict["params"][name] / value - 1) < 0.10, (name, verdict["params"])
    # Forward selection adds nothing that does not earn its parameters on validation.
    assert [e["effect"] for e in verdict["effects"]] == [effect], verdict["effects"]


def test_a_friction_and_an_offset_at_once_are_both_found():
    """Coulomb friction 0.15 N m and a constant torque of 0.08 N m at the joint: each
    alone leaves most of the gap; both are named, each within 10 %, and together they
    close what either one alone cannot."""
    accel = plant(lambda q, qd, u: -0.15 * math.tanh(qd / 0.01) + 0.08)
    result = diagnose(NOMINAL, simulate(accel, 20.0, seed=1), simulate(accel, 20.0, seed=2),
                      jobs=2)
    verdict = result["verdict"]
    found = {e["effect"]: e for e in verdict["effects"]}
    assert set(found) == {"coulomb_friction", "offset"}, verdict["effects"]
    assert abs(found["coulomb_friction"]["params"]["F_c"] / 0.15 - 1) < 0.10
    assert abs(found["offset"]["params"]["tau_0"] / 0.08 - 1) < 0.10
    alone = {(c["effect"], c["location"]): c["holdout_gap_closed"] for c in result["candidates"]}
    assert verdict["gap_closed"] > 0.9
    assert max(alone[("coulomb_friction", "joint")], alone[("offset", "joint")]) < 0.7
    # The first one's figure is what it closes alone; the second's, both together.
    first, second = verdict["effects"]
    assert first["selection_gap_closed"] < second["selection_gap_closed"]


def test_a_second_effect_seen_only_in_blocks_that_are_fitted_is_found():
    """Coulomb friction 0.15 N m and a torque saturating at 0.7 N m, TRAIN's torque
    past the saturation only in blocks that are fitted (0.5 N m elsewhere): the
    validation part cannot see the saturation, and one split would leave it out; scored
    cross-validated, each block by a fit that did not see it, both are named, the
    limit within 5 %, and they close what the friction alone cannot on HOLDOUT."""
    limit = 0.7
    accel = plant(lambda q, qd, u: -0.15 * math.tanh(qd / 0.01),
                  u_map=lambda u: max(-limit, min(limit, u)))
    seconds = 6.0
    validating = validation_blocks(np.arange(0.0, seconds, 1e-3), VALIDATION)

    def amplitude(t):
        # A knot acts over 0.2 s either side: loud only where all of that is fitted.
        quiet = np.array([validating[max(0, round(1e3 * (k - 0.2))):
                                     round(1e3 * (k + 0.2)) + 1].any() for k in t])
        return np.where(quiet, 0.5, 1.2)

    train = simulate(accel, seconds, seed=1, amplitude=amplitude)
    assert np.abs(train.signals["u"][validation_blocks(train.t, VALIDATION)]).max() < limit
    result = diagnose(NOMINAL, train, simulate(accel, seconds, seed=2), jobs=2)
    verdict = result["verdict"]
    found = {e["effect"]: e for e in verdict["effects"]}
    assert set(found) == {"coulomb_friction", "saturation"}, verdict["effects"]
    assert abs(found["saturation"]["params"]["limit"] / limit - 1) < 0.05
    assert found["coulomb_friction"]["gap_closed"] < 0.7 < verdict["gap_closed"]


def test_no_effect_gives_none():
    accel = plant()
    result = diagnose(NOMINAL, simulate(accel, 10.0, seed=3), simulate(accel, 10.0, seed=4))
    assert result["verdict"]["effect"] == "none" and result["verdict"]["reason"]


def test_a_diagnosis_offered_no_candidate_says_none():
    """``effects=[]`` (a caller that only wants the replay checked, or the loops
    compiled, as bench/gap_speed.py does) is no verdict, not a crash."""
    accel = plant(lambda q, qd, u: -0.1 * np.tanh(qd / 0.01))
    result = diagnose(NOMINAL, simulate(accel, 4.0, seed=3), simulate(accel, 4.0, seed=4),
                      effects=[])
    assert result["verdict"]["effect"] == "none" and result["candidates"] == []


def test_diagnosis_json_has_the_fixed_keys(tmp_path):
    accel, _ = CASES["offset"]
    for name, seed in (("train", 5), ("test", 6)):
        e = simulate(accel, 8.0, seed)
        rows = "\n".join(f"{t},{u},{q}" for t, u, q in zip(e.t, e.signals["u"], e.signals["q"]))
        (tmp_path / f"{name}.csv").write_text("t,u,q\n" + rows + "\n")
    params = tmp_path / "p.yaml"
    params.write_text("model: drive\nparams: {J: 0.0626, k_u: 1.0, F_v: 0.047, m_g: 1.0}\n")
    out = tmp_path / "out"
    assert cli.main(["diagnose", str(tmp_path / "train.csv"), "--holdout",
                     str(tmp_path / "test.csv"), "--model", "drive", "--params", str(params),
                     "--out", str(out)]) == 0
    result = json.loads((out / "diagnosis.json").read_text())
    assert set(result) >= {"model", "nominal", "localization", "candidates", "verdict"}
    assert set(result["localization"]) >= {"channels", "regimes", "block"}
    assert set(result["candidates"][0]) >= {"effect", "location", "params", "train_gap_closed",
                                            "holdout_gap_closed"}
    assert result["verdict"]["effect"] == "offset"


@pytest.mark.parametrize("text, message", [
    ("t,u\n" + "\n".join(f"{i},0" for i in range(20)), "column 'q' .* is missing"),
    ("t,u,q\n0,1,x\n" + "\n".join(f"{i},0,0" for i in range(1, 20)), "row 2, column 'q'"),
    ("t,u,q\n0,1,nan\n" + "\n".join(f"{i},0,0" for i in range(1, 20)), "not finite"),
    ("t,u,q\n0,0,0\n1,0,0\n1,0,0\n" + "\n".join(f"{i},0,0" for i in range(2, 20)),
     "row 4: column 't' does not increase"),
])
def test_a_bad_table_is_refused_naming_the_row_or_column(tmp_path, text, message):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(DataError, match=message):
        load_csv(path, ["u", "q"])


def test_the_cli_exits_2_and_writes_nothing_on_a_bad_file(tmp_path, capsys):
    good = tmp_path / "good.csv"
    good.write_text("t,u,q\n" + "\n".join(f"{i * 0.01},0,0" for i in range(50)))
    bad = tmp_path / "bad.csv"
    bad.write_text("t,u,q\n0,0,0\n0.01,zero,0\n" + "\n".join(f"{i * 0.01},0,0"
                                                            for i in range(2, 50)))
    out = tmp_path / "out"
    code = cli.main(["diagnose", str(good), "--holdout", str(bad), "--model", "drive",
                     "--out", str(out)])
    assert code == 2 and not out.exists()
    assert "row 3, column 'u'" in capsys.readouterr().err


def test_params_file_with_an_unknown_parameter_is_refused(tmp_path, capsys):
    good = tmp_path / "good.csv"
    good.write_text("t,u,q\n" + "\n".join(f"{i * 0.01},0,0" for i in range(50)))
    params = tmp_path / "p.yaml"
    params.write_text("model: drive\nparams: {J: 1.0, inertia: 2.0}\n")
    assert cli.main(["diagnose", str(good), "--holdout", str(good), "--model", "drive",
                     "--params", str(params), "--out", str(tmp_path / "o")]) == 2
    assert "unknown key" in capsys.readouterr().err


def test_a_measured_rate_starts_the_replay_where_quantized_positions_cannot(tmp_path):
    """The nominal plant's own run, its angle quantized to 2.9 mrad (a 2160-count
    encoder): from the table's q_dot the replay follows the measurement to within the
    quantization; from the derivative of the steps it starts each segment with the wrong
    speed and strays further."""
    from tendon_sim.gap.diagnose import normalised_residual, replay

    run = simulate(plant(), 10.0, seed=5, every=1)
    count = 2 * math.pi / 2160
    q = run.signals["q"]
    q_dot = np.gradient(q, run.dt)                     # the plant's own rate, smooth
    rows = ["t,u,q,q_dot"] + [f"{t},{u},{round(a / count) * count},{v}"
                              for t, u, a, v in zip(run.t, run.signals["u"], q, q_dot)]
    table = tmp_path / "run.csv"
    table.write_text("\n".join(rows))
    with_rate = load_csv(table, ["u", "q"], optional=["q_dot"])
    without = load_csv(table, ["u", "q"])
    assert "q_dot" in with_rate.signals and "q_dot" not in without.signals

    def rms(exp):
        r = normalised_residual(NOMINAL, exp, replay(NOMINAL, exp, "multiple_shooting", 0.5))
        return float(np.sqrt(np.mean(r ** 2)))

    quantization = count / math.sqrt(12) / np.std(q)   # the floor, normalised
    assert rms(with_rate) < 3 * quantization
    assert rms(without) > 2 * rms(with_rate)



def test_a_noisy_rate_column_is_left_for_the_derivative_of_the_positions():
    """A drive's velocity estimate can be noisier than a derivative of its angle (the
    DFKI pendulum's jumps by 7 rad/s between samples): with white noise of 1 rad/s on
    q_dot the automatic replay starts its segments from the positions' derivative and
    misses the run by less than from the table's rates; with the clean rate and a
    coarse encoder (the test above) it keeps the table's."""
    from tendon_sim.gap.diagnose import choose_replay, normalised_residual

    run = simulate(plant(), 10.0, seed=5, every=1)
    count = 2 * math.pi / 2160
    q = run.signals["q"]
    rate = np.gradient(q, run.dt)
    noisy = rate + np.random.default_rng(3).normal(0.0, 1.0, rate.shape)
    chosen = {}
    encoder = np.round(q / count) * count
    for name, q_dot, reading in (("noisy", noisy, q), ("clean", rate, encoder)):
        exp = Experiment(name, run.t, {"u": run.signals["u"], "q": reading, "q_dot": q_dot})
        setup = choose_replay(NOMINAL, exp, "auto", 0.5, None, exp)
        chosen[name] = setup.table_rates
        if name == "noisy":
            table = dataclasses.replace(setup, table_rates=True)
            rms = [np.sqrt(np.mean(normalised_residual(NOMINAL, exp, s.run(NOMINAL, exp)) ** 2))
                   for s in (setup, table)]
            assert rms[0] < 0.5 * rms[1]
    assert chosen == {"noisy": False, "clean": True}

def test_a_fit_that_ends_on_its_bound_is_flagged_and_never_the_verdict():
    """The real input gain is 0.3 of the nominal, below the 0.5 that parameter_mismatch
    may scale it to: that fit ends on its bound, is listed with at_bound, and the
    verdict is some other candidate or none."""
    accel = plant(u_map=lambda u: 0.3 * u)
    result = diagnose(NOMINAL, simulate(accel, 20.0, seed=6), simulate(accel, 20.0, seed=7))
    gain = [c for c in result["candidates"]
            if c["effect"] == "parameter_mismatch" and c["location"] == "k_u"][0]
    assert gain["at_bound"] == ["factor"] and gain["params"]["factor"] == pytest.approx(0.5)
    assert (result["verdict"]["effect"], result["verdict"]["location"]) != (
        "parameter_mismatch", "k_u")
    assert all(not c["at_bound"] for c in result["candidates"]
               if (c["effect"], c["location"]) == (result["verdict"]["effect"],
                                                   result["verdict"]["location"]))


def test_the_holdout_chooses_nothing_it_only_reports():
    """Friction in TRAIN, none in HOLDOUT (a nominal plant): the verdict is chosen on
    TRAIN's validation part, so it still names the friction, and the figure reported is
    what it does on HOLDOUT, where there is no gap to close. Ranked on HOLDOUT, as
    before, the verdict was `none`: HOLDOUT chose it."""
    accel, truth = CASES["coulomb_friction"]
    result = diagnose(NOMINAL, simulate(accel, 20.0, seed=1), simulate(plant(), 20.0, seed=2))
    verdict = result["verdict"]
    assert verdict["effect"] == "coulomb_friction", result["candidates"][:3]
    assert verdict["selection_gap_closed"] > 0.7
    assert verdict["gap_closed"] < 0.3
    assert abs(verdict["params"]["F_c"] / truth["F_c"] - 1) < 0.10
    ranked = [c["validation_gap_closed"] for c in result["candidates"]]
    assert ranked == sorted(ranked, reverse=True)
    # Held out in blocks over the whole run: 0.5 s blocks, three in ten, the first fitted.
    assert 0.25 <= result["roles"]["validation_share"] <= 0.35
    blocks = result["roles"]["validation"]
    assert blocks[0][0] >= 0.5 and blocks[-1][1] >= 15.0 and len(blocks) >= 10


def test_candidates_the_validation_cannot_tell_apart_go_to_the_part_fitted():
    """Within PARSIMONY on validation and with as many parameters, the verdict is the one
    the fitted part prefers (the DLR demo: the link's friction and its share at a motor
    validate alike on 1.25 s of blocks), never the holdout's favourite."""
    from types import SimpleNamespace

    from tendon_sim.gap.diagnose import PARSIMONY, Candidate, _pick

    def candidate(name, fitted, validated, held_out):
        return Candidate(SimpleNamespace(name=name, param_names=("F_c",)), {"F_c": 0.03},
                         fitted, validated, held_out)

    at_motor = candidate("motor", fitted=0.83, validated=0.945, held_out=0.99)
    at_link = candidate("link", fitted=0.91, validated=0.945 * (1 - PARSIMONY / 2),
                        held_out=0.5)
    assert _pick([at_motor, at_link], nominal_nrmse=0.1) is at_link
    worse = candidate("link", fitted=0.91, validated=0.945 * (1 - 2 * PARSIMONY), held_out=1.0)
    assert _pick([at_motor, worse], nominal_nrmse=0.1) is at_motor


def test_a_none_verdict_says_why():
    """No gap to explain and a gap no candidate explains are different findings (issue:
    0.02 % under the 0.5 % floor was reported as "no candidate earns its parameters");
    in closed loop the first says the controller's commands were scored too."""
    from types import SimpleNamespace

    from tendon_sim.gap.diagnose import MIN_GAP_CLOSED, MIN_NOMINAL_GAP, Candidate, why_none

    def candidate(validated, at_bound=(), negligible=False):
        effect = SimpleNamespace(name="coulomb", location="joint", param_names=("F_c",))
        return Candidate(effect, {"F_c": 0.1}, validated, validated, validated,
                         at_bound=at_bound, negligible=negligible)

    small = why_none([candidate(0.5)], 0.2 * MIN_NOMINAL_GAP, closed_loop=True)
    assert "no gap to explain" in small and "0.10 %" in small and "commands" in small
    assert "commands" not in why_none([], 0.2 * MIN_NOMINAL_GAP, closed_loop=False)
    assert "bound" in why_none([candidate(0.5, at_bound=("F_c",)),
                                candidate(0.4, negligible=True)],
                               0.1, closed_loop=False)
    short = why_none([candidate(0.5 * MIN_GAP_CLOSED)], 0.1, closed_loop=False)
    assert "coulomb at joint, closes 5 %" in short and "under the 10 %" in short


def test_a_step_fits_again_jointly_the_first_rounds_best_even_at_a_bound(monkeypatch):
    """Forward selection: an effect chosen first takes up part of the next one, which,
    fitted with the chosen one held at that size, then ranks low; it is fitted again
    jointly all the same when it was among the first round's best, its fit there at a
    bound or not (the share it took up inflated it), and chosen when that joint fit
    closes most of the gap left."""
    from types import SimpleNamespace

    from tendon_sim.gap import diagnose as gap

    def effect(name):
        return SimpleNamespace(name=name, location="joint", param_names=("p",),
                               lower=(0.0,), upper=(2.0,), negligible=None)

    saturation, dahl, play, mismatch, delay = map(
        effect, ("saturation", "dahl", "play", "mismatch", "delay"))

    def candidate(e, validated, at_bound=()):
        return gap.Candidate(e, {"p": 1.0}, validated, validated, validated,
                             at_bound=at_bound)

    held_step = [candidate(play, 0.84), candidate(mismatch, 0.83), candidate(delay, 0.82),
                 candidate(dahl, 0.70)]
    first_round = [candidate(saturation, 0.84), candidate(dahl, 0.61, at_bound=("p",)),
                   candidate(play, 0.10)]
    refitted = []
    dahl_size = [1.0]

    def refit_together(fitting, steps):
        refitted.append(steps[-1].effect.name)
        closed = 0.95 if steps[-1].effect is dahl else 0.80
        size = dahl_size[0] if steps[-1].effect is dahl else 1.0
        return [*steps[:-1], gap._Step(steps[-1].effect, (size,), closed, closed)]

    monkeypatch.setattr(gap, "_refit_together", refit_together)
    # Cross-validated as on the validation part.
    monkeypatch.setattr(gap, "cross_validated",
                        lambda fitting, sets, pool=None: [s[-1].selection for s in sets])
    chosen = [gap._Step(saturation, (0.3,), 0.80, 0.40)]
    steps = gap._next_effect(None, chosen, held_step, lambda message: None, first_round)
    assert refitted == ["play", "mismatch", "delay", "dahl"]
    assert [s.effect.name for s in steps] == ["saturation", "dahl"]
    # Without the first round, only the held step's best three are tried: none adds.
    refitted.clear()
    assert gap._next_effect(None, chosen, held_step, lambda message: None) is None
    assert refitted == ["play", "mismatch", "delay"]
    # A joint fit that ends on a bound of the friction's range has not found its size.
    dahl_size[0] = 2.0
    assert gap._next_effect(None, chosen, held_step, lambda message: None, first_round) is None


def _swap_rig(monkeypatch, figures: dict, at_bound=()):
    """A fitting whose joint refits close ``figures[(first, second)]`` of the validation
    gap (and whose effects named in ``at_bound`` end on a bound), for :func:`_swaps`."""
    from types import SimpleNamespace

    from tendon_sim.gap import diagnose as gap

    def effect(name, kind, location, parameters):
        return SimpleNamespace(name=name, kind=kind, location=location,
                               param_names=("p",) * parameters, lower=(0.0,) * parameters,
                               upper=(2.0,) * parameters, initial=(1.0,) * parameters,
                               negligible=None)

    effects = [effect("coulomb", "force", "alpha", 1), effect("stiction", "force", "alpha", 3),
               effect("viscous", "force", "theta", 1), effect("mismatch", "parameter", "I2", 1),
               effect("mismatch", "parameter", "m2", 1)]
    refitted = []

    def refit_together(fitting, steps):
        key = tuple(f"{s.effect.name}@{s.effect.location}" for s in steps)
        refitted.append(key)
        size = 0.0 if steps[0].effect.name in at_bound else 1.0
        closed = figures[key]
        return [gap._Step(s.effect, (size,) * len(s.effect.param_names), closed, closed,
                          (1.0 - closed,)) for s in steps]

    monkeypatch.setattr(gap, "_refit_together", refit_together)
    monkeypatch.setattr(gap, "composable", lambda parts, controller: "")
    fitting = SimpleNamespace(effects=effects, model=SimpleNamespace(fixed=()),
                              setup=SimpleNamespace(controller=None))
    chosen = [gap._Step(effects[0], (1.0,), 0.50, 0.50), gap._Step(effects[3], (1.0,), 0.82, 0.8)]
    return gap, fitting, chosen, refitted


def test_a_friction_law_chosen_alone_gives_way_to_the_one_its_neighbour_reveals(monkeypatch):
    """Forward selection's first effect is chosen alone and takes up what the second
    explains: a Coulomb friction chosen for a stiction keeps the wrong parameter's
    mismatch beside it. Each effect replaced in turn by another of its kind at its place
    (another law at that joint, another parameter), fitted jointly with the other, finds
    the pair; a law at another joint is not offered in its place."""
    figures = {("coulomb@alpha", "mismatch@I2"): 0.82, ("stiction@alpha", "mismatch@I2"): 0.88,
               ("coulomb@alpha", "mismatch@m2"): 0.84, ("stiction@alpha", "mismatch@m2"): 0.95}
    gap, fitting, chosen, refitted = _swap_rig(monkeypatch, figures)
    kept, compared = gap._swaps(fitting, chosen, None, lambda message: None)
    assert [(s.effect.name, s.effect.location) for s in kept] == [
        ("stiction", "alpha"), ("mismatch", "m2")]
    assert all("viscous@theta" not in key for key in refitted)
    # The last round compared the kept pair with each of its replacements, and stopped.
    assert any(o is kept for o in compared) and len(compared) == 3


def test_a_law_that_degenerates_beside_its_neighbour_gives_way_to_the_simpler_one(monkeypatch):
    """A stiction whose fit beside a length's mismatch closes what a Coulomb friction
    closes there (its breakaway under its sliding level) gives way to the law with fewer
    parameters; a replacement that ends on a bound of its range is never put in."""
    figures = {("coulomb@alpha", "mismatch@I2"): 0.965, ("stiction@alpha", "mismatch@I2"): 0.97,
               ("coulomb@alpha", "mismatch@m2"): 0.5, ("stiction@alpha", "mismatch@m2"): 0.5}
    gap, fitting, chosen, _ = _swap_rig(monkeypatch, figures)
    chosen = [gap._Step(fitting.effects[1], (1.0,) * 3, 0.6, 0.6),
              gap._Step(fitting.effects[3], (1.0,), 0.97, 0.9)]
    kept, _ = gap._swaps(fitting, chosen, None, lambda message: None)
    assert [s.effect.name for s in kept] == ["coulomb", "mismatch"]
    gap, fitting, _, _ = _swap_rig(monkeypatch, figures, at_bound=("coulomb",))
    kept, _ = gap._swaps(fitting, chosen, None, lambda message: None)
    assert kept is chosen


def test_the_confidence_of_several_effects_is_how_often_they_beat_their_replacements():
    """A set that closes more than its replacement in every validation block survives
    every resampling; one that wins overall on one block of four only in the resamplings
    that draw that block often enough."""
    from types import SimpleNamespace

    from tendon_sim.gap import diagnose as gap

    def option(parameters, sse):
        effect = SimpleNamespace(param_names=("p",) * parameters)
        return [gap._Step(effect, (1.0,) * parameters, 0.0, 0.0, tuple(sse))]

    nominal = np.ones(4)
    better = option(1, [0.1, 0.1, 0.1, 0.1])
    worse = option(1, [0.5, 0.5, 0.5, 0.5])
    assert gap.set_confidence([better, worse], 0, nominal) == 1.0
    assert gap.set_confidence([better, worse], 1, nominal) == 0.0
    lucky = option(1, [0.0, 0.6, 0.6, 0.6])      # 1 - sqrt(0.45) = 0.33 against 0.29
    steady = option(1, [0.5, 0.5, 0.5, 0.5])
    share = gap.set_confidence([lucky, steady], 0, nominal)
    assert 0.2 < share < 0.9


def test_an_unsure_first_choice_is_followed_by_its_runners_up_too(monkeypatch):
    """Two effects that each replay nothing alone (a saturation of an input and a
    mismatch of its gain) lose the first round to a third that replays a little, which
    forward selection then cannot get past. When the first round's choice does not
    survive resampling, forward selection also starts from the runners-up, and the pair
    one of them ends with is the verdict; a confident first choice is followed alone."""
    from types import SimpleNamespace

    from tendon_sim.gap import diagnose as gap

    def effect(name):
        return SimpleNamespace(name=name, location="u", param_names=("p",))

    offset, saturation, gain, play = map(effect, ("offset", "saturation", "gain", "play"))
    first_round = [gap.Candidate(e, {"p": 1.0}, closed, closed, closed)
                   for e, closed in ((offset, 0.18), (saturation, 0.05), (play, 0.01))]
    ends = {"offset": [gap._Step(offset, (1.0,), 0.18, 0.0)],
            "saturation": [gap._Step(saturation, (1.0,), 0.05, 0.0),
                           gap._Step(gain, (1.0,), 0.85, 0.0)],
            "play": [gap._Step(play, (1.0,), 0.01, 0.0)]}
    started = []

    def forward_selection(fitting, seed, pool, progress, alone):
        started.append(seed.effect.name)
        chosen = ends[seed.effect.name]
        return chosen, [chosen]

    monkeypatch.setattr(gap, "_forward_selection", forward_selection)
    chosen, _ = gap._selected(None, first_round[0], 0.58, first_round, None,
                              lambda message: None)
    assert [s.effect.name for s in chosen] == ["saturation", "gain"]
    assert started == ["offset", "saturation", "play"]
    started.clear()
    chosen, _ = gap._selected(None, first_round[0], 0.9, first_round, None,
                              lambda message: None)
    assert [s.effect.name for s in chosen] == ["offset"] and started == ["offset"]
