"""Per-tendon controllers of the hand's joint control task, on the hand plant at the
multiplexed board's 4 ms.

Tension bound: pulling a tendon through its sheath (gamma = pi/2, mu = 0.1186) loses the
Capstan share, T_out = T_in exp(-nu), nu = 0.186 (eq. (3.7)): a motor that just applies
R T_s delivers 0.83 T_s at the joint. Both tension controllers must come within 5 % of
T_s on a pulling step.
"""
import math

import numpy as np
import pytest
from scipy.optimize import brentq

from ubhand_description.models import hand as plant
from ubhand_control.core.actuator_pid import PidGains
from ubhand_control.core.filters import StateVariableFilter
from ubhand_control.core.hand_control import (TendonActuatorControl, TendonReference,
                                              TendonReferences)
from ubhand_control.core.hand_kinematics import HandModel
from ubhand_description.core.ub_hand import load_hand

DESCRIPTION = load_hand()
PARAMS = plant.hand_params(DESCRIPTION)
MODEL = HandModel(DESCRIPTION)
GAINS = PidGains(0.5, 0.0, 0.01, 0.008, 0.42, "setpoint")
TENDON = "index_medial_tendon"
RADIUS = DESCRIPTION.actuation["pulley_radius"]


def _reference(tension: float) -> TendonReference:
    """The set-point the kinematics task sends for a joint held by ``tension`` [N]."""
    joint = MODEL.joint_names.index("index_medial")
    column = MODEL.actuator_names.index(TENDON)

    def unbalanced(angle):
        q = np.zeros(len(MODEL.joint_names))
        q[joint] = angle
        return MODEL.hinge_stiffness[joint] * angle - MODEL.moment_arms(q)[column] * tension

    q = np.zeros(len(MODEL.joint_names))
    q[joint] = brentq(unbalanced, 0.0, math.pi / 2)
    return TendonReference(MODEL.tendon_setpoint(q).angle[column], 0.0, tension)


def _joint_tension(kind: str, schedule) -> list[float]:
    """Run one tendon's controller on the plant at 4 ms; the mean joint-side tension in
    each window of ``schedule`` [(start, end, T_s)]."""
    control = TendonActuatorControl(DESCRIPTION, [TENDON], [kind], GAINS, 0.002, 0.2, 0.004)
    T = PARAMS.n_tendons
    i = DESCRIPTION.actuator_names.index(TENDON)
    references = {ts: _reference(ts) for _, _, ts in schedule}
    x, u = plant.rest_state(PARAMS), np.zeros(T + 3 * PARAMS.n_fingers)
    samples = []
    for k in range(int(schedule[-1][1] / 0.004)):
        t = k * 0.004
        target = next(ts for start, end, ts in schedule if t < end)
        y = plant.output(x, PARAMS)
        u[i] = control.update(np.array([True]), y[[i]], y[[T + i]],
                              TendonReferences.of([references[target]]), np.array([0.004]))[0]
        for _ in range(4):
            x = plant.advance(x, u, PARAMS, 1e-3)
        samples.append((t, plant.output(x, PARAMS)[2 * T + i]))
    samples = np.array(samples)
    means = []
    for start, end, _ in schedule:
        window = (samples[:, 0] > end - 0.2) & (samples[:, 0] < end)
        means.append(float(samples[window, 1].mean()))
    return means


@pytest.mark.parametrize("kind", ["friction_compensation", "optimal_tension"])
def test_tension_controllers_deliver_the_set_tension_at_the_joint(kind):
    schedule = [(0.0, 0.5, 3.0), (0.5, 1.2, 8.0)]
    for (_, _, target), reached in zip(schedule, _joint_tension(kind, schedule)):
        assert abs(reached - target) < 0.05 * target, (kind, target, reached)


