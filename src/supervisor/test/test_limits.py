"""The supervisor's per-device signal checks, on messages built by hand."""
import math

import pytest

from supervisor.core.limits import DlrLimits, HandLimits, Message
from ubhand_description.core.dlr_joint import load_dlr_joint
from ubhand_description.core.ub_hand import load_hand, tendon_displacement

DLR = load_dlr_joint()
HAND = load_hand()


def _dlr_states(theta, alpha, beta):
    return Message(("theta", "alpha", "beta"), (theta, alpha, beta), (), ())


def test_a_dlr_element_is_slack_only_when_it_stays_slack_after_it_was_engaged():
    limits = DlrLimits(DLR, 1.0, slack_time=0.1)
    assert limits.violation("joint_states", _dlr_states(0.05, 0.0, 0.0), 0.0) == ""  # never engaged
    assert limits.violation("joint_states", _dlr_states(0.0, 0.3, 0.3), 0.01) == ""   # engaged
    assert limits.violation("joint_states", _dlr_states(0.05, 0.3, 0.0), 0.02) == ""  # dips
    assert limits.violation("joint_states", _dlr_states(0.0, 0.3, 0.3), 0.03) == ""   # back
    assert limits.violation("joint_states", _dlr_states(0.05, 0.3, 0.0), 0.04) == ""
    reason = limits.violation("joint_states", _dlr_states(0.05, 0.3, 0.0), 0.14)
    assert "element beta slack" in reason and "100 ms" in reason


@pytest.mark.parametrize("stream, msg, words", [
    ("setpoint", Message(("theta", "stiffness"), (0.1,), (), ()), "1 values for 2 names"),
    ("setpoint", Message(("theta", "stiffness"), (math.nan, 1.0), (), ()), "non-finite"),
    ("setpoint", Message(("theta", "stiffness"), (0.1, 400.0), (), ()), "stiffness set-point"),
    ("joint_states", Message(("theta",), (2.0,), (), ()), "beyond"),
    ("motor_command", Message(("alpha", "beta"), (), (), (0.5, 1.5)), "beta command"),
])
def test_dlr_messages_out_of_bounds_are_named(stream, msg, words):
    assert words in DlrLimits(DLR, 1.0, 0.1).violation(stream, msg, 0.0)


def test_hand_tension_angle_and_slack_checks():
    limits = HandLimits(HAND, 0.42, slack_tension=0.1, slack_time=0.1, angle_margin=0.3)
    name = "index_medial_tendon"
    tendon = [t for t in HAND.tendons if t.name == name][0]
    closed = float(tendon_displacement(math.pi / 2, tendon.r, tendon.d, tendon.theta0,
                                       tendon.h0)) / HAND.actuation["pulley_radius"]
    ok = Message((name,), (closed,), (), (20.0,))
    assert limits.violation("joint_states", ok, 0.0) == ""
    assert "beyond 70 N" in limits.violation("joint_states", Message((name,), (1.0,), (), (71.0,)),
                                             0.0)
    assert "outside" in limits.violation("joint_states",
                                         Message((name,), (closed + 1.0,), (), (5.0,)), 0.0)
    # Slack counts only while at least ten times slack_tension is asked, and only after
    # slack_time.
    slack = Message((name,), (1.0,), (), (0.0,))
    assert limits.violation("joint_states", slack, 0.0) == ""
    limits.violation("actuator_setpoint", Message((name,), (1.0,), (0.0,), (5.0,)), 0.0)
    assert limits.violation("joint_states", slack, 0.01) == ""
    assert "slack" in limits.violation("joint_states", slack, 0.11)
    assert "beyond" in limits.violation("motor_command", Message((name,), (), (), (0.5,)), 0.0)
