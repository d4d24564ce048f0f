"""Integration of models ``f(t, x, u, p) -> dx``: fixed-step RK4, RK4 with step doubling
inside a per-period budget (thesis 7.2, Fig. 7.2) for a Python model or around a compiled
model's RK4 run, and per-period execution statistics."""
from __future__ import annotations

from dataclasses import dataclass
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


@dataclass(frozen=True)
class StepReport:
    """How one period was integrated by :func:`rk4_step_doubling`.

    Attributes
    ----------
    substeps : int
        RK4 steps of the solution returned.
    error : float
        Its error estimate, in units of the tolerance (<= 1: within it).
    converged : bool
        Whether the tolerance was met.
    budget_spent : bool
        Whether refining stopped because the period's budget ran out (Fig. 7.2).
    """

    substeps: int
    error: float
    converged: bool
    budget_spent: bool


def rk4_step_doubling(f: Model, t: float, x: np.ndarray, u: np.ndarray, p: object, dt: float,
                      rtol: float = 1e-6, atol: float = 1e-9, substeps: int = 1,
                      max_refinements: int = 10,
                      budget_spent: Callable[[], bool] | None = None
                      ) -> tuple[np.ndarray, StepReport]:
    """One period ``dt`` by RK4 with step doubling (thesis 7.2, Fig. 7.2), within a budget.

    The period is integrated with ``substeps`` and with twice as many RK4 steps; their
    difference, divided by 15 (RK4 is fourth order: the finer solution's error is
    about (fine - coarse) / (2^4 - 1)), is the error estimate, weighted per state by
    ``atol + rtol |x|``. While it exceeds 1 the steps are halved again. Refining stops
    when the estimate is within the tolerance, after ``max_refinements``, or as soon as
    ``budget_spent()`` says the period's execution budget is used up (the caller's
    clock: nothing here reads one); the finest solution so far is returned.

    Returns
    -------
    x : ndarray, shape (n,)
        State at ``t + dt``.
    report : StepReport
    """
    return step_doubling(lambda steps: rk4(f, t, x, u, p, dt, steps), substeps, rtol, atol,
                         max_refinements, budget_spent)


def step_doubling(advance: Callable[[int], np.ndarray], substeps: int = 1,
                  rtol: float = 1e-6, atol: float = 1e-9, max_refinements: int = 10,
                  budget_spent: Callable[[], bool] | None = None
                  ) -> tuple[np.ndarray, StepReport]:
    """Step doubling (see :func:`rk4_step_doubling`) around any fourth-order integrator:
    ``advance(steps)`` is the state at the end of the period integrated in ``steps``
    equal steps (a compiled model's RK4 run, as the plant node uses it)."""
    coarse = advance(substeps)
    error = float("inf")
    for _ in range(max_refinements):
        if budget_spent is not None and budget_spent():
            return coarse, StepReport(substeps, error, False, True)
        fine = advance(2 * substeps)
        scale = atol + rtol * np.abs(fine)
        error = float(np.max(np.abs(fine - coarse) / 15.0 / scale))
        coarse, substeps = fine, 2 * substeps
        if error <= 1.0:
            return fine, StepReport(substeps, error, True, False)
    return coarse, StepReport(substeps, error, False, False)


class StepDoublingStats:
    """What step doubling did over a plant's periods: how many, how many missed the
    tolerance, how many stopped on the budget, and the most steps one period took."""

    def __init__(self):
        self.periods = 0
        self.unconverged = 0
        self.budget_spent = 0
        self.max_substeps = 0

    def add(self, report: StepReport) -> None:
        self.periods += 1
        self.unconverged += not report.converged
        self.budget_spent += report.budget_spent
        self.max_substeps = max(self.max_substeps, report.substeps)


class ExecutionStats:
    """Per-period execution times, as 7.4.3 reports them: mean, min, max, p99 [s].

    The caller times each period (nothing here reads a clock) and :meth:`add`s it; the
    last ``window`` periods are kept for the percentile.
    """

    def __init__(self, window: int = 10000):
        self._samples = np.zeros(window)
        self._count = 0
        self._sum = 0.0
        self._min = float("inf")
        self._max = 0.0

    def add(self, seconds: float) -> None:
        self._samples[self._count % len(self._samples)] = seconds
        self._count += 1
        self._sum += seconds
        self._min = min(self._min, seconds)
        self._max = max(self._max, seconds)

    @property
    def count(self) -> int:
        return self._count

    def summary(self) -> dict[str, float]:
        """``mean``, ``min``, ``max``, ``p99`` [s] over every period added (p99 over the
        window); zeros before the first."""
        if self._count == 0:
            return {"mean": 0.0, "min": 0.0, "max": 0.0, "p99": 0.0}
        kept = self._samples[:min(self._count, len(self._samples))]
        return {"mean": self._sum / self._count, "min": self._min, "max": self._max,
                "p99": float(np.percentile(kept, 99))}
