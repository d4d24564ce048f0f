"""Trajectory shapes: values, rates and file validation."""
import math

import numpy as np
import pytest

from ubhand_control.core.trajectory import trajectory_from_mapping
from ubhand_description.core.validation import ConfigError

DATA = {
    "initial": {"theta": 0.0, "stiffness": 60.0},
    "segments": [
        {"duration": 1.0, "theta": {"shape": "min_jerk", "to": 0.3}},
        {"duration": 1.0, "stiffness": {"shape": "step", "to": 160.0, "tau": 0.05}},
        {"duration": 2.0, "theta": {"shape": "sine", "amplitude": 0.1, "frequency": 1.0}},
    ],
}


def test_shapes_start_and_end_where_they_should():
    traj = trajectory_from_mapping(DATA, "t", ["theta", "stiffness"])
    assert traj.duration == 4.0
    values, rates = traj.sample(0.5)
    assert math.isclose(values[0], 0.15) and math.isclose(rates[0], 0.3 * 30 / 16)
    values, rates = traj.sample(1.05)                    # one tau into the filtered step
    assert math.isclose(values[1], 60.0 + 100.0 * (1 - 2 / math.e))
    values, _ = traj.sample(1.999999)
    assert math.isclose(values[1], 160.0, rel_tol=1e-6)
    values, rates = traj.sample(2.25)                    # a quarter of the sine period
    assert math.isclose(values[0], 0.4) and abs(rates[0]) < 1e-9
    values, rates = traj.sample(10.0)
    assert np.allclose(rates, 0.0) and math.isclose(values[0], 0.3, abs_tol=1e-9)


def test_rates_are_derivatives():
    traj = trajectory_from_mapping(DATA, "t")
    h = 1e-6
    for t in (0.3, 0.7, 1.02, 1.4, 2.1, 3.3):
        _, rate = traj.sample(t)
        numeric = (traj.sample(t + h)[0] - traj.sample(t - h)[0]) / (2 * h)
        assert np.allclose(rate, numeric, rtol=1e-5, atol=1e-6), t


@pytest.mark.parametrize("data, message", [
    ({"initial": {"theta": 0.0}, "segments": [{"duration": 1.0, "theta": {"shape": "jump"}}]},
     "'shape' must be one of"),
    ({"initial": {"theta": 0.0}, "segments": [{"duration": -1.0}]}, "out of range"),
    ({"initial": {"theta": 0.0}, "segments": [{"duration": 1.0, "phi": {"shape": "hold"}}]},
     "unknown key"),
    ({"initial": {"theta": 0.0},
      "segments": [{"duration": 1.0, "theta": {"shape": "step", "to": 1.0}}]},
     "required key 'tau'"),
    ({"segments": []}, "expected keys 'initial'"),
])
def test_bad_files_are_refused(data, message):
    with pytest.raises(ConfigError, match=message):
        trajectory_from_mapping(data, "t")


def test_the_consumer_channels_must_match():
    with pytest.raises(ConfigError, match="needs exactly"):
        trajectory_from_mapping(DATA, "t", ["stiffness", "theta"])
