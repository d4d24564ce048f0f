"""Closed loop: the recorded commands are scored beside the outputs, so an effect a
stiff loop keeps out of the positions is found in the effort it had to spend."""
import math

import numpy as np
import pytest

from tendon_sim.gap.data import Experiment
from tendon_sim.gap.diagnose import NO_VALID_REPLAY, diagnose
from tendon_sim.gap.models import DRIVE
from tendon_sim.gap.replay import PidSpec

DT = 1e-3
AXIS = DRIVE.with_params({"J": 0.0626, "k_u": 1.0, "F_v": 0.047, "m_g": 1.0}, "test")
# A stiff position loop: natural frequency sqrt(KP / J) = 57 rad/s, damping 0.57.
KP, KD = 200.0, 4.0
LOOP = PidSpec(reference="r", measured="q", output="u", kp=KP, kd=KD)
ENCODER_STEP = 2 * math.pi / 65536       # [rad] a 16-bit absolute encoder


def tracking_run(seconds, seed, torque_offset, spacing):
    """The axis (its own RK4 here, at 1 ms) tracking a smooth random reference under
    u = KP (r - q_read) - KD d/dt(q_read), the reading quantized and noisy, with a
    constant torque ``torque_offset`` [N m] acting on it that the nominal model lacks;
    the recorded command is what the loop gave."""
    rng = np.random.default_rng(seed)
    n = round(seconds / DT)
    knots = rng.uniform(-0.6, 0.6, size=int(n * DT / spacing) + 3)
    reference = np.interp(np.arange(n) * DT / spacing, np.arange(len(knots)), knots)
    p = AXIS.params
    x = np.zeros(2)
    q, u = np.empty(n), np.empty(n)
    previous = 0.0
    for i in range(n):
        noisy = x[0] + rng.normal(0.0, 1e-5)
        q[i] = ENCODER_STEP * math.floor(noisy / ENCODER_STEP + 0.5)
        rate = 0.0 if i == 0 else (q[i] - previous) / DT
        previous = q[i]
        u[i] = KP * (reference[i] - q[i]) - KD * rate

        def f(s, ui=u[i]):
            return np.array([s[1], (p.k_u * ui + torque_offset - p.F_v * s[1]
                                    - p.m_g * math.sin(s[0])) / p.J])
        k1 = f(x)
        k2 = f(x + 0.5 * DT * k1)
        k3 = f(x + 0.5 * DT * k2)
        k4 = f(x + DT * k3)
        x = x + DT / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return Experiment(f"run {seed}", np.arange(n) * DT, {"r": reference, "q": q, "u": u})


@pytest.fixture(scope="module")
def offset_runs():
    return (tracking_run(4.0, 1, 0.15, spacing=0.25),
            tracking_run(4.0, 2, 0.15, spacing=0.35))


def test_a_stiff_loop_hides_the_offset_from_the_positions(offset_runs):
    """What makes the test needed: the loop holds the error to offset / KP = 0.75 mrad,
    under the diagnosis's 0.5 % floor of the angle's spread."""
    train, _ = offset_runs
    assert 0.15 / KP / np.std(train.signals["q"]) < 0.005


def test_the_offset_is_found_in_the_commands_the_loop_gave(offset_runs):
    train, holdout = offset_runs
    result = diagnose(AXIS, train, holdout, controller=LOOP)
    verdict = result["verdict"]
    assert result["replay"]["method"] == "closed_loop"
    assert (verdict["effect"], verdict["location"]) == ("offset", "joint"), verdict
    # The loop gives 0.15 N m less to hold the same motion: the model's own offset
    # (its sign: a torque added to the command's) is +0.15 N m.
    assert verdict["params"]["tau_0"] == pytest.approx(0.15, rel=0.1)
    assert verdict["gap_closed"] > 0.5
    # The gap is in the command, and the localization says so.
    channels = result["localization"]["channels"]
    assert channels[0]["name"] == "u" and channels[0]["share"] > 0.5
    assert set(result["nominal"]["holdout_nrmse"]) == {"q", "u"}


def test_a_nominal_axis_under_the_loop_is_no_false_alarm():
    train = tracking_run(4.0, 3, 0.0, spacing=0.25)
    holdout = tracking_run(4.0, 4, 0.0, spacing=0.35)
    verdict = diagnose(AXIS, train, holdout, controller=LOOP)["verdict"]
    assert verdict["effect"] == "none", verdict


def test_a_command_recorded_with_the_other_sign_has_no_valid_replay(offset_runs):
    """The loop's input read with the other sign convention: the replay's commands move
    against the recorded ones, and no verdict is given."""
    def reversed_command(exp):
        return Experiment(exp.source, exp.t, {**exp.signals, "u": -exp.signals["u"]})

    train, holdout = offset_runs
    verdict = diagnose(AXIS, reversed_command(train), reversed_command(holdout),
                       controller=LOOP)["verdict"]
    assert verdict["effect"] == NO_VALID_REPLAY
    assert "u" in verdict["reason"], verdict["reason"]


def test_the_benchmarks_closed_loop_runs_are_a_loop_on_the_boards_reading():
    """The blind benchmark's ``axis`` runs: the angle is recorded on the encoder's
    lattice, and the recorded command is the case's PID law applied to the recorded
    reference and that reading, sample by sample (the loop saw the board's noise and
    steps, as a rig's does)."""
    from tendon_sim.gap.benchmark import SCENARIOS, _loop, _measured, _template

    scenario = SCENARIOS["axis"]
    rng = np.random.default_rng(5)
    template = _template(scenario, rng, spacing=0.2)
    loop = _loop(scenario, rng)
    exp = _measured(scenario, template, None, None, rng, loop)
    q, u, r = exp.signals["q"], exp.signals["u"], exp.signals["r"]
    step = scenario.board_step[0]
    assert np.allclose(q / step, np.round(q / step), atol=1e-6)
    assert np.ptp(q) > 0.5                 # it tracks the +-0.6 rad reference
    error = r - q
    integral = np.cumsum(error) * DT       # the limits are infinite: never frozen
    rate = np.concatenate([[0.0], -np.diff(q) / DT])
    law = loop.kp * error + loop.ki * integral + loop.kd * rate
    assert np.allclose(u[:-1], law[:-1], rtol=0, atol=1e-9 * np.abs(law).max())
