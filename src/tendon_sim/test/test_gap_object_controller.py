"""Closed loop through a controller of the user's own (``package.module:attr``) or of
the project's (:mod:`ubhand_control.core.replayed`): a loop the textbook PID cannot
express is replayed as it ran, and the effect is found in what it had to give."""
import math
import sys
import textwrap

import numpy as np
import pytest

from tendon_sim.gap.data import Experiment
from tendon_sim.gap.diagnose import diagnose
from tendon_sim.gap.models import DLR_JOINT, DRIVE
from tendon_sim.gap.replay import ObjectSpec, PidSpec, controller_from_mapping, replay
from ubhand_description.core.validation import ConfigError

DT = 1e-3
AXIS = DRIVE.with_params({"J": 0.0626, "k_u": 1.0, "F_v": 0.047, "m_g": 1.0}, "test")
ENCODER_STEP = 2 * math.pi / 65536       # [rad] a 16-bit absolute encoder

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


def reference_signal(seconds, seed, spacing):
    rng = np.random.default_rng(seed)
    n = round(seconds / DT)
    knots = rng.uniform(-0.6, 0.6, size=int(n * DT / spacing) + 3)
    return np.interp(np.arange(n) * DT / spacing, np.arange(len(knots)), knots)


def cascade_run(seconds, seed, torque_offset, spacing):
    """The axis (its own RK4 here, at 1 ms) under :data:`CASCADE` on a noisy 16-bit
    reading, with a constant torque ``torque_offset`` [N m] the nominal model lacks."""
    rng = np.random.default_rng(seed)
    reference = reference_signal(seconds, seed, spacing)
    n = len(reference)
    p = AXIS.params
    kp, kv, tf = CASCADE["position_gain"], CASCADE["velocity_gain"], CASCADE["filter_time"]
    x = np.zeros(2)
    q, u = np.empty(n), np.empty(n)
    velocity = 0.0
    for i in range(n):
        noisy = x[0] + rng.normal(0.0, 1e-5)
        q[i] = ENCODER_STEP * math.floor(noisy / ENCODER_STEP + 0.5)
        if i:
            velocity += DT / (tf + DT) * ((q[i] - q[i - 1]) / DT - velocity)
        u[i] = kv * (kp * (reference[i] - q[i]) - velocity)

        def f(s, ui=u[i]):
            return np.array([s[1], (p.k_u * ui + torque_offset - p.F_v * s[1]
                                    - p.m_g * math.sin(s[0])) / p.J])
        k1 = f(x)
        k2 = f(x + 0.5 * DT * k1)
        k3 = f(x + 0.5 * DT * k2)
        k4 = f(x + DT * k3)
        x = x + DT / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return Experiment(f"run {seed}", np.arange(n) * DT, {"r": reference, "q": q, "u": u})


def test_a_users_pid_replays_as_the_compiled_one(rig_module):
    """The same law given as an object (stepped through the compiled plant, and through
    the Python loop) and as the declared PidSpec (the compiled loop): the same outputs
    and commands, sample for sample."""
    reference = reference_signal(2.0, 7, 0.25)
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
    train = cascade_run(3.0, 1, 0.15, spacing=0.25)
    holdout = cascade_run(3.0, 2, 0.15, spacing=0.35)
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
