"""The reference filter: (s + w)^n y = w^n r, sampled exactly."""
import math

import pytest

from ubhand_control.core.filters import ReferenceFilter


@pytest.mark.parametrize("order", [2, 4, 5])
def test_the_step_response_is_the_analytic_one_with_its_derivatives(order):
    """Unit step from rest: y(t) = 1 - exp(-w t) sum_{k<n} (w t)^k / k!, and
    y'(t) = w^n t^(n-1) exp(-w t) / (n-1)!."""
    w, dt = 40.0, 1e-3
    shaped = ReferenceFilter(order, w)
    shaped.update(0.0, dt)
    for k in range(1, 301):
        y = shaped.update(1.0, dt)
        t = k * dt
        expected = 1 - math.exp(-w * t) * sum((w * t) ** i / math.factorial(i)
                                             for i in range(order))
        rate = w ** order * t ** (order - 1) * math.exp(-w * t) / math.factorial(order - 1)
        assert y[0] == pytest.approx(expected, abs=1e-12)
        assert y[1] == pytest.approx(rate, abs=1e-9 * w)


def test_a_ramp_is_followed_with_a_lag_of_n_over_w():
    """Lag n/w, less half a period: each sample's set-point is held over the period
    that ends at it, a staircase half a period ahead of the ramp."""
    w, dt, order = 40.0, 1e-3, 4
    shaped = ReferenceFilter(order, w)
    for k in range(2000):
        y = shaped.update(0.5 * k * dt, dt)
    assert 0.5 * 1999 * dt - y[0] == pytest.approx(0.5 * (order / w - dt / 2), rel=1e-6)
    assert y[1] == pytest.approx(0.5, rel=1e-6) and abs(y[2]) < 1e-6


def test_a_bad_filter_is_refused():
    with pytest.raises(ValueError, match="order must be >= 1"):
        ReferenceFilter(0, 10.0)
