"""The output guard alone: one write per sample, the safe state whenever the supervisor
has not enabled the outputs, commands have gone stale or its heartbeat is silent."""
import pytest

from daq_bridge.core.output_guard import OutputGuard, Write

PERIOD = 1e-3


def enabled_guard(**kwargs) -> OutputGuard:
    guard = OutputGuard(**kwargs)
    guard.enable(True, now=0.0)
    return guard


def test_a_disabled_guard_writes_the_safe_state_at_once_before_any_controller_answered():
    guard = OutputGuard(require_enable=True)
    verdict = guard.sample(0.001)
    assert verdict.accepted and verdict.write is Write.SAFE
    # That sample is answered: its late command is not written a second time.
    assert guard.command(0.001) is Write.NOTHING


def test_once_a_controller_answers_a_disabled_guard_waits_and_writes_the_safe_state():
    guard = OutputGuard(require_enable=True)
    guard.sample(0.001)
    guard.command(0.001)
    assert guard.sample(0.002).write is Write.NOTHING
    assert guard.command(0.002) is Write.SAFE


def test_enabled_it_writes_each_samples_command_once():
    guard = enabled_guard()
    for k in range(1, 6):
        assert guard.sample(k * PERIOD).write is Write.NOTHING
        assert guard.command(k * PERIOD) is Write.COMMAND
        assert guard.command(k * PERIOD) is Write.NOTHING       # a duplicate
    assert guard.counters["samples"] == 5 and guard.counters["missed_commands"] == 0


def test_a_command_for_an_older_sample_is_late_and_the_sample_counts_as_missed():
    guard = enabled_guard()
    guard.sample(0.001)
    guard.sample(0.002)
    assert guard.command(0.001) is Write.NOTHING
    assert guard.counters["late_commands"] == 1
    guard.sample(0.003)
    assert guard.counters["missed_commands"] == 2


def test_commands_older_than_the_timeout_give_the_safe_state():
    guard = enabled_guard(command_timeout=0.0045)
    guard.sample(0.001)
    guard.command(0.001)
    # Samples keep coming, the controller is silent: safe once 4.5 ms have passed.
    writes = [guard.sample(0.001 + k * PERIOD).write for k in range(1, 8)]
    assert writes[:4] == [Write.NOTHING] * 4
    assert writes[4:] == [Write.SAFE] * 3
    assert guard.counters["stale_commands"] == 3


def test_a_silent_heartbeat_disables_until_the_next_enable():
    guard = enabled_guard(heartbeat_timeout=0.05)
    guard.heartbeat(0.010)
    for k in range(1, 60):
        verdict = guard.sample(k * PERIOD)
        guard.command(k * PERIOD)
        assert verdict.supervisor_silent is None
    verdict = guard.sample(0.0605)
    assert verdict.supervisor_silent == pytest.approx(0.0505)
    assert not guard.enabled and guard.counters["heartbeat_timeouts"] == 1
    assert guard.command(0.0605) is Write.SAFE
    guard.heartbeat(0.061)                     # a beat alone does not re-enable
    guard.sample(0.062)
    assert guard.command(0.062) is Write.SAFE
    guard.enable(True, now=0.062)
    guard.sample(0.063)
    assert guard.command(0.063) is Write.COMMAND


def test_without_require_enable_the_heartbeat_is_not_watched():
    guard = OutputGuard(require_enable=False, heartbeat_timeout=0.05)
    assert guard.enabled
    guard.sample(1.0)
    assert guard.command(1.0) is Write.COMMAND


def test_disabling_while_a_sample_waits_writes_the_safe_state_at_once():
    guard = enabled_guard()
    guard.sample(0.001)
    assert guard.enable(False, now=0.001) is Write.SAFE
    assert guard.command(0.001) is Write.NOTHING


