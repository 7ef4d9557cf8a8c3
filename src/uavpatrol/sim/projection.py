"""WGS84 latitude/longitude <-> local east-north metres around an origin. Pure numpy.

A local equirectangular projection on the WGS84 ellipsoid, scaled by the meridional
and prime-vertical radii of curvature at the origin: exact there, with a scale error
below 0.1 % within about 20 km of it, plenty for a patrol area.
"""

from __future__ import annotations

import math

import numpy as np

EARTH_RADIUS_M = 6378137.0  # WGS84 equatorial radius [m]
WGS84_E2 = 6.69437999014e-3  # first eccentricity squared


def metres_per_degree(lat_deg: float) -> tuple[float, float]:
    """(east per degree of longitude, north per degree of latitude) [m] at ``lat_deg``."""
    phi = math.radians(lat_deg)
    w = 1.0 - WGS84_E2 * math.sin(phi) ** 2
    meridional = EARTH_RADIUS_M * (1.0 - WGS84_E2) / w ** 1.5
    prime_vertical = EARTH_RADIUS_M / math.sqrt(w)
    return math.radians(1.0) * prime_vertical * math.cos(phi), math.radians(1.0) * meridional


def xy_from_lat_lon(lat_deg, lon_deg, origin_lat_lon: tuple[float, float]) -> tuple[np.ndarray, np.ndarray]:
    """East and north [m] of points (degrees) relative to ``origin_lat_lon`` (degrees)."""
    lat0, lon0 = origin_lat_lon
    kx, ky = metres_per_degree(lat0)
    return (np.asarray(lon_deg, float) - lon0) * kx, (np.asarray(lat_deg, float) - lat0) * ky


def lat_lon_from_xy(x_m, y_m, origin_lat_lon: tuple[float, float]) -> tuple[np.ndarray, np.ndarray]:
    """Latitude and longitude (degrees) of local points [m]; the inverse of :func:`xy_from_lat_lon`."""
    lat0, lon0 = origin_lat_lon
    kx, ky = metres_per_degree(lat0)
    return lat0 + np.asarray(y_m, float) / ky, lon0 + np.asarray(x_m, float) / kx
