import math

import numpy as np
import pytest

from uavpatrol.sim.roads import Road, RoadNetwork


def cross_network():
    nodes = {0: (0.0, 0.0), 1: (100.0, 0.0), 2: (-100.0, 0.0), 3: (0.0, 100.0), 4: (0.0, -100.0)}
    roads = [Road(i, 0, i, np.array([nodes[0], nodes[i]]), width_m=8.0) for i in range(1, 5)]
    return RoadNetwork(nodes, roads)


def test_nearest_point_heading_offset_and_arc():
    net = cross_network()
    rp = net.nearest((40.0, 3.0))
    assert rp.road_id == 1
    np.testing.assert_allclose(rp.point_m, (40.0, 0.0))
    assert rp.heading_rad == 0.0
    assert rp.distance_m == pytest.approx(3.0)
    assert rp.offset_m == pytest.approx(-3.0)  # left of an eastward road
    assert rp.arc_m == pytest.approx(40.0)
    assert net.nearest((40.0, -2.0)).offset_m == pytest.approx(2.0)


def test_junctions_branches_and_lengths():
    net = cross_network()
    assert net.junctions() == [0]
    assert sorted(net.dead_ends()) == [1, 2, 3, 4]
    headings = [b.heading_rad for b in net.branches(0)]
    np.testing.assert_allclose(headings, [-math.pi / 2, 0.0, math.pi / 2, math.pi])
    assert net.total_length_m == pytest.approx(400.0)
    assert net.bounds_m == (-100.0, -100.0, 100.0, 100.0)
    back = net.branches(1)[0]
    assert (back.road_id, back.from_start, back.other_node) == (1, False, 0)
    assert back.heading_rad == pytest.approx(math.pi)


def test_sharp_corners_are_nodes_of_two_roads_where_the_way_on_turns_45_deg_or_more():
    # from node 0 east to node 1, then on to nodes 2-5 (an L, a straight node, a 30 deg and a 50 deg bend)
    nodes = {0: (0.0, 0.0), 1: (100.0, 0.0), 2: (100.0, 100.0), 3: (100.0, 200.0),
             4: (100.0 + 100 * math.sin(math.radians(30)), 200.0 + 100 * math.cos(math.radians(30))),
             5: (0.0, 0.0)}
    nodes[5] = (nodes[4][0] + 100 * math.sin(math.radians(80)), nodes[4][1] + 100 * math.cos(math.radians(80)))
    net = RoadNetwork(nodes, [Road(i, i, i + 1, np.array([nodes[i], nodes[i + 1]]), 6.0) for i in range(5)])
    assert sorted(net.corners()) == [1, 4]         # 90 deg at node 1, 50 deg at node 4; node 2 straight, 3 30 deg
    assert sorted(net.corners(math.radians(25))) == [1, 3, 4]
    assert net.corners(math.radians(91)) == []
    assert cross_network().corners() == []          # a junction of four roads is no corner


def test_point_at_along_a_bent_road():
    nodes = {0: (0.0, 0.0), 1: (10.0, 10.0)}
    net = RoadNetwork(nodes, [Road(0, 0, 1, np.array([(0.0, 0.0), (10.0, 0.0), (10.0, 10.0)]), 4.0)])
    p, h = net.point_at(0, 15.0)
    np.testing.assert_allclose(p, (10.0, 5.0))
    assert h == pytest.approx(math.pi / 2)


def test_bad_roads_rejected():
    with pytest.raises(ValueError, match="unknown node"):
        RoadNetwork({0: (0, 0)}, [Road(0, 0, 9, np.array([(0, 0), (1, 1)]), 4.0)])
    with pytest.raises(ValueError, match="surface"):
        Road(0, 0, 1, np.array([(0, 0), (1, 1)]), 4.0, surface="lava")