def test_in_lockstep_a_sample_offered_again_is_dropped_not_answered_twice():
    guard = enabled_guard(drop_repeated=True)
    assert guard.sample(0.001, board_time=0.001).accepted
    assert not guard.sample(0.001, board_time=0.001).accepted
    assert guard.counters["repeated_samples"] == 1 and guard.counters["samples"] == 1
    # Without a board clock nothing is compared.
    assert guard.sample(0.0015).accepted


def gated_guard() -> OutputGuard:
    return OutputGuard(require_enable=True, drop_repeated=True, gate_on_verdicts=True)


def test_gated_a_sample_is_written_once_both_its_command_and_its_verdict_have_come():
    for verdict_first in (False, True):
        guard = gated_guard()
        assert guard.sample(0.001, board_time=0.001).write is Write.NOTHING
        if verdict_first:
            assert guard.verdict(0.001, enabled=True) is Write.NOTHING
            assert guard.command(0.001) is Write.COMMAND
        else:
            assert guard.command(0.001) is Write.NOTHING
            assert guard.verdict(0.001, enabled=True) is Write.COMMAND
        assert guard.command(0.001) is Write.NOTHING                 # once


def test_gated_a_disabled_verdict_writes_the_safe_state_without_the_command():
    guard = gated_guard()
    guard.sample(0.001, board_time=0.001)
    assert guard.verdict(0.001, enabled=False) is Write.SAFE
    assert guard.command(0.001) is Write.NOTHING


def test_gated_the_enable_signal_and_sample_time_timeouts_decide_nothing():
    guard = OutputGuard(require_enable=True, command_timeout=0.001, heartbeat_timeout=0.002,
                        gate_on_verdicts=True)
    guard.enable(True, now=0.0)                  # anyone's enable: not a verdict
    assert not guard.enabled
    for k in range(1, 20):                       # no command, no heartbeat, for 19 ms
        assert guard.sample(k * PERIOD).write is Write.NOTHING
    assert guard.counters["stale_commands"] == guard.counters["heartbeat_timeouts"] == 0


def test_gated_a_lost_supervisor_leaves_the_safe_state_until_its_next_verdict():
    guard = gated_guard()
    guard.sample(0.001, board_time=0.001)
    guard.verdict(0.001, enabled=True)
    guard.command(0.001)
    guard.sample(0.002, board_time=0.002)
    guard.command(0.002)
    assert guard.waiting_for_verdict()
    assert guard.supervisor_lost() is Write.SAFE
    assert guard.sample(0.003, board_time=0.003).write is Write.SAFE
    assert guard.counters["heartbeat_timeouts"] == 1
    assert guard.sample(0.004, board_time=0.004).write is Write.SAFE
    assert guard.verdict(0.004, enabled=True) is Write.NOTHING      # already safe
    assert guard.sample(0.005, board_time=0.005).write is Write.NOTHING   # waits again
    guard.command(0.005)
    assert guard.verdict(0.005, enabled=True) is Write.COMMAND


def test_after_each_enable_the_command_fades_in_from_the_safe_state():
    """Bumpless start: the k-th command written after an enable carries k/n of itself
    (n = ramp_samples); a disable and a new enable start the ramp again."""
    guard = OutputGuard(require_enable=True, command_timeout=1.0, ramp_samples=4)
    shares = []
    for cycle in range(2):
        guard.enable(True, 0.0)
        for k in range(6):
            t = cycle * 0.1 + k * 1e-3
            guard.sample(t)
            assert guard.command(t) is Write.COMMAND
            shares.append(guard.command_share())
        guard.enable(False, 0.0)
    assert shares == [0.25, 0.5, 0.75, 1.0, 1.0, 1.0] * 2


def test_gated_verdicts_fade_in_too():
    guard = OutputGuard(require_enable=True, gate_on_verdicts=True, ramp_samples=2)
    shares = []
    for k in range(3):
        t = k * 1e-3
        guard.sample(t)
        guard.command(t)
        assert guard.verdict(t, True) is Write.COMMAND
        shares.append(guard.command_share())
    assert shares == [0.5, 1.0, 1.0]
