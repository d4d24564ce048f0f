"""Feedback linearization of the DLR joint (5.5): the model it cancels is the plant's,
the error dynamics are the designed ones, position and stiffness do not disturb each
other (Fig. 5.8), and the zero dynamics is eq. (5.79)."""
import dataclasses
import math

import numpy as np
import pytest

from ubhand_description.models import dlr_joint as plant
from ubhand_control.core.dlr_inverse import inverse_model
from ubhand_control.core.dlr_linearization import (DlrFeedbackLinearization,
                                                   LinearizationReference, _compiled,
                                                   _model, binomial_gains)
from ubhand_description.core.dlr_joint import load_dlr_joint

DLR = load_dlr_joint()
P = DLR.params
BANDWIDTH = 30.0        # [rad/s]: every error pole, theta's and S's
DT = 1e-3


def _engaged_state(rng):
    """A state with both elements compressed and pushing (the plant's unilateral
    elements then follow the smooth model)."""
    theta = rng.uniform(-0.5, 0.5)
    rest = inverse_model(theta, rng.uniform(60, 250), P, 5.0)
    x = np.array([theta, rng.uniform(-1, 1), rest.alpha, rng.uniform(-3, 3),
                  rest.beta, rng.uniform(-3, 3)])
    for eps, rate in ((P.r_m * x[2] + P.r_j * x[0], P.r_m * x[3] + P.r_j * x[1]),
                      (P.r_m * x[4] - P.r_j * x[0], P.r_m * x[5] - P.r_j * x[1])):
        assert eps > 0 and plant.element_force(eps, rate, P) > 0
    return x


def test_the_linearized_model_is_the_plants():
    import sympy as sp
    x, u, f, g, _ = _model(P, P.b)
    rhs = sp.lambdify([x, u], f + g * u, "numpy")
    rng = np.random.default_rng(2)
    for _ in range(20):
        state, torque = _engaged_state(rng), rng.uniform(-0.5, 0.5, 2)
        assert np.allclose(np.ravel(rhs(state, torque)), plant.f(0.0, state, torque, P),
                           rtol=1e-9, atol=1e-9)


def _sine(amplitude, frequency, offset=0.0):
    w = 2 * math.pi * frequency
    return lambda t, n: tuple([offset + amplitude * math.sin(w * t)]
                              + [amplitude * w ** i * math.sin(w * t + i * math.pi / 2)
                                 for i in range(1, n)])


THETA_D = _sine(0.2, 0.5)
S_VARYING = _sine(30.0, 1.0, 100.0)
S_CONSTANT = _sine(0.0, 1.0, 100.0)


def _track(law, stiffness_d, p=P, seconds=3.0, quantize=False):
    """theta error and stiffness (5.46) error per sample after the first second."""
    controller = DlrFeedbackLinearization(p, law, BANDWIDTH, BANDWIDTH, 200.0, 1.0)
    rest = inverse_model(0.0, 100.0, p, 5.0)
    x = plant.rest_state(0.0, rest.alpha, rest.beta)
    count = 2 * math.pi / 16384
    theta_error, stiffness_error = [], []
    for k in range(int(round(seconds / DT))):
        t = k * DT
        reference = LinearizationReference(THETA_D(t, 5), stiffness_d(t, 3))
        positions = x[[0, 2, 4]]
        if quantize:
            positions = np.round(positions / count) * count
        torque = controller.update(positions, reference, DT,
                                   velocities=None if quantize else x[[1, 3, 5]])
        x = plant.advance(x, torque, p, DT, 4)
        eps_a, eps_b = p.r_m * x[2] + p.r_j * x[0], p.r_m * x[4] - p.r_j * x[0]
        rate_a, rate_b = p.r_m * x[3] + p.r_j * x[1], p.r_m * x[5] - p.r_j * x[1]
        s = p.gamma * p.r_j ** 2 * (p.k * (math.exp(p.gamma * eps_a) + math.exp(p.gamma * eps_b))
                                    + p.b * (rate_a * math.exp(p.gamma * eps_a)
                                             + rate_b * math.exp(p.gamma * eps_b)))
        theta_error.append(x[0] - THETA_D(t + DT, 1)[0])
        stiffness_error.append(s - stiffness_d(t + DT, 1)[0])
    skip = int(round(1.0 / DT))
    return np.array(theta_error[skip:]), np.array(stiffness_error[skip:])


