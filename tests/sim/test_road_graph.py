"""The road-graph rules on small hand-written OpenStreetMap files: what a person at the crossing would say."""

import math

import numpy as np
import pytest

from uavpatrol.sim import projection
from uavpatrol.sim.generator import junction_kind
from uavpatrol.sim.osm import read_osm_xml
from uavpatrol.sim.road_import import DEFAULT_HIGHWAYS, parse_highways

ORIGIN = (47.0, 8.0)


def write_osm(path, nodes: dict[int, tuple[float, float]], ways: list[tuple[list[int], dict]]):
    """An .osm file of ``nodes`` (id -> (x, y) [m] around ORIGIN) and ``ways`` (node ids, tags).
    A far-away pair of nodes on a footway pins the data's centre (the origin) to ORIGIN."""
    xs = [x for x, _ in nodes.values()]
    ys = [y for _, y in nodes.values()]
    half = max(max(map(abs, xs)), max(map(abs, ys))) + 50.0
    nodes = {**nodes, 9001: (-half, -half), 9002: (half, half), 9003: (half, -half)}
    ways = ways + [([9001, 9003, 9002], {"highway": "footway"})]
    kx, ky = projection.metres_per_degree(ORIGIN[0])
    lines = ["<osm version='0.6'>"]
    for n, (x, y) in nodes.items():
        lines.append(f"<node id='{n}' lat='{ORIGIN[0] + y / ky:.9f}' lon='{ORIGIN[1] + x / kx:.9f}'/>")
    for k, (refs, tags) in enumerate(ways):
        lines.append(f"<way id='{k + 1}'>" + "".join(f"<nd ref='{r}'/>" for r in refs)
                     + "".join(f"<tag k='{a}' v='{b}'/>" for a, b in tags.items()) + "</way>")
    path.write_text("\n".join(lines + ["</osm>"]))
    net, origin = read_osm_xml(path)
    assert origin == pytest.approx(ORIGIN, abs=1e-9)
    return net


def main_roads(net):
    """The network without the pinning footway: [(start xy, end xy, length, width, lanes)] sorted."""
    out = []
    for r in net.roads:
        if r.name == "footway":
            continue
        a, b = np.round(r.points_m[0], 2), np.round(r.points_m[-1], 2)
        if tuple(b) < tuple(a):
            a, b = b, a
        out.append((tuple(a), tuple(b), round(r.length_m, 2), round(r.width_m, 2), r.lanes))
    return sorted(out)


def kinds(net):
    footway_nodes = {n for r in net.roads if r.name == "footway" for n in (r.start_node, r.end_node)}
    return sorted(junction_kind(net, n) for n in net.nodes if n not in footway_nodes)


def test_a_small_roundabout_is_one_junction_at_its_centre(tmp_path):
    ring = {i + 1: (15.0 * math.cos(i * math.pi / 4), 15.0 * math.sin(i * math.pi / 4)) for i in range(8)}
    arms = {11: (115.0, 0.0), 13: (0.0, 115.0), 15: (-115.0, 0.0), 17: (0.0, -115.0)}
    ways = [([1, 2, 3, 4, 5, 6, 7, 8, 1], {"highway": "tertiary", "junction": "roundabout", "name": "ring"})]
    ways += [([k - 10, k], {"highway": "residential", "name": f"arm {k}"}) for k in arms]
    net = write_osm(tmp_path / "roundabout.osm", {**ring, **arms}, ways)
    assert kinds(net) == ["X", "dead_end", "dead_end", "dead_end", "dead_end"]
    assert main_roads(net) == [((-115.0, 0.0), (0.0, 0.0), 115.0, 7.0, 2), ((0.0, -115.0), (0.0, 0.0), 115.0, 7.0, 2),
                               ((0.0, 0.0), (0.0, 115.0), 115.0, 7.0, 2), ((0.0, 0.0), (115.0, 0.0), 115.0, 7.0, 2)]


