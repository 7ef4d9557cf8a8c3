"""Turning imported ways (node ids + OpenStreetMap-style tags) into a road network.

Shared by every road-file reader: ``highway=*`` ways of the patrollable classes
(:data:`DEFAULT_HIGHWAYS`, or those given) become roads, widths come from the ``width``
tag or the road class and its lanes, ``surface`` maps onto our surfaces, positions are
projected to local ENU metres around the centre of the data (which becomes
``origin_lat_lon``), ways are split at every node two ways share (or a way passes twice),
except where ways on different levels (``layer``, ``bridge``, ``tunnel``) pass through the
same node, and :func:`uavpatrol.sim.road_graph.simplify` turns the pieces into junctions a
person would name. Pure numpy.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, replace

import numpy as np

from uavpatrol.sim import projection
from uavpatrol.sim.road_graph import Piece, simplify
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


DEFAULT_HIGHWAYS = tuple(k for k in HIGHWAY_CLASSES if k not in ("motorway", "motorway_link", "steps"))
"""Patrollable by default: every class but motorways (no place for a patrol) and steps."""
MINOR_SERVICES = {"parking_aisle", "driveway", "drive-through"}
"""``service=*`` kinds left out: lanes of a car park and the way into a garage, not roads to patrol."""
MAPPED_WITH_ROADS = {"sidewalk", "crossing", "traffic_island"}
"""``footway=*`` / ``cycleway=*`` kinds left out: sidewalks, crossings and cycle lanes mapped
as ways of their own beside or across a road that is already there."""
LANE_WIDTH_M = 3.2


def parse_highways(text: str | None) -> tuple[str, ...]:
    """The patrollable classes of a ``--highways`` value: a comma-separated list of
    highway classes and the words ``default`` (:data:`DEFAULT_HIGHWAYS`) and ``all``;
    None or "" gives the default. ValueError naming an unknown class."""
    if not text:
        return DEFAULT_HIGHWAYS
    chosen: list[str] = []
    for item in (t.strip() for t in text.split(",")):
        names = {"default": DEFAULT_HIGHWAYS, "all": tuple(HIGHWAY_CLASSES)}.get(item, (item,))
        for name in names:
            if name not in HIGHWAY_CLASSES:
                raise ValueError(f"unknown highway class {name!r} in {text!r}; use 'default', 'all' or "
                                 f"classes of {', '.join(HIGHWAY_CLASSES)}")
            if name not in chosen:
                chosen.append(name)
    return tuple(chosen)


def road_attributes(tags: dict, highways: tuple[str, ...] = DEFAULT_HIGHWAYS) -> dict | None:
    """Width, surface, lanes, sidewalk and kerb of a ``highway=*`` way; None if it is no
    road of the patrollable ``highways`` classes."""
    highway = tags.get("highway")
    if highway not in HIGHWAY_CLASSES or highway not in highways or tags.get("area") == "yes":
        return None
    if tags.get("service") in MINOR_SERVICES or tags.get(highway) in MAPPED_WITH_ROADS:
        return None
    width, lanes, surface, sidewalk = HIGHWAY_CLASSES[highway]
    lanes_tag = tags.get("lanes", "")
    if lanes_tag.isdigit() and 0 < int(lanes_tag) <= 10:
        lanes = int(lanes_tag)
        if "width" not in tags and lanes > 0:
            width = max(width, LANE_WIDTH_M * lanes)
    elif is_oneway(tags) and lanes > 0:
        lanes = max(1, lanes // 2)  # as wide as the class: a one-way street is a whole street
    width = parse_width_m(tags.get("width")) or min(width, MAX_WIDTH_M)
    surface = SURFACE_TAGS.get(tags.get("surface", ""), surface)
    sidewalk_tag = tags.get("sidewalk")
    if sidewalk_tag in ("both", "left", "right", "yes"):
        sidewalk = max(sidewalk, 1.8)
    elif sidewalk_tag in ("no", "none", "separate"):
        sidewalk = 0.0
    return {"width_m": float(width), "surface": surface, "lanes": lanes if surface == "asphalt" else 0,
            "sidewalk_m": float(sidewalk), "kerb": sidewalk > 0, "name": tags.get("name", highway)}


def is_roundabout(tags: dict) -> bool:
    return tags.get("junction") in ("roundabout", "circular")


def is_oneway(tags: dict) -> bool:
    return tags.get("oneway") in ("yes", "1", "true", "-1", "reverse") or is_roundabout(tags)


def level(tags: dict) -> int:
    """The way's level: its ``layer`` tag, else 1 on a bridge, -1 in a tunnel, else 0."""
    layer = tags.get("layer", "").strip()
    if re.fullmatch(r"[+-]?[0-9]+", layer):
        return int(layer)
    if tags.get("bridge", "no") not in ("no", "false", "0"):
        return 1
    if tags.get("tunnel", "no") not in ("no", "false", "0"):
        return -1
    return 0


