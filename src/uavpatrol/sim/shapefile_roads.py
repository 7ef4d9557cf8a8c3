"""Reading road lines from an ESRI shapefile (``.shp`` with its ``.dbf`` and ``.prj``), through pyshp.

Every PolyLine shape becomes a road; its ``.dbf`` attributes are read like OpenStreetMap
tags (:func:`uavpatrol.sim.road_import.tags_from_record`: the class from ``highway``,
``fclass`` or ``type``; a line without a class is residential). The ``.prj`` names the
coordinate system (WGS84, Web Mercator or WGS84 UTM, :mod:`uavpatrol.sim.crs`); without
one the coordinates must be longitude/latitude. Lines meet where they share a vertex.
"""

from __future__ import annotations

import struct
from pathlib import Path

import shapefile

from uavpatrol.errors import UserError
from uavpatrol.sim import crs
from uavpatrol.sim.road_import import (DEFAULT_HIGHWAYS, NoRoadsError, network_from_ways, tags_from_record,
                                       ways_from_lines)
from uavpatrol.sim.roads import RoadNetwork

POLYLINE_TYPES = {shapefile.POLYLINE, shapefile.POLYLINEZ, shapefile.POLYLINEM}


def read_shapefile(path, highways: tuple[str, ...] = DEFAULT_HIGHWAYS) -> tuple[RoadNetwork, tuple[float, float]]:
    """Roads of the patrollable ``highways`` classes in a line shapefile; UserError naming the
    file for anything wrong with it."""
    path = Path(path)
    prj = path.with_suffix(".prj")
    epsg = crs.epsg_from_text(prj.read_text(errors="replace")) if prj.exists() else 4326
    try:
        with shapefile.Reader(str(path)) as reader:
            if reader.shapeType not in POLYLINE_TYPES:
                raise UserError(f"{path} holds no roads (its shapes are {reader.shapeTypeName}, not lines); "
                                "give a shapefile of road centre lines")
            names = [f[0] for f in reader.fields[1:]]
            features = [(shape, dict(zip(names, record))) for shape, record in
                        zip(reader.iterShapes(), reader.iterRecords())]
    except (shapefile.ShapefileException, struct.error, ValueError) as exc:
        raise UserError(f"{path} is not a readable shapefile ({exc}); it needs its .shx and .dbf beside it") from None
    except OSError as exc:
        raise UserError(f"cannot read {path}: {exc.strerror or exc}; check the path and its permissions") from None
    lines = []
    for shape, record in features:
        tags = tags_from_record(record)
        starts = list(shape.parts) + [len(shape.points)]
        for a, b in zip(starts[:-1], starts[1:]):
            part = shape.points[a:b]
            if len(part) < 2:
                continue
            x, y = zip(*[(p[0], p[1]) for p in part])
            try:
                lat, lon = crs.lat_lon(x, y, epsg, f"{path}" + ("" if prj.exists() else " (no .prj: read as lon/lat)"))
            except ValueError as exc:
                raise UserError(str(exc)) from None
            lines.append((list(zip(lat.tolist(), lon.tolist())), tags))
    positions, ways = ways_from_lines(lines)
    try:
        return network_from_ways(positions, ways, highways)
    except NoRoadsError as exc:
        raise UserError(f"{path} holds no roads ({exc})") from exc
