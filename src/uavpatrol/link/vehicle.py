"""What a protocol's DRONE side needs from the vehicle it speaks for.

The simulator server (:mod:`uavpatrol.sim.server`) is one vehicle with three protocol
endpoints: our sim protocol (:mod:`uavpatrol.link.sim_vehicle`), a MAVLink autopilot
(:mod:`uavpatrol.link.mav_vehicle`) and the DJI app (:mod:`uavpatrol.link.djiapp_vehicle`).
Each endpoint reads :class:`DroneSnapshot` s and calls the :class:`Vehicle` methods; it
never sees the simulator itself.

Names in :mod:`uavpatrol.link`: ``simproto`` / ``mavproto`` / ``djiproto`` are the
protocols' pure codecs; ``sim`` / ``mavlink`` / ``djiapp`` their runtime (station) sides,
each a :class:`~uavpatrol.link.base.DroneLink`; ``sim_vehicle`` / ``mav_vehicle`` /
``djiapp_vehicle`` their drone sides, built on this module.

Flight modes (:data:`VEHICLE_MODES`): ``idle`` on the ground disarmed, ``takeoff``,
``hold`` (hover), ``velocity`` (following body-velocity setpoints: PX4 OFFBOARD,
ArduPilot GUIDED, DJI virtual stick, our sim protocol), ``return``, ``land``, ``landed``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

from uavpatrol.link.geo import GeoOrigin

VEHICLE_MODES = ("idle", "takeoff", "hold", "velocity", "return", "land", "landed")


@dataclass(frozen=True)
class DroneSnapshot:
    """The vehicle's state at simulator time ``time_s`` [s]: local ENU position [m]
    (``altitude_m`` above home), our yaw [rad, CCW from east], attitude [rad], body
    velocities [m/s] (``up_mps`` + = climbing), WGS84 position [deg], battery, mode."""

    time_s: float
    x_m: float
    y_m: float
    altitude_m: float
    yaw_rad: float
    forward_mps: float
    right_mps: float
    up_mps: float
    yaw_rate_rps: float
    roll_rad: float
    pitch_rad: float
    lat_deg: float
    lon_deg: float
    battery_percent: float
    battery_voltage_v: float
    mode: str
    armed: bool


class Vehicle(Protocol):
    home: GeoOrigin
    """The WGS84 point of local (0, 0): where the vehicle took off."""

    def snapshot(self) -> DroneSnapshot:
        """The latest state."""

    def set_velocity(self, forward_mps: float, right_mps: float, yaw_rate_rps: float, up_mps: float = 0.0,
                     timeout_s: float = 0.5) -> None:
        """A body-frame setpoint (our conventions), flown for ``timeout_s`` [s] unless a newer
        one comes; taken only in ``velocity`` mode."""

    def end_takeoff(self) -> None:
        """Stop a take-off under way where it is and follow velocity setpoints (ArduPilot
        GUIDED given a setpoint mid-climb); nothing when not taking off."""

    def prearm_check(self) -> str | None:
        """Why arming would be refused now, None when it would not."""

    def request_mode(self, mode: str) -> bool:
        """Switch to one of :data:`VEHICLE_MODES`; False when refused (e.g. velocity while disarmed)."""

    def arm(self, armed: bool) -> bool:
        """Arm (on the ground) or disarm (on the ground only); False when refused."""

    def takeoff(self, altitude_m: float) -> bool:
        """Climb to ``altitude_m`` above home and hover; False when refused (not armed)."""
