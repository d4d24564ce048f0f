"""Closed loop: the recorded commands are scored beside the outputs, so an effect a
stiff loop keeps out of the positions is found in the effort it had to spend; and a loop
through a controller of the user's own (``package.module:attr``) or of the project's
(:mod:`ubhand_control.core.replayed`), which the textbook PID cannot express, is replayed
as it ran."""
import math
import sys
import textwrap

import numpy as np
import pytest

from tendon_sim.gap.data import Experiment
from tendon_sim.gap.diagnose import NO_VALID_REPLAY, diagnose
from tendon_sim.gap.models import DLR_JOINT, DRIVE
from tendon_sim.gap.replay import ObjectSpec, PidSpec, controller_from_mapping, replay
from ubhand_description.core.validation import ConfigError

DT = 1e-3
AXIS = DRIVE.with_params({"J": 0.0626, "k_u": 1.0, "F_v": 0.047, "m_g": 1.0}, "test")
# A stiff position loop: natural frequency sqrt(KP / J) = 57 rad/s, damping 0.57.
KP, KD = 200.0, 4.0
LOOP = PidSpec(reference="r", measured="q", output="u", kp=KP, kd=KD)
ENCODER_STEP = 2 * math.pi / 65536       # [rad] a 16-bit absolute encoder


class PdOnReading:
    """u = KP (r - q_read) - KD d/dt(q_read), the rate a backward difference."""

    def __init__(self):
        self.previous = None

    def __call__(self, q, r):
        rate = 0.0 if self.previous is None else (q - self.previous) / DT
        self.previous = q
        return KP * (r - q) - KD * rate


def tracking_run(seconds, seed, torque_offset, spacing, law=None):
    """The axis (its own RK4 here, at 1 ms) tracking a smooth random reference under
    ``law(q_read, r) -> u`` (default :class:`PdOnReading`), the reading quantized and
    noisy, with a constant torque ``torque_offset`` [N m] acting on it that the nominal
    model lacks; the recorded command is what the loop gave."""
    law = law or PdOnReading()
    rng = np.random.default_rng(seed)
    n = round(seconds / DT)
    knots = rng.uniform(-0.6, 0.6, size=int(n * DT / spacing) + 3)
    reference = np.interp(np.arange(n) * DT / spacing, np.arange(len(knots)), knots)
    p = AXIS.params
    x = np.zeros(2)
    q, u = np.empty(n), np.empty(n)
    for i in range(n):
        noisy = x[0] + rng.normal(0.0, 1e-5)
        q[i] = ENCODER_STEP * math.floor(noisy / ENCODER_STEP + 0.5)
        u[i] = law(q[i], reference[i])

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


def test_the_benchmarks_cascade_runs_are_that_loop_on_the_boards_reading():
    """The ``axis`` cases with a cascade: the recorded command is, sample by sample, a
    velocity loop's on the reading's filtered difference, around a position loop's on
    the recorded reference, at the PID's gains (velocity gain kd, position gain kp /
    kd); the loop is declared as a user's object would be."""
    from tendon_sim.gap.benchmark import SCENARIOS, _loop, _measured, _template

    scenario = SCENARIOS["axis"]
    rng = np.random.default_rng(5)
    template = _template(scenario, rng, spacing=0.2)
    loop = _loop(scenario, rng, filter_time=0.003)
    gains = dict(loop.parameters)
    assert loop.target.endswith(":CascadeLoop") and loop.drives == ("u",)
    exp = _measured(scenario, template, None, None, rng, loop)
    q, u, r = exp.signals["q"], exp.signals["u"], exp.signals["r"]
    assert np.ptp(q) > 0.5                 # it tracks the +-0.6 rad reference
    share = DT / (0.003 + DT)
    velocity, integral, law = 0.0, 0.0, np.empty(len(q))
    for i in range(len(q)):
        if i:
            velocity += share * ((q[i] - q[i - 1]) / DT - velocity)
        error = gains["position_gain"] * (r[i] - q[i]) - velocity
        integral += error * DT
        law[i] = gains["velocity_gain"] * error + gains["integral_gain"] * integral
    assert np.allclose(u[:-1], law[:-1], rtol=0, atol=1e-9 * np.abs(law).max())


