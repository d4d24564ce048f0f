"""Reading a JointState that names only some joints (a multiplexed cycle, a set-point
for a few joints)."""
import math

from sensor_msgs.msg import JointState

from node_support import read_partial_joint_state

NAMES = ["a", "b", "c"]


def test_present_names_are_read_and_the_others_are_zero_and_absent():
    msg = JointState(name=["c", "x", "a"], position=[3.0, 9.0, 1.0], effort=[30.0, 90.0, 10.0])
    state, reason = read_partial_joint_state(msg, NAMES, ("position", "effort"))
    assert reason == "" and list(state.present) == [True, False, True]
    assert list(state.values["position"]) == [1.0, 0.0, 3.0]
    assert list(state.values["effort"]) == [10.0, 0.0, 30.0]
    assert state.unknown == ["x"]


def test_an_optional_field_may_be_empty():
    state, _ = read_partial_joint_state(JointState(name=["b"], position=[2.0]), NAMES,
                                        ("position", "velocity"), optional=("velocity",))
    assert list(state.values["velocity"]) == [0.0, 0.0, 0.0]


def test_repeated_names_wrong_lengths_and_non_finite_values_are_refused():
    cases = [(JointState(name=["a", "a"], position=[1.0, 2.0]), "repeat"),
             (JointState(name=["a", "b"], position=[1.0]), "1 values for 2 names"),
             (JointState(name=["a", "x"], position=[1.0, math.nan]), "non-finite")]
    for msg, words in cases:
        state, reason = read_partial_joint_state(msg, NAMES, ("position",))
        assert state is None and words in reason
