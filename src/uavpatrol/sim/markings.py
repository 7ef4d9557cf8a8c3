"""Paint on the roads: lane lines, edge lines and zebra crossings, as world-metre geometry.

Markings sit on asphalt roads with lanes; they stop short of junctions (where roads
of three or more directions meet) so that junctions read as open areas, and dashes
are laid out by arc length from the road's start, so they are anchored to the world.
Pure numpy.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uavpatrol.sim.roads import Road, RoadNetwork

DASH_M, GAP_M = 3.0, 6.0  # [m] lane-divider dashes
LINE_M = 0.15  # [m] width of a painted line
WHITE = (236, 238, 240)  # BGR
JOINT_M, JOINT_SPACING_M = 0.03, 5.0  # [m] concrete slab joints: width, spacing along the road
JOINT_BGR = (118, 121, 123)


@dataclass(frozen=True)
class Marking:
    """A painted polyline (N, 2) [m] of ``width_m``, or a filled polygon when ``filled``."""

    points_m: np.ndarray
    width_m: float
    filled: bool = False
    colour: tuple[int, int, int] = WHITE


def offset_polyline(points: np.ndarray, offset_m: float) -> np.ndarray:
    """The polyline shifted sideways by ``offset_m`` (positive = left of its direction)."""
    d = np.diff(points, axis=0)
    n = np.column_stack([-d[:, 1], d[:, 0]]) / np.maximum(np.linalg.norm(d, axis=1), 1e-12)[:, None]
    vertex_n = np.concatenate([n[:1], n[:-1] + n[1:], n[-1:]])
    vertex_n /= np.maximum(np.linalg.norm(vertex_n, axis=1), 1e-12)[:, None]
    return points + offset_m * vertex_n


def sub_polyline(points: np.ndarray, a_m: float, b_m: float) -> np.ndarray:
    """The part of a polyline between arc lengths ``a_m`` < ``b_m`` [m]."""
    cum = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])
    inner = points[(cum > a_m) & (cum < b_m)]
    ends = [np.array([np.interp(t, cum, points[:, 0]), np.interp(t, cum, points[:, 1])]) for t in (a_m, b_m)]
    return np.vstack([ends[0], inner, ends[1]])


def junction_trim_m(network: RoadNetwork, node: int) -> float:
    """How far [m] from a node the markings of its roads stop."""
    branches = network.branches(node)
    if len(branches) < 3:
        return 0.5
    widest = max(network.road(b.road_id).width_m + 2 * network.road(b.road_id).sidewalk_m for b in branches)
    return widest / 2 + 2.0


def concrete_joints(road: Road) -> list[Marking]:
    """Slab joints of a concrete road: across it every 5 m, and along its centre if 6 m or wider."""
    if road.surface != "concrete":
        return []
    pts = road.points_m
    half = road.width_m / 2
    out = []
    for s in np.arange(JOINT_SPACING_M, road.length_m - 1.0, JOINT_SPACING_M):
        centre = sub_polyline(pts, s, s + 0.01)
        d = centre[-1] - centre[0]
        n = np.array([-d[1], d[0]]) / max(float(np.linalg.norm(d)), 1e-12)
        out.append(Marking(np.array([centre[0] - half * n, centre[0] + half * n]), JOINT_M, colour=JOINT_BGR))
    if road.width_m >= 6.0:
        out.append(Marking(pts.copy(), JOINT_M, colour=JOINT_BGR))
    return out


def road_markings(network: RoadNetwork, road: Road) -> list[Marking]:
    """Paint and joints of one road: lane lines, edge lines and zebras on asphalt roads
    with lanes (5 m or wider), slab joints on concrete."""
    if road.surface == "concrete":
        return concrete_joints(road)
    if road.surface != "asphalt" or road.lanes < 1 or road.width_m < 5.0:
        return []
    length = road.length_m
    a = junction_trim_m(network, road.start_node)
    b = length - junction_trim_m(network, road.end_node)
    if b - a < 4.0:
        return []
    pts = road.points_m
    out: list[Marking] = []

    def line(offset: float, dashed: bool):
        shifted = offset_polyline(pts, offset)
        if not dashed:
            out.append(Marking(sub_polyline(shifted, a, b), LINE_M))
            return
        start = a + (DASH_M + GAP_M - a % (DASH_M + GAP_M)) % (DASH_M + GAP_M)
        for s in np.arange(start, b - DASH_M, DASH_M + GAP_M):
            out.append(Marking(sub_polyline(shifted, s, s + DASH_M), LINE_M))

    half = road.width_m / 2
    if road.lanes >= 2:
        if road.lanes >= 4:
            line(0.15, False)
            line(-0.15, False)
        else:
            line(0.0, True)
        per_side = road.lanes // 2
        lane_w = half / per_side
        for k in range(1, per_side):
            line(k * lane_w, True)
            line(-k * lane_w, True)
    if road.lanes >= 4 or road.width_m >= 10.0:
        line(half - 0.35, False)
        line(-(half - 0.35), False)
    if road.kerb and road.lanes >= 2:
        for node, at_start in ((road.start_node, True), (road.end_node, False)):
            if network.degree(node) >= 3 and b - a > 12.0:
                out.extend(_zebra(pts, a if at_start else b - 3.0, road.width_m))
    return out


def _zebra(points: np.ndarray, arc_m: float, width_m: float) -> list[Marking]:
    """A 3 m deep crossing: stripes 0.5 m wide every 1 m across the road."""
    stripes = []
    centre = sub_polyline(points, arc_m, arc_m + 3.0)
    for off in np.arange(-width_m / 2 + 0.75, width_m / 2 - 0.5, 1.0):
        left = offset_polyline(centre, off + 0.25)
        right = offset_polyline(centre, off - 0.25)
        stripes.append(Marking(np.vstack([left, right[::-1]]), 0.0, filled=True))
    return stripes
