"""Road network: a graph of centre-line polylines with widths. Pure numpy.

Positions are world ENU metres; headings are radians counter-clockwise from east
(:mod:`uavpatrol.geometry.conventions`). A road runs from its ``start_node`` to its
``end_node``; its polyline starts and ends at those nodes' positions.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

SURFACES = ("asphalt", "concrete", "paving", "dirt", "gravel")
CORNER_MIN_TURN_RAD = math.radians(45)
"""A node where exactly two roads meet is a sharp corner if the way on turns by at least
this [rad] there (measured over each road's first 5 m)."""


@dataclass(frozen=True)
class Road:
    """One road between two nodes.

    ``points_m`` (N >= 2, 2) is the centre line; ``width_m`` the carriageway width;
    ``sidewalk_m`` the width of the sidewalk on each side (0 = none); ``kerb`` whether
    a kerb separates them; ``lanes`` drives the lane markings on asphalt.
    """

    id: int
    start_node: int
    end_node: int
    points_m: np.ndarray
    width_m: float
    surface: str = "asphalt"
    sidewalk_m: float = 0.0
    kerb: bool = False
    lanes: int = 2
    name: str = ""

    def __post_init__(self):
        pts = np.asarray(self.points_m, float)
        if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) < 2:
            raise ValueError(f"road {self.id}: a centre line needs at least 2 points (x, y), got {pts.shape}")
        if not 0.5 <= self.width_m <= 60.0:
            raise ValueError(f"road {self.id}: width {self.width_m} m outside 0.5..60 m")
        if self.surface not in SURFACES:
            raise ValueError(f"road {self.id}: surface {self.surface!r} not one of {SURFACES}")
        object.__setattr__(self, "points_m", pts)

    @property
    def segment_lengths_m(self) -> np.ndarray:
        return np.linalg.norm(np.diff(self.points_m, axis=0), axis=1)

    @property
    def length_m(self) -> float:
        return float(self.segment_lengths_m.sum())


@dataclass(frozen=True)
class RoadPoint:
    """The nearest point of the network to a query point."""

    road_id: int
    point_m: np.ndarray
    heading_rad: float
    """Heading of the road at that point, along start -> end."""
    distance_m: float
    """Unsigned distance from the query point to the centre line."""
    offset_m: float
    """Signed offset of the query point: positive = right of the road's start -> end direction."""
    arc_m: float
    """Distance along the road from its start node."""
    width_m: float


@dataclass(frozen=True)
class Branch:
    """A road leaving a node: which road, in which direction, at what heading."""

    road_id: int
    from_start: bool
    """True if the road is walked start -> end when leaving this node."""
    heading_rad: float
    """Heading of the road as it leaves the node (over its first few metres)."""
    other_node: int