def test_a_dual_carriageway_crossing_is_one_crossroads_of_one_wide_road(tmp_path):
    # two one-way carriageways 16 m apart from x = -200 to 200, joined into one road beyond;
    # a two-way street crosses both at x = 0
    nodes = {1: (-300.0, 0.0), 2: (-200.0, 0.0), 3: (-180.0, 8.0), 4: (0.0, 8.0), 5: (180.0, 8.0), 6: (200.0, 0.0),
             7: (300.0, 0.0), 13: (-180.0, -8.0), 14: (0.0, -8.0), 15: (180.0, -8.0),
             21: (0.0, 200.0), 22: (0.0, -200.0)}
    primary = {"highway": "primary", "name": "Avenue"}
    ways = [([1, 2], primary), ([6, 7], primary),
            ([6, 5, 4, 3, 2], {**primary, "oneway": "yes"}), ([2, 13, 14, 15, 6], {**primary, "oneway": "yes"}),
            ([21, 4, 14, 22], {"highway": "residential", "name": "Street"})]
    net = write_osm(tmp_path / "dual.osm", nodes, ways)
    assert kinds(net) == ["X", "bend", "bend", "dead_end", "dead_end", "dead_end", "dead_end"]
    # each carriageway: primary one-way without lanes -> the class's 14 m and half its 4 lanes; merged
    # along their middle (y = 0): the widest gap between them (15.23 m at the widest of 21 samples)
    # + half of each, 2 + 2 lanes
    assert main_roads(net) == [
        ((-300.0, 0.0), (-200.0, 0.0), 100.0, 14.0, 4), ((-200.0, 0.0), (0.0, 0.0), 200.0, 29.23, 4),
        ((0.0, -200.0), (0.0, 0.0), 200.0, 7.0, 2), ((0.0, 0.0), (0.0, 200.0), 200.0, 7.0, 2),
        ((0.0, 0.0), (200.0, 0.0), 200.0, 29.23, 4), ((200.0, 0.0), (300.0, 0.0), 100.0, 14.0, 4)]


def test_a_junction_cluster_is_one_crossing(tmp_path):
    # a side street from the north meets the road at x = 0, one from the south 6 m further east
    nodes = {1: (-100.0, 0.0), 2: (0.0, 0.0), 3: (6.0, 0.0), 4: (100.0, 0.0), 5: (0.0, 100.0), 6: (6.0, -100.0)}
    ways = [([1, 2, 3, 4], {"highway": "residential", "name": "Road"}),
            ([5, 2], {"highway": "residential", "name": "North"}), ([3, 6], {"highway": "residential", "name": "South"})]
    net = write_osm(tmp_path / "cluster.osm", nodes, ways)
    assert kinds(net) == ["X", "dead_end", "dead_end", "dead_end", "dead_end"]
    assert main_roads(net) == [((-100.0, 0.0), (3.0, 0.0), 103.0, 7.0, 2), ((0.0, 100.0), (3.0, 0.0), 100.04, 7.0, 2),
                               ((3.0, 0.0), (6.0, -100.0), 100.04, 7.0, 2), ((3.0, 0.0), (100.0, 0.0), 97.0, 7.0, 2)]


def test_a_way_split_mid_road_is_one_road_unless_the_road_changes(tmp_path):
    nodes = {1: (-100.0, 0.0), 2: (0.0, 0.0), 3: (60.0, 0.0), 4: (150.0, 0.0), 5: (250.0, 0.0), 6: (0.0, 80.0)}
    road = {"highway": "residential", "name": "Road"}
    ways = [([1, 2, 3], road), ([3, 4], road), ([4, 5], {**road, "surface": "gravel"}),
            ([2, 6], {"highway": "service", "name": "Yard"})]
    net = write_osm(tmp_path / "split.osm", nodes, ways)
    # node 3 (same road on both sides) goes; node 4 stays (asphalt meets gravel)
    assert kinds(net) == ["T", "bend", "dead_end", "dead_end", "dead_end"]
    assert main_roads(net) == [((-100.0, 0.0), (0.0, 0.0), 100.0, 7.0, 2), ((0.0, 0.0), (0.0, 80.0), 80.0, 4.0, 1),
                               ((0.0, 0.0), (150.0, 0.0), 150.0, 7.0, 2), ((150.0, 0.0), (250.0, 0.0), 100.0, 7.0, 0)]


