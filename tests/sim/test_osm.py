"""OpenStreetMap import: a small map written by the test, as XML and as PBF."""

import numpy as np
import osmium
import pytest

from uavpatrol.errors import UserError
from uavpatrol.sim.generator import junction_kind
from uavpatrol.sim.osm import read_osm_pbf, read_osm_xml
from uavpatrol.sim.world import load_world

LAT0, LON0 = 47.0, 8.0
D = 0.001  # deg: 111.3 m of latitude, 75.9 m of longitude at 47 deg
# A main street 1-2-3-4 (west -> east), a footway 5-2-6 crossing it at 2 (X), a gravel
# track 3-7-8 leaving it at 3 (T) to a dead end, a building outline and a proposed road
# (both ignored), and a one-node way (dropped).
NODES = {1: (0, 0), 2: (0, 1), 3: (0, 2), 4: (0, 3), 5: (1, 1), 6: (-1, 1), 7: (0.5, 2), 8: (1, 2.2),
         10: (2, 0), 11: (2, 0.2), 12: (2.2, 0.2), 13: (-1, 3), 14: (-1, 4)}
WAYS = [
    (101, [1, 2, 3, 4], {"highway": "residential", "name": "Main Street", "sidewalk": "both"}),
    (102, [5, 2, 6], {"highway": "footway", "width": "3"}),
    (103, [3, 7, 8], {"highway": "track", "surface": "gravel"}),
    (104, [10, 11, 12, 10], {"building": "yes"}),
    (105, [13, 14], {"highway": "proposed"}),
    (106, [4], {"highway": "service"}),
]


def node_latlon(node):
    dlat, dlon = NODES[node]
    return LAT0 + dlat * D, LON0 + dlon * D


def write_xml(path):
    lines = ["<?xml version='1.0' encoding='UTF-8'?>", "<osm version='0.6' generator='test'>"]
    for node in NODES:
        lat, lon = node_latlon(node)
        lines.append(f"  <node id='{node}' lat='{lat:.7f}' lon='{lon:.7f}'/>")
    for wid, refs, tags in WAYS:
        lines.append(f"  <way id='{wid}'>")
        lines += [f"    <nd ref='{r}'/>" for r in refs]
        lines += [f"    <tag k='{k}' v='{v}'/>" for k, v in tags.items()]
        lines.append("  </way>")
    lines.append("</osm>")
    path.write_text("\n".join(lines) + "\n")
    return path


def write_pbf(path):
    writer = osmium.SimpleWriter(str(path), overwrite=True)
    for node in NODES:
        lat, lon = node_latlon(node)
        writer.add_node(osmium.osm.mutable.Node(id=node, location=(lon, lat), tags={}))
    for wid, refs, tags in WAYS:
        writer.add_way(osmium.osm.mutable.Way(id=wid, nodes=refs, tags=tags))
    writer.close()
    return path


@pytest.fixture(params=["xml", "pbf"])
def imported(request, tmp_path):
    if request.param == "xml":
        return read_osm_xml(write_xml(tmp_path / "town.osm"))
    return read_osm_pbf(write_pbf(tmp_path / "town.osm.pbf"))


def test_roads_split_at_shared_nodes_into_junctions(imported):
    net, origin = imported
    assert len(net.roads) == 6  # main street in 3, footway in 2, track in 1
    assert len(net.nodes) == 7  # 1, 2, 3, 4, 5, 6, 8 (7 is an inner point of the track)
    kinds = sorted(junction_kind(net, n) for n in net.nodes)
    assert kinds == ["T", "X", "dead_end", "dead_end", "dead_end", "dead_end", "dead_end"]
    assert len(net.junctions()) == 2 and len(net.dead_ends()) == 5
    # origin: centre of the road nodes' bounding box (lat -1..1 D, lon 0..3 D)
    assert origin == pytest.approx((LAT0, LON0 + 1.5 * D), abs=1e-9)


def test_widths_surfaces_and_projection(imported):
    net, _ = imported
    by_name = {}
    for road in net.roads:
        by_name.setdefault(road.name, []).append(road)
    main, foot, track = by_name["Main Street"], by_name["footway"], by_name["track"]
    assert [r.width_m for r in main] == [7.0, 7.0, 7.0]
    assert all(r.sidewalk_m == 1.8 and r.kerb and r.surface == "asphalt" for r in main)
    assert [r.width_m for r in foot] == [3.0, 3.0] and foot[0].surface == "paving"
    assert track[0].width_m == 3.5 and track[0].surface == "gravel" and len(track[0].points_m) == 3
    # Main street: 3 x 0.001 deg of longitude at 47 deg (76.0 m each on the WGS84 ellipsoid), along y = 0
    assert sum(r.length_m for r in main) == pytest.approx(3 * 76.0, abs=0.3)
    pts = np.vstack([r.points_m for r in main])
    np.testing.assert_allclose(pts[:, 1], 0.0, atol=1e-6)


def test_load_world_from_osm_files(tmp_path):
    world = load_world(str(write_pbf(tmp_path / "town.osm.pbf")))
    assert world.seed is None and world.source == "osm-pbf" and world.name == "town"
    meta = world.to_meta()
    assert (meta["roads"], meta["junctions"], meta["junction_kinds"]["X"], meta["junction_kinds"]["T"]) == (6, 2, 1, 1)
    lat, lon = world.lat_lon_from_xy(*world.roads.nodes[0])
    assert (round(lat, 7), round(lon, 7)) in {tuple(round(v, 7) for v in node_latlon(n)) for n in NODES}


@pytest.mark.parametrize("content, message", [
    ("<osm><node id='1' lat='47' lon='8'/>", "not valid OpenStreetMap XML"),
    ("<gpx></gpx>", "not OpenStreetMap data"),
    ("<osm><node id='1' lat='47' lon='8'/><node id='2' lat='47' lon='8.1'/><way id='1'><nd ref='1'/>"
     "<nd ref='2'/><tag k='building' v='yes'/></way></osm>", "holds no roads"),
    ("<osm><node id='1' lat='north' lon='8'/></osm>", "bad id/lat/lon/ref"),
])
def test_bad_osm_xml_is_a_user_error_naming_the_file(tmp_path, content, message):
    path = tmp_path / "bad.osm"
    path.write_text(content)
    with pytest.raises(UserError, match=message) as err:
        load_world(str(path))
    assert "bad.osm" in str(err.value)


def test_bad_or_missing_files(tmp_path):
    junk = tmp_path / "junk.osm.pbf"
    junk.write_bytes(b"\x00\x01 this is not a pbf" * 10)
    with pytest.raises(UserError, match="junk.osm.pbf"):
        load_world(str(junk))
    with pytest.raises(UserError, match="does not exist"):
        load_world(str(tmp_path / "missing.osm"))
    odd = tmp_path / "roads.dxf"
    odd.write_text("x")
    with pytest.raises(UserError, match="unknown road file type"):
        load_world(str(odd))
    junk_shp = tmp_path / "roads.shp"
    junk_shp.write_text("x")
    with pytest.raises(UserError, match="roads.shp is not a readable shapefile"):
        load_world(str(junk_shp))
