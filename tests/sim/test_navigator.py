import math

import numpy as np
import pytest

from networks import corner_network, cross_network, ring_network, straight_network
from uavpatrol.errors import UserError
from uavpatrol.sim.roads import Road, RoadNetwork
from uavpatrol.geometry.conventions import wrap_angle_rad
from uavpatrol.sim.navigator import (Leg, Navigator, NavigatorConfig, bend_turn_rad, legs_from_nodes, next_leg,
                                     random_leg_into, random_route, side_path_branch)

DT = 1 / 30
STILL = NavigatorConfig(wander_m=0.0, speed_variation=0.0)


def walk(nav, seconds):
    return [nav.step(DT) for _ in range(round(seconds / DT))]


def test_straight_walk_keeps_the_centre_line_and_heading_exactly():
    nav = Navigator(straight_network(0.0), STILL, np.random.default_rng(3), start=Leg(0, True), start_arc_m=10.0)
    states = walk(nav, 60.0)
    assert all(s.position_m[1] == 0.0 and s.heading_rad == 0.0 for s in states)
    speeds = {round(s.speed_mps, 12) for s in states}
    assert len(speeds) == 1 and 1.0 <= speeds.pop() <= 1.8
    assert states[-1].position_m[0] == pytest.approx(10.0 + 60.0 * states[-1].speed_mps)


def test_speed_per_walk_lies_in_the_walking_range_and_varies_slightly():
    base = [Navigator(straight_network(), NavigatorConfig(), np.random.default_rng(s), start=Leg(0, True),
                      start_arc_m=0.0) for s in range(24)]
    speeds = [np.array([n.step(DT).speed_mps for _ in range(600)]) for n in base]
    means = np.array([s.mean() for s in speeds])
    assert means.min() > 0.95 and means.max() < 1.85 and means.max() - means.min() > 0.5
    spreads = np.array([s.max() / s.min() - 1 for s in speeds])
    assert 0.05 < spreads.max() < 0.12  # +-5 % and a little slowing in the wander


def test_walk_round_a_curve_turns_at_speed_over_radius():
    radius = 40.0
    nav = Navigator(ring_network(radius), STILL, np.random.default_rng(0), start=Leg(0, True), start_arc_m=0.0)
    states = walk(nav, 40.0)[300:]
    rate = np.diff(np.unwrap([s.heading_rad for s in states])) / DT
    assert np.mean(rate) == pytest.approx(states[0].speed_mps / radius, rel=0.01)
    radii = [np.linalg.norm(s.position_m) for s in states]
    assert max(abs(r - radius) for r in radii) < 0.06


def test_lateral_wander_is_small_smooth_and_capped_by_road_width():
    for width, cap in ((8.0, 0.4), (2.0, 0.3)):
        nav = Navigator(straight_network(width_m=width, length_m=2000.0), NavigatorConfig(),
                        np.random.default_rng(5), start=Leg(0, True), start_arc_m=0.0)
        offsets = np.array([s.position_m[1] for s in walk(nav, 300.0)])
        assert cap * 0.5 < np.abs(offsets).max() <= cap + 0.01
        assert np.abs(np.diff(offsets)).max() < 0.01  # per frame [m]: smooth


def test_weaving_walk_swings_the_heading_and_stays_within_its_share_of_the_road():
    for width, sway_cap in ((10.0, 1.5), (2.0, 0.6)):
        nav = Navigator(straight_network(width_m=width, length_m=2000.0), NavigatorConfig(weave_m=1.5),
                        np.random.default_rng(0), start=Leg(0, True), start_arc_m=0.0)
        states = walk(nav, 60.0)
        offsets = np.array([s.position_m[1] for s in states])
        headings = np.degrees([s.heading_rad for s in states])
        assert np.abs(offsets).max() <= sway_cap + 0.4  # the sway's cap plus the plain wander
        crossings = np.count_nonzero(np.diff(np.sign(headings[30:])) != 0)
        assert crossings >= 2 * 60.0 / 8.0 - 1  # a full sway every 4-8 s: two heading sign changes
    nav = Navigator(straight_network(width_m=10.0, length_m=2000.0), NavigatorConfig(weave_m=1.5),
                    np.random.default_rng(0), start=Leg(0, True), start_arc_m=0.0)
    headings = np.degrees([s.heading_rad for s in walk(nav, 60.0)])
    assert 30.0 < np.abs(headings).max() < 45.0
    with pytest.raises(ValueError, match="weave_m"):
        NavigatorConfig(weave_m=-1.0)


def test_junction_turns_are_random_but_never_straight_back():
    net = cross_network()
    arriving = Leg(1, False)  # walking west from the east dead end into the junction
    taken = {next_leg(net, arriving, np.random.default_rng(s)) for s in range(60)}
    assert taken == {Leg(2, True), Leg(3, True), Leg(4, True)}
    assert next_leg(net, Leg(1, True), np.random.default_rng(0)) == Leg(1, False)  # dead end: turn around


