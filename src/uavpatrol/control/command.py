"""What the controller reads (telemetry) and what it sends (a body-frame command). Pure.

Signs follow :mod:`uavpatrol.geometry.conventions`: ``right_mps`` positive = move right,
``yaw_rate_rps`` positive = turn left (counter-clockwise seen from above).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Command:
    """One velocity setpoint in the drone's body frame."""

    forward_mps: float = 0.0
    right_mps: float = 0.0
    yaw_rate_rps: float = 0.0

    def as_tuple(self) -> tuple[float, float, float]:
        """``(forward_mps, right_mps, yaw_rate_rps)``."""
        return (float(self.forward_mps), float(self.right_mps), float(self.yaw_rate_rps))


HOLD = Command()
"""Zero velocity and zero yaw rate: the autopilot brakes and holds position."""


@dataclass(frozen=True)
class Telemetry:
    """The drone's state as the controller may know it (no simulator truth).

    ``position_m`` is the APPROXIMATE (GPS, noisy) position (x, y) [m] in world ENU;
    ``yaw_rad`` the heading (CCW from east); ``battery_fraction`` in [0, 1];
    ``time_s`` the clock the prediction times are measured on.
    """

    time_s: float
    position_m: tuple[float, float]
    yaw_rad: float
    battery_fraction: float = 1.0

    def __post_init__(self):
        pos = tuple(float(v) for v in self.position_m)
        if len(pos) != 2 or not np.all(np.isfinite(pos)):
            raise ValueError(f"telemetry position must be two finite metres (x, y), got {self.position_m!r}")
        if not np.isfinite(self.yaw_rad) or not np.isfinite(self.time_s):
            raise ValueError(f"telemetry time {self.time_s!r} and yaw {self.yaw_rad!r} must be finite")
        object.__setattr__(self, "position_m", pos)
