"""Chapter 4: the decoupling matrix of arms with antagonistic joints, eq. (4.20)-(4.50)."""
import numpy as np
import pytest

from ubhand_description.models.dlr_joint import stiffness as dlr_stiffness
from ubhand_description.models.two_link import TwoLinkParams, mass_matrix
from ubhand_control.core.antagonistic import (AntagonisticJoints, ExponentialElement,
                                              QuadraticElement)
from ubhand_description.core.dlr_joint import load_dlr_joint

DLR = load_dlr_joint().params
EXPONENTIAL = AntagonisticJoints(ExponentialElement(DLR.k, DLR.gamma), DLR.r_m, DLR.r_j)
QUADRATIC = AntagonisticJoints(QuadraticElement(k2=2.0e5, k1=500.0), DLR.r_m, DLR.r_j)
ARM = TwoLinkParams()
RNG = np.random.default_rng(4)


def _random_state(joints, low=0.0, high=3e-3):
    """(theta, alpha, beta) for two joints with both compressions in [low, high] [m]."""
    theta = RNG.uniform(-1.0, 1.0, 2)
    eps_a, eps_b = RNG.uniform(low, high, (2, 2))
    return (theta, (eps_a - joints.r_j * theta) / joints.r_m,
            (eps_b + joints.r_j * theta) / joints.r_m)


@pytest.mark.parametrize("joints", [EXPONENTIAL, QUADRATIC])
def test_the_coupling_jacobian_is_the_derivative_of_torque_and_stiffness(joints):
    theta, alpha, beta = _random_state(joints)
    g = joints.coupling_jacobian(theta, alpha, beta)
    h = 1e-7
    steps = [(e, 0 * e) for e in np.eye(2)] + [(0 * e, e) for e in np.eye(2)]
    for column, (da, db) in enumerate(steps):
        plus = (np.concatenate([joints.joint_torque(theta, alpha + h * da, beta + h * db),
                                joints.stiffness(theta, alpha + h * da, beta + h * db)]))
        minus = (np.concatenate([joints.joint_torque(theta, alpha - h * da, beta - h * db),
                                 joints.stiffness(theta, alpha - h * da, beta - h * db)]))
        assert np.allclose(g[:, column], (plus - minus) / (2 * h), rtol=1e-5, atol=1e-6)


def test_the_exponential_elements_give_the_dlr_joint_stiffness():
    theta, alpha, beta = _random_state(EXPONENTIAL)
    for i in range(2):
        assert EXPONENTIAL.stiffness(theta, alpha, beta)[i] == pytest.approx(
            dlr_stiffness(theta[i], alpha[i], beta[i], DLR))


def test_the_exponential_decoupling_matrix_is_never_singular():
    """det Q = det B_d * prod_i 2 k^2 gamma^3 r_j^3 r_m^2 exp(gamma (eps_a + eps_b)): its
    logarithm matches that, and no state makes it zero, down to slack elements."""
    e, r_j, r_m = EXPONENTIAL.element, EXPONENTIAL.r_j, EXPONENTIAL.r_m
    for low, high in ((0.0, 3e-3), (3e-3, 8e-3), (-5e-3, 0.0)):       # slack too
        theta, alpha, beta = _random_state(EXPONENTIAL, low, high)
        eps_a, eps_b = EXPONENTIAL.compressions(theta, alpha, beta)
        block = np.linalg.det(EXPONENTIAL.coupling_jacobian(theta, alpha, beta))
        expected = np.prod(2 * e.k ** 2 * e.gamma ** 3 * r_j ** 3 * r_m ** 2
                           * np.exp(e.gamma * (eps_a + eps_b)))
        assert block == pytest.approx(expected, rel=1e-9)
        q = EXPONENTIAL.decoupling_matrix(theta, alpha, beta, mass_matrix(theta, ARM), DLR.J_m)
        assert np.linalg.matrix_rank(q) == 4