def _level_nodes(runs: list[tuple[list[int], dict, Way]]) -> list[list[tuple[int, int]]]:
    """Each run's nodes as graph keys ``(node, level)``: a node that ways of different levels
    pass THROUGH (a bridge drawn sharing a node with the road below) is one node per level;
    a way that ends there (a bridge's end) meets every level passing through, else its own."""
    through: dict[int, set[int]] = {}
    for run, _, way in runs:
        for node in run[1:-1]:
            through.setdefault(node, set()).add(level(way.tags))
    keyed = []
    for run, _, way in runs:
        own = level(way.tags)
        keys = []
        for k, node in enumerate(run):
            levels = through.get(node, set())
            if len(levels) <= 1:
                keys.append((node, 0))
            elif 0 < k < len(run) - 1 or own in levels:
                keys.append((node, own))
            else:
                keys.append((node, min(levels, key=lambda v: (abs(v - own), v))))
        keyed.append(keys)
    return keyed


def network_from_ways(positions: dict[int, tuple[float, float]], ways: list[Way],
                      highways: tuple[str, ...] = DEFAULT_HIGHWAYS) -> tuple[RoadNetwork, tuple[float, float]]:
    """A road network from node positions ``id -> (lat, lon)`` [deg] and ways, of the
    patrollable ``highways`` classes, simplified by :func:`uavpatrol.sim.road_graph.simplify`.

    The origin is the centre of the bounding box of the road nodes. Nodes missing from
    ``positions`` split a way (as an extract clipped at its border does). Raises
    NoRoadsError if no way is a road with at least two known nodes.
    """
    runs = []
    for way in ways:
        attrs = road_attributes(way.tags, highways)
        if attrs is None:
            continue
        run: list[int] = []
        for node in list(way.nodes) + [None]:
            if node is not None and node in positions:
                if not run or run[-1] != node:
                    run.append(node)
                continue
            if len(run) >= 2:
                runs.append((run, attrs, way))
            run = []
    if not runs:
        classes = "patrollable " if tuple(highways) != tuple(HIGHWAY_CLASSES) else ""
        raise NoRoadsError(f"no {classes}highway=* line with two or more known points"
                           + ("; motorways and steps are left out unless --highways names them" if classes else ""))
    used = sorted({n for run, _, _ in runs for n in run})
    lat = np.array([positions[n][0] for n in used])
    lon = np.array([positions[n][1] for n in used])
    origin = (float((lat.min() + lat.max()) / 2), float((lon.min() + lon.max()) / 2))
    x, y = projection.xy_from_lat_lon(lat, lon, origin)
    xy = {n: np.array([x[k], y[k]]) for k, n in enumerate(used)}
    keyed = _level_nodes(runs)
    uses: dict[tuple[int, int], int] = {}
    for keys in keyed:
        for k, key in enumerate(keys):
            uses[key] = uses.get(key, 0) + (2 if k in (0, len(keys) - 1) else 1)
    splits = {key for key, count in uses.items() if count >= 2}  # ends of ways and shared nodes
    graph_id = {key: i for i, key in enumerate(sorted(uses))}
    pieces = []
    for (run, attrs, way), keys in zip(runs, keyed):
        start = 0
        for k in range(1, len(keys)):
            if keys[k] in splits or k == len(keys) - 1:
                pts = np.array([xy[n] for n in run[start:k + 1]])
                keep = np.concatenate([[True], np.linalg.norm(np.diff(pts, axis=0), axis=1) > 1e-6])
                if keep.sum() >= 2:
                    pieces.append(Piece(graph_id[keys[start]], graph_id[keys[k]], pts[keep], attrs,
                                        way.tags["highway"], is_oneway(way.tags), is_roundabout(way.tags)))
                start = k
    nodes = {graph_id[key]: xy[key[0]] for key in uses}
    nodes, pieces = simplify(nodes, pieces)
    pieces = _open_loops(nodes, pieces)
    if not pieces:
        raise NoRoadsError("every highway=* line has zero length")
    used_nodes = sorted({p.a for p in pieces} | {p.b for p in pieces})
    renumber = {n: i for i, n in enumerate(used_nodes)}
    roads = [Road(k, renumber[p.a], renumber[p.b], p.points_m, **p.attrs) for k, p in enumerate(pieces)]
    return RoadNetwork({renumber[n]: nodes[n] for n in used_nodes}, roads), origin


