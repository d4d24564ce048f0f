"""RK4's order, step doubling to a tolerance, the per-period budget, execution stats."""
import math

import numpy as np
import pytest

from ubhand_description.models import pendulum
from ubhand_description.models.integrators import ExecutionStats, rk4, rk4_step_doubling


def decay(t, x, u, p):
    return -x


def test_rk4_is_fourth_order():
    errors = [abs(rk4(decay, 0.0, np.array([1.0]), np.zeros(0), None, 1.0, n)[0] - math.exp(-1))
              for n in (16, 32)]
    assert 14.0 < errors[0] / errors[1] < 17.0            # 2^4 = 16


def test_step_doubling_meets_its_tolerance_on_the_swinging_pendulum():
    p = pendulum.PendulumParams()
    x0, u = np.array([0.0, 2.5, 3.0, -8.0]), np.array([3.0])
    reference = rk4(pendulum.f, 0.0, x0, u, p, 1e-3, 1024)
    for rtol in (1e-4, 1e-8):
        x, report = rk4_step_doubling(pendulum.f, 0.0, x0, u, p, 1e-3, rtol=rtol, atol=1e-12)
        assert report.converged and not report.budget_spent and report.error <= 1.0
        assert np.all(np.abs(x - reference) <= 2 * rtol * np.abs(reference) + 1e-10)
    assert rk4_step_doubling(pendulum.f, 0.0, x0, u, p, 1e-3, rtol=1e-10, atol=1e-14)[
        1].substeps > rk4_step_doubling(pendulum.f, 0.0, x0, u, p, 1e-3, rtol=1e-4)[1].substeps


def test_a_spent_budget_returns_the_finest_solution_so_far_and_says_so():
    calls = []

    def budget_spent():
        calls.append(None)
        return len(calls) > 2                              # two refinements, then out

    x, report = rk4_step_doubling(decay, 0.0, np.array([1.0]), np.zeros(0), None, 1.0,
                                  rtol=1e-15, atol=1e-300, budget_spent=budget_spent)
    assert report.budget_spent and not report.converged and report.substeps == 4
    assert x[0] == pytest.approx(math.exp(-1), rel=1e-4)


def test_execution_stats_report_mean_min_max_and_p99():
    stats = ExecutionStats(window=1000)
    samples = np.linspace(1e-6, 100e-6, 100)
    for s in samples:
        stats.add(float(s))
    summary = stats.summary()
    assert summary["mean"] == pytest.approx(samples.mean())
    assert summary["min"] == pytest.approx(1e-6) and summary["max"] == pytest.approx(100e-6)
    assert summary["p99"] == pytest.approx(np.percentile(samples, 99))
    assert ExecutionStats().summary()["p99"] == 0.0
