"""The supervisor's per-device signal checks, on messages built by hand."""
import math

import pytest

from supervisor.core.limits import (DlrLimits, HandLimits, Message, PendulumLimits,
                                    StuckReadings)
from ubhand_description.core.dlr_joint import load_dlr_joint
from ubhand_description.core.ub_hand import load_hand, tendon_displacement

DLR = load_dlr_joint()
HAND = load_hand()


def _dlr_states(theta, alpha, beta):
    return Message(("theta", "alpha", "beta"), (theta, alpha, beta), (), ())


def test_a_dlr_element_is_slack_only_when_it_stays_slack_after_it_was_engaged():
    limits = DlrLimits(DLR, 1.0, slack_time=0.1, stuck=StuckReadings(0.1, 0.1))
    assert limits.violation("motor_states", _dlr_states(0.05, 0.0, 0.0), 0.0) == ""  # never engaged
    assert limits.violation("motor_states", _dlr_states(0.0, 0.3, 0.3), 0.01) == ""   # engaged
    assert limits.violation("motor_states", _dlr_states(0.05, 0.3, 0.0), 0.02) == ""  # dips
    assert limits.violation("motor_states", _dlr_states(0.0, 0.3, 0.3), 0.03) == ""   # back
    assert limits.violation("motor_states", _dlr_states(0.05, 0.3, 0.0), 0.04) == ""
    reason = limits.violation("motor_states", _dlr_states(0.05, 0.3, 0.0), 0.14)
    assert "element beta slack" in reason and "100 ms" in reason


@pytest.mark.parametrize("stream, msg, words", [
    ("setpoint", Message(("theta", "stiffness"), (0.1,), (), ()), "1 values for 2 names"),
    ("setpoint", Message(("theta", "stiffness"), (math.nan, 1.0), (), ()), "non-finite"),
    ("setpoint", Message(("theta", "stiffness"), (0.1, 400.0), (), ()), "stiffness set-point"),
    ("motor_states", Message(("theta",), (2.0,), (), ()), "beyond"),
    ("motor_command", Message(("alpha", "beta"), (), (), (0.5, 1.5)), "beta command"),
])
def test_dlr_messages_out_of_bounds_are_named(stream, msg, words):
    assert words in DlrLimits(DLR, 1.0, 0.1, StuckReadings(0.1, 0.1)).violation(stream, msg, 0.0)


def test_hand_tension_angle_and_slack_checks():
    limits = HandLimits(HAND, 0.42, slack_tension=0.1, slack_time=0.1, angle_margin=0.3,
                        stuck=StuckReadings(0.1, 0.042), engage_time=0.5)
    name = "index_medial_tendon"
    tendon = [t for t in HAND.tendons if t.name == name][0]
    closed = float(tendon_displacement(math.pi / 2, tendon.r, tendon.d, tendon.theta0,
                                       tendon.h0)) / HAND.actuation["pulley_radius"]
    ok = Message((name,), (closed,), (), (20.0,))
    assert limits.violation("motor_states", ok, 0.0) == ""
    assert "beyond 70 N" in limits.violation("motor_states", Message((name,), (1.0,), (), (71.0,)),
                                             0.0)
    assert "outside" in limits.violation("motor_states",
                                         Message((name,), (closed + 1.0,), (), (5.0,)), 0.0)
    # Slack counts only while at least ten times slack_tension is asked, and, for a
    # tendon that has been taut (the 20 N above), only after slack_time.
    slack = Message((name,), (1.0,), (), (0.0,))
    assert limits.violation("motor_states", slack, 0.0) == ""
    limits.violation("actuator_setpoint", Message((name,), (1.0,), (0.0,), (5.0,)), 0.0)
    assert limits.violation("motor_states", slack, 0.01) == ""
    assert limits.violation("motor_states", slack, 0.109) == ""
    assert "slack" in limits.violation("motor_states", slack, 0.11)
    assert "beyond" in limits.violation("motor_command", Message((name,), (), (), (0.5,)), 0.0)