def _open_loops(nodes: dict[int, np.ndarray], pieces: list[Piece]) -> list[Piece]:
    """Every closed loop (a large roundabout, a ring road) as two roads meeting at a new node
    at its middle point, so that every road joins two different nodes (``nodes`` gains those
    nodes); a loop too short for it goes."""
    fresh = max(nodes, default=-1) + 1
    out = []
    for piece in pieces:
        if piece.a != piece.b:
            out.append(piece)
        elif len(piece.points_m) >= 3:
            mid = len(piece.points_m) // 2
            nodes[fresh] = piece.points_m[mid]
            out += [replace(piece, b=fresh, points_m=piece.points_m[:mid + 1]),
                    replace(piece, a=fresh, points_m=piece.points_m[mid:])]
            fresh += 1
    return out


def ways_from_lines(lines) -> tuple[dict[int, tuple[float, float]], list[Way]]:
    """Node positions and ways from lines given as ``(points, tags)``, ``points`` a sequence of
    ``(lat, lon)`` [deg]: lines meet where they share a vertex (equal to 1e-7 deg, about 1 cm),
    as in GeoJSON, shapefiles and GeoPackages, which have no node ids."""
    positions: dict[int, tuple[float, float]] = {}
    ids: dict[tuple[int, int], int] = {}
    ways = []
    for points, tags in lines:
        refs = []
        for lat, lon in points:
            key = (round(float(lon) * 1e7), round(float(lat) * 1e7))
            if key not in ids:
                ids[key] = len(ids)
                positions[ids[key]] = (float(lat), float(lon))
            refs.append(ids[key])
        ways.append(Way(len(ways), tuple(refs), tags))
    return positions, ways


CLASS_FIELDS = ("highway", "fclass", "type", "road_type", "class")
"""Attribute names that hold the highway class in files other than OpenStreetMap's (first found wins)."""
TRUE_WORDS, FALSE_WORDS = {"t", "true", "yes", "1", "y"}, {"f", "false", "no", "0", "n", ""}


def tags_from_record(record: dict) -> dict:
    """OpenStreetMap-style tags from a feature's attributes (a shapefile's, a GeoPackage's,
    a GraphML edge's): names lower-cased, empty values dropped, the class taken from the
    first of :data:`CLASS_FIELDS` (a list such as ``['residential', 'tertiary']`` gives its
    first), ``oneway`` / ``bridge`` / ``tunnel`` flags such as ``T``, ``True`` or ``B`` read as
    yes or no. A line without a class counts as residential."""
    tags = {}
    for key, value in record.items():
        if value is None:
            continue
        text = str(value).strip()
        if text.startswith("[") and text.endswith("]"):  # OSMnx keeps merged ways' tags as lists
            text = text[1:-1].split(",")[0].strip().strip("'\"")
        if text:
            tags[str(key).lower()] = text
    for field in CLASS_FIELDS:
        if tags.get(field, "").lower() in HIGHWAY_CLASSES:
            tags["highway"] = tags[field].lower()
            break
    else:
        tags["highway"] = "residential"
    oneway = tags.get("oneway", "").lower()
    if oneway in ("ft", "tf", "-1"):
        tags["oneway"] = "yes"
    elif oneway in ("b",) or oneway in FALSE_WORDS:
        tags.pop("oneway", None)
    elif oneway in TRUE_WORDS:
        tags["oneway"] = "yes"
    for flag in ("bridge", "tunnel"):
        value = tags.get(flag, "").lower()
        if value in FALSE_WORDS:
            tags.pop(flag, None)
    return tags
