"""A 0.1 rad position step oscillates at omega_n = sqrt(S/J_j), damped more at higher S.

Eq. (5.22)-(5.23): with the actuators held, the joint is a mass J_j on the stiffness S
with damping b_eq = b_j + b S / (k gamma), so omega_n = sqrt(S/J_j) and
delta = b_eq / (2 sqrt(J_j S)) grows with S (Fig. 5.4). The actuators here are position
servos (K_p = 20 N m/rad), not rigid, which lowers the frequency a little: 10 % allowed,
as the issue states.
"""
import numpy as np

from graph_helpers import PARAMS, record

STEP = """
initial: {{theta: 0.0, stiffness: {S}}}
segments:
  - duration: 0.3
  - duration: 0.6
    theta: {{shape: step, to: 0.1, tau: 0.0005}}
"""


def natural_frequency_and_damping(t, theta):
    """omega_n and delta of a decaying oscillation, from its zero crossings (damped
    period) and the logarithmic decrement of successive half-wave peaks."""
    y = theta - theta[-1]
    crossings = np.where(np.diff(np.sign(y)) != 0)[0]
    half_periods = np.diff(t[crossings[:6]])
    omega_d = np.pi / np.mean(half_periods)
    peaks = [np.max(np.abs(y[a:b])) for a, b in zip(crossings[:4], crossings[1:5])]
    sigma = np.mean(np.log(np.array(peaks[:-1]) / np.array(peaks[1:]))) / np.mean(half_periods)
    omega_n = np.hypot(omega_d, sigma)
    return omega_n, sigma / omega_n


def test_step_frequency_follows_the_commanded_stiffness_and_damping_grows(make_graph):
    dampings = []
    for stiffness in (60.0, 100.0, 150.0):
        graph = make_graph(STEP.format(S=stiffness))
        run = record(graph, 0.9)
        after = run["t"] > 0.3 + 0.004
        omega_n, delta = natural_frequency_and_damping(run["t"][after], run["x"][after, 0])
        expected = np.sqrt(stiffness / PARAMS.J_j)
        assert abs(omega_n / expected - 1.0) < 0.10, (stiffness, omega_n, expected)
        dampings.append(delta)
        graph.close()
    assert dampings[0] < dampings[1] < dampings[2], dampings
