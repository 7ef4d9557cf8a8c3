"""Road networks from the other vector forms real extracts come in: shapefile, GeoPackage, OSMnx GraphML."""

import math
import sqlite3
import struct

import pytest
import shapefile

from uavpatrol.errors import UserError
from uavpatrol.sim.crs import epsg_from_text, lat_lon
from uavpatrol.sim.generator import junction_kind
from uavpatrol.sim.road_import import tags_from_record
from uavpatrol.sim.wkb import lines_from_gpkg_blob, lines_from_wkb
from uavpatrol.sim.world import load_world

# a T: a street west -> east through (8.001, 47.0), a lane north from there (lon, lat)
STREET = [(8.000, 47.0), (8.001, 47.0), (8.002, 47.0)]
LANE = [(8.001, 47.0), (8.001, 47.001)]
WGS84_WKT = 'GEOGCS["WGS 84",DATUM["WGS_1984",SPHEROID["WGS 84",6378137,298.257223563]],AUTHORITY["EPSG","4326"]]'


def assert_t_junction(world):
    kinds = sorted(junction_kind(world.roads, n) for n in world.roads.nodes)
    assert kinds == ["T", "dead_end", "dead_end", "dead_end"]
    widths = sorted((r.name, r.width_m) for r in world.roads.roads)
    assert widths == [("Lane", 4.0), ("Street", 9.0), ("Street", 9.0)]
    # 1e-3 deg of latitude at 47 deg is 111.17 m
    assert max(r.length_m for r in world.roads.roads) == pytest.approx(111.17, abs=0.01)


def test_a_shapefile_of_osm_lines(tmp_path):
    with shapefile.Writer(str(tmp_path / "roads"), shapeType=shapefile.POLYLINE) as w:
        w.field("TYPE", "C", 12)
        w.field("NAME", "C", 32)
        w.field("ONEWAY", "C", 4)
        w.line([list(STREET)])
        w.record("tertiary", "Street", "")
        w.line([list(LANE)])
        w.record("service", "Lane", "F")
    (tmp_path / "roads.prj").write_text(WGS84_WKT)
    world = load_world(str(tmp_path / "roads.shp"))
    assert world.source == "shapefile"
    assert_t_junction(world)


def wkb_line(points) -> bytes:
    return struct.pack("<BII", 1, 2, len(points)) + b"".join(struct.pack("<dd", *p) for p in points)


def test_a_geopackage_of_web_mercator_lines(tmp_path):
    r = 6378137.0

    def mercator(lon, lat):
        return math.radians(lon) * r, r * math.log(math.tan(math.pi / 4 + math.radians(lat) / 2))

    path = tmp_path / "streets.gpkg"
    db = sqlite3.connect(path)
    db.execute("CREATE TABLE gpkg_spatial_ref_sys (srs_name TEXT, srs_id INTEGER, organization TEXT, "
               "organization_coordsys_id INTEGER, definition TEXT)")
    db.execute("INSERT INTO gpkg_spatial_ref_sys VALUES ('WGS 84 / Pseudo-Mercator', 3857, 'EPSG', 3857, '')")
    db.execute("CREATE TABLE gpkg_geometry_columns (table_name TEXT, column_name TEXT, geometry_type_name TEXT, "
               "srs_id INTEGER, z INTEGER, m INTEGER)")
    db.execute("INSERT INTO gpkg_geometry_columns VALUES ('streets', 'geom', 'LINESTRING', 3857, 0, 0)")
    db.execute("CREATE TABLE streets (fid INTEGER PRIMARY KEY, geom BLOB, highway TEXT, name TEXT)")
    for line, highway, name in ((STREET, "tertiary", "Street"), (LANE, "service", "Lane")):
        blob = b"GP\x00\x01" + struct.pack("<i", 3857) + wkb_line([mercator(*p) for p in line])
        db.execute("INSERT INTO streets (geom, highway, name) VALUES (?, ?, ?)", (blob, highway, name))
    db.commit()
    db.close()
    world = load_world(str(path))
    assert world.source == "geopackage"
    assert_t_junction(world)


