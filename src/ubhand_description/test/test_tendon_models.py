"""Tendon-sheath models of chapter 3 against their physics.

Quasi-static runs use a triangular input force between 2 N and 10 N over 4 s: slow
against the load's 45 rad/s mode, so the characteristic is the static one of eq. (3.7).
"""
import math

import numpy as np
from scipy.integrate import solve_ivp
from scipy.linalg import expm, matrix_balance

from ubhand_description.models import tendon_lumped as tl
from ubhand_description.models import tendon_static as ts
from ubhand_description.models import three_mass as tm
from ubhand_description.models.integrators import rk4

PERIOD = 4.0


def triangle(t):
    phase = (t % PERIOD) / PERIOD
    return 2.0 + 8.0 * (2 * phase if phase < 0.5 else 2 - 2 * phase)


def characteristic(step, x, output, dt=1e-3, duration=PERIOD):
    """(t, T_in, T_out) under the triangle input from ``step(x, u, dt) -> x``."""
    rows = []
    for i in range(round(duration / dt)):
        t = i * dt
        x = step(x, np.array([triangle(t), 0.0]), dt)
        y = output(x)
        rows.append((t + dt, y[2], y[3]))
    return np.array(rows).T


def slopes(t, t_in, t_out):
    """Slopes of T_out against T_in in the middle of the pulling and loosening phases."""
    pulling = (t > 0.8) & (t < 1.8)
    loosening = (t > 2.9) & (t < 3.8)
    return (np.polyfit(t_in[pulling], t_out[pulling], 1)[0],
            np.polyfit(t_in[loosening], t_out[loosening], 1)[0])


def lumped_run(p, duration=PERIOD):
    return characteristic(lambda x, u, dt: tl.advance(x, u, p, dt), tl.equilibrium(2.0, p),
                          lambda x: tl.output(x, p), duration=duration)


# -- static model ---------------------------------------------------------------------
def test_static_profile_decays_exponentially_up_to_the_propagation_length():
    mu, length, angle = 0.1186, 0.1, math.pi / 2
    radius = length / angle
    x = np.linspace(0.0, length, 201)
    profile = ts.tension_profile(x, 10.0, 9.0, mu, radius, length)
    l_1 = radius / mu * math.log(10.0 / 9.0)
    assert math.isclose(ts.propagation_length(10.0, 9.0, mu, radius, length), l_1)
    assert math.isclose(profile[0], 10.0)
    assert np.allclose(profile[x >= l_1], 9.0)
    inside = x < l_1
    assert np.allclose(profile[inside], 10.0 * np.exp(-mu * x[inside] / radius))
    # Pulled far enough, the whole tendon transmits with exp(-nu); released, exp(+nu).
    assert math.isclose(ts.output_tension(10.0, 2.0, mu, radius, length) / 10.0,
                        ts.transmission_ratio(mu, angle, pulling=True))
    assert math.isclose(ts.output_tension(2.0, 10.0, mu, radius, length) / 2.0,
                        ts.transmission_ratio(mu, angle, pulling=False))


def test_static_elongation_is_the_integral_of_the_extra_tension():
    mu, radius, length, rho = 0.2, 0.05, 0.1, 1e-4
    x = np.linspace(0, length, 1001)
    delta = ts.elongation(x, 12.0, 10.0, mu, radius, length, rho)
    extra = rho * (ts.tension_profile(x, 12.0, 10.0, mu, radius, length) - 10.0)
    integral = np.r_[0.0, np.cumsum(0.5 * (extra[1:] + extra[:-1]) * np.diff(x))]
    assert np.allclose(delta, integral, rtol=1e-4, atol=1e-12)
    assert delta[-1] > 0 and math.isclose(delta[-1], delta[-2])      # flat beyond L_1