def test_slack_is_judged_only_while_the_motors_are_driven():
    """With the outputs off the safe state lets a tendon go slack: no fault then. Once
    they are enabled a tendon that has not been taut since has engage_time to become
    so (the loop hears the enable later and winds in the slack); one that was taut and
    goes slack again has slack_time."""
    limits = HandLimits(HAND, 0.42, slack_tension=0.1, slack_time=0.1, angle_margin=0.3,
                        stuck=StuckReadings(0.1, 0.042), engage_time=0.5)
    name = "index_medial_tendon"
    limits.violation("actuator_setpoint", Message((name,), (1.0,), (0.0,), (5.0,)), 0.0)
    slack = Message((name,), (1.0,), (), (0.0,))
    taut = Message((name,), (1.0,), (), (5.0,))
    limits.violation("motor_states", taut, 0.0)          # taut before the outputs went off
    for t in (0.0, 0.1, 0.2, 0.3):
        assert limits.violation("motor_states", slack, t, driving=False) == ""
    # Enabled at 0.31: still slack at 0.41 and 0.80 is within engage_time...
    for t in (0.31, 0.41, 0.80):
        assert limits.violation("motor_states", slack, t) == ""
    reason = limits.violation("motor_states", slack, 0.811)
    assert "slack" in reason and "not taut since the outputs were enabled" in reason
    # ...and a tendon taut after the enable is held to slack_time again.
    limits.violation("motor_states", slack, 0.9, driving=False)
    assert limits.violation("motor_states", taut, 1.0) == ""
    assert limits.violation("motor_states", slack, 1.01) == ""
    assert limits.violation("motor_states", slack, 1.10) == ""
    reason = limits.violation("motor_states", slack, 1.111)
    assert "slack" in reason and "not taut" not in reason


def _alpha(value):
    return Message(("theta", "alpha", "beta"), (0.0, value, 0.3), (), ())


def test_a_stuck_motor_encoder_is_a_fault_only_while_its_command_swings():
    limits = DlrLimits(DLR, 1.0, slack_time=0.1, stuck=StuckReadings(0.1, 0.1))
    command = lambda tau, t: limits.violation(  # noqa: E731
        "motor_command", Message(("alpha", "beta"), (), (), (tau, 0.1)), t)
    # A motor at rest under a steady command may keep one count for ever.
    for k in range(300):
        command(0.1, 1e-3 * k)
        assert limits.violation("motor_states", _alpha(0.3), 1e-3 * k) == ""
    # Its command now swings by 0.2 N m (past the 0.1 N m span at 350 ms) and the
    # reading does not move: stuck once it has kept its value 100 ms after that.
    first = None
    for k in range(300, 500):
        command(0.1 + 0.2 * min(k - 300, 100) / 100, 1e-3 * k)
        reason = limits.violation("motor_states", _alpha(0.3), 1e-3 * k)
        if reason and first is None:
            first = 1e-3 * k
            assert "alpha encoder stuck at 0.30000 rad" in reason
    assert 0.45 <= first <= 0.452


def test_a_moving_encoder_under_a_swinging_command_is_fine():
    limits = DlrLimits(DLR, 1.0, slack_time=0.1, stuck=StuckReadings(0.1, 0.1))
    for k in range(400):
        limits.violation("motor_command",
                         Message(("alpha", "beta"), (), (), (0.5 * (k % 2), 0.1)), 1e-3 * k)
        count = 2 * math.pi / 16384
        reading = 0.3 + count * (k // 50)        # one count every 50 ms
        assert limits.violation("motor_states", _alpha(reading), 1e-3 * k) == ""


def _pendulum_states(alpha, theta):
    return Message(("alpha", "theta"), (alpha, theta), (), ())


def test_the_pendulum_arm_range_holds_and_the_pendulum_range_only_when_set():
    swing_up = PendulumLimits(10.0, arm_range=5.0, pendulum_range=0.0)
    assert swing_up.violation("motor_states", _pendulum_states(3.9, math.pi), 0.0) == ""
    assert "arm alpha = 5.1000 rad beyond" in swing_up.violation(
        "motor_states", _pendulum_states(5.1, 0.0), 0.0)
    assert "v command" in swing_up.violation(
        "motor_command", Message(("v",), (), (), (10.5,)), 0.0)
    balance = PendulumLimits(10.0, arm_range=5.0, pendulum_range=math.pi / 2)
    assert balance.violation("motor_states", _pendulum_states(0.0, 1.5), 0.0) == ""
    assert "pendulum theta" in balance.violation("motor_states", _pendulum_states(0.0, -1.6),
                                                 0.0)
