import math

import numpy as np
import pytest

from uavpatrol.evaluation.branches import all_branches_found, branch_recall, junction_ahead, visible_branch_directions
from uavpatrol.geometry.camera import CameraIntrinsics, CameraPose
from uavpatrol.geometry.view import flight_view
from uavpatrol.sim.roads import Road, RoadNetwork


def cross(arm_m=100.0):
    """An X-junction (node 0) with dead-end arms east 1, west 2, north 3, south 4."""
    nodes = {0: (0.0, 0.0), 1: (arm_m, 0.0), 2: (-arm_m, 0.0), 3: (0.0, arm_m), 4: (0.0, -arm_m)}
    return RoadNetwork(nodes, [Road(i, 0, i, np.array([nodes[0], nodes[i]]), 8.0) for i in range(1, 5)])


def test_junction_ahead_of_a_walker_on_the_south_arm():
    ahead = junction_ahead(cross(), (0.5, -12.0), math.pi / 2)
    assert (ahead.node, ahead.degree, ahead.arriving_road, ahead.from_node) == (0, 4, 4, 4)
    assert ahead.distance_m == pytest.approx(12.0)
    away = junction_ahead(cross(), (0.5, -12.0), -math.pi / 2)  # walking south: the arm's dead end
    assert (away.node, away.degree) == (4, 1) and away.distance_m == pytest.approx(88.0)


def test_branches_of_a_crossing_seen_from_above():
    roads = cross()
    intrinsics = CameraIntrinsics.from_hfov(1920, 1080, 70.0)
    pose = CameraPose(0.0, -10.0, 60.0, math.pi / 2)  # nadir, facing north, 10 m before the crossing
    ahead = junction_ahead(roads, (0.0, -10.0), math.pi / 2)
    found = visible_branch_directions(roads, ahead, intrinsics, pose, flight_view(1920, 1080))
    np.testing.assert_allclose(found, [-1.0, 0.0, 1.0], atol=1e-9)  # east = right, north ahead, west = left
    far = CameraPose(0.0, -60.0, 60.0, math.pi / 2)  # 60 m before: the band ends short of the crossing
    ahead = junction_ahead(roads, (0.0, -60.0), math.pi / 2)
    assert visible_branch_directions(roads, ahead, intrinsics, far, flight_view(1920, 1080)).size == 0


def test_every_branch_needs_a_candidate_within_15_deg():
    assert all_branches_found([-0.9, 0.1], [-1.0, 0.0])
    assert not all_branches_found([-0.9, 0.1], [-1.0, 0.0, 1.0])
    assert not all_branches_found([0.0], [1 / 6])  # exactly the tolerance is a miss
    assert all_branches_found([0.3], [])


def test_branch_recall_by_degree():
    candidates = [[-1.0, 0.0, 1.0], [0.05], [0.0], [0.9, -0.05]]
    branches = [[-1.0, 0.0, 1.0], [0.0, 1.0], [], [1.0, 0.0]]
    recall = branch_recall(candidates, branches, [4, 3, 3, 3])
    assert recall == {"3": {"frames": 2, "found": 1, "recall": 0.5}, "4": {"frames": 1, "found": 1, "recall": 1.0},
                      "all": {"frames": 3, "found": 2, "recall": 2 / 3}}
    assert math.isnan(branch_recall([], [], [])["all"]["recall"])
    with pytest.raises(ValueError):
        branch_recall([[0.0]], [], [3])
