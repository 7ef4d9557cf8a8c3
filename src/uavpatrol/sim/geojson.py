"""Reading road geometry from GeoJSON (RFC 7946: WGS84 longitude, latitude).

Every LineString and MultiLineString feature becomes a road; its properties are read
like OpenStreetMap tags (``highway``, ``width``, ``surface``, ``lanes``, ``sidewalk``,
``name``), and a feature without ``highway`` counts as a residential road. Lines that
share a vertex (equal to 1e-7 deg, about 1 cm) meet at a junction there.
"""

from __future__ import annotations

import json
from pathlib import Path

from uavpatrol.errors import UserError
from uavpatrol.sim.road_import import DEFAULT_HIGHWAYS, NoRoadsError, network_from_ways, ways_from_lines
from uavpatrol.sim.roads import RoadNetwork


def _lines(geometry: dict) -> list[list]:
    """The coordinate lists of the line geometries in a GeoJSON geometry (others are ignored)."""
    kind = geometry.get("type") if isinstance(geometry, dict) else None
    coords = geometry.get("coordinates") if isinstance(geometry, dict) else None
    if kind == "LineString":
        return [coords]
    if kind == "MultiLineString":
        return list(coords or [])
    if kind == "GeometryCollection":
        return [line for g in geometry.get("geometries", []) for line in _lines(g)]
    return []


def read_geojson(path, highways: tuple[str, ...] = DEFAULT_HIGHWAYS) -> tuple[RoadNetwork, tuple[float, float]]:
    """Roads of the patrollable ``highways`` classes in a GeoJSON file: a FeatureCollection,
    a Feature or a bare geometry."""
    path = Path(path)
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise UserError(f"cannot read {path}: {exc.strerror}; check the path and its permissions") from exc
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise UserError(f"{path} is not valid JSON ({exc}); give a GeoJSON file of LineStrings") from exc
    if not isinstance(data, dict) or "type" not in data:
        raise UserError(f"{path} is JSON but not GeoJSON (no 'type'); give a FeatureCollection of LineStrings")
    if data["type"] == "FeatureCollection":
        features = data.get("features")
        if not isinstance(features, list):
            raise UserError(f"{path}: a FeatureCollection needs a 'features' list")
    elif data["type"] == "Feature":
        features = [data]
    else:
        features = [{"type": "Feature", "geometry": data, "properties": {}}]
    lines = []
    for k, feature in enumerate(features):
        if not isinstance(feature, dict):
            raise UserError(f"{path}: feature {k} is not an object")
        props = feature.get("properties") or {}
        tags = {str(key): str(value) for key, value in props.items() if value is not None}
        tags.setdefault("highway", "residential")
        for line in _lines(feature.get("geometry")):
            points = []
            try:
                for point in line:
                    lon, lat = float(point[0]), float(point[1])
                    if not (-180.0 <= lon <= 180.0 and -90.0 <= lat <= 90.0):
                        raise UserError(f"{path}: feature {k} has the point ({point[0]}, {point[1]}) outside "
                                        "longitude/latitude range; GeoJSON must be WGS84 (lon, lat) degrees")
                    points.append((lat, lon))
            except (TypeError, ValueError, IndexError) as exc:
                raise UserError(f"{path}: feature {k} has a malformed coordinate ({exc}); "
                                "a LineString is a list of [lon, lat] pairs") from exc
            lines.append((points, tags))
    positions, ways = ways_from_lines(lines)
    try:
        return network_from_ways(positions, ways, highways)
    except NoRoadsError as exc:
        raise UserError(f"{path} holds no roads ({exc}); give LineString or MultiLineString features") from exc
