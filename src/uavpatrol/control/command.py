"""What the controller sends: a body-frame velocity command. Pure.

It reads :class:`uavpatrol.messages.Telemetry`, the drone's report as every link gives it.

Signs follow :mod:`uavpatrol.geometry.conventions`: ``right_mps`` positive = move right,
``yaw_rate_rps`` positive = turn left (counter-clockwise seen from above).
"""

from __future__ import annotations

from dataclasses import dataclass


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
