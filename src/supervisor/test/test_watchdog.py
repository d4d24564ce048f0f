"""Watchdog rules: arming, timeouts, signal faults, latching, refused resets."""
import pytest

from supervisor.core.watchdog import Lateness, Watchdog


def test_arms_only_once_every_stream_was_heard():
    w = Watchdog({"a": 0.002, "b": 0.01})
    w.heard("a", 0.0)
    w.check(0.001)
    assert not w.enabled
    w.heard("b", 0.001)
    w.check(0.001)
    assert w.enabled


def test_with_a_steady_stretch_it_arms_only_after_every_stream_kept_time_that_long():
    """A graph that has just started runs its first periods slowly: a silence before
    arming is no fault, but the 0.5 s of steady streams start again after it."""
    w = Watchdog({"a": 0.0025}, steady=0.5)
    for k in range(300):                      # 0.3 s on time
        w.heard("a", k * 1e-3)
        w.check(k * 1e-3)
    assert not w.enabled
    w.check(0.303)                            # 4 ms silent (another stream's stamp)...
    assert w.fault is None and not w.enabled  # ...no fault before arming
    w.heard("a", 0.305)
    w.check(0.305)
    for k in range(306, 804):                 # ...but the stretch restarts at 0.305
        w.heard("a", k * 1e-3)
        w.check(k * 1e-3)
    assert not w.enabled
    w.heard("a", 0.805)
    w.check(0.805)
    assert w.enabled


def test_a_silent_stream_latches_a_fault_and_reset_waits_for_it():
    w = Watchdog({"a": 0.0015})
    w.heard("a", 0.0)
    w.check(0.0)
    w.check(0.0015)
    assert w.enabled                      # exactly at the limit: still fine
    w.check(0.002)
    assert not w.enabled and w.fault.source == "a" and w.fault.time == 0.002
    ok, why = w.reset(0.003)
    assert not ok and "a: silent for 3.0 ms" in why
    w.heard("a", 0.004)
    w.check(0.004)
    assert not w.enabled                  # latched
    ok, _ = w.reset(0.004)
    assert ok and w.enabled


def test_a_failed_signal_check_latches_until_good_values_return():
    w = Watchdog({"a": 1.0})
    w.heard("a", 0.0)
    w.check(0.0)
    w.signal("a", False, "non-finite", 0.1)
    assert not w.enabled and w.fault.reason == "non-finite"
    assert not w.reset(0.2)[0]
    w.signal("a", True, "", 0.3)
    assert w.reset(0.3)[0] and w.enabled


def test_the_first_fault_is_the_one_reported():
    w = Watchdog({"a": 0.001, "b": 0.001})
    w.heard("a", 0.0)
    w.heard("b", 0.0)
    w.check(0.0)
    w.signal("b", False, "beyond limit", 0.0005)
    w.check(0.01)
    assert w.fault.source == "b"


def test_a_stream_stale_before_arming_delays_arming_without_latching():
    w = Watchdog({"a": 0.002, "b": 0.002})
    w.heard("a", 0.0)
    w.heard("b", 0.0)
    w.check(0.5)                          # a supervisor whose clock jumped ahead at start
    assert not w.enabled and w.fault is None
    w.heard("a", 0.5)
    w.heard("b", 0.5)
    w.check(0.5)
    assert w.enabled


def _feed(w, stamps, latency):
    for stamp in stamps:
        w.heard("a", stamp, stamp + latency)
        w.check(stamp + latency)


def test_a_task_late_over_its_samples_for_count_periods_latches_a_fault():
    """Realtime: each message arrives 1.5 ms after its 1 ms sample (a joint control
    task that takes too long): late from the 10th one on, and a reset is refused
    until messages come on time again."""
    w = Watchdog({"a": 0.1}, {"a": 0.001}, Lateness(tolerance=0.001, count=10))
    _feed(w, [1e-3 * k for k in range(20)], latency=1e-4)
    assert w.enabled
    _feed(w, [0.020 + 1e-3 * k for k in range(9)], latency=1.5e-3)
    assert w.enabled                      # nine in a row: not yet
    _feed(w, [0.029], latency=1.5e-3)
    assert not w.enabled and "late: 10 messages in a row" in w.fault.reason
    assert not w.reset(0.0315)[0]
    _feed(w, [0.030], latency=1e-4)
    assert w.reset(0.0302)[0]


