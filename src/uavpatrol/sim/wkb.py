"""Line geometries from well-known binary (WKB, ISO and EWKB) and GeoPackage geometry blobs. Pure.

Only the line types roads come in are read: LineString and MultiLineString (with or
without Z / M, whose extra ordinates are dropped) and GeometryCollections of them; other
types give no lines.
"""

from __future__ import annotations

import struct

LINESTRING, MULTILINESTRING, COLLECTION = 2, 5, 7
GPKG_ENVELOPE_DOUBLES = {0: 0, 1: 4, 2: 6, 3: 6, 4: 8}
"""GeoPackage header envelope indicator -> number of doubles in the envelope."""


def lines_from_wkb(blob: bytes) -> list[list[tuple[float, float]]]:
    """The (x, y) lists of the lines in a WKB geometry; ValueError for a malformed blob."""
    lines: list[list[tuple[float, float]]] = []
    try:
        end = _read(memoryview(blob), 0, lines)
    except struct.error as exc:
        raise ValueError(f"truncated WKB geometry ({exc})") from exc
    if end > len(blob):
        raise ValueError("truncated WKB geometry")
    return lines


def lines_from_gpkg_blob(blob: bytes) -> tuple[list[list[tuple[float, float]]], int]:
    """(lines, srs id) of a GeoPackage geometry blob (``GP`` header + WKB); ValueError if malformed."""
    if len(blob) < 8 or blob[:2] != b"GP":
        raise ValueError("not a GeoPackage geometry (no 'GP' header)")
    flags = blob[3]
    order = "<" if flags & 1 else ">"
    srs_id = struct.unpack(order + "i", blob[4:8])[0]
    envelope = GPKG_ENVELOPE_DOUBLES.get((flags >> 1) & 7)
    if envelope is None:
        raise ValueError("GeoPackage geometry with a bad envelope indicator")
    if flags & 0x10:  # an empty geometry
        return [], srs_id
    return lines_from_wkb(bytes(blob[8 + 8 * envelope:])), srs_id


def _header(view: memoryview, at: int) -> tuple[str, int, int, int]:
    """(byte order, base type, ordinates per point, offset after the header) of the geometry at ``at``."""
    order = "<" if view[at] == 1 else ">"
    raw = struct.unpack_from(order + "I", view, at + 1)[0]
    at += 5 + (4 if raw & 0x20000000 else 0)  # EWKB: an SRID follows
    kind = raw & 0x0FFFFFFF
    dims = 2 + bool(raw & 0x80000000) + bool(raw & 0x40000000) + {1: 1, 2: 1, 3: 2}.get(kind // 1000, 0)
    return order, kind % 1000, dims, at


def _read(view: memoryview, at: int, lines: list) -> int:
    """Append the lines of the geometry at ``at``; returns where it ends."""
    order, kind, dims, body = _header(view, at)
    if kind == LINESTRING:
        count = struct.unpack_from(order + "I", view, body)[0]
        values = struct.unpack_from(order + "d" * (count * dims), view, body + 4)
        lines.append([(values[k * dims], values[k * dims + 1]) for k in range(count)])
        return body + 4 + 8 * count * dims
    if kind in (MULTILINESTRING, COLLECTION):
        count = struct.unpack_from(order + "I", view, body)[0]
        body += 4
        for _ in range(count):
            body = _read(view, body, lines)
        return body
    return _skip(view, at)


def _skip(view: memoryview, at: int) -> int:
    """Past a geometry that holds no lines (points, polygons), returning where it ends."""
    order, kind, dims, body = _header(view, at)
    if kind == 1:
        return body + 8 * dims
    count = struct.unpack_from(order + "I", view, body)[0]
    body += 4
    if kind == 3:
        for _ in range(count):
            points = struct.unpack_from(order + "I", view, body)[0]
            body += 4 + 8 * dims * points
        return body
    if kind in (4, 5, 6, 7):
        for _ in range(count):
            body = _skip(view, body)
        return body
    raise ValueError(f"unsupported WKB geometry type {kind}")
