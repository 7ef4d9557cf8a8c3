"""Return-home triggers stay live while the watchdog holds the drone: low battery and the
geofence start the return during a stale-frame hold (flown: it needs no camera), and a
silent link still holds it."""
import math

from uavpatrol.control.config import ControllerConfig
from uavpatrol.messages import PredictionInfo, Telemetry
from uavpatrol.runtime.pilot import Pilot
from uavpatrol.runtime.watchdog import WatchdogConfig

STRAIGHT = dict(weights=(1.0,), means=(0.0,), sigma=0.05, translation=0.0, latency_ms=1.0)
FENCE = ((-50.0, -50.0), (50.0, -50.0), (50.0, 50.0), (-50.0, 50.0))


def telemetry(now, x_m=40.0, battery=80.0, link_age_s=0.05):
    return Telemetry(time_s=now, x_m=x_m, y_m=0.0, altitude_m=60.0, yaw_rad=0.0, forward_mps=0.0, right_mps=0.0,
                     battery_percent=battery, link_age_s=link_age_s)


def fly_then_lose_the_camera(pilot, after, ticks=30):
    """10 ticks with fresh frames, then ``ticks`` with the last frame (index 9) going stale;
    ``after(now)`` gives the telemetry of the stale ticks."""
    for i in range(10):
        pilot.tick(0.1 * i, telemetry(0.1 * i), 0.1 * i, i, PredictionInfo(time_s=0.1 * i, frame_index=i, **STRAIGHT))
    last = PredictionInfo(time_s=0.9, frame_index=9, **STRAIGHT)
    return [pilot.tick(0.1 * i, after(0.1 * i), 0.9, 9, last) for i in range(10, 10 + ticks)]


def test_low_battery_during_a_stale_frame_hold_flies_home():
    pilot = Pilot(ControllerConfig(), WatchdogConfig(), 0.1)
    results = fly_then_lose_the_camera(pilot, lambda now: telemetry(now, battery=10.0 if now >= 2.0 else 80.0))
    sources = [r.command.source for r in results]
    assert sources[:2] == ["policy", "policy"] and "hold" in sources[2:10]  # the frame went stale at 1.2 s
    assert pilot.controller.state.value == "returning" and pilot.controller.return_reason == "battery 10%"
    assert sources[-1] == "return"
    # facing east, 40 m east of home: it turns round (yaw towards pi) before flying
    assert results[-1].command.yaw_rate_rps != 0.0 and math.isfinite(results[-1].command.forward_mps)


def test_leaving_the_geofence_during_a_stale_frame_hold_flies_home():
    pilot = Pilot(ControllerConfig(geofence_m=FENCE), WatchdogConfig(), 0.1)
    results = fly_then_lose_the_camera(pilot, lambda now: telemetry(now, x_m=60.0 if now >= 2.0 else 40.0))
    assert pilot.controller.return_reason == "outside the geofence"
    assert results[-1].command.source == "return"


def test_a_silent_link_holds_even_a_return():
    pilot = Pilot(ControllerConfig(), WatchdogConfig(failsafe_after_s=30.0), 0.1)
    results = fly_then_lose_the_camera(pilot, lambda now: telemetry(now, battery=10.0, link_age_s=max(0.05, now - 1.0)))
    assert pilot.controller.state.value == "returning"  # the trigger fired while held ...
    assert results[-1].command.source == "hold" and results[-1].command.forward_mps == 0.0  # ... but silence holds
