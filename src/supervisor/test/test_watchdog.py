"""Watchdog rules: arming, timeouts, signal faults, latching, refused resets."""
from supervisor.core.watchdog import Watchdog


def test_arms_only_once_every_stream_was_heard():
    w = Watchdog({"a": 0.002, "b": 0.01})
    w.heard("a", 0.0)
    w.check(0.001)
    assert not w.enabled
    w.heard("b", 0.001)
    w.check(0.001)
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
