"""GeoJSON import: LineStrings and MultiLineStrings meeting at shared vertices."""

import json

import pytest

from uavpatrol.errors import UserError
from uavpatrol.sim.generator import junction_kind
from uavpatrol.sim.geojson import read_geojson
from uavpatrol.sim.world import load_world


def line(coords, **props):
    return {"type": "Feature", "properties": props, "geometry": {"type": "LineString", "coordinates": coords}}


COLLECTION = {"type": "FeatureCollection", "features": [
    # east-west avenue through (8.001, 47) and (8.002, 47)
    line([[8.000, 47.0], [8.001, 47.0], [8.002, 47.0], [8.003, 47.0]], highway="primary", lanes="4"),
    # a lane crossing the avenue at (8.001, 47): an X
    line([[8.001, 47.001], [8.001, 47.0], [8.001, 46.999]], width="5.5 m", surface="paving_stones"),
    # two paths of one MultiLineString: a T at (8.002, 47) and a Y off the lane's north end
    {"type": "Feature", "properties": {"highway": "path"}, "geometry": {"type": "MultiLineString", "coordinates": [
        [[8.002, 47.0], [8.002, 46.9985]],
        [[8.001, 47.001], [8.0015, 47.002]],
    ]}},
    {"type": "Feature", "properties": {"name": "a lake"}, "geometry": {"type": "Polygon", "coordinates": []}},
]}


def test_geojson_roads_and_junctions(tmp_path):
    path = tmp_path / "roads.geojson"
    path.write_text(json.dumps(COLLECTION))
    net, origin = read_geojson(path)
    assert len(net.roads) == 7  # avenue 3 pieces, lane 2, paths 1 + 1
    assert len(net.nodes) == 8
    kinds = sorted(junction_kind(net, n) for n in net.nodes)
    assert kinds.count("X") == 1 and kinds.count("T") == 1 and kinds.count("dead_end") == 5
    assert kinds.count("bend") == 1  # lane end + path: two roads at a node
    assert origin == pytest.approx((47.00025, 8.0015))
    widths = sorted({(r.name, r.width_m, r.surface, r.lanes) for r in net.roads})
    assert widths == [("path", 2.0, "dirt", 0), ("primary", 14.0, "asphalt", 4), ("residential", 5.5, "paving", 0)]


def test_a_bare_geometry_loads_as_a_world(tmp_path):
    path = tmp_path / "one.json"
    path.write_text(json.dumps({"type": "LineString", "coordinates": [[8.0, 47.0], [8.0, 47.001]]}))
    world = load_world(str(path))
    assert world.source == "geojson" and world.to_meta()["roads"] == 1
    assert world.roads.roads[0].length_m == pytest.approx(111.17, abs=0.01)  # 1e-3 deg of latitude at 47 deg


@pytest.mark.parametrize("content, message", [
    ("{not json", "not valid JSON"),
    ('{"features": []}', "not GeoJSON"),
    ('{"type": "FeatureCollection", "features": []}', "holds no roads"),
    ('{"type": "LineString", "coordinates": [[800, 47], [8, 47.1]]}', "WGS84"),
    ('{"type": "LineString", "coordinates": [["a"], [8, 47.1]]}', "malformed coordinate"),
])
def test_bad_geojson_is_a_user_error_naming_the_file(tmp_path, content, message):
    path = tmp_path / "bad.geojson"
    path.write_text(content)
    with pytest.raises(UserError, match=message) as err:
        load_world(str(path))
    assert "bad.geojson" in str(err.value)
