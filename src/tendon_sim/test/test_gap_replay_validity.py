"""Replays the diagnosis can vouch for: a sign convention against the model's and a
replay that falls over get no verdict (exit status 3); an unstable plant balanced by a
loop is replayed on segments short enough to track it."""
import json
import math

import numpy as np

from tendon_sim.gap import cli
from tendon_sim.gap.data import Experiment
from tendon_sim.gap.diagnose import (GROWTH_EXPONENT, NO_VALID_REPLAY, ReplaySetup,
                                     choose_horizon, diagnose, replay_fault)
from tendon_sim.gap.models import DRIVE

DT = 1e-3
HANGING = DRIVE.with_params({"J": 0.0626, "k_u": 1.0, "F_v": 0.047, "m_g": 1.0}, "test")
# m_g < 0: q = 0 is upright, an unstable mode of rate sqrt(|m_g| / J) = 22.4 1/s.
UPRIGHT = DRIVE.with_params({"J": 0.002, "k_u": 1.0, "F_v": 0.047, "m_g": -1.0}, "test")


def run(model, seconds, seed, loop=None, amplitude=1.2, noise=5e-4):
    """A run of ``model``'s plant (its own RK4 here, at 1 ms) under a random torque, plus
    ``loop(q, q_dot)`` on the noisy reading when given; the recorded input is what the
    plant got, the recorded angle the reading."""
    rng = np.random.default_rng(seed)
    n = round(seconds / DT)
    knots = rng.uniform(-amplitude, amplitude, size=n // 200 + 2)
    excitation = np.interp(np.arange(n), np.arange(len(knots)) * 200, knots)
    p = model.params
    x, q, u = np.zeros(2), np.empty(n), np.empty(n)
    reading = rng.normal(0.0, noise, n)
    for i in range(n):
        q[i] = x[0]
        u[i] = excitation[i] + (loop(x[0] + reading[i], x[1]) if loop else 0.0)

        def f(s, ui=u[i]):
            return np.array([s[1], (p.k_u * ui - p.F_v * s[1] - p.m_g * math.sin(s[0])) / p.J])
        k1 = f(x)
        k2 = f(x + 0.5 * DT * k1)
        k3 = f(x + 0.5 * DT * k2)
        k4 = f(x + DT * k3)
        x = x + DT / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return Experiment(f"run {seed}", np.arange(n) * DT, {"u": u, "q": q + reading})


def balanced(seed):
    return run(UPRIGHT, 6.0, seed, loop=lambda q, qd: -4.0 * q - 0.1 * qd, amplitude=0.5)


def mirrored(exp):
    """The same run read with the angle's other sign convention."""
    return Experiment(exp.source, exp.t, {"u": exp.signals["u"], "q": -exp.signals["q"]})


def _csv(path, exp):
    np.savetxt(path, np.column_stack([exp.t, exp.signals["u"], exp.signals["q"]]),
               delimiter=",", header="t,u,q", comments="")


def test_the_right_convention_is_vouched_for_and_the_mirrored_one_is_not():
    exp = run(HANGING, 4.0, 1)
    setup = ReplaySetup("multiple_shooting", 0.5)
    assert replay_fault(HANGING, exp, setup, setup.run(HANGING, exp)) == ""
    mirror = mirrored(exp)
    # Whichever test it fails first (here it misses q by more than q's spread, and
    # tracks it far better with u reversed), it is not vouched for.
    assert replay_fault(HANGING, mirror, setup, setup.run(HANGING, mirror))


def test_a_run_with_the_other_sign_convention_gets_no_verdict(tmp_path, capsys):
    train, holdout = tmp_path / "train.csv", tmp_path / "holdout.csv"
    _csv(train, mirrored(run(HANGING, 4.0, 1)))
    _csv(holdout, mirrored(run(HANGING, 4.0, 2)))
    params = tmp_path / "params.yaml"
    params.write_text("model: drive\nparams: {J: 0.0626, k_u: 1.0, F_v: 0.047, m_g: 1.0}\n")
    out = tmp_path / "diagnosis"
    code = cli.main(["diagnose", str(train), "--holdout", str(holdout), "--model", "drive",
                     "--params", str(params), "--out", str(out)])
    printed = capsys.readouterr().out
    assert code == 3 and printed.startswith("no valid replay:") and "no verdict" in printed
    result = json.loads((out / "diagnosis.json").read_text())
    assert result["verdict"]["effect"] == NO_VALID_REPLAY and not result["replay"]["valid"]
    assert result["candidates"] == [] and not (out / "report.html").exists()


def test_an_upright_plant_falls_over_inside_long_segments():
    exp = balanced(3)
    setup = ReplaySetup("multiple_shooting", 0.5)
    fault = replay_fault(UPRIGHT, exp, setup, setup.run(UPRIGHT, exp))
    assert "misses q by" in fault and "times its spread" in fault


def test_an_upright_plant_is_replayed_on_segments_it_can_track():
    """The unstable mode grows e-fold in 1 / 22.4 s: over 0.5 s a start's error grows
    e^11 times, over 0.25 s e^5.6. The horizon stops growing where the nominal error does
    faster than the square of the horizon; the nominal run then gets no verdict."""
    train, holdout = balanced(3), balanced(4)
    chosen, _ = choose_horizon(UPRIGHT, train, ReplaySetup("multiple_shooting", 0.5))
    assert chosen.horizon < 0.5
    assert GROWTH_EXPONENT < 3.0          # e^(22.4 h) outgrows h^3 well before 0.5 s
    result = diagnose(UPRIGHT, train, holdout)
    assert result["replay"]["valid"] and result["replay"]["horizon"] < 0.5
    assert result["verdict"]["effect"] == "none"


def test_an_unstable_mode_that_grows_within_the_shortest_segment_gets_no_verdict():
    """Upright with an unstable mode of 160 1/s (e-fold in 6.3 ms), balanced by a PD loop
    whose commands are the recorded input: over the shortest horizon (50 ms) a start's
    error grows e^8 times, yet the replay stays within 3 times the angle's spread, and a
    Dahl friction fitted to the divergence was the verdict. Between 25 and 50 ms the
    nominal error grows faster than the square of the segment's length, which no
    unmodelled force makes: no verdict."""
    rate, inertia = 160.0, 0.002
    stiffness = rate ** 2 * inertia                     # |m_g| [N m / rad]
    upright = DRIVE.with_params({"J": inertia, "k_u": 1.0, "F_v": 0.047,
                                 "m_g": -stiffness}, "test")
    damping = 2 * 0.7 * rate * inertia

    def loop(q, q_dot):
        return -2.0 * stiffness * q - damping * q_dot
    train, holdout = (run(upright, 6.0, seed, loop=loop, amplitude=0.5 * stiffness)
                      for seed in (3, 4))
    result = diagnose(upright, train, holdout)
    assert not result["replay"]["valid"] and result["verdict"]["effect"] == NO_VALID_REPLAY
    assert "drifts from q as the segments' length to the power" in result["replay"]["reason"]


def test_a_pendulum_angle_read_with_the_other_sign_is_not_vouched_for():
    """The rotary pendulum hanging, its arm driven by a random voltage (the benchmark's
    scenario), theta read with the other sign. The pendulum's own swing correlates with
    itself either way and the arm is untouched, so neither the increments' sign nor a
    reversed input shows it; replaying with theta's reading reversed does. The right
    convention passes."""
    from tendon_sim.gap.benchmark import SCENARIOS, _measured, _template

    scenario = SCENARIOS["pendulum"]
    model = scenario.model
    rng = np.random.default_rng(5)
    exp = _measured(scenario, _template(scenario, rng, spacing=0.2), None, None, rng)
    setup, _ = choose_horizon(model, exp, ReplaySetup("multiple_shooting", 0.5))
    assert replay_fault(model, exp, setup, setup.run(model, exp)) == ""
    other = Experiment(exp.source, exp.t, {**exp.signals, "theta": -exp.signals["theta"]})
    setup, _ = choose_horizon(model, other, ReplaySetup("multiple_shooting", 0.5))
    fault = replay_fault(model, other, setup, setup.run(model, other))
    assert "with theta reversed" in fault, fault
