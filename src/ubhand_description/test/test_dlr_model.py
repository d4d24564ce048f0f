"""The DLR joint model is eq. (5.40)-(5.42): energy, unilateral elements, linearisation."""
import math

import numpy as np
import pytest

from ubhand_description.models import dlr_joint as model
from ubhand_description.models.integrators import rk4
from ubhand_description.core.dlr_joint import load_dlr_joint

P = load_dlr_joint().params


def energy(x, p):
    """Kinetic energy plus the elastic energy U(eps) = k (exp(gamma eps) - 1)/gamma - k eps
    of each compressed element (the integral of F = k (exp(gamma eps) - 1))."""
    theta, dtheta, alpha, dalpha, beta, dbeta = x
    kinetic = 0.5 * (p.J_j * dtheta ** 2 + p.J_m * (dalpha ** 2 + dbeta ** 2))
    potential = 0.0
    for eps in model.compressions(theta, alpha, beta, p):
        if eps > 0:
            potential += p.k * (math.expm1(p.gamma * eps) / p.gamma - eps)
    return kinetic + potential


def test_energy_is_conserved_without_damping_or_input():
    p = P.replace(b=0.0, b_j=0.0, b_m=0.0)
    x = model.rest_state(0.02, 0.15, 0.05)          # both elements compressed, unbalanced
    e0 = energy(x, p)
    for step in range(2000):
        x = rk4(model.f, step * 1e-3, x, np.zeros(2), p, 1e-3, substeps=8)
    assert abs(energy(x, p) / e0 - 1.0) < 1e-5
    assert abs(x[1]) > 0.0                           # it did move


def test_element_is_unilateral_and_never_pushes():
    assert model.element_force(-1e-4, 0.0, P) == 0.0
    assert model.element_force(-1e-4, 10.0, P) == 0.0
    assert model.element_force(1e-4, -100.0, P) == 0.0      # damping would pull: clipped
    eps = 1e-3
    assert math.isclose(model.element_force(eps, 0.0, P), P.k * math.expm1(P.gamma * eps))


def test_joint_linearisation_is_eq_5_22():
    """With the actuators held, d(theta'')/d(theta) = -S/J_j and
    d(theta'')/d(theta') = -(b_j + b S/(k gamma))/J_j at an equilibrium theta = 0."""
    alpha = beta = math.log(1.6) / (P.gamma * P.r_m)        # S = 1.6 S0, symmetric
    x0 = model.rest_state(0.0, alpha, beta)
    S = model.stiffness(0.0, alpha, beta, P)
    assert math.isclose(S, 1.6 * P.S0, rel_tol=1e-12)
    h = 1e-7
    d_theta = (model.f(0, x0 + [h, 0, 0, 0, 0, 0], np.zeros(2), P)[1]
               - model.f(0, x0 - [h, 0, 0, 0, 0, 0], np.zeros(2), P)[1]) / (2 * h)
    d_rate = (model.f(0, x0 + [0, h, 0, 0, 0, 0], np.zeros(2), P)[1]
              - model.f(0, x0 - [0, h, 0, 0, 0, 0], np.zeros(2), P)[1]) / (2 * h)
    assert math.isclose(d_theta, -S / P.J_j, rel_tol=1e-6)
    assert math.isclose(d_rate, -(P.b_j + P.b * S / (P.k * P.gamma)) / P.J_j, rel_tol=1e-6)


def test_motor_torque_balances_the_element_at_rest():
    x = model.rest_state(0.0, 0.1, 0.1)
    eps_a, _ = model.compressions(0.0, 0.1, 0.1, P)
    tau = P.r_m * P.k * math.expm1(P.gamma * eps_a)
    dx = model.f(0.0, x, np.array([tau, tau]), P)
    assert np.allclose(dx, 0.0, atol=1e-9)


def test_gravity_pulls_the_link_down():
    p = P.replace(g=9.81)
    dx = model.f(0.0, model.rest_state(0.5, -3.0, 0.0), np.zeros(2), p)   # both slack
    assert math.isclose(dx[1], -p.m_j * 9.81 * p.l_c * math.sin(0.5) / p.J_j)


@pytest.mark.parametrize("substeps", [1, 2])
def test_rk4_is_fourth_order(substeps):
    """Harmonic oscillator x'' = -x: halving the step cuts the error 16-fold."""
    def oscillator(t, x, u, p):
        return np.array([x[1], -x[0]])

    def error(dt):
        x = np.array([1.0, 0.0])
        n = round(2.0 / dt)
        for i in range(n):
            x = rk4(oscillator, i * dt, x, None, None, dt, substeps)
        return abs(x[0] - math.cos(2.0))

    ratio = error(0.1) / error(0.05)
    assert 14.0 < ratio < 18.0


def test_the_plants_reality_profile_is_coulomb_friction_on_the_link_and_dlr_only():
    """A link coasting at 1 rad/s with its elements slack: the profile's friction torque
    F_c decelerates it at F_c / J_j more than the nominal model does; other plants refuse
    the profile when they start."""
    from tendon_sim.core.plants import build_plant
    from tendon_sim.nodes.plant_node import SCHEMA as PLANT_SCHEMA
    from ubhand_description.core.validation import ConfigError

    config = {k: f.default for k, f in PLANT_SCHEMA.items()}
    config.update(channel_map="config/dlr_joint_channels.yaml")
    nominal, x0 = build_plant(config)
    real, _ = build_plant({**config, "reality": "link_friction", "reality_friction": 0.03})
    x = x0.copy()
    x[1] = 1.0                                   # theta' [rad/s]; motors at rest, slack
    x[2], x[4] = -0.5, -0.5                      # motors wound back: both elements slack
    dt = 1e-3
    slowdown = (nominal.step(0.0, x, np.zeros(2), dt)[1]
                - real.step(0.0, x, np.zeros(2), dt)[1]) / dt
    p = load_dlr_joint().params
    assert slowdown == pytest.approx(0.03 / p.J_j, rel=1e-3)
    with pytest.raises(ConfigError, match="only the dlr_joint plant"):
        build_plant({**config, "device": "pendulum", "reality": "link_friction"})
