"""Reading an OSMnx street graph saved as GraphML (``ox.save_graphml``), with xml.etree.

Nodes carry ``x``, ``y`` in the graph's ``crs`` (WGS84 longitude/latitude, or a UTM
projection when the graph was projected); edges carry OpenStreetMap tags (``highway``,
``oneway``, ``lanes``, ``name``, ``bridge``, ``junction``...) and, where the street is
not straight, a ``geometry`` as WKT ``LINESTRING`` (from either end). A two-way street is stored twice
(u -> v and v -> u, the same line reversed) and becomes one road.
"""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET
from pathlib import Path

from uavpatrol.errors import UserError
from uavpatrol.sim import crs
from uavpatrol.sim.road_import import DEFAULT_HIGHWAYS, NoRoadsError, Way, network_from_ways, tags_from_record
from uavpatrol.sim.roads import RoadNetwork

NS = "{http://graphml.graphdrawing.org/xmlns}"
SKIPPED_EDGE_KEYS = {"geometry", "length", "reversed", "from", "to", "osmid", "key"}


def _wkt_line(text: str) -> list[tuple[float, float]]:
    m = re.fullmatch(r"\s*LINESTRING\s*\((.*)\)\s*", text, re.IGNORECASE | re.DOTALL)
    if not m:
        raise ValueError(f"not a WKT LINESTRING: {text[:40]!r}")
    return [tuple(float(v) for v in pair.split()[:2]) for pair in m.group(1).split(",")]


def read_graphml(path, highways: tuple[str, ...] = DEFAULT_HIGHWAYS) -> tuple[RoadNetwork, tuple[float, float]]:
    """Roads of the patrollable ``highways`` classes in an OSMnx GraphML street graph;
    UserError naming the file for anything wrong with it."""
    path = Path(path)
    try:
        root = ET.parse(path).getroot()
    except OSError as exc:
        raise UserError(f"cannot read {path}: {exc.strerror}; check the path and its permissions") from exc
    except ET.ParseError as exc:
        raise UserError(f"{path} is not valid GraphML XML ({exc}); save it again with osmnx.save_graphml") from exc
    if root.tag != NS + "graphml":
        raise UserError(f"{path} is XML but not GraphML (root element <{root.tag}>)")
    keys = {k.get("id"): (k.get("for"), k.get("attr.name")) for k in root.iter(NS + "key")}
    graph = root.find(NS + "graph")
    if graph is None:
        raise UserError(f"{path} holds no graph; save it with osmnx.save_graphml")

    def data(element) -> dict:
        return {keys.get(d.get("key"), (None, d.get("key")))[1]: d.text or "" for d in element.findall(NS + "data")}

    epsg = crs.epsg_from_text(data(graph).get("crs", "epsg:4326"))
    try:
        node_xy = {}
        for node in graph.iter(NS + "node"):
            attrs = data(node)
            node_xy[node.get("id")] = (float(attrs["x"]), float(attrs["y"]))
        edges = []
        for edge in graph.iter(NS + "edge"):
            attrs = data(edge)
            u, v = edge.get("source"), edge.get("target")
            line = _wkt_line(attrs["geometry"]) if attrs.get("geometry") else [node_xy[u], node_xy[v]]
            if math.dist(line[0], node_xy[u]) > math.dist(line[-1], node_xy[u]):
                line = line[::-1]  # OSMnx may store an edge's geometry from v to u
            edges.append((u, v, line, attrs))
    except (KeyError, ValueError) as exc:
        raise UserError(f"{path} has a node without x/y or an edge with a bad geometry or end ({exc}); "
                        "save it again with osmnx.save_graphml") from None
    ids = {name: k for k, name in enumerate(node_xy)}
    points: dict[int, tuple[float, float]] = {ids[n]: xy for n, xy in node_xy.items()}
    ways, seen = [], set()
    for u, v, line, attrs in edges:
        signature = tuple((round(x, 3), round(y, 3)) for x, y in line)
        if (v, u, signature[::-1]) in seen:
            continue  # the other direction of a two-way street
        seen.add((u, v, signature))
        inner = []
        for xy in line[1:-1]:
            points[len(points)] = xy
            inner.append(len(points) - 1)
        tags = tags_from_record({k: val for k, val in attrs.items() if k not in SKIPPED_EDGE_KEYS})
        ways.append(Way(len(ways), (ids[u], *inner, ids[v]), tags))
    if points:
        x, y = zip(*points.values())
        try:
            lat, lon = crs.lat_lon(x, y, epsg, f"{path}")
        except ValueError as exc:
            raise UserError(str(exc)) from None
        positions = {n: (float(a), float(b)) for n, a, b in zip(points, lat, lon)}
    else:
        positions = {}
    try:
        return network_from_ways(positions, ways, highways)
    except NoRoadsError as exc:
        raise UserError(f"{path} holds no roads ({exc}); give an OSMnx street graph") from exc