@dataclass
class RoadNetwork:
    """Nodes (id -> position [m]) and the roads joining them."""

    nodes: dict[int, np.ndarray]
    roads: list[Road]
    _seg_a: np.ndarray = field(init=False, repr=False)
    _seg_d: np.ndarray = field(init=False, repr=False)
    _seg_len2: np.ndarray = field(init=False, repr=False)
    _seg_road: np.ndarray = field(init=False, repr=False)
    _seg_arc0: np.ndarray = field(init=False, repr=False)

    def __post_init__(self):
        self.nodes = {int(k): np.asarray(v, float) for k, v in self.nodes.items()}
        by_id = {}
        for road in self.roads:
            if road.id in by_id:
                raise ValueError(f"road id {road.id} appears twice")
            for node in (road.start_node, road.end_node):
                if node not in self.nodes:
                    raise ValueError(f"road {road.id} refers to unknown node {node}")
            by_id[road.id] = road
        self._by_id = by_id
        if not self.roads:
            raise ValueError("a road network needs at least one road")
        a, d, road_ids, arc0 = [], [], [], []
        for road in self.roads:
            pts = road.points_m
            a.append(pts[:-1])
            d.append(np.diff(pts, axis=0))
            road_ids.append(np.full(len(pts) - 1, road.id))
            arc0.append(np.concatenate([[0.0], np.cumsum(road.segment_lengths_m)[:-1]]))
        self._seg_a = np.concatenate(a)
        self._seg_d = np.concatenate(d)
        self._seg_len2 = np.maximum(np.einsum("ij,ij->i", self._seg_d, self._seg_d), 1e-12)
        self._seg_road = np.concatenate(road_ids)
        self._seg_arc0 = np.concatenate(arc0)
        self._branches: dict[int, list[Branch]] = {n: [] for n in self.nodes}
        for road in self.roads:
            self._branches[road.start_node].append(
                Branch(road.id, True, self._leaving_heading(road, True), road.end_node))
            self._branches[road.end_node].append(
                Branch(road.id, False, self._leaving_heading(road, False), road.start_node))

    # --- queries -------------------------------------------------------------------
    def road(self, road_id: int) -> Road:
        return self._by_id[road_id]

    def nearest(self, point_m) -> RoadPoint:
        """The point of the network nearest to ``point_m`` (x, y) [m]."""
        p = np.asarray(point_m, float)
        rel = p - self._seg_a
        t = np.clip(np.einsum("ij,ij->i", rel, self._seg_d) / self._seg_len2, 0.0, 1.0)
        closest = self._seg_a + t[:, None] * self._seg_d
        dist2 = np.sum((p - closest) ** 2, axis=1)
        k = int(np.argmin(dist2))
        d = self._seg_d[k]
        heading = math.atan2(d[1], d[0])
        to_p = p - closest[k]
        cross = d[0] * to_p[1] - d[1] * to_p[0]  # > 0: point is left of the direction
        distance = math.sqrt(dist2[k])
        road = self._by_id[int(self._seg_road[k])]
        return RoadPoint(
            road_id=road.id, point_m=closest[k].copy(), heading_rad=heading, distance_m=distance,
            offset_m=-math.copysign(distance, cross) if distance > 0 else 0.0,
            arc_m=float(self._seg_arc0[k] + t[k] * math.sqrt(self._seg_len2[k])), width_m=road.width_m,
        )

    def point_at(self, road_id: int, arc_m: float) -> tuple[np.ndarray, float]:
        """Position [m] and heading [rad, along start -> end] at ``arc_m`` from the road's start."""
        road = self._by_id[road_id]
        lengths = road.segment_lengths_m
        cum = np.concatenate([[0.0], np.cumsum(lengths)])
        arc = float(np.clip(arc_m, 0.0, cum[-1]))
        k = int(np.clip(np.searchsorted(cum, arc, side="right") - 1, 0, len(lengths) - 1))
        t = (arc - cum[k]) / max(lengths[k], 1e-12)
        a, b = road.points_m[k], road.points_m[k + 1]
        return a + t * (b - a), math.atan2(b[1] - a[1], b[0] - a[0])

    def branches(self, node_id: int) -> list[Branch]:
        """Roads leaving a node, sorted by heading."""
        return sorted(self._branches[node_id], key=lambda b: b.heading_rad)

    def degree(self, node_id: int) -> int:
        return len(self._branches[node_id])

    def junctions(self) -> list[int]:
        """Nodes where three or more roads meet."""
        return [n for n, b in self._branches.items() if len(b) >= 3]

    def corners(self, min_turn_rad: float = CORNER_MIN_TURN_RAD) -> list[int]:
        """Nodes where exactly two roads meet and the way on turns by at least
        ``min_turn_rad`` [rad]: sharp corners of one road (0 = straight on)."""
        found = []
        for node, branches in self._branches.items():
            if len(branches) == 2:
                between = abs(math.remainder(branches[0].heading_rad - branches[1].heading_rad, 2 * math.pi))
                if math.pi - between >= min_turn_rad:
                    found.append(node)
        return found

    def dead_ends(self) -> list[int]:
        return [n for n, b in self._branches.items() if len(b) == 1]

    @property
    def total_length_m(self) -> float:
        return float(sum(r.length_m for r in self.roads))

    @property
    def bounds_m(self) -> tuple[float, float, float, float]:
        """(xmin, ymin, xmax, ymax) of all centre lines, without road widths."""
        pts = np.concatenate([r.points_m for r in self.roads])
        return float(pts[:, 0].min()), float(pts[:, 1].min()), float(pts[:, 0].max()), float(pts[:, 1].max())

    @staticmethod
    def _leaving_heading(road: Road, from_start: bool, look_m: float = 5.0) -> float:
        pts = road.points_m if from_start else road.points_m[::-1]
        origin = pts[0]
        dist = np.linalg.norm(pts - origin, axis=1)
        beyond = np.nonzero(dist >= look_m)[0]
        target = pts[beyond[0]] if len(beyond) else pts[-1]
        return math.atan2(target[1] - origin[1], target[0] - origin[0])