def test_a_task_that_runs_slow_but_under_its_timeout_is_late():
    """Stamps 2.5 ms apart on a 1 ms stream: never silent for its 3 ms timeout, late
    by 1.5 ms every period."""
    w = Watchdog({"a": 0.003}, {"a": 0.001}, Lateness(tolerance=0.001, count=10))
    _feed(w, [1e-3 * k for k in range(10)], latency=0.0)
    _feed(w, [0.009 + 2.5e-3 * k for k in range(1, 11)], latency=0.0)
    assert w.fault is not None and "late" in w.fault.reason


def test_jitter_that_catches_up_is_not_late():
    """A timer that fires 0.9 ms late, then on time (the gap after it is short): no
    single period is more than the tolerance behind."""
    w = Watchdog({"a": 0.003}, {"a": 0.001}, Lateness(tolerance=0.001, count=3))
    stamps = [1e-3 * k + (0.9e-3 if k % 2 else 0.0) for k in range(40)]
    _feed(w, stamps, latency=0.0)
    assert w.enabled


def test_lockstep_streams_are_never_late():
    w = Watchdog({"a": 1.0}, {"a": 0.001})
    for stamp in [1e-3 * k for k in range(20)]:
        w.heard("a", stamp, stamp + 0.5)
    w.check(0.02)
    assert w.enabled


def test_a_fault_of_an_instant_latches_and_leaves_nothing_to_refuse_a_reset():
    w = Watchdog({"a": 0.01})
    w.heard("a", 0.0)
    w.check(0.0)
    w.latch("clock", "simulated time jumped back by 2.0 ms", 0.001)
    assert not w.enabled and w.fault.source == "clock" and w.fault.time == 0.001
    assert w.active_conditions(0.002) == []
    ok, why = w.reset(0.002)
    assert ok and w.enabled, why


def test_silent_names_the_streams_past_their_timeout_once_heard():
    w = Watchdog({"fast": 0.0025, "slow": 0.0105, "unheard": 0.001})
    w.heard("fast", 0.0)
    w.heard("slow", 0.0)
    assert w.silent(0.0025) == []                  # at the limit: not yet
    assert w.silent(0.003) == ["fast"]
    assert w.silent(0.011) == ["fast", "slow"]     # never heard: not silent, unarmed


def test_with_a_skew_a_stream_behind_another_is_silent_only_past_timeout_plus_skew():
    """Realtime: streams come up to ``skew`` behind one another. b, last heard at 0, is
    not silent beside a's stamps until they are 2 ms (timeout) + 10 ms (skew) past it."""
    w = Watchdog({"a": 0.002, "b": 0.002}, skew=0.010)
    for k in range(13):
        w.heard("a", k * 1e-3)
        if k == 0:
            w.heard("b", 0.0)
        w.check(k * 1e-3)
    assert w.enabled
    w.heard("a", 0.013)
    w.check(0.013)
    assert w.fault is not None and w.fault.source == "b"
    assert w.fault.reason == ("silent for 13.0 ms (limit 2.0 ms), behind the newest stamp "
                              "(allowance 10.0 ms)")


def test_with_a_skew_a_gap_in_a_streams_own_stamps_is_judged_when_it_is_back():
    """Before arming, the gap only restarts the steady stretch; once armed, it latches
    at the stamp the stream came back with, an old message (stamped before the newest)
    changes nothing."""
    w = Watchdog({"a": 0.0025}, steady=0.005, skew=1.0)
    for t in (0.0, 0.001, 0.005):            # 4 ms gap: the stretch restarts at 5 ms
        w.heard("a", t)
        w.check(t)
    w.heard("a", 0.009)                       # 4 ms again: still not armed
    w.check(0.009)
    assert not w.armed
    for k in range(10, 16):
        w.heard("a", k * 1e-3)
        w.check(k * 1e-3)
    assert w.enabled
    w.heard("a", 0.012)                       # delivered late: no gap, no going back
    w.heard("a", 0.016)
    assert w.enabled
    w.heard("a", 0.020)
    assert w.fault is not None and w.fault.time == 0.020
    assert w.fault.reason == "silent for 4.0 ms (limit 2.5 ms) in its own stamps"


