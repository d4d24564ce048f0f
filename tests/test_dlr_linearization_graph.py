"""Feedback linearization on the DLR joint graph in lockstep (Fig. 5.8): position and
stiffness trajectories tracked together, the position unaffected by the stiffness.

The set-points (a 0.2 rad, 0.5 Hz position sine; the stiffness held at 100 N m/rad or
swung by +-40 N m/rad at 1 Hz) reach the law through the joint control task's reference
filters, (s + w)^6 for theta and (s + w)^4 for S with w = 40 rad/s, and the set-points'
4 ms staircase (in lockstep the trajectory at each grid point of simulated time, held
until the next: half a period late on average): the trajectory expected at the joint is
the sine through that filter's gain and lag, 2 ms late. The encoders have 16384 counts a turn (0.38 mrad) and
the laws estimate the velocities from them.
"""
import math

import numpy as np

from graph_helpers import PARAMS as P
from graph_helpers import record
from ubhand_control.core.dlr_inverse import inverse_model

REST = inverse_model(0.0, 100.0, P, 5.0)
AT_REST = {"plant": {"initial_positions": [0.0, REST.alpha, REST.beta]}}
W, HOLD = 40.0, 2e-3
COUNT = 2 * math.pi / 16384
# Bounds: the static law within five counts of the expected position and the stiffness
# swing moving it by under three counts RMS. (The dynamic law is not run here: from
# 14-bit encoders it is marginal, see the README; its tracking and decoupling are
# tested with the state known in src/ubhand_control/test/test_dlr_linearization.py.)
POSITION_BOUND, COUPLING_BOUND, STIFFNESS_BOUND = 5 * COUNT, 3 * COUNT, 3.0


def _trajectory(stiffness_shape: str) -> str:
    return f"""
initial: {{theta: 0.0, stiffness: 100.0}}
segments:
  - duration: 4.0
    theta: {{shape: sine, amplitude: 0.2, frequency: 0.5}}
    {stiffness_shape}
"""


def _through_the_filter(t, amplitude, omega, order):
    gain, lag = (1 + (omega / W) ** 2) ** (-order / 2), order * math.atan(omega / W)
    return amplitude * gain * np.sin(omega * (t - HOLD) - lag)


def test_the_static_law_tracks_position_unaffected_by_the_stiffness(make_graph):
    runs = {}
    for name, shape in (("swinging", "stiffness: {shape: sine, amplitude: 40.0, frequency: 1.0}"),
                        ("constant", "")):
        graph = make_graph(_trajectory(shape), overrides={
            **AT_REST, "joint_control": {"controller": "dlr_linearization", "dlr_linearization.law": "static"}})
        runs[name] = record(graph, 4.0)
    position_bound, coupling_bound, stiffness_bound = (POSITION_BOUND, COUPLING_BOUND,
                                                       STIFFNESS_BOUND)
    t = runs["swinging"]["t"]
    late = t > 1.5                          # the start-up transient gone
    theta = runs["swinging"]["x"][:, 0]
    error = theta - _through_the_filter(t, 0.2, math.pi, 6)
    assert np.max(np.abs(error[late])) < position_bound
    coupling = theta - runs["constant"]["x"][:, 0]
    assert np.sqrt(np.mean(coupling[late] ** 2)) < coupling_bound
    stiffness_error = runs["swinging"]["stiffness"] - 100.0 - _through_the_filter(
        t, 40.0, 2 * math.pi, 4)
    assert np.sqrt(np.mean(stiffness_error[late] ** 2)) < stiffness_bound