def test_an_osmnx_graphml_street_graph(tmp_path):
    # a two-way street is stored both ways; the lane has its geometry as WKT, from its far end
    nodes = {"1": STREET[0], "2": STREET[1], "3": STREET[2], "4": LANE[1]}
    keys = ('<key id="d0" for="graph" attr.name="crs"/><key id="d1" for="node" attr.name="x"/>'
            '<key id="d2" for="node" attr.name="y"/><key id="d3" for="edge" attr.name="highway"/>'
            '<key id="d4" for="edge" attr.name="name"/><key id="d5" for="edge" attr.name="geometry"/>'
            '<key id="d6" for="edge" attr.name="oneway"/>')
    body = "".join(f'<node id="{n}"><data key="d1">{x}</data><data key="d2">{y}</data></node>'
                   for n, (x, y) in nodes.items())
    street = '<data key="d3">tertiary</data><data key="d4">Street</data><data key="d6">False</data>'
    for u, v in (("1", "2"), ("2", "1"), ("2", "3"), ("3", "2")):
        body += f'<edge source="{u}" target="{v}">{street}</edge>'
    body += ('<edge source="2" target="4"><data key="d3">[\'service\', \'residential\']</data>'
             '<data key="d4">Lane</data><data key="d5">LINESTRING (8.001 47.001, 8.001 47.0005, 8.001 47.0)</data>'
             '<data key="d6">True</data></edge>')
    path = tmp_path / "graph.graphml"
    path.write_text('<?xml version="1.0"?><graphml xmlns="http://graphml.graphdrawing.org/xmlns">' + keys
                    + '<graph edgedefault="directed"><data key="d0">epsg:4326</data>' + body + "</graph></graphml>")
    world = load_world(str(path))
    assert world.source == "graphml"
    kinds = sorted(junction_kind(world.roads, n) for n in world.roads.nodes)
    assert kinds == ["T", "dead_end", "dead_end", "dead_end"]
    # the one-way service lane: as wide as its class (a one-way street is a whole street)
    assert sorted((r.name, r.width_m) for r in world.roads.roads) == [("Lane", 4.0), ("Street", 9.0), ("Street", 9.0)]
    lane = next(r for r in world.roads.roads if r.name == "Lane")
    assert lane.length_m == pytest.approx(111.17, abs=0.01)  # not there and back


def test_wkb_and_geopackage_blobs():
    assert lines_from_wkb(wkb_line([(1.0, 2.0), (3.0, 4.0)])) == [[(1.0, 2.0), (3.0, 4.0)]]
    multi = struct.pack("<BII", 1, 5, 2) + wkb_line([(0.0, 0.0), (1.0, 0.0)]) + wkb_line([(5.0, 5.0), (6.0, 6.0)])
    assert lines_from_wkb(multi) == [[(0.0, 0.0), (1.0, 0.0)], [(5.0, 5.0), (6.0, 6.0)]]
    z_line = struct.pack("<BII", 1, 1002, 2) + struct.pack("<ddddddd", 1, 2, 9, 3, 4, 9, 0)[:48]
    assert lines_from_wkb(z_line) == [[(1.0, 2.0), (3.0, 4.0)]]
    point = struct.pack("<BIdd", 1, 1, 1.0, 2.0)
    assert lines_from_wkb(point) == []
    envelope = b"GP\x00\x03" + struct.pack("<i", 4326) + struct.pack("<dddd", 0, 1, 0, 1) + wkb_line([(0, 0), (1, 1)])
    assert lines_from_gpkg_blob(envelope) == ([[(0.0, 0.0), (1.0, 1.0)]], 4326)
    with pytest.raises(ValueError, match="truncated"):
        lines_from_wkb(wkb_line([(1.0, 2.0), (3.0, 4.0)])[:-4])


def test_coordinate_systems_and_attribute_tags():
    assert epsg_from_text("+proj=utm +zone=18 +ellps=WGS84 +datum=WGS84 +units=m +no_defs") == 32618
    assert epsg_from_text("epsg:3857") == 3857 and epsg_from_text(WGS84_WKT) == 4326
    lat, lon = lat_lon([500000.0], [0.0], 32631, "x")
    assert (float(lat[0]), float(lon[0])) == pytest.approx((0.0, 3.0), abs=1e-9)
    with pytest.raises(ValueError, match="EPSG:5514, which is not supported.*ogr2ogr"):
        lat_lon([0.0], [0.0], 5514, "streets.gpkg")
    assert tags_from_record({"FCLASS": "primary", "ONEWAY": "T", "BRIDGE": "F", "NAME": None}) == {
        "fclass": "primary", "highway": "primary", "oneway": "yes"}
    assert tags_from_record({"name": "x"})["highway"] == "residential"


def test_a_geopackage_without_line_layers_says_so(tmp_path):
    path = tmp_path / "blocks.gpkg"
    db = sqlite3.connect(path)
    db.execute("CREATE TABLE gpkg_geometry_columns (table_name TEXT, column_name TEXT, geometry_type_name TEXT, "
               "srs_id INTEGER, z INTEGER, m INTEGER)")
    db.execute("INSERT INTO gpkg_geometry_columns VALUES ('buildings', 'geom', 'POLYGON', 4326, 0, 0)")
    db.commit()
    db.close()
    with pytest.raises(UserError, match=r"blocks.gpkg holds no roads \(no line layer; layers: buildings \(POLYGON\)\)"):
        load_world(str(path))
    junk = tmp_path / "junk.gpkg"
    junk.write_text("not sqlite")
    with pytest.raises(UserError, match="junk.gpkg is not a readable GeoPackage"):
        load_world(str(junk))
