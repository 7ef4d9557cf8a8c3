"""Reading road lines from a GeoPackage (``.gpkg``: SQLite with WKB geometries), standard library only.

Every feature table with a line geometry (LINESTRING, MULTILINESTRING, GEOMETRY...) is
read (or only the one named). Each feature's
columns are read like OpenStreetMap tags (:func:`uavpatrol.sim.road_import.tags_from_record`):
a line without a class is a residential road. Coordinates may be WGS84, Web Mercator or
WGS84 UTM (:mod:`uavpatrol.sim.crs`); lines meet where they share a vertex.
"""

from __future__ import annotations

import sqlite3
from pathlib import Path

from uavpatrol.errors import UserError
from uavpatrol.sim import crs
from uavpatrol.sim.road_import import (DEFAULT_HIGHWAYS, NoRoadsError, network_from_ways, tags_from_record,
                                       ways_from_lines)
from uavpatrol.sim.roads import RoadNetwork
from uavpatrol.sim.wkb import lines_from_gpkg_blob

LINE_TYPES = {"LINESTRING", "MULTILINESTRING", "GEOMETRY", "GEOMETRYCOLLECTION", "MULTICURVE", "CURVE"}


def _srs_epsg(db: sqlite3.Connection, srs_id: int) -> int | None:
    row = db.execute("SELECT organization, organization_coordsys_id FROM gpkg_spatial_ref_sys WHERE srs_id = ?",
                     (srs_id,)).fetchone()
    if row is None or str(row[0]).upper() != "EPSG":
        return None
    return int(row[1])


def read_geopackage(path, highways: tuple[str, ...] = DEFAULT_HIGHWAYS,
                    layer: str | None = None) -> tuple[RoadNetwork, tuple[float, float]]:
    """Roads of the patrollable ``highways`` classes in the line layers of a GeoPackage
    (only ``layer`` if given); UserError naming the file for anything wrong with it."""
    path = Path(path)
    try:
        db = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
        tables = db.execute("SELECT table_name, column_name, geometry_type_name, srs_id "
                            "FROM gpkg_geometry_columns").fetchall()
    except sqlite3.Error as exc:
        raise UserError(f"{path} is not a readable GeoPackage ({exc}); give a .gpkg written by GDAL/QGIS") from None
    try:
        lines_layers = [t for t in tables if str(t[2]).upper() in LINE_TYPES]
        if layer is not None:
            lines_layers = [t for t in lines_layers if t[0] == layer]
            if not lines_layers:
                raise UserError(f"{path} has no line layer {layer!r}; its layers: "
                                f"{', '.join(str(t[0]) for t in tables) or 'none'}")
        if not lines_layers:
            raise UserError(f"{path} holds no roads (no line layer; layers: "
                            f"{', '.join(f'{t[0]} ({t[2]})' for t in tables) or 'none'}); give a layer of road lines")
        lines = []
        for table, column, _, srs_id in lines_layers:
            epsg = _srs_epsg(db, srs_id)
            cursor = db.execute(f'SELECT * FROM "{table}"')
            names = [d[0] for d in cursor.description]
            for row in cursor:
                record = dict(zip(names, row))
                blob = record.pop(column)
                if blob is None:
                    continue
                try:
                    parts, _ = lines_from_gpkg_blob(bytes(blob))
                except ValueError as exc:
                    raise UserError(f"{path}: layer {table} has a malformed geometry ({exc}); re-export it") from exc
                tags = tags_from_record({k: v for k, v in record.items() if not isinstance(v, bytes)})
                for part in parts:
                    if len(part) < 2:
                        continue
                    x, y = zip(*part)
                    try:
                        lat, lon = crs.lat_lon(x, y, epsg, f"{path} layer {table}")
                    except ValueError as exc:
                        raise UserError(str(exc)) from None
                    lines.append((list(zip(lat.tolist(), lon.tolist())), tags))
    except sqlite3.Error as exc:
        raise UserError(f"{path} is not a readable GeoPackage ({exc}); give a .gpkg written by GDAL/QGIS") from None
    finally:
        db.close()
    positions, ways = ways_from_lines(lines)
    try:
        return network_from_ways(positions, ways, highways)
    except NoRoadsError as exc:
        raise UserError(f"{path} holds no roads ({exc})") from exc