# -- lumped model ---------------------------------------------------------------------
def test_without_friction_the_lumped_model_is_the_linear_mass_spring_chain():
    p = tl.LumpedTendonParams(n=6, friction="none")
    nodes = p.n + 2
    masses = np.r_[p.m_act, np.full(p.n, p.m), p.m_load]
    laplacian = (np.diag(np.r_[1, np.full(p.n, 2), 1]) - np.eye(nodes, k=1) - np.eye(nodes, k=-1))
    stiffness = p.k * laplacian
    stiffness[-1, -1] += p.k_env
    damping = p.c * laplacian + np.diag(np.r_[p.b_act, np.zeros(p.n), p.b_load])
    A = np.block([[np.zeros((nodes, nodes)), np.eye(nodes)],
                  [-stiffness / masses[:, None], -damping / masses[:, None]]])
    b = np.r_[np.zeros(nodes), 1.0 / p.m_act, np.zeros(nodes - 1)]
    # Response to a 5 N step from rest: x(t) = x_ss + expm(A t) (x0 - x_ss).
    x_ss = -np.linalg.solve(A, 5.0 * b)
    t = 0.03
    expected = x_ss + expm(A * t) @ (np.zeros(2 * nodes) - x_ss)
    x = np.zeros(p.size)
    for _ in range(30):
        x = tl.advance(x, np.array([5.0, 0.0]), p, 1e-3)
    # Positions to a thousandth of one spring's stretch; velocities carry the chain's top
    # modes, where the leapfrog at omega h ~ 1.8 has a phase error: 1e-3 of the peak
    # velocity.
    assert np.allclose(x[:nodes], expected[:nodes], rtol=0, atol=1e-3 * 5.0 / p.k)
    velocity = expected[nodes:]
    assert np.allclose(x[nodes:2 * nodes], velocity, rtol=0, atol=1e-3 * np.max(np.abs(velocity)))


def test_with_dahl_friction_the_leapfrog_follows_scipys_integrator_of_the_model():
    """``advance`` is the model's right-hand side ``f`` integrated: against DOP853 on ``f``
    (tolerance 1e-10), a pull from 2 N to 8 N, then a release to 5 N that leaves the Dahl
    states beyond the shrunken bound mu gamma T / n (there only the bound acts)."""
    p = tl.LumpedTendonParams(n=5)
    nodes = p.n + 2
    x = reference = tl.equilibrium(2.0, p)
    for i in range(80):
        pull = 2.0 + 6.0 * min(i / 40, 1.0) - 3.0 * min(max(i - 50, 0) / 20, 1.0)
        u = np.array([pull, 0.0])
        x = tl.advance(x, u, p, 1e-3)
        reference = solve_ivp(tl.f, (0.0, 1e-3), reference, method="DOP853", rtol=1e-10,
                              atol=1e-14, args=(u, p)).y[:, -1]
    assert np.all(reference[2 * nodes:] > p.nu * 5.0 / p.n)
    stretch = 8.0 / p.k
    assert np.allclose(x[:nodes], reference[:nodes], rtol=0, atol=1e-3 * stretch)
    assert np.allclose(x[2 * nodes:], reference[2 * nodes:], rtol=0, atol=1e-5)
    assert np.allclose(tl.output(x, p)[2:], tl.output(reference, p)[2:], rtol=0, atol=1e-4)


