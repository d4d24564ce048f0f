"""Rotary inverted pendulum (thesis 7.4): energy, linearization, LQR balance, swing-up."""
import math

import numpy as np
import pytest

from daq_bridge.core.board import SENSORAY_626
from ubhand_description.models import pendulum as pm
from ubhand_description.models.integrators import rk4
from ubhand_control.core.pendulum_control import (BalanceController, SwingUpController,
                                                  arm_voltage_for_acceleration, lqr_gain,
                                                  pendulum_energy)

P = pm.PendulumParams()
FREE = pm.PendulumParams(d_alpha=0.0, d_theta=0.0, Km=0.0)    # no friction, no motor


def test_energy_is_conserved_without_input_and_friction():
    x = np.array([0.0, 0.3, 2.0, 0.0])
    e0 = pm.energy(x, FREE)
    for i in range(3000):
        x = rk4(pm.f, i * 1e-3, x, np.zeros(1), FREE, 1e-3, 4)
    assert abs(pm.energy(x, FREE) - e0) < 1e-6 * abs(e0) + 1e-9
    assert abs(x[1]) > 1.0                              # it fell and swung: a real test


def _reference_f(t, x, u, p, coriolis_sign=1.0):
    """Eq. (7.5) written with the module's M and h, solved by numpy (the compiled model
    must be this), with h's sign flipped for the printed (7.7)."""
    alpha, theta, alpha_dot, theta_dot = x
    rhs = (np.array([p.K_v * u[0] - p.K_alpha * alpha_dot, p.m2 * p.l2 * p.g * np.sin(theta)])
           - coriolis_sign * pm.coriolis(theta, alpha_dot, theta_dot, p)
           - np.array([p.d_alpha * alpha_dot, p.d_theta * theta_dot]))
    return np.r_[alpha_dot, theta_dot, np.linalg.solve(pm.mass_matrix(theta, p), rhs)]


def test_the_compiled_model_is_eq_7_5_with_its_mass_matrix_and_coriolis_term():
    rng = np.random.default_rng(5)
    for _ in range(20):
        x, u = rng.normal(size=4) * [1.0, 2.0, 5.0, 5.0], rng.normal(size=1)
        assert np.allclose(pm.f(0.0, x, u, P), _reference_f(0.0, x, u, P), rtol=1e-12,
                           atol=1e-12)


def test_the_printed_sign_of_eq_7_7_would_not_conserve_energy():
    x0 = np.array([0.0, 0.3, 2.0, 0.0])
    e0 = pm.energy(x0, FREE)
    x = x0
    for i in range(3000):
        x = rk4(lambda t, x, u, p: _reference_f(t, x, u, p, -1.0), i * 1e-3, x, np.zeros(1),
                FREE, 1e-3, 4)
    assert abs(pm.energy(x, FREE) - e0) > 1e-3 * abs(e0)


def test_linearization_matches_the_model_at_the_top():
    A, B = pm.linearized_upright(P)
    h = 1e-6
    J = np.column_stack([(pm.f(0, h * e, np.zeros(1), P) - pm.f(0, -h * e, np.zeros(1), P))
                         / (2 * h) for e in np.eye(4)])
    Bn = (pm.f(0, np.zeros(4), np.array([h]), P) - pm.f(0, np.zeros(4), np.array([-h]), P)) / (2 * h)
    assert np.allclose(A, J, rtol=1e-6, atol=1e-8)
    assert np.allclose(B[:, 0], Bn, rtol=1e-6, atol=1e-8)
    assert np.max(np.linalg.eigvals(A).real) > 0        # the top is unstable


def closed_loop(controller, x0, seconds, dt=1e-3, reference=lambda t: 0.0):
    """1 kHz closed loop with the board's quantization: pot on a 16-bit +-10 V ADC,
    encoder counts, 14-bit +-10 V DAC. Returns the states after each period, (n, 4)."""
    x = np.array(x0, dtype=float)
    states = []
    for i in range(round(seconds / dt)):
        volts = SENSORAY_626.adc.to_phys(SENSORAY_626.adc.from_phys(x[0] / P.P_s))
        alpha = float(volts) * P.P_s
        theta = math.floor(x[1] * P.E_r + 0.5) / P.E_r
        v = controller.update(np.array([alpha, theta]), reference(i * dt), dt)
        v = float(SENSORAY_626.dac.to_phys(SENSORAY_626.dac.from_phys(v)))
        x = rk4(pm.f, i * dt, x, np.array([v]), P, dt, 2)
        states.append(x)
    return np.array(states)


