"""The static inverse model yields the commanded stiffness and load torque (eq. (5.7)-(5.11))."""
import math

import pytest

from ubhand_control.core.dlr_inverse import inverse_model, minimum_stiffness
from ubhand_description.core.dlr_joint import load_dlr_joint

P = load_dlr_joint().params


def static_torque_and_stiffness(theta, alpha, beta):
    """Eq. (5.3)-(5.4), (5.7) and (5.8) written out independently of the code under test."""
    ea, eb = P.r_m * alpha + P.r_j * theta, P.r_m * beta - P.r_j * theta
    torque = P.r_j * P.k * (math.exp(P.gamma * ea) - math.exp(P.gamma * eb))
    stiffness = P.k * P.gamma * P.r_j ** 2 * (math.exp(P.gamma * ea) + math.exp(P.gamma * eb))
    return torque, stiffness, ea, eb


@pytest.mark.parametrize("theta, S, load", [(0.0, 60.0, 0.0), (0.3, 150.0, 0.0),
                                            (-0.2, 120.0, 0.4), (0.1, 200.0, -0.8)])
def test_actuator_positions_give_the_commanded_stiffness_and_balance_the_load(theta, S, load):
    sp = inverse_model(theta, S, P, threshold=5.0, load_torque=load)
    torque, stiffness, ea, eb = static_torque_and_stiffness(theta, sp.alpha, sp.beta)
    assert math.isclose(torque, load, abs_tol=1e-9)
    assert math.isclose(stiffness, S, rel_tol=1e-9)
    assert ea >= 0 and eb >= 0                                    # no slack, eq. (5.11)
    assert math.isclose(sp.static_torque_alpha, P.r_m * P.k * math.expm1(P.gamma * ea))
    assert math.isclose(sp.static_torque_beta, P.r_m * P.k * math.expm1(P.gamma * eb))


def test_a_stiffness_below_the_slack_free_floor_is_raised():
    floor = minimum_stiffness(P, 5.0, 0.5)
    assert math.isclose(floor, P.S0 + 5.0 + P.gamma * P.r_j * 0.5)
    sp = inverse_model(0.0, 10.0, P, threshold=5.0, load_torque=0.5)
    assert sp.raised and math.isclose(sp.stiffness, floor)
    assert not inverse_model(0.0, floor + 1.0, P, 5.0, 0.5).raised


def test_rates_are_the_derivative_of_the_positions():
    h = 1e-6
    theta, S, theta_dot, S_dot = 0.2, 100.0, 0.7, 30.0
    sp = inverse_model(theta, S, P, 5.0, 0.0, theta_dot, S_dot)
    later = inverse_model(theta + h * theta_dot, S + h * S_dot, P, 5.0)
    earlier = inverse_model(theta - h * theta_dot, S - h * S_dot, P, 5.0)
    assert math.isclose(sp.alpha_dot, (later.alpha - earlier.alpha) / (2 * h), rel_tol=1e-6)
    assert math.isclose(sp.beta_dot, (later.beta - earlier.beta) / (2 * h), rel_tol=1e-6)


def test_the_load_on_a_joint_at_rest_is_read_from_its_positions():
    """(5.32): hang the link in gravity behind self-locking gears (the motors cannot
    move, backdrive 0) and let it settle: the elements' torque read from theta, alpha,
    beta balances gravity, m_j g l_c sin(theta)."""
    from ubhand_description.models import dlr_joint as plant
    from ubhand_control.core.dlr_inverse import load_torque_estimate, inverse_model

    p = load_dlr_joint().params.replace(g=9.81, backdrive=0.0)
    rest = inverse_model(0.8, 60.0, p, 5.0)
    x = plant.rest_state(0.8, rest.alpha, rest.beta)
    for _ in range(3000):
        x = plant.advance(x, [0.0, 0.0], p, 1e-3, 4)
    theta, alpha, beta = x[0], x[2], x[4]
    assert abs(x[1]) < 1e-6 and (alpha, beta) == (rest.alpha, rest.beta)
    gravity = p.m_j * p.g * p.l_c * math.sin(theta)
    assert theta < 0.8 - 1e-3            # gravity moved it, by about T / S = 5 mrad
    assert load_torque_estimate(theta, alpha, beta, p) == pytest.approx(-gravity, rel=1e-6)
