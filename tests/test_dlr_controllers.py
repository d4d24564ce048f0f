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
    graph = make_graph(HOLD, overrides={"joint_control": {"actuator_pid.compensation": compensation}})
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


def _description_with(tmp_path, **changes):
    """The packaged DLR description with some mechanics changed, as a file of its own."""
    import yaml

    from ubhand_description.core.dlr_joint import default_data_file

    data = yaml.safe_load(default_data_file().read_text())
    data["mechanics"].update(changes)
    path = tmp_path / "dlr_joint.yaml"
    path.write_text(yaml.safe_dump(data))
    return str(path)


def test_non_backdrivable_actuators_need_no_compensation(make_graph, tmp_path):
    """5.4.1: behind a self-locking gear (backdrive 0, eq. (5.24)-(5.25)) the element's
    torque never reaches the motor, so the plain PD of (5.26)-(5.31) brings each motor to
    its set-point and the stiffness to S_d: the error of (5.35) is the backdrivable
    actuator's. Without the elements' damping on the motor (b r_m^2 e^(gamma eps), some
    0.03 N m s/rad) the 20 N m/rad servo limit-cycles at 1 kHz: this motor's loop is
    tuned for itself, K_p = 10 N m/rad, K_d = 0.03 N m s/rad (390 rad/s, damping 0.67)."""
    description = _description_with(tmp_path, backdrive=0.0)
    graph = make_graph(HOLD, overrides={"plant": {"description_file": description},
                                        "joint_control": {"actuator_pid.compensation": "none",
                                                          "actuator_pid.kp": 10.0,
                                                          "actuator_pid.kd": 0.03}})
    run = record(graph, 2.0)
    stiffness = np.mean(run["stiffness"][run["t"] > 1.7])
    assert abs(stiffness / 200.0 - 1) < 0.01
    assert abs(np.mean(run["x"][run["t"] > 1.7, 0]) - 0.05) < 0.25e-3