# A user's module: a PID with the declared PidSpec's law, and a cascade (position loop
# around a velocity loop on a filtered derivative) that PidSpec cannot express.
RIG_LOOPS = textwrap.dedent('''
    import numpy as np

    class Pid:
        def __init__(self, kp, ki, kd):
            self.kp, self.ki, self.kd = kp, ki, kd

        def reset(self):
            self.integral, self.previous = 0.0, None

        def update(self, measured, reference, dt):
            error = reference[0] - measured[0]
            rate = 0.0 if self.previous is None else -(measured[0] - self.previous) / dt
            self.previous = measured[0]
            self.integral += error * dt
            return np.array([self.kp * error + self.ki * self.integral + self.kd * rate])

    class Cascade:
        def __init__(self, position_gain, velocity_gain, filter_time):
            self.kp, self.kv, self.tf = position_gain, velocity_gain, filter_time

        def reset(self):
            self.previous, self.velocity = None, 0.0

        def update(self, measured, reference, dt):
            q = measured[0]
            if self.previous is not None:
                raw = (q - self.previous) / dt
                self.velocity += dt / (self.tf + dt) * (raw - self.velocity)
            self.previous = q
            return np.array([self.kv * (self.kp * (reference[0] - q) - self.velocity)])
''')
# Position loop 40 1/s around a velocity loop of 4 N m s/rad (its bandwidth kv / J = 64
# rad/s), the velocity filtered over 2 ms.
CASCADE = {"position_gain": 40.0, "velocity_gain": 4.0, "filter_time": 0.002}


@pytest.fixture
def rig_module(tmp_path, monkeypatch):
    (tmp_path / "rig_loops.py").write_text(RIG_LOOPS)
    monkeypatch.syspath_prepend(str(tmp_path))
    yield "rig_loops"
    sys.modules.pop("rig_loops", None)


def declared(target, parameters, measured=("q",), reference=("r",), output=("u",),
             model=AXIS):
    return controller_from_mapping({"type": "object", "object": target,
                                    "parameters": parameters, "measured": list(measured),
                                    "reference": list(reference), "output": list(output)},
                                   model, "test.yaml")


class CascadeOnReading:
    """:data:`CASCADE` on the board's reading, as the rig ran it."""

    def __init__(self):
        self.previous, self.velocity = None, 0.0

    def __call__(self, q, r):
        kp, kv, tf = (CASCADE[k] for k in ("position_gain", "velocity_gain", "filter_time"))
        if self.previous is not None:
            self.velocity += DT / (tf + DT) * ((q - self.previous) / DT - self.velocity)
        self.previous = q
        return kv * (kp * (r - q) - self.velocity)


def test_a_users_pid_replays_as_the_compiled_one(rig_module):
    """The same law given as an object (stepped through the compiled plant, and through
    the Python loop) and as the declared PidSpec (the compiled loop): the same outputs
    and commands, sample for sample."""
    reference = tracking_run(2.0, 7, 0.0, 0.25).signals["r"]
    zeros = np.zeros_like(reference)
    exp = Experiment("pid", np.arange(len(reference)) * DT,
                     {"r": reference, "q": zeros, "u": zeros})
    gains = {"kp": 200.0, "ki": 30.0, "kd": 4.0}
    compiled = replay(AXIS, exp, "closed_loop", controller=PidSpec("r", "q", "u", **gains),
                      commands=True)
    spec = declared(f"{rig_module}:Pid", gains)
    for engine in ("compiled", "python"):
        stepped = replay(AXIS, exp, "closed_loop", controller=spec, commands=True,
                         engine=engine)
        assert np.ptp(stepped[:, 0]) > 0.5                       # it tracks the +-0.6 rad
        np.testing.assert_allclose(stepped, compiled, rtol=0, atol=1e-9)