def test_only_fresh_actuators_run_and_the_others_hold_their_torque():
    names = DESCRIPTION.actuator_names[:3]
    control = TendonActuatorControl(DESCRIPTION, names, ["pid", "friction_compensation",
                                                         "pid"], GAINS, 0.002, 0.2, 0.004)
    references = TendonReferences.of([TendonReference(1.0, 0.0, 5.0)] * 3)
    first = control.update(np.array([True, True, True]), np.zeros(3), np.zeros(3), references,
                           np.full(3, 0.004))
    assert np.all(first != 0.0)
    second = control.update(np.array([False, True, False]), np.full(3, 0.5), np.zeros(3),
                            references, np.full(3, 0.004))
    assert second[0] == first[0] and second[2] == first[2]
    assert second[1] != 0.0


class _OneTendonPid:
    """Eq. (5.26) + (5.39) for one tendon written out from the thesis, its derivative
    through the state-variable filter (6.6)-(6.9), conditional integration."""

    def __init__(self, gains: PidGains):
        self.g, self.velocity, self.integral = gains, StateVariableFilter(
            1.0 / gains.derivative_time, 1), 0.0

    def reset(self):
        self.velocity.reset()
        self.integral = 0.0

    def update(self, angle, ref: TendonReference, dt):
        g = self.g
        rate = self.velocity.update(np.array([angle]), dt)[0]
        error = ref.angle + RADIUS * ref.tension / g.kp - angle
        unclipped = g.kp * error + g.ki * (self.integral + error * dt) + g.kd * (ref.rate - rate)
        command = min(max(unclipped, -g.torque_limit), g.torque_limit)
        if not (command != unclipped and np.sign(error) == np.sign(unclipped)):
            self.integral += error * dt
        return command


def test_each_pid_tendon_follows_eq_5_26_with_its_own_readings():
    """The hand's pid tendons, run as one compiled vector, give each tendon the torque of
    eq. (5.26) + (5.39) on its own fresh readings and intervals, through restarts of the
    filter (dt 0, reset) and saturation (+-1 rad errors on a 0.42 N m clip)."""
    names = DESCRIPTION.actuator_names[:4]
    control = TendonActuatorControl(DESCRIPTION, names, ["pid"] * 4, GAINS, 0.002, 0.2, 0.004)
    alone = [_OneTendonPid(GAINS) for _ in names]
    rng = np.random.default_rng(7)
    held = np.zeros(4)
    for step in range(400):
        fresh = rng.random(4) < 0.5
        angles = rng.normal(0.0, 1.0, 4)
        dt = rng.choice([0.001, 0.004, 0.0], 4)
        references = TendonReferences(rng.normal(0, 1, 4), rng.normal(0, 5, 4),
                                      rng.uniform(0, 20, 4))
        if step % 97 == 0:
            control.restart(fresh)
            for pid, restarted in zip(alone, fresh):
                if restarted:
                    pid.reset()
        torques = control.update(fresh, angles, np.zeros(4), references, dt)
        for i in np.flatnonzero(fresh):
            held[i] = alone[i].update(angles[i], references[i], float(dt[i]))
        np.testing.assert_allclose(torques, held, rtol=1e-12, atol=1e-15)
    assert np.any(np.abs(held) == GAINS.torque_limit)        # saturation was reached


def test_the_hand_refuses_a_compensation_it_cannot_measure():
    gains = PidGains(0.5, 0.0, 0.01, 0.008, 0.42, "feedforward")
    with pytest.raises(ValueError, match="element torque"):
        TendonActuatorControl(DESCRIPTION, [TENDON], ["pid"], gains, 0.002, 0.2, 0.004)


@pytest.mark.parametrize("actuators, kinds, words", [
    (["index_medial_tendon"], ["magic"], "unknown"),
    (["index_medial_tendon"], ["pid", "pid"], "one per actuator"),
    (["index_medial"], ["pid"], "no tendons"),
])
def test_bad_controller_choices_are_refused(actuators, kinds, words):
    with pytest.raises(ValueError, match=words):
        TendonActuatorControl(DESCRIPTION, actuators, kinds, GAINS, 0.002, 0.2, 0.004)
