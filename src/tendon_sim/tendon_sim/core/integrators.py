"""Fixed-step integration of models ``f(t, x, u, p) -> dx``."""
from __future__ import annotations

from typing import Callable

import numpy as np

Model = Callable[[float, np.ndarray, np.ndarray, object], np.ndarray]


def rk4(f: Model, t: float, x: np.ndarray, u: np.ndarray, p: object, dt: float,
        substeps: int = 1) -> np.ndarray:
    """Advance ``x`` by ``dt`` with classical Runge-Kutta, input ``u`` held (ZOH).

    Parameters
    ----------
    f : callable
        Model ``f(t, x, u, p)`` returning dx/dt, shape (n,).
    t : float
        Time at the start of the step [s].
    x : ndarray, shape (n,)
        State at ``t``.
    u : ndarray, shape (m,)
        Input held over the step.
    p : object
        Model parameters (a frozen dataclass).
    dt : float
        Step [s].
    substeps : int
        Equal RK4 sub-steps within ``dt``; pick them from the model's fastest mode
        (RK4 is stable for |lambda| h < 2.78 on the real axis).

    Returns
    -------
    ndarray, shape (n,)
        State at ``t + dt``.
    """
    h = dt / substeps
    for i in range(substeps):
        ti = t + i * h
        k1 = f(ti, x, u, p)
        k2 = f(ti + 0.5 * h, x + 0.5 * h * k1, u, p)
        k3 = f(ti + 0.5 * h, x + 0.5 * h * k2, u, p)
        k4 = f(ti + h, x + h * k3, u, p)
        x = x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return x