def test_dahl_lumped_model_shows_four_phases_with_slopes_exp_minus_and_plus_nu():
    p = tl.LumpedTendonParams()
    t, t_in, t_out = lumped_run(p, duration=1.25 * PERIOD)
    first = t <= PERIOD
    up, down = slopes(t[first], t_in[first], t_out[first])
    assert abs(up / math.exp(-p.nu) - 1) < 0.01                       # pulling (A)
    assert abs(down / math.exp(p.nu) - 1) < 0.01                      # loosening (C)
    # Dead zones: T_out holds within 2 % of the input's swing (the load's own 45 rad/s
    # dynamics move it a little at the turns).
    swing = np.ptp(t_in)
    # Relaxation dead zone (B): from the peak, T_in falls to exp(-2 nu) of it.
    top = np.argmax(np.where(first, t_in, 0))
    relaxing = (t > t[top]) & (t_in > t_in[top] * math.exp(-2 * p.nu) * 1.01) & first
    assert np.ptp(t_out[relaxing]) < 0.02 * swing
    assert t_in[top] - t_in[relaxing].min() > 0.9 * t_in[top] * (1 - math.exp(-2 * p.nu))
    # Stretching dead zone (D): from the bottom, T_in rises to exp(2 nu) of it.
    bottom = np.argmin(np.where(t > 0.5 * PERIOD, t_in, np.inf))
    stretching = (t > t[bottom]) & (t_in < t_in[bottom] * math.exp(2 * p.nu) / 1.01)
    assert np.ptp(t_out[stretching]) < 0.02 * swing
    assert t_in[stretching].max() - t_in[bottom] > 0.9 * t_in[bottom] * (math.exp(2 * p.nu) - 1)


def test_characteristic_depends_on_the_bending_angle_not_the_length():
    base = tl.LumpedTendonParams()
    shorter = tl.LumpedTendonParams(k=2 * base.k, m=base.m / 2)   # half length, same angle
    sharper = tl.LumpedTendonParams(gamma=2 * base.gamma)
    up_base, _ = slopes(*lumped_run(base))
    up_short, _ = slopes(*lumped_run(shorter))
    up_sharp, _ = slopes(*lumped_run(sharper))
    assert abs(up_short / up_base - 1) < 0.005
    assert abs(up_sharp / math.exp(-2 * base.nu) - 1) < 0.01


def test_karnopp_friction_lets_the_output_creep_at_rest_and_dahl_does_not():
    results = {}
    for friction in ("karnopp", "dahl"):
        p = tl.LumpedTendonParams(friction=friction, k_v=100.0)
        x = tl.equilibrium(2.0, p)
        for i in range(1000):                           # pull to 8 N in 1 s, then hold
            x = tl.advance(x, np.array([2.0 + 6.0 * min(i / 800, 1.0), 0.0]), p, 1e-3)
        held = tl.output(x, p)[3]
        for _ in range(1000):
            x = tl.advance(x, np.array([8.0, 0.0]), p, 1e-3)
        results[friction] = tl.output(x, p)[3] - held
    assert results["karnopp"] > 0.05                    # Fig. 3.3(a): friction fades
    assert abs(results["dahl"]) < 0.01                  # Fig. 3.3(b): it holds


# -- three-mass model -----------------------------------------------------------------
def test_three_mass_model_reproduces_the_lumped_characteristic():
    """Bound: the three-mass sliding balance gives (1 - nu/2)/(1 + nu/2) for exp(-nu)
    (error nu^3/12 = 0.02 % at gamma = pi/2), so slopes agree within 1 % and the
    hysteresis (T_out at the top) within 2 %."""
    gamma = math.pi / 2
    lumped = tl.LumpedTendonParams(gamma=gamma)
    three = tm.ThreeMassParams(gamma=gamma)
    t, t_in, t_out = lumped_run(lumped)
    t3, t_in3, t_out3 = characteristic(
        lambda x, u, dt: rk4(tm.f, 0.0, x, u, three, dt, 8), tm.equilibrium(2.0, three),
        lambda x: tm.output(x, three))
    for a, b in zip(slopes(t, t_in, t_out), slopes(t3, t_in3, t_out3)):
        assert abs(a / b - 1) < 0.01
    assert abs(t_out3.max() / t_out.max() - 1) < 0.02


def _rank(matrix, tol=1e-9):
    s = np.linalg.svd(matrix, compute_uv=False)
    return int(np.sum(s > tol * s[0]))


