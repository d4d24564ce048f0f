"""Loop timing statistics and watched waits, on hand-made times."""
import math

import numpy as np
import pytest

from node_support.core.timing import LoopTiming, WatchedWait


def test_latency_period_error_and_late_share():
    timing = LoopTiming(period=0.001, window=100)
    # 100 cycles 1 ms apart, each done 0.2 ms after its moment; every 10th 1.5 ms after.
    for k in range(100):
        served = 1e-3 * k
        latency = 1.5e-3 if k % 10 == 9 else 0.2e-3
        timing.cycle(served + latency, served)
    summary = timing.summary()
    assert summary["latency_p50_us"] == pytest.approx(200.0)
    assert summary["late_share"] == pytest.approx(0.10)
    # A late cycle stretches its period by 1.3 ms and shortens the next by as much.
    assert summary["period_error_p99_us"] == pytest.approx(1300.0, rel=0.01)
    assert timing.cycles == 100 and timing.late == 10


def test_the_window_forgets_old_cycles():
    timing = LoopTiming(period=0.001, window=10)
    for k in range(10):
        timing.cycle(1e-3 * k + 5e-3, 1e-3 * k)            # all late
    for k in range(10, 20):
        timing.cycle(1e-3 * k + 1e-4, 1e-3 * k)            # all on time
    assert timing.summary()["late_share"] == 0.0
    assert timing.late == 10                               # the total is kept
    assert np.isfinite(list(timing.summary().values())).all()


def test_a_late_period_runs_at_once_on_its_grid_and_a_missed_one_starts_a_new_grid():
    """On time, the grid's next deadline (no drift); a period whose work ran past the next
    deadline by less than a period runs at once and keeps the grid (a late sample, not a
    lost one); further behind, the grid restarts now (no burst of catch-up periods)."""
    from node_support import next_deadline

    period = 1e-3
    assert next_deadline(5.0, 5.0 + 0.2e-3, period) == 5.0 + period
    assert next_deadline(5.0, 5.0 + 0.9e-3, period) == 5.0 + period
    assert next_deadline(5.0, 5.0 + 1.7e-3, period) == 5.0 + period      # due: at once
    assert next_deadline(5.0, 5.0 + 2.0e-3, period) == 5.0 + period
    assert next_deadline(5.0, 5.0 + 3.5e-3, period) == 5.0 + 3.5e-3


def test_the_percentiles_of_a_sorted_window_are_numpys():
    from node_support.core.timing import percentiles

    rng = np.random.default_rng(3)
    for size in (1, 2, 7, 1000):
        values = np.sort(rng.exponential(1e-4, size))
        assert percentiles(values, (0.0, 50.0, 99.0, 99.9, 100.0)) == pytest.approx(
            np.percentile(values, [0.0, 50.0, 99.0, 99.9, 100.0]), rel=1e-12, abs=0.0)


def test_a_watched_wait_counts_a_late_check_as_two_check_periods_at_most():
    wait = WatchedWait(0.05)
    wait.restart(10.0)
    assert wait.check(10.05) == pytest.approx(0.05)
    # Held up 3 s (the guard's process kept from running): 0.1 s of it counts.
    assert wait.check(13.05) == pytest.approx(0.15)
    assert wait.check(13.10) == pytest.approx(0.20)
    wait.restart(13.12)
    assert wait.check(13.17) == pytest.approx(0.05)


def test_a_wait_over_from_the_start_is_over_at_the_first_check():
    assert WatchedWait(0.05, math.inf).check(1.0) == math.inf
