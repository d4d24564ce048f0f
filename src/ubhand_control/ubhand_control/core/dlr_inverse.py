"""Static inverse model of the DLR joint, eq. (5.9) and (5.29)-(5.31).

Given a joint position and stiffness set-point, the actuator positions that produce
them at equilibrium under a known load torque T_l::

    S_d2    = max(S_d, S_0 + S_T + gamma r_j |T_l|)                          (5.31)
    alpha_d = -(r_j/r_m) theta_d + ln((S_d2 + gamma r_j T_l) / S_0) / (gamma r_m)   (5.29)
    beta_d  = +(r_j/r_m) theta_d + ln((S_d2 - gamma r_j T_l) / S_0) / (gamma r_m)   (5.30)

with S_0 = 2 gamma r_j^2 k (5.10). Both compressions are then
eps = ln((S_d2 +- gamma r_j T_l)/S_0)/gamma >= 0, which is the slack-free condition
S >= S_0 + gamma r_j |T_l| of eq. (5.11). The static element torque on each motor at that
equilibrium, r_m k (exp(gamma eps) - 1) = r_m k ((S_d2 +- gamma r_j T_l)/S_0 - 1), is what a
backdrivable actuator must hold; eq. (5.38)-(5.39) divide it by K_p.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from ubhand_description.models.dlr_joint import element_force
from ubhand_description.core.dlr_joint import DlrJointParams, compressions


@dataclass(frozen=True)
class ActuatorSetpoint:
    """Result of the inverse model.

    Attributes
    ----------
    alpha, beta : float
        Actuator positions [rad].
    alpha_dot, beta_dot : float
        Their rates for the given set-point rates [rad/s].
    static_torque_alpha, static_torque_beta : float
        Element torque on each motor at equilibrium [N m].
    stiffness : float
        The stiffness actually commanded, S_d2 [N m/rad].
    raised : bool
        True when S_d was below the slack-free minimum and was raised (5.31).
    """

    alpha: float
    beta: float
    alpha_dot: float
    beta_dot: float
    static_torque_alpha: float
    static_torque_beta: float
    stiffness: float
    raised: bool


def minimum_stiffness(p: DlrJointParams, threshold: float, load_torque: float = 0.0) -> float:
    """Lowest stiffness the inverse model commands, S_0 + S_T + gamma r_j |T_l| [N m/rad]."""
    return p.S0 + threshold + p.gamma * p.r_j * abs(load_torque)


def inverse_model(theta_d: float, stiffness_d: float, p: DlrJointParams, threshold: float,
                  load_torque: float = 0.0, theta_dot_d: float = 0.0,
                  stiffness_dot_d: float = 0.0) -> ActuatorSetpoint:
    """Actuator set-points for a joint position and stiffness, eq. (5.29)-(5.31).

    Parameters
    ----------
    theta_d : float
        Joint position set-point [rad].
    stiffness_d : float
        Joint stiffness set-point S_d [N m/rad].
    p : DlrJointParams
        Joint parameters.
    threshold : float
        S_T [N m/rad].
    load_torque : float
        Known external torque T_l on the joint [N m].
    theta_dot_d, stiffness_dot_d : float
        Set-point rates [rad/s], [N m/(rad s)], for the actuator rate feedforward.
    """
    floor = minimum_stiffness(p, threshold, load_torque)
    raised = stiffness_d < floor
    s_d2 = floor if raised else stiffness_d
    s_dot = 0.0 if raised else stiffness_dot_d
    load = p.gamma * p.r_j * load_torque
    ratio = p.r_j / p.r_m
    to_angle = 1.0 / (p.gamma * p.r_m)
    n_alpha, n_beta = s_d2 + load, s_d2 - load
    return ActuatorSetpoint(
        alpha=-ratio * theta_d + to_angle * math.log(n_alpha / p.S0),
        beta=ratio * theta_d + to_angle * math.log(n_beta / p.S0),
        alpha_dot=-ratio * theta_dot_d + to_angle * s_dot / n_alpha,
        beta_dot=ratio * theta_dot_d + to_angle * s_dot / n_beta,
        static_torque_alpha=p.r_m * p.k * (n_alpha / p.S0 - 1.0),
        static_torque_beta=p.r_m * p.k * (n_beta / p.S0 - 1.0),
        stiffness=s_d2,
        raised=raised,
    )


def load_torque_estimate(theta: float, alpha: float, beta: float, p: DlrJointParams) -> float:
    """The external torque on the joint at rest, eq. (5.32): the elements' torque
    ``r_j k (exp(gamma eps_a) - exp(gamma eps_b))`` [N m] (each element only while
    compressed), from the joint and motor positions [rad]."""
    eps_a, eps_b = compressions(theta, alpha, beta, p)
    return p.r_j * (element_force(eps_a, 0.0, p) - element_force(eps_b, 0.0, p))
