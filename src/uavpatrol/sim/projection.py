"""WGS84 latitude/longitude <-> local east-north metres around an origin. Pure numpy.

A local tangent-plane (equirectangular) projection: exact at the origin, with a scale
error below 0.1 % within about 20 km of it, plenty for a patrol area.
"""

from __future__ import annotations

import math

import numpy as np

EARTH_RADIUS_M = 6378137.0  # WGS84 equatorial radius


def xy_from_lat_lon(lat_deg, lon_deg, origin_lat_lon: tuple[float, float]) -> tuple[np.ndarray, np.ndarray]:
    """East and north [m] of points (degrees) relative to ``origin_lat_lon`` (degrees)."""
    lat0, lon0 = origin_lat_lon
    k = math.pi / 180.0 * EARTH_RADIUS_M
    x = (np.asarray(lon_deg, float) - lon0) * k * math.cos(math.radians(lat0))
    y = (np.asarray(lat_deg, float) - lat0) * k
    return x, y


def lat_lon_from_xy(x_m, y_m, origin_lat_lon: tuple[float, float]) -> tuple[np.ndarray, np.ndarray]:
    """Latitude and longitude (degrees) of local points [m]; the inverse of :func:`xy_from_lat_lon`."""
    lat0, lon0 = origin_lat_lon
    k = math.pi / 180.0 * EARTH_RADIUS_M
    lat = lat0 + np.asarray(y_m, float) / k
    lon = lon0 + np.asarray(x_m, float) / (k * math.cos(math.radians(lat0)))
    return lat, lon
