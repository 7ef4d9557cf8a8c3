import math

import numpy as np
import pytest

from uavpatrol.control.instructions import Instruction
from uavpatrol.patrol.route import Route, corner_instructions, generate_route, instruction_placement_warnings
from uavpatrol.sim.generator import generate_road_network


@pytest.fixture(scope="module")
def network():
    return generate_road_network(3)


def test_generated_route_has_its_length_and_three_instructions(network):
    route = generate_route(network, 3)
    assert route.length_m == 1000.0
    line = route.polyline(network)
    assert np.linalg.norm(np.diff(line, axis=0), axis=1).sum() == pytest.approx(1000.0, abs=2.0)
    assert line[0] == pytest.approx(route.start_m, abs=1.0)
    assert line[-1] == pytest.approx(route.end_m)
    assert len(route.instructions) == 3
    with_instruction = [j for j in route.junctions if j.instruction is not None]
    assert [j.instruction for j in with_instruction] == [0, 1, 2]
    for j in with_instruction:
        ins = route.instructions[j.instruction]
        assert ins.point_m == pytest.approx(tuple(network.nodes[j.node]))
        assert 25.0 <= ins.radius_m <= 60.0
        assert network.degree(j.node) >= 3
    arcs = [j.arc_m for j in route.junctions]
    assert arcs == sorted(arcs) and arcs[-1] <= 940.0


def test_each_leg_starts_where_the_route_reaches_the_node_it_leaves(network):
    route = generate_route(network, 3)
    starts = route.leg_start_arcs_m(network)
    assert len(starts) == len(route.legs) and starts[0] == 0.0 and np.all(np.diff(starts) > 0)
    first_road = network.road(route.legs[0][0])
    assert starts[1] == pytest.approx(first_road.length_m - route.start_arc_m, abs=1.0)
    line = route.polyline(network)
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(line, axis=0), axis=1))])
    for (road_id, from_start), start in zip(route.legs[1:], starts[1:]):
        road = network.road(road_id)
        node = network.nodes[road.start_node if from_start else road.end_node]
        where = np.array([np.interp(start, arc, line[:, 0]), np.interp(start, arc, line[:, 1])])
        assert np.linalg.norm(where - node) <= 1.0  # within half the polyline's 2 m spacing


def test_route_is_deterministic_and_round_trips(network):
    route = generate_route(network, 3)
    assert generate_route(network, 3) == route
    assert generate_route(network, 4) != route
    again = Route.from_dict(route.to_dict())
    assert again.legs == route.legs and again.junctions == route.junctions
    assert again.start_yaw_rad == pytest.approx(route.start_yaw_rad)
    assert [i.yaw_rad for i in again.instructions] == pytest.approx([i.yaw_rad for i in route.instructions])


def test_bad_route_files_are_refused():
    with pytest.raises(ValueError, match="not a route"):
        Route.from_dict({"format": "something"})
    with pytest.raises(ValueError, match="missing or mistypes field 'legs'"):
        Route.from_dict({"format": "uavpatrol-route/1", "start": {"point_m": [0, 0], "yaw_deg": 0, "arc_m": 0}})


def test_impossible_route_says_so(network):
    with pytest.raises(ValueError, match="no 100000 m route with 3 junction instructions"):
        generate_route(network, 0, length_m=100000.0, attempts=5)
    assert math.isfinite(generate_route(network, 0).start_yaw_rad)


def test_map_points_off_every_junction_are_reported(network):
    node = network.junctions()[0]
    x, y = (float(v) for v in network.nodes[node])
    others = np.array([network.nodes[n] for n in network.junctions()[1:] + network.corners()], float)
    assert np.min(np.linalg.norm(others - (x + 12.0, y + 16.0), axis=1)) > 20.0  # the nearest stays this one
    instructions = [Instruction(yaw_rad=0.0, point_m=(x + 3.0, y + 4.0)),             # 5 m off: fine
                    Instruction(yaw_rad=0.0, point_m=(x + 12.0, y + 16.0), label="east at the mill"),  # 20 m off
                    Instruction(turn_rad=math.pi / 2)]                                  # no point: nothing to check
    (warning,) = instruction_placement_warnings(instructions, network)
    assert warning.startswith(f"map instruction 2 (east at the mill) at ({x + 12:.0f}, {y + 16:.0f}) m lies 20 m "
                              f"from the nearest junction or sharp corner (node {node} at ({x:.0f}, {y:.0f}) m)")
    assert "place the point on the junction or corner" in warning
    assert instruction_placement_warnings(instructions, network, max_m=25.0) == []


def test_a_map_point_on_a_sharp_corner_is_well_placed(network):
    """A corner of one road is where an instruction makes the drone turn rather than fly on."""
    corner = network.corners()[0]
    x, y = (float(v) for v in network.nodes[corner])
    assert instruction_placement_warnings([Instruction(yaw_rad=0.0, point_m=(x + 3.0, y + 4.0))], network) == []