def balance_run(theta0, seconds=3.0):
    A, B = pm.linearized_upright(P)
    K = lqr_gain(A, B, np.diag([5.0, 50.0, 0.1, 0.5]), np.array([[1.0]]))
    states = closed_loop(BalanceController(K), [0.0, theta0, 0.0, 0.0], seconds)
    return states[:, 1], K, A, B


@pytest.mark.parametrize("theta0", [-0.2, -0.1, 0.1, 0.2])
def test_lqr_catches_the_pendulum_from_within_0_2_rad(theta0):
    """Region stated: |theta(0)| <= 0.2 rad at rest, arm at 0, 10 V limit."""
    thetas, K, A, B = balance_run(theta0)
    assert np.all(np.linalg.eigvals(A - B @ K).real < 0)
    assert np.max(np.abs(thetas[-500:])) < 0.01


def test_the_arm_voltage_gives_the_model_the_commanded_arm_acceleration():
    rng = np.random.default_rng(7)
    for _ in range(20):
        x = rng.normal(size=4) * [1.0, 2.0, 5.0, 8.0]
        a = rng.normal() * 30.0
        v = arm_voltage_for_acceleration(x, a, P)
        assert pm.f(0.0, x, np.array([v]), P)[2] == pytest.approx(a, rel=1e-9, abs=1e-9)


def test_the_pendulum_energy_rate_is_the_arms_work_on_it_less_friction():
    """E' = theta' (m2 l1 l2 cos(theta) alpha'' + m2 l2^2 sin cos alpha'^2 - d theta'),
    the law the swing-up pumps by, against the model's own motion."""
    rng = np.random.default_rng(3)
    for _ in range(20):
        x = rng.normal(size=4) * [1.0, 2.0, 4.0, 6.0]
        dx = pm.f(0.0, x, np.array([rng.normal() * 5.0]), P)
        h = 1e-6
        rate = (pendulum_energy(x[1] + h * dx[1], x[3] + h * dx[3], P)
                - pendulum_energy(x[1] - h * dx[1], x[3] - h * dx[3], P)) / (2 * h)
        s, c = math.sin(x[1]), math.cos(x[1])
        law = x[3] * (P.m2 * P.l1 * P.l2 * c * dx[2] + P.m2 * P.l2 ** 2 * s * c * x[2] ** 2
                      - P.d_theta * x[3])
        assert rate == pytest.approx(law, rel=1e-6, abs=1e-9)


def swing_up_controller():
    A, B = pm.linearized_upright(P)
    return SwingUpController(P, lqr_gain(A, B, np.diag([0.5, 50.0, 0.1, 0.5]),
                                         np.array([[1.0]])))


@pytest.mark.parametrize("offset", [-0.3, 0.0, 0.3])
def test_the_swing_up_brings_the_pendulum_from_the_bottom_and_balances_it(offset):
    """Region stated: the pendulum at rest within 0.3 rad of hanging straight down, the
    arm at its reference, Table 7.1's plant, the board's quantization and 10 V. Bounds:
    caught within 10 s (about 4.7 s here: a build-up over some eight swings), the arm
    within 4.5 rad of its reference meanwhile, and afterwards upright within 0.02 rad
    with the arm back at its reference."""
    controller = swing_up_controller()
    states = closed_loop(controller, [0.0, math.pi + offset, 0.0, 0.0], 16.0)
    upright = (states[:, 1] + math.pi) % (2 * math.pi) - math.pi
    caught = np.flatnonzero(np.abs(upright) < controller.catch_angle)[0]
    assert caught < 10_000
    assert np.max(np.abs(states[:caught, 0])) < 4.5
    assert controller.balancing and controller.catches == 1
    assert np.max(np.abs(upright[caught + 1000:])) < 0.02
    assert abs(states[-1, 0]) < 0.05
    assert np.max(np.abs(upright[:caught - 1000])) > 1.0       # it did start from below


def test_the_swing_up_balances_a_pendulum_released_near_the_top():
    controller = swing_up_controller()
    states = closed_loop(controller, [0.0, 0.15, 0.0, 0.0], 3.0)
    assert controller.catches == 1 and np.max(np.abs(states[:, 1])) < 0.2
    assert np.max(np.abs(states[-500:, 1])) < 0.01