def test_walker_turns_around_at_a_dead_end_and_walks_back():
    nav = Navigator(straight_network(length_m=60.0), STILL, np.random.default_rng(1), start=Leg(0, True),
                    start_arc_m=30.0)
    states = walk(nav, 60.0)
    xs = np.array([s.position_m[0] for s in states])
    assert 56.0 < xs.max() < 60.0 and xs[-1] < 20.0
    assert max(abs(s.position_m[1]) for s in states) < 1.0  # a small arc, as a walker turns round
    assert abs(float(wrap_angle_rad(states[-1].heading_rad - math.pi))) < 1e-3


def test_route_of_node_ids_is_followed():
    net = cross_network()
    nav = Navigator(net, STILL, np.random.default_rng(2), route=(1, 0, 3))
    states = walk(nav, 140.0)
    assert np.allclose(states[0].position_m, (100.0, 0.0), atol=0.1)
    far_north = max(states, key=lambda s: s.position_m[1])
    assert far_north.position_m[1] > 30.0 and abs(far_north.position_m[0]) < 0.5
    assert nav.path.legs[:2] == [Leg(1, False), Leg(3, True)]


def test_bad_routes_are_refused():
    net = cross_network()
    with pytest.raises(UserError, match="not joined"):
        legs_from_nodes(net, [1, 3])
    with pytest.raises(UserError, match="not in the world"):
        legs_from_nodes(net, [0, 99])
    with pytest.raises(UserError, match="at least two"):
        legs_from_nodes(net, [0])


def test_random_route_reaches_the_length_asked_for():
    legs = random_route(cross_network(), np.random.default_rng(4), Leg(1, False), 1000.0)
    assert len(legs) == 10 and all(legs[i + 1] != legs[i].reversed() or legs[i].end_node(cross_network()) != 0
                                   for i in range(len(legs) - 1))


def test_same_seed_same_walk():
    runs = [[s.position_m for s in walk(Navigator(cross_network(), NavigatorConfig(), np.random.default_rng(9)),
                                          30.0)] for _ in range(2)]
    assert all(np.array_equal(a, b) for a, b in zip(*runs))


def test_junction_lead_starts_the_walk_that_far_before_a_junction():
    # cross_network: every arm runs from the X-junction (node 0) out to a dead end, so the
    # only legs that end at a junction are the arms walked inwards, 100 m long.
    for seed in range(6):
        nav = Navigator(cross_network(), STILL, np.random.default_rng(seed), junction_lead_m=(10.0, 30.0))
        distance_to_junction = float(np.linalg.norm(nav.state.position_m))
        assert 10.0 - 1e-9 <= distance_to_junction <= 30.0 + 1e-9
        walk(nav, 40.0)  # 40 s at >= 1 m/s: through the junction and onto another arm
        assert np.linalg.norm(nav.state.position_m) > 5.0
        assert len(nav.path.legs) >= 2


def test_junction_lead_without_any_junction_falls_back_to_a_random_start():
    nav = Navigator(straight_network(), STILL, np.random.default_rng(0), junction_lead_m=(10.0, 30.0))
    assert 0.0 <= nav.state.position_m[0] <= 400.0


def test_junction_lead_must_be_an_ordered_pair_of_distances():
    with pytest.raises(ValueError, match="junction_lead_m"):
        Navigator(cross_network(), STILL, np.random.default_rng(0), junction_lead_m=(30.0, 10.0))


def test_bend_turn_is_the_turn_of_a_walk_through_a_node_of_two_roads():
    roads = corner_network()
    assert bend_turn_rad(roads, 1) == pytest.approx(math.pi / 2, abs=1e-12)  # the L-corner
    assert bend_turn_rad(roads, 2) == pytest.approx(0.0, abs=1e-12)  # straight on
    assert bend_turn_rad(roads, 0) == 0.0  # a dead end is no bend
    assert bend_turn_rad(cross_network(), 0) == 0.0  # nor is a junction


def test_bend_lead_starts_the_walk_that_far_before_the_corner_and_walks_round_it():
    roads = corner_network()
    for seed in range(6):
        nav = Navigator(roads, STILL, np.random.default_rng(seed), junction_lead_m=(5.0, 20.0), lead_into="bend")
        assert nav.path.legs[0].end_node(roads) == 1  # never into the straight node 2
        assert 5.0 - 1e-9 <= float(np.linalg.norm(nav.state.position_m)) <= 20.0 + 1e-9
        walk(nav, 30.0)  # >= 30 m at >= 1 m/s: round the corner onto the other road
        assert len(nav.path.legs) >= 2 and nav.path.legs[1].start_node(roads) == 1
        assert float(np.linalg.norm(nav.state.position_m)) > 5.0