def test_corner_instructions_point_along_the_road_after_each_sharp_corner_of_the_route():
    from uavpatrol.sim.roads import Road, RoadNetwork

    # east 100 m to node 1 (an L: on north), north 100 m to node 2 (20 deg to the right: no corner),
    # then on to node 3
    nodes = {0: (0.0, 0.0), 1: (100.0, 0.0), 2: (100.0, 100.0),
             3: (100.0 + 100 * math.sin(math.radians(20)), 100.0 + 100 * math.cos(math.radians(20)))}
    roads = RoadNetwork(nodes, [Road(0, 0, 1, np.array([nodes[0], nodes[1]]), 6.0),
                                Road(1, 2, 1, np.array([nodes[2], nodes[1]]), 6.0),   # drawn north to south
                                Road(2, 2, 3, np.array([nodes[2], nodes[3]]), 6.0)])
    route = Route((10.0, 0.0), 0.0, 10.0, ((0, True), (1, False), (2, True)), nodes[3], 280.0, (), ())
    (corner,) = corner_instructions(route, roads)
    assert corner.point_m == (100.0, 0.0)
    assert corner.yaw_rad == pytest.approx(math.pi / 2)   # north, along road 1 walked from its end
    assert corner.label == "corner 1"
    assert corner.path_m == tuple((100.0, 5.0 * k) for k in range(21))  # the route's next 100 m
    assert corner_instructions(route, roads, min_turn_rad=math.radians(15))[1].yaw_rad == pytest.approx(
        math.radians(70))                                 # node 2 counts at 15 deg: 20 deg right of north


def test_the_search_finds_a_route_where_random_draws_are_not_tried(network):
    route = generate_route(network, 5, attempts=0)
    assert len(route.instructions) == 3 and route.length_m == 1000.0
    assert [j.instruction for j in route.junctions if j.instruction is not None] == [0, 1, 2]
    assert route.junctions[-1].arc_m <= 1000.0 - 60.0
    assert generate_route(network, 5, attempts=0) == route


def test_no_route_says_what_the_network_holds():
    from tests.sim.networks import cross_network

    with pytest.raises(ValueError) as err:
        generate_route(cross_network(), 0, length_m=1000.0, turns=1)
    assert str(err.value) == (
        "no 1000 m route with 1 junction instructions (searched every start road) in the network "
        "(4 roads, 400 m, 1 junctions): routes with 1 instructions reach at most 185 m, routes of 1000 m hold "
        "at most 0 (dead ends, turns over 110 deg and crossings without a clear way on end the others); "
        "try --route-length 150 or --turns 0")


@pytest.mark.parametrize("attempts", [400, 0])
def test_a_junction_with_an_instruction_is_crossed_once(network, attempts):
    for seed in range(6):
        route = generate_route(network, seed, attempts=attempts)
        asked = [j.node for j in route.junctions if j.instruction is not None]
        assert all(sum(j.node == node for j in route.junctions) == 1 for node in asked)


def test_each_instruction_carries_its_branch_up_to_the_next_instruction():
    from uavpatrol.patrol.route import BRANCH_PATH_M, Junction, with_branch_paths
    from uavpatrol.sim.roads import Road, RoadNetwork

    # east 100 m to node 1, north 60 m to node 2, east 60 m to node 3 (and on, 100 m, to node 4)
    nodes = {0: (0.0, 0.0), 1: (100.0, 0.0), 2: (100.0, 60.0), 3: (160.0, 60.0), 4: (260.0, 60.0)}
    roads = RoadNetwork(nodes, [Road(0, 0, 1, np.array([nodes[0], nodes[1]]), 6.0),
                                Road(1, 2, 1, np.array([nodes[2], nodes[1]]), 6.0),   # drawn north to south
                                Road(2, 2, 3, np.array([nodes[2], nodes[3]]), 6.0),
                                Road(3, 3, 4, np.array([nodes[3], nodes[4]]), 6.0)])
    asked = (Instruction(yaw_rad=math.pi / 2, point_m=nodes[1]), Instruction(yaw_rad=0.0, point_m=nodes[2]))
    route = Route((10.0, 0.0), 0.0, 10.0, ((0, True), (1, False), (2, True), (3, True)), nodes[4], 310.0, asked,
                  (Junction(1, 90.0, 0), Junction(2, 150.0, 1)))
    north, east = with_branch_paths(route, roads).instructions
    # the first branch runs north to the next instruction's junction (60 m), every 5 m
    assert north.path_m == tuple((100.0, 5.0 * k) for k in range(13))
    assert north.yaw_rad == math.pi / 2 and north.point_m == nodes[1]
    # the second one east for BRANCH_PATH_M (100 m), past node 3 (no instruction there)
    assert east.path_m == tuple((100.0 + 5.0 * k, 60.0) for k in range(int(BRANCH_PATH_M / 5) + 1))
    # and the path survives the route's JSON
    assert Route.from_dict(with_branch_paths(route, roads).to_dict()).instructions[1].path_m == east.path_m
