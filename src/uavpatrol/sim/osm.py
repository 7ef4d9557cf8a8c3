"""Reading OpenStreetMap road geometry: ``.osm`` XML (xml.etree) and ``.osm.pbf`` (osmium).

Both return ``(RoadNetwork, origin_lat_lon)`` built by
:func:`uavpatrol.sim.road_import.network_from_ways`, and raise UserError naming the
file for anything wrong with it: unreadable, malformed, or without roads.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import osmium

from uavpatrol.errors import UserError
from uavpatrol.sim.road_import import DEFAULT_HIGHWAYS, NoRoadsError, Way, network_from_ways, road_attributes
from uavpatrol.sim.roads import RoadNetwork


def _no_roads(path: Path, why: str) -> UserError:
    return UserError(f"{path} holds no roads ({why}); export an area with highway=* ways, "
                     "e.g. from openstreetmap.org 'Export' or an extract cut with osmium")


def read_osm_xml(path, highways: tuple[str, ...] = DEFAULT_HIGHWAYS) -> tuple[RoadNetwork, tuple[float, float]]:
    """Roads of the patrollable ``highways`` classes in an OpenStreetMap XML file."""
    path = Path(path)
    try:
        root = ET.parse(path).getroot()
    except OSError as exc:
        raise UserError(f"cannot read {path}: {exc.strerror}; check the path and its permissions") from exc
    except ET.ParseError as exc:
        raise UserError(f"{path} is not valid OpenStreetMap XML ({exc}); re-export it or give a .osm.pbf file") from exc
    if root.tag != "osm":
        raise UserError(f"{path} is XML but not OpenStreetMap data (root element <{root.tag}>, expected <osm>)")
    positions: dict[int, tuple[float, float]] = {}
    ways = []
    try:
        for el in root:
            if el.tag == "node" and el.get("visible") != "false":
                positions[int(el.get("id"))] = (float(el.get("lat")), float(el.get("lon")))
            elif el.tag == "way" and el.get("visible") != "false":
                tags = {t.get("k"): t.get("v") for t in el.findall("tag")}
                refs = tuple(int(nd.get("ref")) for nd in el.findall("nd"))
                ways.append(Way(int(el.get("id")), refs, tags))
    except (TypeError, ValueError) as exc:
        raise UserError(f"{path} has a node or way with a missing or bad id/lat/lon/ref ({exc}); "
                        "re-export the file") from exc
    try:
        return network_from_ways(positions, ways, highways)
    except NoRoadsError as exc:
        raise _no_roads(path, str(exc)) from exc


def read_osm_pbf(path, highways: tuple[str, ...] = DEFAULT_HIGHWAYS) -> tuple[RoadNetwork, tuple[float, float]]:
    """Roads of the patrollable ``highways`` classes in an OpenStreetMap PBF file (two
    passes: road ways, then their nodes)."""
    path = Path(path)
    try:
        with open(path, "rb") as fh:
            fh.read(1)
        ways = []
        for obj in osmium.FileProcessor(str(path), osmium.osm.WAY):
            tags = dict(obj.tags)
            if road_attributes(tags, highways) is not None:
                ways.append(Way(obj.id, tuple(n.ref for n in obj.nodes), tags))
        needed = {n for way in ways for n in way.nodes}
        positions = {}
        if needed:
            for obj in osmium.FileProcessor(str(path), osmium.osm.NODE):
                if obj.id in needed and obj.location.valid():
                    positions[obj.id] = (obj.location.lat, obj.location.lon)
    except OSError as exc:
        raise UserError(f"cannot read {path}: {exc.strerror}; check the path and its permissions") from exc
    except RuntimeError as exc:
        raise UserError(f"{path} is not a valid OpenStreetMap PBF file ({exc}); re-download or re-export it") from exc
    try:
        return network_from_ways(positions, ways, highways)
    except NoRoadsError as exc:
        raise _no_roads(path, str(exc)) from exc
