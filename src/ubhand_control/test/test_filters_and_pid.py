"""State-variable filter (6.6)-(6.9) and the actuator PID (5.26) with (5.39)."""
import math

import numpy as np
import pytest

from ubhand_control.core.actuator_pid import ActuatorPid, ActuatorReference, PidGains
from ubhand_control.core.filters import StateVariableFilter


def test_filter_tracks_a_ramp_after_its_time_constant():
    f = StateVariableFilter(500.0, 1)
    dt, v = 1e-3, 0.8
    for k in range(50):
        zeta = f.update(np.array([v * k * dt]), dt)
    assert math.isclose(zeta[0], v, rel_tol=1e-6)


@pytest.mark.parametrize("omega", [20.0, 200.0, 500.0])
def test_filter_gain_is_d_omega_over_sqrt_omega2_plus_d2(omega):
    """|G(j w)| of eq. (6.9), sampled finely enough that the ZOH is negligible."""
    d, dt = 200.0, 1e-5
    f = StateVariableFilter(d, 1)
    t = np.arange(0, 0.5, dt)
    out = np.array([f.update(np.array([math.sin(omega * tk)]), dt)[0] for tk in t])
    amplitude = np.max(np.abs(out[t > 0.3]))
    assert math.isclose(amplitude, d * omega / math.hypot(omega, d), rel_tol=0.01)


def gains(**changes):
    values = dict(kp=20.0, ki=0.0, kd=0.05, derivative_time=0.002, torque_limit=1.0,
                  compensation="setpoint")
    values.update(changes)
    return PidGains(**values)


def test_setpoint_compensation_holds_the_element_torque_at_the_setpoint():
    """At rest on the set-point, eq. (5.39) makes the PD output the static element
    torque, so the motor stays where the inverse model put it (5.35)."""
    pid = ActuatorPid(gains(), 2)
    ref = ActuatorReference(np.array([0.1, 0.2]), np.zeros(2), np.array([0.05, 0.02]))
    for _ in range(5):
        torque = pid.update(np.array([0.1, 0.2]), ref, 1e-3)
    assert np.allclose(torque, [0.05, 0.02], atol=1e-12)
    plain = ActuatorPid(gains(compensation="none"), 2)
    assert np.allclose(plain.update(np.array([0.1, 0.2]), ref, 1e-3), 0.0)


def test_output_saturates_and_the_integral_does_not_wind_up():
    pid = ActuatorPid(gains(ki=50.0, compensation="none"), 1)
    ref = ActuatorReference(np.array([10.0]), np.zeros(1), np.zeros(1))
    for _ in range(1000):
        torque = pid.update(np.array([0.0]), ref, 1e-3)
    assert torque[0] == 1.0
    assert pid._integral[0] == 0.0
    ref_back = ActuatorReference(np.array([0.0]), np.zeros(1), np.zeros(1))
    assert abs(pid.update(np.array([0.0]), ref_back, 1e-3)[0]) < 1e-12


def test_integral_with_setpoint_compensation_is_refused():
    with pytest.raises(ValueError, match="assumes ki = 0"):
        gains(ki=1.0)
