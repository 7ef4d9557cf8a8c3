"""Multirotor flight dynamics for closed-loop simulation: a first-order velocity response. Pure numpy.

Commands are body-frame velocities and a yaw rate (:mod:`uavpatrol.geometry.conventions`:
``forward_mps`` along the heading, ``right_mps`` positive to the right, ``yaw_rate_rps``
positive = turning left). Each is clipped to its limit, then the drone's velocity
follows it with a first-order lag; the step is integrated exactly for the lag and at
the mid-step heading for the position. Altitude is held.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from uavpatrol.geometry.conventions import body_to_world_velocity, wrap_angle_rad


@dataclass(frozen=True)
class DynamicsConfig:
    """Limits [m/s, rad/s] and time constants [s] (the paper's command ranges by default)."""

    max_forward_mps: float = 10.0
    max_right_mps: float = 3.0
    max_yaw_rate_rps: float = math.pi / 2
    velocity_time_constant_s: float = 0.5
    yaw_rate_time_constant_s: float = 0.25

    def __post_init__(self):
        if min(self.max_forward_mps, self.max_right_mps, self.max_yaw_rate_rps) <= 0:
            raise ValueError("velocity and yaw-rate limits must be positive")
        if min(self.velocity_time_constant_s, self.yaw_rate_time_constant_s) <= 0:
            raise ValueError("time constants must be positive")


@dataclass(frozen=True)
class DroneState:
    """Pose [m, rad] and body velocities [m/s, rad/s] of a drone."""

    x_m: float
    y_m: float
    altitude_m: float
    yaw_rad: float
    forward_mps: float = 0.0
    right_mps: float = 0.0
    yaw_rate_rps: float = 0.0

    @property
    def speed_mps(self) -> float:
        return math.hypot(self.forward_mps, self.right_mps)


def clip_command(config: DynamicsConfig, forward_mps: float, right_mps: float, yaw_rate_rps: float):
    """The command within its limits; ValueError for a non-finite one."""
    values = (float(forward_mps), float(right_mps), float(yaw_rate_rps))
    if not all(math.isfinite(v) for v in values):
        raise ValueError(f"a command must be finite, got {values}")
    return (float(np.clip(values[0], -config.max_forward_mps, config.max_forward_mps)),
            float(np.clip(values[1], -config.max_right_mps, config.max_right_mps)),
            float(np.clip(values[2], -config.max_yaw_rate_rps, config.max_yaw_rate_rps)))


def _lag(value: float, command: float, dt_s: float, tau_s: float) -> tuple[float, float]:
    """(value at the end of the step, mean value over the step) of a first-order lag."""
    keep = math.exp(-dt_s / tau_s)
    end = command + (value - command) * keep
    mean = command + (value - command) * tau_s / dt_s * (1.0 - keep)
    return end, mean


def step(config: DynamicsConfig, state: DroneState, command, dt_s: float) -> DroneState:
    """The state ``dt_s`` seconds later under ``command = (forward_mps, right_mps, yaw_rate_rps)``."""
    if not dt_s > 0:
        raise ValueError(f"time step must be positive, got {dt_s}")
    forward_cmd, right_cmd, yaw_rate_cmd = clip_command(config, *command)
    forward, forward_mean = _lag(state.forward_mps, forward_cmd, dt_s, config.velocity_time_constant_s)
    right, right_mean = _lag(state.right_mps, right_cmd, dt_s, config.velocity_time_constant_s)
    yaw_rate, yaw_rate_mean = _lag(state.yaw_rate_rps, yaw_rate_cmd, dt_s, config.yaw_rate_time_constant_s)
    dyaw = yaw_rate_mean * dt_s
    east, north = body_to_world_velocity(forward_mean, right_mean, state.yaw_rad + dyaw / 2.0)
    return replace(
        state, x_m=state.x_m + east * dt_s, y_m=state.y_m + north * dt_s,
        yaw_rad=float(wrap_angle_rad(state.yaw_rad + dyaw)),
        forward_mps=forward, right_mps=right, yaw_rate_rps=yaw_rate,
    )
