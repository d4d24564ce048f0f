"""The actuator-level controllers of 5.4.2 on the backdrivable DLR joint (Fig. 5.5-5.7).

With the plain PD (K_i = 0) each motor settles where its element's torque balances the
proportional action, eq. (5.35): r_m k (exp(gamma eps) - 1) = K_p (alpha_d - alpha), so
the compressions, hence the stiffness (5.8), fall short of the set-point by a predictable
amount; the feedforward (5.36)-(5.37) and the set-point compensation (5.39) remove it.
"""
import math

import numpy as np
import pytest
from scipy.optimize import brentq

from graph_helpers import PARAMS as P
from graph_helpers import record
from ubhand_control.core.dlr_inverse import inverse_model

HOLD = """
initial: {theta: 0.05, stiffness: 200.0}
segments:
  - duration: 2.0
"""
KP = 20.0


def pd_equilibrium_stiffness(theta, stiffness):
    """Stiffness where eq. (5.35) balances both motors (position error shared)."""
    sp = inverse_model(theta, stiffness, P, threshold=5.0)

    def balance(alpha, alpha_d, sign):
        eps = P.r_m * alpha + sign * P.r_j * theta
        return P.r_m * P.k * math.expm1(P.gamma * eps) - KP * (alpha_d - alpha)

    alpha = brentq(balance, sp.alpha - 1.0, sp.alpha, args=(sp.alpha, +1))
    beta = brentq(balance, sp.beta - 1.0, sp.beta, args=(sp.beta, -1))
    eps_a, eps_b = P.r_m * alpha + P.r_j * theta, P.r_m * beta - P.r_j * theta
    return P.k * P.gamma * P.r_j ** 2 * (math.exp(P.gamma * eps_a) + math.exp(P.gamma * eps_b))


@pytest.mark.parametrize("compensation", ["none", "feedforward", "setpoint"])
def test_steady_stiffness_error_only_without_compensation(make_graph, compensation):
    graph = make_graph(HOLD, overrides={"joint_control": {"compensation": compensation}})
    run = record(graph, 2.0)
    stiffness = np.mean(run["stiffness"][run["t"] > 1.7])
    theta = np.mean(run["x"][run["t"] > 1.7, 0])
    assert abs(theta - 0.05) < 0.25e-3                     # position unaffected in all three
    if compensation == "none":
        expected = pd_equilibrium_stiffness(0.05, 200.0)
        assert expected < 0.9 * 200.0                       # a real error: > 10 %
        assert abs(stiffness / expected - 1) < 0.01         # and the one (5.35) predicts
    else:
        assert abs(stiffness / 200.0 - 1) < 0.01
