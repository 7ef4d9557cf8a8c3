"""Turning imported ways (node ids + OpenStreetMap-style tags) into a road network.

Shared by the OpenStreetMap and GeoJSON readers: ``highway=*`` ways become roads,
widths come from the ``width`` tag or the road class, ``surface`` maps onto our
surfaces, positions are projected to local ENU metres around the centre of the data
(which becomes ``origin_lat_lon``), and ways are split at every node that two ways
share (or that a way passes twice), so junctions become graph nodes. Pure numpy.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from uavpatrol.sim import projection
from uavpatrol.sim.roads import Road, RoadNetwork

# highway class -> (width [m], lanes, default surface, sidewalk [m])
HIGHWAY_CLASSES = {
    "motorway": (25.0, 6, "asphalt", 0.0), "motorway_link": (8.0, 2, "asphalt", 0.0),
    "trunk": (20.0, 4, "asphalt", 0.0), "trunk_link": (8.0, 2, "asphalt", 0.0),
    "primary": (14.0, 4, "asphalt", 2.5), "primary_link": (7.0, 2, "asphalt", 0.0),
    "secondary": (11.0, 2, "asphalt", 2.0), "secondary_link": (7.0, 2, "asphalt", 0.0),
    "tertiary": (9.0, 2, "asphalt", 2.0), "tertiary_link": (6.0, 2, "asphalt", 0.0),
    "unclassified": (6.0, 2, "asphalt", 0.0), "residential": (7.0, 2, "asphalt", 1.8),
    "living_street": (5.5, 0, "paving", 0.0), "service": (4.0, 1, "asphalt", 0.0),
    "pedestrian": (5.0, 0, "paving", 0.0), "road": (6.0, 2, "asphalt", 0.0),
    "track": (3.5, 0, "gravel", 0.0), "cycleway": (2.5, 0, "asphalt", 0.0),
    "footway": (2.0, 0, "paving", 0.0), "path": (2.0, 0, "dirt", 0.0),
    "bridleway": (2.5, 0, "dirt", 0.0), "steps": (2.0, 0, "concrete", 0.0),
    "busway": (7.0, 2, "asphalt", 0.0),
}
SURFACE_TAGS = {
    "asphalt": "asphalt", "paved": "asphalt", "chipseal": "asphalt", "metal": "asphalt",
    "concrete": "concrete", "concrete:plates": "concrete", "concrete:lanes": "concrete",
    "paving_stones": "paving", "sett": "paving", "cobblestone": "paving", "unhewn_cobblestone": "paving",
    "bricks": "paving", "wood": "paving",
    "gravel": "gravel", "fine_gravel": "gravel", "compacted": "gravel", "pebblestone": "gravel", "unpaved": "gravel",
    "dirt": "dirt", "earth": "dirt", "ground": "dirt", "mud": "dirt", "sand": "dirt", "grass": "dirt",
}
MIN_WIDTH_M, MAX_WIDTH_M = 1.0, 50.0


@dataclass(frozen=True)
class Way:
    """An imported line: its node ids in order and its tags."""

    id: int
    nodes: tuple[int, ...]
    tags: dict


class NoRoadsError(ValueError):
    """The data holds no usable ``highway=*`` line."""


def parse_width_m(value: str | None) -> float | None:
    """Metres from an OSM width tag ('7', '7.5 m', '7,5', "12'"); None if absent or unreadable."""
    if not value:
        return None
    m = re.match(r"^\s*([0-9]+(?:[.,][0-9]+)?)\s*(m|metres|meters|ft|')?\s*$", value)
    if not m:
        return None
    width = float(m.group(1).replace(",", "."))
    if m.group(2) in ("ft", "'"):
        width *= 0.3048
    return width if MIN_WIDTH_M <= width <= MAX_WIDTH_M else None


def road_attributes(tags: dict) -> dict | None:
    """Width, surface, lanes, sidewalk and kerb of a ``highway=*`` way; None if not a road."""
    highway = tags.get("highway")
    if highway not in HIGHWAY_CLASSES or tags.get("area") == "yes":
        return None
    width, lanes, surface, sidewalk = HIGHWAY_CLASSES[highway]
    lanes_tag = tags.get("lanes", "")
    if lanes_tag.isdigit() and 0 < int(lanes_tag) <= 10:
        lanes = int(lanes_tag)
        if "width" not in tags and lanes > 0:
            width = max(width, 3.2 * lanes)
    width = parse_width_m(tags.get("width")) or min(width, MAX_WIDTH_M)
    surface = SURFACE_TAGS.get(tags.get("surface", ""), surface)
    sidewalk_tag = tags.get("sidewalk")
    if sidewalk_tag in ("both", "left", "right", "yes"):
        sidewalk = max(sidewalk, 1.8)
    elif sidewalk_tag in ("no", "none", "separate"):
        sidewalk = 0.0
    return {"width_m": float(width), "surface": surface, "lanes": lanes if surface == "asphalt" else 0,
            "sidewalk_m": float(sidewalk), "kerb": sidewalk > 0, "name": tags.get("name", highway)}


def network_from_ways(positions: dict[int, tuple[float, float]], ways: list[Way]) -> tuple[RoadNetwork, tuple[float, float]]:
    """A road network from node positions ``id -> (lat, lon)`` [deg] and ways.

    The origin is the centre of the bounding box of the road nodes. Nodes missing from
    ``positions`` split a way (as an extract clipped at its border does). Raises
    NoRoadsError if no way is a road with at least two known nodes.
    """
    roads_in = []
    for way in ways:
        attrs = road_attributes(way.tags)
        if attrs is None:
            continue
        run: list[int] = []
        for node in list(way.nodes) + [None]:
            if node is not None and node in positions:
                if not run or run[-1] != node:
                    run.append(node)
                continue
            if len(run) >= 2:
                roads_in.append((run, attrs))
            run = []
    if not roads_in:
        raise NoRoadsError("no highway=* line with two or more known points")
    used = sorted({n for run, _ in roads_in for n in run})
    lat = np.array([positions[n][0] for n in used])
    lon = np.array([positions[n][1] for n in used])
    origin = (float((lat.min() + lat.max()) / 2), float((lon.min() + lon.max()) / 2))
    x, y = projection.xy_from_lat_lon(lat, lon, origin)
    xy = {n: np.array([x[k], y[k]]) for k, n in enumerate(used)}
    uses: dict[int, int] = {}
    for run, _ in roads_in:
        for k, n in enumerate(run):
            uses[n] = uses.get(n, 0) + (2 if k in (0, len(run) - 1) else 1)
    # split points: ends of ways and nodes used more than once
    splits = {n for n, count in uses.items() if count >= 2}
    pieces = []
    for run, attrs in roads_in:
        start = 0
        for k in range(1, len(run)):
            if run[k] in splits or k == len(run) - 1:
                piece = run[start:k + 1]
                if piece[0] == piece[-1]:  # a closed loop (roundabout): cut it in two
                    if len(piece) < 4:
                        start = k
                        continue
                    mid = len(piece) // 2
                    pieces.append((piece[:mid + 1], attrs))
                    pieces.append((piece[mid:], attrs))
                else:
                    pieces.append((piece, attrs))
                start = k
    ends = sorted({p[0] for p, _ in pieces} | {p[-1] for p, _ in pieces})
    node_id = {n: i for i, n in enumerate(ends)}
    roads = []
    for rid, (piece, attrs) in enumerate(pieces):
        pts = np.array([xy[n] for n in piece])
        keep = np.concatenate([[True], np.linalg.norm(np.diff(pts, axis=0), axis=1) > 1e-6])
        pts = pts[keep]
        if len(pts) < 2:
            continue
        roads.append(Road(len(roads), node_id[piece[0]], node_id[piece[-1]], pts, **attrs))
    if not roads:
        raise NoRoadsError("every highway=* line has zero length")
    used_ids = {r.start_node for r in roads} | {r.end_node for r in roads}
    nodes = {node_id[n]: xy[n] for n in ends if node_id[n] in used_ids}
    return RoadNetwork(nodes, roads), origin