@pytest.mark.parametrize("law", ["static", "dynamic"])
def test_position_and_stiffness_track_without_disturbing_each_other(law):
    """A 0.2 rad, 0.5 Hz position sine with the stiffness held at 100 N m/rad or swung
    by +-30 N m/rad at 1 Hz, the state known: the only error left is the 1 ms hold's
    (theta' dt ~ 0.6 mrad bounds it), and the stiffness swing changes the position
    error by a small part of it."""
    theta_varying, stiffness_varying = _track(law, S_VARYING)
    theta_constant, _ = _track(law, S_CONSTANT)
    bound = 0.2 * math.pi * DT
    assert np.max(np.abs(theta_varying)) < bound
    assert np.max(np.abs(stiffness_varying)) < 0.02 * 100.0
    assert np.max(np.abs(theta_varying - theta_constant)) < bound


def test_the_static_law_tracks_from_quantized_encoders():
    """The realistic case: 14-bit encoders (16384 counts a turn), velocities from the
    state-variable filter: the position error stays within a few counts."""
    theta_error, stiffness_error = _track("static", S_VARYING, quantize=True)
    count = 2 * math.pi / 16384
    assert np.sqrt(np.mean(theta_error ** 2)) < 3 * count
    assert np.sqrt(np.mean(stiffness_error ** 2)) < 0.05 * 100.0


def test_the_elastic_limit_tracks_a_joint_without_element_damping():
    """b -> 0 (5.112): on a plant whose elements are purely elastic."""
    elastic = dataclasses.replace(P, b=0.0)
    theta_error, stiffness_error = _track("elastic", S_VARYING, p=elastic)
    assert np.max(np.abs(theta_error)) < 2 * 0.2 * math.pi * DT
    assert np.max(np.abs(stiffness_error)) < 0.05 * 100.0


def test_the_static_law_is_ill_conditioned_as_b_vanishes():
    """Q of (5.83) is proportional to b: its determinant to b^2."""
    x = _engaged_state(np.random.default_rng(3))
    dets = []
    for b in (100.0, 10.0, 1.0):
        _, _, _, q = _compiled(dataclasses.replace(P, b=b), "static")(x)
        dets.append(np.linalg.det(np.asarray(q, dtype=float)))
    assert dets[1] / dets[0] == pytest.approx(1e-2, rel=1e-9)
    assert dets[2] / dets[1] == pytest.approx(1e-2, rel=1e-9)


def test_closed_loop_poles_are_the_designed_ones_plus_the_zero_dynamics():
    """Linearized about a set-point held (theta = 0.1 rad, S = 120 N m/rad) in
    continuous time: three poles at -30 (theta's chain), one at -30 (S), and the zero
    dynamics: two poles at -k gamma / b = -179 1/s, each element relaxing on its own
    time constant (derived in the module docstring; the printed (5.79) would put them at
    -(b_m + r_m^2 b e^(gamma eps)) / J_m, -300 1/s here)."""
    controller = DlrFeedbackLinearization(P, "static", BANDWIDTH, BANDWIDTH, 200.0, 1.0)
    controller.torque_limit = math.inf
    reference = LinearizationReference((0.1, 0, 0, 0, 0), (120.0, 0, 0))
    rest = inverse_model(0.1, 120.0, P, 5.0)
    x0 = plant.rest_state(0.1, rest.alpha, rest.beta)

    def closed(x):
        torque = controller.update(x[[0, 2, 4]], reference, DT, velocities=x[[1, 3, 5]])
        return plant.f(0.0, x, torque, P)

    assert np.allclose(closed(x0), 0.0, atol=1e-6)      # the set-point is an equilibrium
    h = 1e-7
    jacobian = np.column_stack([(closed(x0 + h * e) - closed(x0 - h * e)) / (2 * h)
                                for e in np.eye(6)])
    poles = np.sort(np.linalg.eigvals(jacobian).real)
    relax = -P.k * P.gamma / P.b
    # A triple pole moves by the cube root of the differencing error: 1 % here.
    assert np.allclose(poles, [relax, relax] + [-BANDWIDTH] * 4, rtol=1e-2)


def test_binomial_gains_place_every_pole_at_the_bandwidth():
    gains = binomial_gains(4, 30.0)
    roots = np.roots(np.concatenate([[1.0], gains[::-1]]))
    assert np.allclose(roots, -30.0, rtol=1e-3)