def test_bend_lead_without_any_bend_falls_back_to_a_random_start_and_unknown_targets_are_refused():
    leg = random_leg_into(cross_network(), np.random.default_rng(0), 30.0, "bend")
    assert leg.road_id in range(4)
    with pytest.raises(ValueError, match="lead walks into one of"):
        random_leg_into(corner_network(), np.random.default_rng(0), 30.0, "roundabout")


def test_straight_on_walks_across_a_crossing_where_a_random_walk_turns():
    # cross_network: arriving at the X from the east (arm 1 walked inwards), straight on is arm 2 (west)
    roads = cross_network()
    arriving = Leg(1, False)  # road 1 runs 0 -> 1 (east arm); walked 1 -> 0 it arrives from the east
    assert all(next_leg(roads, arriving, np.random.default_rng(s), straight_on=1.0) == Leg(2, True) for s in range(8))
    turns = {next_leg(roads, arriving, np.random.default_rng(s)) for s in range(40)}
    assert turns == {Leg(2, True), Leg(3, True), Leg(4, True)}  # at 0: any branch but back
    # a T entered from its stem (arm 4, from the south): no road within 30 deg of straight on,
    # so a random branch even at 1, both sides in turn
    nodes = {0: (0.0, 0.0), 1: (100.0, 0.0), 2: (-100.0, 0.0), 4: (0.0, -100.0)}
    tee = RoadNetwork(nodes, [Road(i, 0, i, np.array([nodes[0], nodes[i]]), 8.0) for i in (1, 2, 4)])
    sides = {next_leg(tee, Leg(4, False), np.random.default_rng(s), straight_on=1.0) for s in range(40)}
    assert sides == {Leg(1, True), Leg(2, True)}
    with pytest.raises(ValueError, match="straight_on"):
        NavigatorConfig(straight_on=1.5)


def _fork_network():
    """A wide road (12 m) west -> east through node 0 at (0, 0), a 3 m path forking off it to
    the north-east at 30 deg, a 3 m road leaving to the south-south-west at -110 deg."""
    nodes = {0: (0.0, 0.0), 1: (-100.0, 0.0), 2: (100.0, 0.0), 3: (100.0 * math.cos(math.pi / 6), 50.0),
             4: (100.0 * math.cos(math.radians(-110)), 100.0 * math.sin(math.radians(-110)))}
    roads = [Road(1, 1, 0, np.array([nodes[1], nodes[0]]), 12.0), Road(2, 0, 2, np.array([nodes[0], nodes[2]]), 12.0),
             Road(3, 0, 3, np.array([nodes[0], nodes[3]]), 3.0, surface="dirt"),
             Road(4, 0, 4, np.array([nodes[0], nodes[4]]), 3.0)]
    return RoadNetwork(nodes, roads)


def test_side_path_is_the_narrow_shallow_fork_beside_a_wider_road():
    roads = _fork_network()
    # arriving from the west along the wide road: the 30 deg path, 4x narrower than the road 30 deg from it
    assert side_path_branch(roads, Leg(1, True)) == Leg(3, True)
    # arriving from the south-south-west (heading 70 deg): the path turns 40 deg off, the wide road
    # east 70 deg; 30 deg apart, so the path is still a fork beside a wider road
    assert side_path_branch(roads, Leg(4, False)) == Leg(3, True)
    # arriving from the east (heading west): the path turns 150 deg off, the south road 70: none;
    # back down the path: the south road turns 40 deg off but no wider road runs within 60 deg of it
    assert side_path_branch(roads, Leg(2, False)) is None
    assert side_path_branch(roads, Leg(3, False)) is None
    # on the cross every arm is 8 m wide: no side paths anywhere
    cross = cross_network()
    assert all(side_path_branch(cross, Leg(r.id, f)) is None for r in cross.roads for f in (True, False)
               if cross.degree(Leg(r.id, f).end_node(cross)) >= 3)


def test_side_path_lead_walks_into_the_fork_and_takes_the_path():
    roads = _fork_network()
    for seed in range(6):
        nav = Navigator(roads, STILL, np.random.default_rng(seed), junction_lead_m=(10.0, 30.0), lead_into="side-path")
        assert nav.path.legs[0] in (Leg(1, True), Leg(4, False))  # the legs into node 0 with a side path
        assert 10.0 - 1e-9 <= float(np.linalg.norm(nav.state.position_m)) <= 30.0 + 1e-9
        walk(nav, 40.0)
        assert nav.path.legs[1] == Leg(3, True)
        x, y = nav.state.position_m
        assert y > 5.0 and abs(math.atan2(y, x) - math.pi / 6) < math.radians(3)  # out along the path
