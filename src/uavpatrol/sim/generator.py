"""Procedural road networks: a jittered street grid with curves, forks and dead ends.

The generator lays out a grid of junctions with random spacing and jitter, removes
some grid roads (T-junctions, dead ends), bends some into curves of varying radius,
adds diagonal roads and forks (Y-junctions) and short spurs (dead ends). Every
optional road is accepted only if it crosses no other road and leaves its nodes at
least :data:`MIN_JUNCTION_ANGLE_DEG` away from the roads already there. The result
is connected and deterministic per seed. Pure numpy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from uavpatrol.sim.roads import Road, RoadNetwork

MIN_JUNCTION_ANGLE_DEG = 30.0
LOOK_M = 5.0  # [m] how far along a road its leaving heading is measured (as RoadNetwork does)


@dataclass(frozen=True)
class RoadClass:
    """A kind of road: width range [m], surfaces to pick from, sidewalks, lanes."""

    name: str
    width_m: tuple[float, float]
    surfaces: tuple[str, ...]
    sidewalk_m: tuple[float, float] = (0.0, 0.0)
    lanes: int = 2


ROAD_CLASSES = {
    "highway": RoadClass("highway", (21.0, 25.0), ("asphalt",), lanes=6),
    "arterial": RoadClass("arterial", (12.0, 15.0), ("asphalt",), (2.5, 3.5), lanes=4),
    "residential": RoadClass("residential", (6.0, 8.0), ("asphalt", "asphalt", "concrete"), (1.5, 2.5)),
    "pedestrian": RoadClass("pedestrian", (4.0, 6.0), ("paving",), lanes=0),
    "service": RoadClass("service", (3.5, 5.0), ("concrete", "asphalt"), lanes=1),
    "track": RoadClass("track", (3.0, 4.0), ("dirt", "gravel"), lanes=0),
    "footpath": RoadClass("footpath", (2.0, 2.5), ("gravel", "dirt", "paving"), lanes=0),
}


@dataclass(frozen=True)
class GeneratorConfig:
    """Size of the procedural world and the density of its features."""

    size_m: float = 1500.0
    spacing_m: tuple[float, float] = (150.0, 260.0)
    jitter_m: float = 18.0
    remove_fraction: float = 0.22
    curve_fraction: float = 0.35
    diagonal_fraction: float = 0.25
    fork_fraction: float = 0.2
    spur_count: int = 14

    def __post_init__(self):
        if not 400.0 <= self.size_m <= 20000.0:
            raise ValueError(f"world size must lie in 400..20000 m, got {self.size_m}")
        lo, hi = self.spacing_m
        if not 100.0 <= lo <= hi:
            raise ValueError(f"grid spacing must satisfy 100 <= min <= max, got {self.spacing_m}")
        if not 0.0 <= self.jitter_m <= lo / 6.0:
            raise ValueError(f"jitter must lie in 0..spacing/6 = {lo / 6.0:.0f} m, got {self.jitter_m}")


# --- geometry helpers -------------------------------------------------------------
def leaving_heading(points: np.ndarray) -> float:
    """Heading [rad] of a polyline as it leaves its first point (over LOOK_M metres)."""
    dist = np.linalg.norm(points - points[0], axis=1)
    beyond = np.nonzero(dist >= LOOK_M)[0]
    target = points[beyond[0]] if len(beyond) else points[-1]
    return math.atan2(target[1] - points[0][1], target[0] - points[0][0])


def angle_between(a: float, b: float) -> float:
    """Smallest absolute angle [rad] between two headings."""
    return abs((a - b + math.pi) % (2 * math.pi) - math.pi)


def _segments_cross(p: np.ndarray, q: np.ndarray) -> bool:
    """Whether polylines p and q intersect anywhere except at a shared end point."""
    a0, a1 = p[:-1], p[1:]
    b0, b1 = q[:-1], q[1:]
    box_p = np.minimum(a0, a1).min(0), np.maximum(a0, a1).max(0)
    box_q = np.minimum(b0, b1).min(0), np.maximum(b0, b1).max(0)
    if np.any(box_p[1] < box_q[0]) or np.any(box_q[1] < box_p[0]):
        return False
    d1 = a1 - a0
    d2 = b1 - b0
    r = b0[None, :, :] - a0[:, None, :]
    denom = d1[:, None, 0] * d2[None, :, 1] - d1[:, None, 1] * d2[None, :, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (r[..., 0] * d2[None, :, 1] - r[..., 1] * d2[None, :, 0]) / denom
        u = (r[..., 0] * d1[:, None, 1] - r[..., 1] * d1[:, None, 0]) / denom
    eps = 1e-6
    hit = (np.abs(denom) > 1e-12) & (t > eps) & (t < 1 - eps) & (u > eps) & (u < 1 - eps)
    return bool(hit.any())


def _min_distance(p: np.ndarray, q: np.ndarray) -> float:
    """Smallest distance [m] from the vertices of p to the segments of q."""
    a, d = q[:-1], np.diff(q, axis=0)
    len2 = np.maximum(np.einsum("ij,ij->i", d, d), 1e-12)
    rel = p[:, None, :] - a[None]
    t = np.clip(np.einsum("pij,ij->pi", rel, d) / len2, 0.0, 1.0)
    closest = a[None] + t[..., None] * d[None]
    return float(np.sqrt(((p[:, None, :] - closest) ** 2).sum(-1)).min())


def curved_polyline(a, b, bulge_m: float, s_bend_m: float, step_m: float = 4.0) -> np.ndarray:
    """Centre line from a to b bent sideways by ``bulge_m`` (arc) and ``s_bend_m`` (S-curve).

    The lateral offset is ``bulge sin(pi t) + s_bend sin(2 pi t)``: its curvature varies
    along the road and vanishes at both ends, so the radius changes continuously.
    """
    a, b = np.asarray(a, float), np.asarray(b, float)
    length = float(np.linalg.norm(b - a))
    n = max(2, int(math.ceil(length / step_m)) + 1)
    t = np.linspace(0.0, 1.0, n)
    along = (b - a) / max(length, 1e-9)
    normal = np.array([-along[1], along[0]])
    lateral = bulge_m * np.sin(math.pi * t) + s_bend_m * np.sin(2 * math.pi * t)
    return a + t[:, None] * (b - a) + lateral[:, None] * normal


# --- the generator ----------------------------------------------------------------
class _Builder:
    """Mutable road list with the acceptance checks for new roads."""

    def __init__(self, min_clearance_m: float = 12.0):
        self.nodes: dict[int, np.ndarray] = {}
        self.roads: dict[int, tuple[int, int, np.ndarray, str]] = {}
        self.min_clearance_m = min_clearance_m
        self._next_road = 0

    def add_node(self, xy) -> int:
        node = len(self.nodes)
        self.nodes[node] = np.asarray(xy, float)
        return node

    def headings_at(self, node: int, skip: int | None = None) -> list[float]:
        out = []
        for rid, (s, e, pts, _) in self.roads.items():
            if rid == skip:
                continue
            if s == node:
                out.append(leaving_heading(pts))
            if e == node:
                out.append(leaving_heading(pts[::-1]))
        return out

    def acceptable(self, start: int, end: int, pts: np.ndarray, skip: int | None = None) -> bool:
        min_angle = math.radians(MIN_JUNCTION_ANGLE_DEG) + 0.05
        for node, h in ((start, leaving_heading(pts)), (end, leaving_heading(pts[::-1]))):
            if any(angle_between(h, other) < min_angle for other in self.headings_at(node, skip)):
                return False
        for rid, (s, e, other, _) in self.roads.items():
            if rid == skip:
                continue
            if _segments_cross(pts, other):
                return False
            shared = {s, e} & {start, end}
            if not shared:
                if min(_min_distance(pts, other), _min_distance(other, pts)) < self.min_clearance_m:
                    return False
        return True

    def add(self, start: int, end: int, pts: np.ndarray, kind: str) -> int:
        rid = self._next_road
        self._next_road += 1
        self.roads[rid] = (start, end, pts, kind)
        return rid

    def connected_without(self, skip: int) -> bool:
        adjacency: dict[int, list[int]] = {n: [] for n in self.nodes}
        used = set()
        for rid, (s, e, _, _) in self.roads.items():
            if rid != skip:
                adjacency[s].append(e)
                adjacency[e].append(s)
                used.update((s, e))
        if not used:
            return False
        first = next(iter(used))
        seen, stack = {first}, [first]
        while stack:
            for nb in adjacency[stack.pop()]:
                if nb not in seen:
                    seen.add(nb)
                    stack.append(nb)
        return used <= seen


def _grid_lines(rng: np.random.Generator, half: float, cfg: GeneratorConfig) -> np.ndarray:
    """Grid line positions [m] spanning roughly -half..half with random spacing."""
    lines = [-half + rng.uniform(40.0, 90.0)]
    while True:
        nxt = lines[-1] + rng.uniform(*cfg.spacing_m)
        if nxt > half - 40.0:
            break
        lines.append(nxt)
    return np.array(lines)


def generate_road_network(seed: int, config: GeneratorConfig | None = None) -> RoadNetwork:
    """A connected procedural road network centred on (0, 0), spanning ``config.size_m``.

    Deterministic per ``seed`` (an int >= 0). Raises ValueError for a negative seed.
    """
    if seed < 0:
        raise ValueError(f"world seed must be >= 0, got {seed}")
    cfg = config or GeneratorConfig()
    rng = np.random.default_rng(np.random.SeedSequence([seed, 0x5EED]))
    half = cfg.size_m / 2.0
    xs, ys = _grid_lines(rng, half, cfg), _grid_lines(rng, half, cfg)
    b = _Builder()
    grid = np.empty((len(xs), len(ys)), int)
    for i, x in enumerate(xs):
        for j, y in enumerate(ys):
            grid[i, j] = b.add_node((x + rng.uniform(-cfg.jitter_m, cfg.jitter_m),
                                     y + rng.uniform(-cfg.jitter_m, cfg.jitter_m)))
    row_kind = rng.choice(["arterial", "residential", "residential", "pedestrian"], size=len(ys))
    col_kind = rng.choice(["arterial", "residential", "residential", "service"], size=len(xs))
    highway_row = int(rng.integers(1, len(ys) - 1)) if len(ys) > 2 else -1
    if highway_row >= 0:
        row_kind[highway_row] = "highway"
    grid_roads = []
    for j in range(len(ys)):
        for i in range(len(xs) - 1):
            a, c = grid[i, j], grid[i + 1, j]
            grid_roads.append(b.add(a, c, np.array([b.nodes[a], b.nodes[c]]), str(row_kind[j])))
    for i in range(len(xs)):
        for j in range(len(ys) - 1):
            a, c = grid[i, j], grid[i, j + 1]
            grid_roads.append(b.add(a, c, np.array([b.nodes[a], b.nodes[c]]), str(col_kind[i])))

    # Remove grid roads (never the highway) while the network stays connected.
    for rid in rng.permutation(grid_roads):
        if b.roads[rid][3] != "highway" and rng.random() < cfg.remove_fraction and b.connected_without(rid):
            del b.roads[rid]

    # Bend some roads into curves; keep a bend only if it passes the checks.
    for rid in list(b.roads):
        s, e, pts, kind = b.roads[rid]
        if kind == "highway" or rng.random() >= cfg.curve_fraction:
            continue
        length = float(np.linalg.norm(pts[-1] - pts[0]))
        slope = math.tan(math.radians(rng.uniform(8.0, 22.0)))
        share = rng.uniform(0.0, 1.0)
        bulge = rng.choice([-1, 1]) * share * slope * length / math.pi
        s_bend = rng.choice([-1, 1]) * (1 - share) * slope * length / (2 * math.pi)
        bent = curved_polyline(pts[0], pts[-1], bulge, s_bend)
        if b.acceptable(s, e, bent, skip=rid):
            new_kind = kind if rng.random() < 0.6 else "track"
            b.roads[rid] = (s, e, bent, new_kind)

    # Diagonals across grid cells: Y-junctions at the corners.
    for i in range(len(xs) - 1):
        for j in range(len(ys) - 1):
            if rng.random() >= cfg.diagonal_fraction:
                continue
            a, c = (grid[i, j], grid[i + 1, j + 1]) if rng.random() < 0.5 else (grid[i + 1, j], grid[i, j + 1])
            pts = curved_polyline(b.nodes[a], b.nodes[c], rng.uniform(-15.0, 15.0), 0.0)
            if b.acceptable(a, c, pts):
                b.add(a, c, pts, str(rng.choice(["footpath", "track", "residential"])))

    # Forks: split a road at a new node and join it to a corner of a neighbouring cell.
    for rid in list(b.roads):
        if rid not in b.roads or rng.random() >= cfg.fork_fraction:
            continue
        _fork(b, rid, rng)

    for _ in range(cfg.spur_count):
        _spur(b, rng, half)
    return _to_network(b, rng)


def _fork(b: _Builder, rid: int, rng: np.random.Generator) -> None:
    s, e, pts, kind = b.roads[rid]
    if kind == "highway" or len(pts) != 2:
        return
    t = rng.uniform(0.35, 0.65)
    mid = pts[0] + t * (pts[1] - pts[0])
    candidates = [n for n in b.nodes if n not in (s, e) and 90.0 < np.linalg.norm(b.nodes[n] - mid) < 300.0
                  and b.headings_at(n)]
    if not candidates:
        return
    target = int(rng.choice(candidates))
    first, second = np.array([pts[0], mid]), np.array([mid, pts[1]])
    branch = curved_polyline(mid, b.nodes[target], rng.uniform(-10.0, 10.0), 0.0)
    del b.roads[rid]
    m = b.add_node(mid)
    r1, r2 = b.add(s, m, first, kind), b.add(m, e, second, kind)
    if b.acceptable(m, target, branch):
        b.add(m, target, branch, str(rng.choice(["footpath", "track", "service", "residential"])))
    else:
        del b.roads[r1], b.roads[r2], b.nodes[m]
        b.roads[rid] = (s, e, pts, kind)


def _spur(b: _Builder, rng: np.random.Generator, half: float) -> None:
    """A short dead-end road leaving an existing node or the middle of a straight road."""
    rid = int(rng.choice(list(b.roads)))
    s, e, pts, kind = b.roads[rid]
    if kind == "highway":
        return
    heading = leaving_heading(pts) + rng.choice([-1, 1]) * rng.uniform(math.radians(60), math.radians(120))
    length = rng.uniform(40.0, 110.0)
    from_node = not (len(pts) == 2 and rng.random() < 0.6)
    if not from_node:
        start_xy = pts[0] + rng.uniform(0.3, 0.7) * (pts[1] - pts[0])
        end_xy = start_xy + length * np.array([math.cos(heading), math.sin(heading)])
    else:
        start_xy = b.nodes[s]
        end_xy = None
        for h in np.linspace(-math.pi, math.pi, 12, endpoint=False) + rng.uniform(0, math.pi / 6):
            if all(angle_between(h, o) > math.radians(70) for o in b.headings_at(s)):
                end_xy = start_xy + length * np.array([math.cos(h), math.sin(h)])
                break
        if end_xy is None:
            return
    if np.any(np.abs(end_xy) > half - 10.0):
        return
    spur = curved_polyline(start_xy, end_xy, rng.uniform(-6.0, 6.0), 0.0)
    spur_kind = str(rng.choice(["footpath", "service", "track", "residential"]))
    if from_node:
        end = b.add_node(end_xy)
        if b.acceptable(s, end, spur):
            b.add(s, end, spur, spur_kind)
        else:
            del b.nodes[end]
        return
    del b.roads[rid]
    m, end = b.add_node(start_xy), b.add_node(end_xy)
    r1, r2 = b.add(s, m, np.array([pts[0], start_xy]), kind), b.add(m, e, np.array([start_xy, pts[1]]), kind)
    if b.acceptable(m, end, spur):
        b.add(m, end, spur, spur_kind)
    else:
        del b.roads[r1], b.roads[r2], b.nodes[m], b.nodes[end]
        b.roads[rid] = (s, e, pts, kind)


def _to_network(b: _Builder, rng: np.random.Generator) -> RoadNetwork:
    """Freeze the builder: drop unused nodes, renumber, draw widths and surfaces per road."""
    used = sorted({n for s, e, _, _ in b.roads.values() for n in (s, e)})
    renumber = {old: new for new, old in enumerate(used)}
    roads = []
    for new_id, rid in enumerate(sorted(b.roads)):
        s, e, pts, kind = b.roads[rid]
        cls = ROAD_CLASSES[kind]
        surface = str(rng.choice(cls.surfaces))
        sidewalk = float(rng.uniform(*cls.sidewalk_m)) if cls.sidewalk_m[1] > 0 else 0.0
        roads.append(Road(
            id=new_id, start_node=renumber[s], end_node=renumber[e], points_m=pts,
            width_m=round(float(rng.uniform(*cls.width_m)), 2), surface=surface,
            sidewalk_m=round(sidewalk, 2), kerb=sidewalk > 0, lanes=cls.lanes if surface == "asphalt" else 0,
            name=kind,
        ))
    return RoadNetwork({renumber[n]: b.nodes[n] for n in used}, roads)


def junction_kind(network: RoadNetwork, node: int) -> str:
    """'dead_end', 'bend', 'T', 'Y' or 'X' (four or more roads) for a node of the network.

    A three-way node is a T when two of its roads continue each other (within 25 deg
    of straight) and the third leaves within 25 deg of perpendicular; otherwise a Y.
    """
    branches = network.branches(node)
    if len(branches) == 1:
        return "dead_end"
    if len(branches) == 2:
        return "bend"
    if len(branches) >= 4:
        return "X"
    h = [br.heading_rad for br in branches]
    tol = math.radians(25.0)
    for k in range(3):
        a, c, other = h[k], h[(k + 1) % 3], h[(k + 2) % 3]
        if angle_between(a, c) > math.pi - tol:
            if abs(angle_between(other, a) - math.pi / 2) < tol:
                return "T"
    return "Y"
