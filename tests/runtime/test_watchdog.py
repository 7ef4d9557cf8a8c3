import pytest

from uavpatrol.runtime.watchdog import Watchdog, WatchdogConfig


def kinds(verdict):
    return [(k, s) for k, s, _ in verdict.faults]


def test_fresh_inputs_fly_and_stale_frame_holds_after_300_ms():
    dog = Watchdog(WatchdogConfig())
    assert dog.update(1.0, 0.95, 0.99).action == "fly"
    assert dog.update(1.25, 1.0, 1.2).action == "fly"        # 250 ms old
    assert dog.update(1.296875, 1.0, 1.2).action == "fly"    # 297 ms old (binary-exact times)
    held = dog.update(1.3046875, 1.0, 1.2)                   # 305 ms old
    assert held.action == "hold" and kinds(held) == [("stale_frame", "warning")]
    assert dog.update(1.35, 1.0, 1.3).faults == ()           # reported once
    back = dog.update(1.4, 1.39, 1.39)
    assert back.action == "fly" and kinds(back) == [("stale_frame", "info")]


def test_silent_link_holds_then_hands_over_once_after_the_timeout():
    dog = Watchdog(WatchdogConfig(failsafe_after_s=2.0, failsafe_action="land"))
    assert dog.update(1.0, 1.0, 1.0).action == "fly"
    silent = dog.update(2.05, 2.0, 1.0)                       # heard 1.05 s ago
    assert silent.action == "hold" and kinds(silent) == [("link_silent", "fault")]
    assert dog.update(3.9, 3.9, 1.0).action == "hold"         # silent since 2.0: 1.9 s
    handover = dog.update(4.0, 4.0, 1.0)
    assert handover.action == "land" and handover.failsafe_now and kinds(handover) == [("failsafe_land", "fault")]
    later = dog.update(4.1, 4.1, 4.05)                        # drone heard again: still not flown blind
    assert later.action == "land" and not later.failsafe_now and kinds(later) == [("link_silent", "info")]


def test_silence_limit_follows_slow_telemetry_and_never_heard_is_silent():
    dog = Watchdog(WatchdogConfig(), telemetry_period_s=2.0)
    assert dog.silence_limit_s == 5.0
    assert dog.update(10.0, 10.0, 5.5).action == "fly"
    assert dog.update(10.0, None, None).action == "hold"
    for bad in (dict(stale_input_s=0.0), dict(link_silent_s=100.0), dict(failsafe_action="crash")):
        with pytest.raises(ValueError):
            WatchdogConfig(**bad)