def _pbh(A, M, dual=False):
    """PBH test: (A, B) controllable iff rank [A - lambda I, B] = n at every eigenvalue
    (observability: the dual). Robust where the Kalman matrix is ill-conditioned."""
    n = A.shape[0]
    for lam in np.linalg.eigvals(A):
        shifted = A - lam * np.eye(n)
        # Output and input scaling changes no rank: give M's rows (columns) the size of
        # the shifted matrix, so the tolerance means the same for both blocks.
        size = np.linalg.norm(shifted, 2)
        if dual:
            test = np.vstack([shifted, size * M / np.linalg.norm(M, axis=1, keepdims=True)])
        else:
            test = np.hstack([shifted, size * M / np.linalg.norm(M, axis=0, keepdims=True)])
        if _rank(test, tol=1e-7) < n:
            return False
    return True


def balanced(lin):
    """The model in balanced coordinates (A spans 1e0..1e8 in SI): rank tests need it."""
    A, (scale, _) = matrix_balance(lin.A, separate=True, permute=False)
    T = np.diag(scale)
    Ti = np.diag(1.0 / scale)
    return A, Ti @ lin.B, Ti @ lin.H, lin.C @ T, lin.E @ T


def test_linear_three_mass_properties_of_section_3_5_2():
    lin = tm.linear_model(tm.ThreeMassParams())
    eig = np.linalg.eigvals(lin.A)
    assert np.sum(np.abs(eig) < 1e-6 * np.max(np.abs(eig))) == 1      # one at the origin
    A, B, _, C, E = balanced(lin)
    assert _pbh(A, B)                                                   # controllable from u
    assert _pbh(A, C, dual=True)                                        # observable from y
    assert not _pbh(A, E, dual=True)                                    # not from w
    assert _pbh(A, C[[1, 3]], dual=True)                                # from [x2, T_out]
    assert _pbh(A, C[[0, 2]], dual=True)                                # from [x1, T_in]


def _orth(matrix, tol=1e-9):
    if matrix.size == 0:
        return matrix.reshape(matrix.shape[0], 0)
    u, s, _ = np.linalg.svd(matrix, full_matrices=False)
    return u[:, s > tol * max(s.max(), 1e-300)] if s.size else u[:, :0]


def _null(matrix, tol=1e-9):
    _, s, vt = np.linalg.svd(matrix)
    rank = int(np.sum(s > tol * s[0])) if s.size else 0
    return vt[rank:].T


def _intersect(U, V):
    if U.shape[1] == 0 or V.shape[1] == 0:
        return np.zeros((U.shape[0], 0))
    coeffs = _null(np.hstack([U, -V]))
    return _orth(U @ coeffs[:U.shape[1]])


def _max_output_nulling_controlled_invariant(A, B, E):
    """V*: V_0 = ker E, V_(k+1) = ker E  intersect  A^-1 (V_k + im B) (Basile-Marro)."""
    V = _null(E)
    while True:
        S = _orth(np.hstack([V, B]))
        # A^-1(S) = {x : A x in S} = ker of the projection onto S's complement times A.
        complement = np.eye(A.shape[0]) - S @ S.T
        preimage = _null(complement @ A)
        V_next = _intersect(_null(E), preimage)
        if V_next.shape[1] == V.shape[1]:
            return V_next
        V = V_next


def _contained(M, V):
    """im M inside span V."""
    if V.shape[1] == 0:
        return np.allclose(M, 0)
    residual = M - V @ (V.T @ M)
    return np.linalg.norm(residual) <= 1e-7 * np.linalg.norm(M)


def test_disturbance_decoupling_is_not_solvable_eq_3_23_3_24():
    A, B, H, _, E = balanced(tm.linear_model(tm.ThreeMassParams()))
    V = _max_output_nulling_controlled_invariant(A, B, E)
    assert not _contained(H, V)                                         # (3.23)
    assert not _contained(H, _orth(np.hstack([V, B])))                  # (3.24)