def test_with_a_gap_limit_a_gap_up_to_it_is_a_miss_and_misses_count_within_a_second():
    """One miss a stream may have within a second (``miss_limit`` 1): two 4 ms gaps 1.2 s
    apart pass, a third 0.5 s after the second is a fault; a gap over the 20 ms limit
    is a silence at once, whatever the count."""
    def armed():
        w = Watchdog({"a": 0.0025}, skew=1.0, gap_limit=0.020, miss_limit=1)
        for k in range(5):
            w.heard("a", k * 1e-3)
            w.check(k * 1e-3)
        assert w.enabled
        return w

    w = armed()
    missed_at = (8, 1208, 1708)              # [ms]: each 4 ms after the stamp before it
    for k in range(5, 1709):
        if not any(0 < m - k < 4 for m in missed_at):
            w.heard("a", k * 1e-3)
        assert (w.fault is None) == (k < 1708), k
    assert w.streams["a"].missed == 3
    assert w.fault.time == pytest.approx(1.708)
    assert w.fault.reason == ("2 gaps over 2.5 ms within 1 s (limit 1), the last 4.0 ms "
                              "in its own stamps")
    w = armed()
    w.heard("a", 0.025)                      # 21 ms after the stamp at 4 ms
    assert w.fault is not None and w.streams["a"].missed == 0
    assert w.fault.reason == "silent for 21.0 ms (limit 20.0 ms) in its own stamps"


def test_a_stream_whose_timeout_is_over_the_gap_limit_has_no_misses():
    """A 0.5 s timeout beside a 20 ms gap limit: a gap over the timeout is a silence, named
    after the timeout."""
    w = Watchdog({"a": 0.5}, skew=1.0, gap_limit=0.020, miss_limit=3)
    for t in (0.0, 0.1, 0.2):
        w.heard("a", t)
        w.check(t)
    assert w.enabled
    w.heard("a", 0.4)                        # 0.2 s: within the timeout, neither
    w.heard("a", 1.0)
    assert w.streams["a"].missed == 0
    assert w.fault.reason == "silent for 600.0 ms (limit 500.0 ms) in its own stamps"


def test_the_gap_limit_is_on_the_silence_beyond_a_streams_period():
    """One stall of the machine, 18 ms, leaves a gap of 19 ms in a 1 ms stream and of
    22 ms in a 4 ms one: both are misses under a 20 ms limit, which bounds the stall;
    a 4 ms stream's gap of 25 ms (21 ms beyond its period) is a silence."""
    def armed():
        w = Watchdog({"fast": 0.0025, "slow": 0.0105}, {"fast": 0.001, "slow": 0.004},
                     skew=1.0, gap_limit=0.020, miss_limit=3)
        for k in range(9):
            w.heard("fast", k * 1e-3)
            if k % 4 == 0:
                w.heard("slow", k * 1e-3)
            w.check(k * 1e-3)
        assert w.enabled
        return w

    w = armed()
    w.heard("fast", 0.027)                   # 19 ms after the stamp at 8 ms
    w.heard("slow", 0.030)                   # 22 ms after the stamp at 8 ms
    assert w.fault is None
    assert w.streams["fast"].missed == 1 and w.streams["slow"].missed == 1
    w = armed()
    w.heard("slow", 0.033)                   # 25 ms after the stamp at 8 ms
    assert w.fault is not None and w.fault.source == "slow"
    assert w.fault.reason == "silent for 25.0 ms (limit 24.0 ms) in its own stamps"