def test_a_bridge_over_a_road_is_no_junction_even_when_it_shares_a_node(tmp_path):
    # the bridge (layer 1) was drawn through the road's node 2 below it
    nodes = {1: (-100.0, 0.0), 2: (0.0, 0.0), 3: (100.0, 0.0), 4: (0.0, -120.0), 5: (0.0, -40.0), 6: (0.0, 40.0),
             7: (0.0, 120.0)}
    ways = [([1, 2, 3], {"highway": "residential", "name": "Under"}),
            ([4, 5], {"highway": "secondary", "name": "Over"}),
            ([5, 2, 6], {"highway": "secondary", "name": "Over", "bridge": "yes", "layer": "1"}),
            ([6, 7], {"highway": "secondary", "name": "Over"})]
    net = write_osm(tmp_path / "bridge.osm", nodes, ways)
    assert kinds(net) == ["dead_end"] * 4
    assert main_roads(net) == [((-100.0, 0.0), (100.0, 0.0), 200.0, 7.0, 2), ((0.0, -120.0), (0.0, 120.0), 240.0, 11.0, 2)]


def test_slip_roads_stubs_and_classes_that_are_no_patrol_roads(tmp_path):
    nodes = {1: (-150.0, 0.0), 2: (-40.0, 0.0), 3: (0.0, 0.0), 4: (150.0, 0.0), 5: (0.0, 40.0), 6: (0.0, 150.0),
             7: (60.0, 0.0), 8: (60.0, -10.0), 9: (-80.0, 0.0), 10: (-80.0, -90.0), 11: (-120.0, 0.0),
             12: (-120.0, 60.0)}
    ways = [([1, 11, 9, 2, 3, 7, 4], {"highway": "primary", "name": "Main"}),
            ([3, 5, 6], {"highway": "secondary", "name": "Side"}),
            ([2, 5], {"highway": "primary_link"}),  # cuts the corner: part of the junction at 3
            ([7, 8], {"highway": "service"}),  # a 10 m stub
            ([9, 10], {"highway": "motorway"}), ([11, 12], {"highway": "footway", "footway": "sidewalk"})]
    net = write_osm(tmp_path / "slip.osm", nodes, ways)
    assert kinds(net) == ["T", "dead_end", "dead_end", "dead_end"]
    assert [r[2] for r in main_roads(net)] == [150.0, 150.0, 150.0]


def test_patrollable_classes():
    assert "motorway" not in DEFAULT_HIGHWAYS and "residential" in DEFAULT_HIGHWAYS
    assert parse_highways(None) == DEFAULT_HIGHWAYS
    assert parse_highways("default,motorway") == DEFAULT_HIGHWAYS + ("motorway",)
    assert parse_highways("residential, service") == ("residential", "service")
    with pytest.raises(ValueError, match="unknown highway class 'freeway'"):
        parse_highways("residential,freeway")


def test_a_sharp_corner_between_two_ways_stays_a_node(tmp_path):
    nodes = {1: (-100.0, 0.0), 2: (0.0, 0.0), 3: (0.0, 100.0), 4: (100.0, 100.0), 5: (170.0, 130.0)}
    road = {"highway": "residential", "name": "Road"}
    # 90 deg at nodes 2 and 3: corners; 23 deg at node 4: joined away
    net = write_osm(tmp_path / "corner.osm", nodes, [([1, 2], road), ([2, 3], road), ([3, 4], road), ([4, 5], road)])
    assert kinds(net) == ["bend", "bend", "dead_end", "dead_end"]
    assert [r[2] for r in main_roads(net)] == [100.0, 100.0, 176.16]
