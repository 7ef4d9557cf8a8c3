"""Safety layer of the controller: stale inputs, limits, geofence, return home. Pure.

Every command the controller sends passes :func:`clip_command` last, so the configured
speed and yaw-rate limits are never exceeded, whatever came before. Flight commands are
rate-limited by :func:`limit_acceleration`; a hold (:data:`~uavpatrol.control.command.HOLD`)
is not: it hands braking to the autopilot at once, because a ramp would keep the drone
flying blind for seconds after its input went stale. A target holding a non-finite number
(a model that outputs NaN) is a hold too: no NaN or infinity ever becomes a command.
"""

from __future__ import annotations

import math

import numpy as np

from uavpatrol.control.command import HOLD, Command
from uavpatrol.control.config import ControllerConfig
from uavpatrol.geometry.conventions import wrap_angle_rad
from uavpatrol.messages import Telemetry


def is_stale(now_s: float, prediction_time_s: float | None, max_age_s: float) -> bool:
    """True when there is no prediction or it is older than ``max_age_s`` [s]."""
    return prediction_time_s is None or now_s - prediction_time_s > max_age_s


def clip_command(command: Command, config: ControllerConfig) -> Command:
    """The command with each axis clipped to its configured limit (NaN becomes 0)."""
    def clip(value, limit):
        value = float(value)
        return 0.0 if not math.isfinite(value) else min(max(value, -limit), limit)

    return Command(
        clip(command.forward_mps, config.max_forward_mps),
        clip(command.right_mps, config.max_lateral_mps),
        clip(command.yaw_rate_rps, config.max_yaw_rate_rps),
    )


def is_finite_command(command: Command) -> bool:
    """Whether every axis of ``command`` is a finite number."""
    return all(math.isfinite(float(v)) for v in command.as_tuple())


def is_finite_prediction(prediction) -> bool:
    """Whether a prediction's mixture (weights, means, sigma) and translation (None allowed)
    are all finite numbers."""
    mixture = prediction.mixture
    values = [*np.ravel(mixture.weights), *np.ravel(mixture.means), mixture.sigma]
    if prediction.translation is not None:
        values.append(prediction.translation)
    return bool(np.all(np.isfinite(np.asarray(values, float))))


def limit_acceleration(previous: Command, target: Command, config: ControllerConfig) -> Command:
    """``target`` moved towards from ``previous`` by at most one period of each acceleration bound.

    A ``target`` with a non-finite axis gives :data:`~uavpatrol.control.command.HOLD` at once
    (``min(step, nan)`` is ``step``: unguarded, a NaN would ramp at the full acceleration)."""
    if not is_finite_command(target):
        return HOLD
    dt = config.dt_s

    def step(old, new, max_rate):
        change = max(-max_rate * dt, min(max_rate * dt, new - old))
        return old + change

    return Command(
        step(previous.forward_mps, target.forward_mps, config.max_forward_accel_mps2),
        step(previous.right_mps, target.right_mps, config.max_lateral_accel_mps2),
        step(previous.yaw_rate_rps, target.yaw_rate_rps, config.max_yaw_accel_rps2),
    )


def point_in_polygon(point_m, polygon_m) -> bool:
    """Whether ``point_m`` (x, y) lies inside ``polygon_m`` ((N, 2), any winding), even-odd rule.

    Points exactly on an edge count as inside.
    """
    x, y = float(point_m[0]), float(point_m[1])
    poly = np.asarray(polygon_m, float)
    inside = False
    n = len(poly)
    for i in range(n):
        (x0, y0), (x1, y1) = poly[i], poly[(i + 1) % n]
        cross = (x1 - x0) * (y - y0) - (y1 - y0) * (x - x0)
        if abs(cross) < 1e-9 and min(x0, x1) - 1e-9 <= x <= max(x0, x1) + 1e-9 \
                and min(y0, y1) - 1e-9 <= y <= max(y0, y1) + 1e-9:
            return True
        if (y0 > y) != (y1 > y):
            x_cross = x0 + (y - y0) * (x1 - x0) / (y1 - y0)
            if x < x_cross:
                inside = not inside
    return inside


def limit_breach(telemetry: Telemetry, home_m, config: ControllerConfig) -> str | None:
    """Why the drone must go home now (geofence or distance), or None when it may fly on."""
    if config.geofence_m is not None and not point_in_polygon(telemetry.position_m, config.geofence_m):
        return "outside the geofence"
    distance = math.dist(telemetry.position_m, home_m)
    if distance > config.max_distance_from_home_m:
        return f"{distance:.0f} m from home (limit {config.max_distance_from_home_m:.0f} m)"
    return None


def battery_low(telemetry: Telemetry, config: ControllerConfig) -> bool:
    return telemetry.battery_fraction < config.low_battery_fraction


def return_home_command(telemetry: Telemetry, home_m, config: ControllerConfig) -> tuple[Command, float]:
    """Target command flying straight to ``home_m`` (x, y) [m], and the distance left [m].

    The drone yaws towards home (yaw rate = gain x heading error) and flies forward at
    ``return_speed_mps`` scaled by the cosine of the heading error (no forward motion while
    facing away) and slowed linearly inside ``return_slow_radius_m``.
    """
    dx, dy = home_m[0] - telemetry.position_m[0], home_m[1] - telemetry.position_m[1]
    distance = math.hypot(dx, dy)
    if distance < 1e-6:
        return Command(), 0.0
    error = float(wrap_angle_rad(math.atan2(dy, dx) - telemetry.yaw_rad))
    speed = config.return_speed_mps * min(1.0, distance / config.return_slow_radius_m) * max(0.0, math.cos(error))
    return Command(speed, 0.0, config.yaw_gain_per_s * error), distance
