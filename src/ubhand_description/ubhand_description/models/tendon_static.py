"""Static model of a tendon in a sheath, eq. (3.1)-(3.7) (Coulomb friction).

A tendon of length L in a sheath of constant radius R (bending angle gamma = L/R), preload
T_0, input tension T_in moving in one direction (pulling, s = +1, or releasing, s = -1)::

    dT/dx = -(mu / R) s T                                   (3.2)
    T(x)  = T_in exp(-(mu / R) s x)   for x < L_1,   T_0 beyond    (3.4)
    L_1   = (R / mu) s ln(T_in / T_0), clipped to [0, L]  (where T has come down/up to T_0)
    delta(x) = rho (integral_0^x T - T_0 x),   rho = 1/(E A)   (3.5)-(3.6)

Once L_1 = L, every change of T_in reaches the output with the ratio of eq. (3.7):
dT_out/dT_in = exp(-nu) pulling, exp(+nu) releasing, nu = mu L / R = mu gamma.
"""
from __future__ import annotations

import math

import numpy as np


def transmission_ratio(mu: float, bending_angle: float, pulling: bool) -> float:
    """dT_out/dT_in of eq. (3.7): exp(-nu) pulling, exp(+nu) releasing."""
    nu = mu * bending_angle
    return math.exp(-nu) if pulling else math.exp(nu)


def propagation_length(t_in: float, t_0: float, mu: float, radius: float, length: float) -> float:
    """L_1 [m]: how far along the tendon the change from the preload has travelled.

    Pulling when t_in > t_0, releasing when t_in < t_0 (both tensions > 0 [N]).
    """
    if t_in <= 0 or t_0 <= 0:
        raise ValueError("tensions must be > 0 (a slack tendon has no static solution)")
    return min(length, radius / mu * abs(math.log(t_in / t_0)))


def tension_profile(x: np.ndarray, t_in: float, t_0: float, mu: float, radius: float,
                    length: float) -> np.ndarray:
    """T(x) [N] of eq. (3.4) at positions ``x`` [m] along the tendon (0 = input end).

    One formula covers both branches: beyond L_1 the exponential has reached T_0.
    """
    s = 1.0 if t_in >= t_0 else -1.0
    l_1 = propagation_length(t_in, t_0, mu, radius, length)
    return t_in * np.exp(-mu / radius * s * np.minimum(np.asarray(x, dtype=float), l_1))


def output_tension(t_in: float, t_0: float, mu: float, radius: float, length: float) -> float:
    """T(L) [N]: the preload until the change has travelled the whole tendon."""
    return float(tension_profile(length, t_in, t_0, mu, radius, length))


def elongation(x: np.ndarray, t_in: float, t_0: float, mu: float, radius: float,
               length: float, compliance: float) -> np.ndarray:
    """delta(x) [m] of eq. (3.5)-(3.6): stretch of [0, x] beyond the preload's,
    ``compliance`` = rho = 1/(E A) [1/N]."""
    x = np.asarray(x, dtype=float)
    s = 1.0 if t_in >= t_0 else -1.0
    l_1 = propagation_length(t_in, t_0, mu, radius, length)
    reach = np.minimum(x, l_1)
    integral = t_in * radius / (mu * s) * (1.0 - np.exp(-mu / radius * s * reach))
    return compliance * (integral - t_0 * reach)
