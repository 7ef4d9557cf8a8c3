"""WGS84 latitude/longitude of coordinates in the few coordinate systems road files come in. Pure numpy.

Geographic WGS84 (EPSG:4326, x = longitude), Web Mercator (EPSG:3857) and WGS84 UTM
(EPSG:326zz north, 327zz south). Anything else raises ValueError saying how to reproject.
"""

from __future__ import annotations

import math
import re

import numpy as np

from uavpatrol.sim import projection
from uavpatrol.sim.orthophoto import utm_to_lat_lon

REPROJECT_HINT = "reproject it to WGS84 first, e.g. ogr2ogr -t_srs EPSG:4326 out.gpkg in.gpkg"


def epsg_from_text(text: str) -> int | None:
    """The EPSG code a coordinate-system text names: ``epsg:4326``, a PROJ string
    (``+proj=utm +zone=18 [+south] +datum=WGS84``, ``+proj=longlat``) or WKT (a
    ``PROJCS``/``GEOGCS`` of WGS84 geographic, Web Mercator or UTM); None if it names none."""
    text = text.strip()
    m = re.fullmatch(r"(?i)epsg:\s*([0-9]+)", text)
    if m:
        return int(m.group(1))
    if text.startswith("+"):
        zone = re.search(r"\+zone=([0-9]+)", text)
        if "+proj=utm" in text and zone and ("WGS84" in text or "+ellps=WGS84" in text):
            return (32700 if "+south" in text else 32600) + int(zone.group(1))
        if re.search(r"\+proj=(longlat|latlong)", text) and "WGS84" in text:
            return 4326
        return None
    upper = text.upper()
    if upper.startswith("PROJCS"):
        authority = re.findall(r'AUTHORITY\["EPSG","?([0-9]+)"?\]', text)
        if authority and authority[-1].isdigit() and int(authority[-1]) in {3857, 900913} | _utm_codes():
            return 3857 if int(authority[-1]) == 900913 else int(authority[-1])
        if "PSEUDO-MERCATOR" in upper or "MERCATOR_AUXILIARY_SPHERE" in upper:
            return 3857
        zone = re.search(r"UTM[_ ]ZONE[_ ]([0-9]+)([NS])?", upper)
        if zone and "WGS" in upper:
            return (32700 if zone.group(2) == "S" else 32600) + int(zone.group(1))
        return None
    if upper.startswith("GEOGCS") and ("WGS_1984" in upper or "WGS 84" in upper):
        return 4326
    return None


def _utm_codes() -> set[int]:
    return set(range(32601, 32661)) | set(range(32701, 32761))


def lat_lon(x, y, epsg: int | None, what: str) -> tuple[np.ndarray, np.ndarray]:
    """(lat, lon) [deg] of points ``x``, ``y`` in EPSG ``epsg``; ValueError, naming ``what``
    (the file) and how to reproject, for any other system or None."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    if epsg == 4326:
        if len(x) and (np.abs(x).max() > 180 or np.abs(y).max() > 90):
            raise ValueError(f"{what} says WGS84 longitude/latitude but holds coordinates beyond +-180/+-90; "
                             f"{REPROJECT_HINT}")
        return y, x
    if epsg == 3857:
        lon = np.degrees(x / projection.EARTH_RADIUS_M)
        return np.degrees(2 * np.arctan(np.exp(y / projection.EARTH_RADIUS_M)) - math.pi / 2), lon
    if epsg in _utm_codes():
        return utm_to_lat_lon(x, y, epsg % 100, north=epsg < 32700)
    name = "an unknown coordinate system" if epsg is None else f"coordinate system EPSG:{epsg}"
    raise ValueError(f"{what} uses {name}, which is not supported (WGS84 EPSG:4326, Web Mercator "
                     f"EPSG:3857 or WGS84 UTM are); {REPROJECT_HINT}")
