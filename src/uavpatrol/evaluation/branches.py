"""Every branch at a crossing: which roads leave the junction ahead, where they lie in the view, and
branch recall. Pure numpy.

Branch recall (issue 34) is the share of frames 0-20 m before a junction in which every
branch visible in the network's view has a candidate direction within 15 deg
(:data:`uavpatrol.evaluation.metrics.DIRECTION_TOLERANCE`) at the controller's candidate
threshold. A branch is a road leaving the junction other than the one the walk arrives on;
its direction is the image direction of its first :data:`BRANCH_HEADING_M` metres, in the
normalised units of :mod:`uavpatrol.geometry.conventions`; it is visible when the point
:data:`BRANCH_SEEN_M` metres along it lies inside the view.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from uavpatrol.evaluation.metrics import DIRECTION_TOLERANCE
from uavpatrol.geometry.camera import CameraIntrinsics, CameraPose, project_ground_points
from uavpatrol.geometry.conventions import direction_from_displacement, wrap_angle_rad
from uavpatrol.geometry.view import ViewRect
from uavpatrol.sim.roads import RoadNetwork

BRANCH_HEADING_M = 5.0
"""Length of a branch over which its direction is taken [m] (as the road graph's leaving heading)."""
BRANCH_SEEN_M = 8.0
"""A branch is visible when its point this far from the junction lies inside the view [m]."""
BEFORE_JUNCTION_M = (0.0, 20.0)
"""Frames whose walk reaches a junction within this distance ahead [m] count for branch recall."""


@dataclass(frozen=True)
class JunctionAhead:
    """The node the walk reaches next along its road, and the road it arrives on."""

    node: int
    distance_m: float
    """Along the road, from the walker's nearest centre-line point to the node."""
    degree: int
    arriving_road: int
    from_node: int
    """The other end of the arriving road."""


def junction_ahead(roads: RoadNetwork, position_m, heading_rad: float) -> JunctionAhead:
    """The node ahead of a walker at ``position_m`` [m] heading ``heading_rad`` along its nearest road."""
    nearest = roads.nearest(position_m)
    road = roads.road(nearest.road_id)
    forward = abs(float(wrap_angle_rad(nearest.heading_rad - heading_rad))) <= math.pi / 2
    node, other = (road.end_node, road.start_node) if forward else (road.start_node, road.end_node)
    distance = road.length_m - nearest.arc_m if forward else nearest.arc_m
    return JunctionAhead(node, float(distance), roads.degree(node), road.id, other)


def visible_branch_directions(roads: RoadNetwork, ahead: JunctionAhead, intrinsics: CameraIntrinsics,
                              pose: CameraPose, view: ViewRect) -> np.ndarray:
    """Normalised directions (k,) in the image of the branches of ``ahead.node`` seen in ``view``
    (a rectangle of the frame), in the road graph's heading order; the arriving road is left out."""
    centre = roads.nodes[ahead.node]
    found = []
    for branch in roads.branches(ahead.node):
        if branch.road_id == ahead.arriving_road and branch.other_node == ahead.from_node:
            continue
        road = roads.road(branch.road_id)
        seen_arc = min(BRANCH_SEEN_M, road.length_m)
        seen, _ = roads.point_at(branch.road_id, seen_arc if branch.from_start else road.length_m - seen_arc)
        step = BRANCH_HEADING_M * np.array([math.cos(branch.heading_rad), math.sin(branch.heading_rad)])
        junction_px, heading_px, seen_px = project_ground_points(intrinsics, pose,
                                                                 np.stack([centre, centre + step, seen]))
        inside = (view.x0 <= seen_px[0] < view.x0 + view.width) and (view.y0 <= seen_px[1] < view.y0 + view.height)
        if inside:
            d = heading_px - junction_px
            found.append(float(direction_from_displacement(d[0], d[1])))
    return np.asarray(found, float)


def all_branches_found(candidates, branches, tolerance: float = DIRECTION_TOLERANCE) -> bool:
    """True when every branch direction has a candidate strictly within ``tolerance`` (normalised units)."""
    cands = np.asarray(candidates, float).reshape(-1)
    branches = np.asarray(branches, float).reshape(-1)
    if branches.size == 0:
        return True
    if cands.size == 0:
        return False
    return bool(np.all(np.min(np.abs(branches[:, None] - cands[None, :]), axis=1) < tolerance))


def branch_recall(candidates, branches, degrees, tolerance: float = DIRECTION_TOLERANCE) -> dict:
    """Branch recall by junction degree over frames with at least one visible branch.

    ``candidates``, ``branches``: per-frame arrays of normalised directions; ``degrees``:
    per-frame degree of the junction ahead (3 = a T or Y, 4 = a crossing, ...). Returns
    ``{"3": {"frames", "found", "recall"}, "4": ..., "all": ...}`` with recall NaN where
    there are no frames; degrees with no frame are left out except "all".
    """
    if not len(candidates) == len(branches) == len(degrees):
        raise ValueError(f"{len(candidates)} candidate sets, {len(branches)} branch sets, {len(degrees)} degrees")
    counts: dict[str, list[int]] = {"all": [0, 0]}
    for cands, seen, degree in zip(candidates, branches, degrees):
        if np.asarray(seen).size == 0:
            continue
        hit = all_branches_found(cands, seen, tolerance)
        for key in (str(int(degree)), "all"):
            tally = counts.setdefault(key, [0, 0])
            tally[0] += 1
            tally[1] += int(hit)
    return {key: {"frames": n, "found": k, "recall": k / n if n else math.nan}
            for key, (n, k) in sorted(counts.items())}
