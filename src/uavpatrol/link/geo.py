"""WGS84 latitude / longitude <-> local ENU metres around a home point. Pure.

A local tangent plane (equirectangular about the home latitude): exact enough for a
patrol of a few kilometres (error < 0.1 % within 10 km), which is all the links need to
turn GPS fixes into the world ENU metres of :mod:`uavpatrol.geometry.conventions`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

EARTH_RADIUS_M = 6_378_137.0
"""WGS84 equatorial radius [m]."""

@dataclass(frozen=True)
class GeoOrigin:
    """The geodetic point [deg] that local ENU (0, 0) stands for."""

    lat_deg: float
    lon_deg: float

    def __post_init__(self):
        if not (math.isfinite(self.lat_deg) and -89.0 <= self.lat_deg <= 89.0):
            raise ValueError(f"home latitude {self.lat_deg} must lie in [-89, 89] deg")
        if not (math.isfinite(self.lon_deg) and -180.0 <= self.lon_deg <= 180.0):
            raise ValueError(f"home longitude {self.lon_deg} must lie in [-180, 180] deg")

    def to_enu(self, lat_deg: float, lon_deg: float) -> tuple[float, float]:
        """Local (east, north) [m] of a geodetic point."""
        d_lon = (lon_deg - self.lon_deg + 180.0) % 360.0 - 180.0
        east = math.radians(d_lon) * EARTH_RADIUS_M * math.cos(math.radians(self.lat_deg))
        north = math.radians(lat_deg - self.lat_deg) * EARTH_RADIUS_M
        return east, north

    def to_geodetic(self, east_m: float, north_m: float) -> tuple[float, float]:
        """Latitude, longitude [deg] of a local (east, north) point [m]."""
        lat = self.lat_deg + math.degrees(north_m / EARTH_RADIUS_M)
        lon = self.lon_deg + math.degrees(east_m / (EARTH_RADIUS_M * math.cos(math.radians(self.lat_deg))))
        return lat, (lon + 180.0) % 360.0 - 180.0


def yaw_from_compass_deg(heading_deg: float) -> float:
    """Our yaw [rad] (CCW from east, [-pi, pi)) from a compass heading [deg] (0 north, clockwise)."""
    return (math.pi / 2 - math.radians(heading_deg) + math.pi) % (2 * math.pi) - math.pi


def compass_deg_from_yaw(yaw_rad: float) -> float:
    """Compass heading [deg] in [0, 360) (0 north, clockwise) from our yaw [rad]."""
    return (90.0 - math.degrees(yaw_rad)) % 360.0