def test_an_offset_under_a_cascade_loop_is_found_in_its_commands(rig_module):
    """A cascade holds the angle; the 0.15 N m offset is found in the commands it gave,
    with the controller replayed as it ran."""
    train = tracking_run(3.0, 1, 0.15, spacing=0.25, law=CascadeOnReading())
    holdout = tracking_run(3.0, 2, 0.15, spacing=0.35, law=CascadeOnReading())
    result = diagnose(AXIS, train, holdout, controller=declared(f"{rig_module}:Cascade",
                                                                CASCADE))
    verdict = result["verdict"]
    assert result["replay"]["method"] == "closed_loop"
    assert (verdict["effect"], verdict["location"]) == ("offset", "joint"), verdict
    assert verdict["params"]["tau_0"] == pytest.approx(0.15, rel=0.1)
    assert verdict["gap_closed"] > 0.5
    assert set(result["nominal"]["holdout_nrmse"]) == {"q", "u"}


def test_a_controller_that_cannot_be_used_is_refused_when_declared(rig_module):
    with pytest.raises(ConfigError, match="nowhere_module"):
        declared("nowhere_module:Loop", {})
    with pytest.raises(ConfigError, match="package.module:attr"):
        declared("rig_loops.Pid", {})
    with pytest.raises(ConfigError, match="unexpected keyword"):
        declared(f"{rig_module}:Pid", {"kp": 1.0, "ki": 0.0, "kd": 0.0, "kq": 2.0})
    with pytest.raises(ConfigError, match="'x' is not an output"):
        declared(f"{rig_module}:Pid", {"kp": 1.0, "ki": 0.0, "kd": 0.0}, measured=["x"])
    with pytest.raises(ConfigError, match="answers a sample with 1 values"):
        declared(f"{rig_module}:Cascade", CASCADE, measured=["alpha"],
                 output=["tau_alpha", "tau_beta"], model=DLR_JOINT)


def test_the_projects_controller_drives_the_dlr_joint_as_the_node_configures_it():
    """The DLR joint under its actuator PID (the joint control node's actuator_pid, plain),
    declared with the node's parameters: both motors track their set-points, and a
    kind that reads efforts is refused with the reason."""
    spec = declared("ubhand_control.core.replayed:JointControl",
                    {"controller": "actuator_pid",
                     "actuator_pid": {"kp": 10.0, "kd": 0.1, "compensation": "none"}},
                    measured=("alpha", "beta"),
                    reference=("alpha_ref", "beta_ref", "zero", "zero", "zero", "zero"),
                    output=("tau_alpha", "tau_beta"), model=DLR_JOINT)
    assert isinstance(spec, ObjectSpec)
    t = np.arange(0.0, 3.0, DT)
    alpha_ref = 0.05 * np.sin(2 * np.pi * 0.5 * t)     # the motors turn apart: the link moves
    zero = np.zeros_like(t)
    exp = Experiment("dlr", t, {"tau_alpha": zero, "tau_beta": zero, "theta": zero,
                                "alpha": zero, "beta": zero, "alpha_ref": alpha_ref,
                                "beta_ref": -alpha_ref, "zero": zero})
    out = replay(DLR_JOINT, exp, "closed_loop", controller=spec, commands=True)
    settled = t > 1.0
    for column, target in ((1, alpha_ref), (2, -alpha_ref)):
        assert np.max(np.abs(out[settled, column] - target[settled])) < 0.1 * 0.05
    assert np.ptp(out[settled, 0]) > 0.01
    with pytest.raises(ConfigError, match="effort"):
        declared("ubhand_control.core.replayed:JointControl",
                 {"controller": "friction_compensation", "actuators": ["alpha"]}, model=DLR_JOINT,
                 measured=("alpha",), output=("tau_alpha",))
