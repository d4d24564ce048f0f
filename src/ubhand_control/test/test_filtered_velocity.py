"""Chapter 6: feedback linearization with filtered velocities on the two-link arm of
Table 6.1 (K_p = K_v = diag(3, 3); D = diag(8, 8) and diag(1, 1))."""
import math

import numpy as np
import pytest

from ubhand_description.models.two_link import (TwoLinkParams, coriolis, energy, mass_matrix, step)
from ubhand_control.core.filtered_velocity import (FilteredFeedbackLinearization,
                                                   coriolis_bound, lyapunov,
                                                   stability_conditions)

P = TwoLinkParams()
GAIN = np.diag([3.0, 3.0])


def test_the_arm_model_is_a_lagrangian_one():
    """M symmetric positive definite, M' - 2C skew-symmetric, and energy conserved with
    no input and no friction (under gravity, so g(q) is checked too)."""
    rng = np.random.default_rng(1)
    for _ in range(20):
        q, dq = rng.uniform(-math.pi, math.pi, 2), rng.uniform(-3, 3, 2)
        m = mass_matrix(q, P)
        assert np.allclose(m, m.T) and np.all(np.linalg.eigvalsh(m) > 0)
        h = 1e-6
        m_dot = (mass_matrix(q + h * dq, P) - mass_matrix(q - h * dq, P)) / (2 * h)
        n = m_dot - 2 * coriolis(q, dq, P)
        assert np.allclose(n, -n.T, atol=1e-8)
    free = TwoLinkParams(b_j=0.0, g=9.81)
    x = np.array([0.3, -0.5, 1.0, -2.0])
    e0 = energy(x, free)
    for k in range(2000):
        x = step(1e-3 * k, x, np.zeros(2), 1e-3, free)
    # The arm tumbles (link 2 reaches 35 rad/s): RK4's error leaves some 2e-6 of the
    # energy; a wrong sign anywhere in M, C or g changes it by its own order.
    assert abs(energy(x, free) - e0) < 1e-5 * abs(e0)


def test_the_coriolis_bound_is_the_largest_gain_of_c():
    """k_C1 against the largest singular value of C(q, x) over a fine grid of unit x
    (with sin q_2 = 1, where h is largest)."""
    k_c1, m_low = coriolis_bound(P)
    q = np.array([0.0, math.pi / 2])
    largest = max(np.linalg.svd(coriolis(q, np.array([math.cos(a), math.sin(a)]), P),
                                compute_uv=False)[0] for a in np.linspace(0, math.pi, 20001))
    assert k_c1 == pytest.approx(largest, rel=1e-6)
    assert m_low == pytest.approx(min(np.linalg.eigvalsh(mass_matrix(np.array([0.0, a]), P))[0]
                                      for a in np.linspace(0, 2 * math.pi, 3601)), rel=1e-4)


def test_theorem_1_holds_with_d_8_and_condition_6_50_fails_with_d_1():
    """By hand from (6.30)-(6.32), (6.49)-(6.50) with l{K_p} = l{K_v} = 3:
    D = 8: 3/8 - 1/3 = 1/24, 3 - 1/3, 1 - 2/3; eta_max = min(3 - 4/3, 8/3 - 1/3 - 4/3) = 1.
    D = 1: (6.50) is 1/3 - 1/3 - 1/6 = -1/6 < 0 for every eta >= 0."""
    fast = stability_conditions(GAIN, GAIN, np.diag([8.0, 8.0]), P)
    assert fast.margin_6_30 == pytest.approx(1 / 24)
    assert fast.margin_6_31 == pytest.approx(8 / 3)
    assert fast.margin_6_32 == pytest.approx(1 / 3)
    assert fast.margin_6_49 == pytest.approx(5 / 3)
    assert fast.eta_max == pytest.approx(1.0)
    assert fast.holds and fast.ball_radius() == pytest.approx(1.0 / fast.k_m)
    slow = stability_conditions(GAIN, GAIN, np.diag([1.0, 1.0]), P)
    assert slow.lyapunov_positive                       # V is still positive definite
    assert slow.margin_6_50 == pytest.approx(-1 / 6)
    assert not slow.holds and slow.ball_radius() == 0.0
    with pytest.raises(ValueError, match="positive definite"):
        stability_conditions(GAIN, GAIN, np.diag([0.0, 1.0]), P)


def _simulate(d, q0, setpoint, seconds, dt=2e-3):
    """The 6.5 case study on the plant at ``dt`` (controller and RK4 plant): states
    (q, q'), shape (steps, 4), and the controller's zeta."""
    controller = FilteredFeedbackLinearization([3.0, 3.0], [3.0, 3.0], [d, d], P)
    x = np.concatenate([q0, np.zeros(2)])
    states, zetas = [], []
    for k in range(int(round(seconds / dt))):
        t = k * dt
        torque = controller.update(x[:2], (setpoint(t), np.zeros(2), np.zeros(2)), dt)
        x = step(t, x, torque, dt, P, substeps=1)
        states.append(x)
        zetas.append(controller.zeta.copy())
    return np.array(states), np.array(zetas)


def _case_study(t):
    """0.2 rad step on joint 2 at t = 0, -2 rad on joint 1 at t = 10 s."""
    return np.array([-2.0 if t >= 10.0 else 0.0, 0.2])


def test_with_d_8_the_case_study_steps_settle():
    states, _ = _simulate(8.0, np.zeros(2), _case_study, 25.0)
    assert np.all(np.isfinite(states))
    assert np.max(np.abs(states[-1, :2] - [-2.0, 0.2])) < 1e-3
    assert np.max(np.abs(states[-1, 2:])) < 1e-3


def test_inside_the_ball_v_decreases():
    """Started inside the ball of (6.46) (D = 8, half its radius), V of (6.22) falls
    at every step."""
    conditions = stability_conditions(GAIN, GAIN, np.diag([8.0, 8.0]), P)
    error = 0.5 * conditions.ball_radius() * 3.0          # ||q~|| / l_m{K_v} = half
    setpoint = np.array([error / math.sqrt(2), error / math.sqrt(2)])
    states, zetas = _simulate(8.0, np.zeros(2), lambda t: setpoint, 3.0, dt=1e-3)
    v = [lyapunov(z, setpoint - x[:2], x[2:], GAIN, GAIN, np.diag([8.0, 8.0]))
         for x, z in zip(states, zetas)]
    assert np.all(np.diff(v) < 0.0)


def test_with_d_1_the_large_step_swings_far_harder():
    """D = 1 lets the estimate lag: on the -2 rad step the Coriolis mismatch (6.14)
    grows with the square of the speed. Here the arm does not diverge (its linearized
    loop is stable for any d > 0, module docstring of filtered_velocity), but it swings
    faster and settles later than with D = 8: what Theorem 1 cannot rule out."""
    def swing(d):
        states, _ = _simulate(d, np.array([0.0, 0.2]), lambda t: np.array([-2.0, 0.2]), 12.0)
        speed = np.max(np.abs(states[:, 2:]))
        far = np.abs(states[:, 0] + 2.0) > 0.05
        return speed, np.nonzero(far)[0][-1] * 2e-3
    slow_speed, slow_settle = swing(1.0)
    fast_speed, fast_settle = swing(8.0)
    assert slow_speed > 1.5 * fast_speed
    assert slow_settle > 2.0 * fast_settle