def test_the_quadratic_decoupling_matrix_is_singular_exactly_where_4_44_says():
    e, r_m = QUADRATIC.element, QUADRATIC.r_m
    theta, alpha, beta = _random_state(QUADRATIC)
    assert abs(np.linalg.det(QUADRATIC.coupling_jacobian(theta, alpha, beta))) > 0
    # alpha_1 + beta_1 = -k_1 / (k_2 r_m): joint 1's stiffness is zero, Q is singular.
    singular_beta = beta.copy()
    singular_beta[0] = -e.k1 / (e.k2 * r_m) - alpha[0]
    assert QUADRATIC.stiffness(theta, alpha, singular_beta)[0] == pytest.approx(0.0, abs=1e-9)
    q = QUADRATIC.decoupling_matrix(theta, alpha, singular_beta, mass_matrix(theta, ARM),
                                    DLR.J_m)
    assert np.linalg.matrix_rank(q) == 3
    # Linear elements (k_2 = 0): always singular, whatever the state.
    linear = AntagonisticJoints(QuadraticElement(k2=0.0, k1=500.0), r_m, QUADRATIC.r_j)
    assert np.linalg.matrix_rank(linear.coupling_jacobian(theta, alpha, beta)) == 2
    # Purely quadratic (k_1 = 0): one element at zero compression is not enough, both are.
    pure = AntagonisticJoints(QuadraticElement(k2=2.0e5, k1=0.0), r_m, QUADRATIC.r_j)
    one = (theta, -QUADRATIC.r_j * theta / r_m, beta)               # eps_a = 0 only
    assert np.linalg.matrix_rank(pure.coupling_jacobian(*one)) == 4
    both = (theta, -QUADRATIC.r_j * theta / r_m, QUADRATIC.r_j * theta / r_m)
    assert np.linalg.matrix_rank(pure.coupling_jacobian(*both)) == 2


def _sine(amplitude, frequency, t, offset=0.0):
    """A sine and its first four derivatives."""
    w = 2 * np.pi * frequency
    return [offset + amplitude * np.sin(w * t)] + [
        amplitude * w ** i * np.sin(w * t + i * np.pi / 2) for i in range(1, 5)]


def test_the_two_link_arm_tracks_position_and_stiffness_without_interaction():
    """4.6: joint 1 on a 0.3 rad, 0.5 Hz sine and joint 2 on a 0.2 rad, 1 Hz sine while
    joint 1's stiffness swings 150 +- 40 N m/rad at 1 Hz (or is held at 150) and joint 2's
    is held at 150 N m/rad. Continuous-time simulation with the state known, as the
    thesis's: both positions and both stiffnesses track, and neither the stiffness swing
    moves the positions nor the motions move the held stiffness."""
    from scipy.integrate import solve_ivp

    from ubhand_description.models import antagonistic_arm as arm
    from ubhand_control.core.antagonistic import ArmLinearization

    p = arm.AntagonisticArmParams()
    controller = ArmLinearization(p, 20.0, 20.0)
    slope = 150.0 / (2 * p.k * p.gamma * p.r_j ** 2)       # e^(gamma eps) at S = 150
    x0 = np.zeros(12)
    x0[4:6] = x0[8:10] = np.log(slope) / p.gamma / p.r_m
    times = np.linspace(0.0, 2.0, 201)

    def simulate(swing):
        def references(t):
            theta_d = np.array([_sine(0.3, 0.5, t), _sine(0.2, 1.0, t)]).T
            stiffness_d = np.array([_sine(swing, 1.0, t, 150.0)[:3], [150.0, 0.0, 0.0]]).T
            return theta_d, stiffness_d

        def closed_loop(t, x):
            return arm.f(t, x, controller.update(x, *references(t)), p)

        run = solve_ivp(closed_loop, (0.0, 2.0), x0, t_eval=times, max_step=2e-3,
                        rtol=1e-8, atol=1e-10)
        theta_error = np.array([x[0:2] - references(t)[0][0] for t, x in zip(run.t, run.y.T)])
        stiffness = np.array([arm.joint_stiffness(x, p) for x in run.y.T])
        return theta_error, stiffness

    swinging, stiffness = simulate(40.0)
    held, stiffness_held = simulate(0.0)
    late = times >= 1.0                 # the start-up transient (four poles at -20) gone
    assert np.max(np.abs(swinging[late])) < 1e-4          # of 0.3 and 0.2 rad
    expected_1 = 150.0 + 40.0 * np.sin(2 * np.pi * times)
    assert np.max(np.abs(stiffness[late, 0] - expected_1[late])) < 0.05
    assert np.max(np.abs(stiffness[late, 1] - 150.0)) < 0.05
    assert np.max(np.abs(swinging - held)[late]) < 1e-5
    assert np.max(np.abs(stiffness_held[late, 1] - stiffness[late, 1])) < 1e-3
