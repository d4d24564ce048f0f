"""Only the bound supervisor's verdicts count; a verdict enables only on its rising edge."""
import pytest

from node_support.core.verdicts import (SupervisorBinding, new_token, parse_verdict,
                                        verdict_frame)

SUPERVISOR, STRANGER = new_token(), new_token()


def test_a_verdict_round_trips_and_anything_else_is_not_one():
    assert parse_verdict(verdict_frame(True, SUPERVISOR)) == (True, SUPERVISOR)
    assert parse_verdict(verdict_frame(False, SUPERVISOR)) == (False, SUPERVISOR)
    for frame in ("enabled", "disabled", "", "enabled  ", "on " + SUPERVISOR,
                  f"enabled {SUPERVISOR} extra"):
        assert parse_verdict(frame) is None, frame
    assert SUPERVISOR != STRANGER and len(SUPERVISOR) == 16


def test_the_first_token_binds_and_another_is_refused_while_it_speaks():
    binding = SupervisorBinding(rebind_after=0.05)
    assert binding.hear(verdict_frame(False, SUPERVISOR), 0.0).accepted
    refused = binding.hear(verdict_frame(True, STRANGER), 0.01)
    assert not refused.accepted and STRANGER in refused.reason and SUPERVISOR in refused.reason
    assert not binding.hear("enabled", 0.02).accepted          # the old, tokenless form
    assert binding.refused == 2 and binding.token == SUPERVISOR


def test_another_supervisor_is_obeyed_only_once_the_bound_one_is_silent():
    binding = SupervisorBinding(rebind_after=0.05)
    binding.hear(verdict_frame(True, SUPERVISOR), 0.0)
    assert not binding.hear(verdict_frame(False, STRANGER), 0.05).accepted
    heard = binding.hear(verdict_frame(True, STRANGER), 0.101)   # 101 ms after the last
    assert heard.accepted and heard.rising and binding.token == STRANGER


def test_only_a_rising_verdict_may_switch_the_outputs_on():
    binding = SupervisorBinding(rebind_after=1.0)
    first = binding.hear(verdict_frame(True, SUPERVISOR), 0.0)
    assert first.rising                       # first heard: the supervisor already enabled
    again = binding.hear(verdict_frame(True, SUPERVISOR), 0.01)
    assert again.accepted and again.enabled and not again.rising
    assert not binding.hear(verdict_frame(False, SUPERVISOR), 0.02).rising
    assert binding.hear(verdict_frame(True, SUPERVISOR), 0.03).rising


def test_rebind_after_must_be_positive():
    with pytest.raises(ValueError, match="rebind_after"):
        SupervisorBinding(0.0)
