"""The road graph a person standing at a crossing would draw, from imported road pieces. Pure numpy.

Map data splits roads where nothing changes for someone on the ground: at every node two
ways share, at the few metres between the two carriageways of a divided road, at the
ring of a small roundabout, at a slip road cutting a corner. :func:`simplify` turns such
pieces into a graph whose junctions are the places a person calls one crossing, whose
branches are the roads they could take there, and whose "straight on" is the road ahead.
The rules, in the order applied (each with its constant):

1. **Doubled nodes**: a piece shorter than :data:`MERGE_NODES_M` joins its two ends.
2. **Roundabouts**: the ring pieces of a roundabout (``junction=roundabout`` or
   ``circular``) whose every point lies within :data:`ROUNDABOUT_RADIUS_M` of the ring's
   centre become one junction there; the roads leaving the ring leave it.
3. **Slip roads**: a ``*_link`` piece up to :data:`SLIP_MAX_M` long whose two ends both
   reach one junction within :data:`SLIP_REACH_M` along other roads belongs to that
   junction and is dropped.
4. **Stubs**: a dead end shorter than :data:`STUB_M` off a junction is dropped.
5. **Junction clusters**: junctions joined by a piece up to :data:`CLUSTER_M` long (the
   crossings of a dual carriageway, a staggered crossroads) become one junction at their
   mean position, no cluster wider than :data:`CLUSTER_SPAN_M`.
6. **Dual carriageways**: roads between the same two junctions that stay within
   :data:`PARALLEL_M` of each other (both one-way) or :data:`ISLAND_M` (any) become one
   road along their middle, as wide as both carriageways and the gap between them.
7. **Pass-through nodes**: where exactly two pieces with the same attributes meet, they
   become one road, unless the way on turns there by
   :data:`~uavpatrol.sim.roads.CORNER_MIN_TURN_RAD` or more (a sharp corner stays a node).

Bridges and tunnels are kept apart by the importer (a node two ways on different
``layer`` s both pass through is two nodes), and every rule above only joins nodes that a
piece joins, so no rule joins a bridge to the road it crosses.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from uavpatrol.sim.roads import CORNER_MIN_TURN_RAD

MERGE_NODES_M = 2.0
ROUNDABOUT_RADIUS_M = 30.0
SLIP_MAX_M = 150.0
SLIP_REACH_M = 80.0
STUB_M = 15.0
CLUSTER_M = 20.0
CLUSTER_SPAN_M = 35.0
PARALLEL_M = 30.0
ISLAND_M = 12.0
MAX_WIDTH_M = 50.0
"""A merged carriageway pair is never drawn wider than this [m]."""


@dataclass(frozen=True)
class Piece:
    """A road between two nodes: its centre line (N >= 2, 2) [m] from node ``a`` to node ``b``,
    its :class:`~uavpatrol.sim.roads.Road` attributes (``width_m``, ``surface``, ...) and
    what the map said of it."""

    a: int
    b: int
    points_m: np.ndarray
    attrs: dict
    highway: str
    oneway: bool = False
    roundabout: bool = False

    @property
    def length_m(self) -> float:
        return float(np.linalg.norm(np.diff(self.points_m, axis=0), axis=1).sum())

    @property
    def link(self) -> bool:
        return self.highway.endswith("_link")

    def reversed(self) -> "Piece":
        return replace(self, a=self.b, b=self.a, points_m=self.points_m[::-1].copy())


def simplify(nodes: dict[int, np.ndarray], pieces: list[Piece]) -> tuple[dict[int, np.ndarray], list[Piece]]:
    """Apply rules 1-7 (module docstring) to ``nodes`` (id -> (x, y) [m]) and the pieces joining
    them; returns the nodes still used (same ids, a merged junction keeping its smallest id)
    and the pieces, both in a deterministic order."""
    nodes = {int(k): np.asarray(v, float) for k, v in nodes.items()}
    pieces = [p for p in pieces if len(p.points_m) >= 2]
    pieces = _contract(nodes, pieces, [p for p in pieces if p.a != p.b and p.length_m < MERGE_NODES_M], {})
    pieces = _collapse_roundabouts(nodes, pieces)
    pieces = _drop_slip_roads(pieces)
    pieces = _drop_stubs(pieces)
    pieces = _cluster_junctions(nodes, pieces)
    pieces = _merge_parallel(pieces)
    pieces = _drop_stubs(pieces)
    pieces = _join_pass_through(pieces)
    used = sorted({p.a for p in pieces} | {p.b for p in pieces})
    return {n: nodes[n] for n in used}, pieces


# --- helpers -----------------------------------------------------------------------------
def _degrees(pieces: list[Piece]) -> dict[int, int]:
    degree: dict[int, int] = {}
    for p in pieces:
        degree[p.a] = degree.get(p.a, 0) + 1
        degree[p.b] = degree.get(p.b, 0) + 1
    return degree


class _Groups:
    """Union-find over node ids."""

    def __init__(self):
        self.parent: dict[int, int] = {}

    def find(self, n: int) -> int:
        self.parent.setdefault(n, n)
        while self.parent[n] != n:
            self.parent[n] = self.parent[self.parent[n]]
            n = self.parent[n]
        return n

    def union(self, a: int, b: int) -> None:
        ra, rb = self.find(a), self.find(b)
        if ra != rb:
            self.parent[max(ra, rb)] = min(ra, rb)

    def members(self) -> dict[int, list[int]]:
        out: dict[int, list[int]] = {}
        for n in list(self.parent):
            out.setdefault(self.find(n), []).append(n)
        return out


def _contract(nodes: dict[int, np.ndarray], pieces: list[Piece], joining: list[Piece],
              centres: dict[int, np.ndarray], groups: _Groups | None = None) -> list[Piece]:
    """Merge the ends of every ``joining`` piece (and the nodes already in ``groups``) into one
    node each, at ``centres[root]`` or the members' mean; the joining pieces go, every other
    piece's ends move to the merged node (``nodes`` is updated in place)."""
    groups = groups or _Groups()
    for p in joining:
        groups.union(p.a, p.b)
    members = groups.members()
    if not members:
        return pieces
    radius = {}
    for root, group in members.items():
        centre = centres.get(root)
        if centre is None:
            centre = np.mean([nodes[n] for n in group], axis=0)
        radius[root] = max(float(np.linalg.norm(nodes[n] - centre)) for n in group)
        nodes[root] = np.asarray(centre, float)
    drop = {id(p) for p in joining}
    out = []
    for p in pieces:
        if id(p) in drop:
            continue
        a, b = groups.find(p.a), groups.find(p.b)
        if (a, b) == (p.a, p.b) and a not in members and b not in members:
            out.append(p)
            continue
        pts = _moved_ends(p.points_m, nodes[a], nodes[b], radius.get(a, 0.0), radius.get(b, 0.0))
        if a == b and _length(pts) < 2 * CLUSTER_SPAN_M:
            continue  # a short piece inside a merged junction
        out.append(replace(p, a=a, b=b, points_m=pts))
    return out


def _moved_ends(pts: np.ndarray, start: np.ndarray, end: np.ndarray, start_r: float, end_r: float) -> np.ndarray:
    """The centre line with its ends moved to ``start`` and ``end``, dropping the inner points that
    lay inside the merged junctions (within ``start_r`` / ``end_r`` of them)."""
    inner = pts[1:-1]
    keep = np.ones(len(inner), bool)
    if len(inner):
        keep &= np.linalg.norm(inner - start, axis=1) > start_r
        keep &= np.linalg.norm(inner - end, axis=1) > end_r
    return np.vstack([start, inner[keep], end])


def _length(pts: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum())


# --- rule 2: roundabouts -------------------------------------------------------------------
def _collapse_roundabouts(nodes: dict[int, np.ndarray], pieces: list[Piece]) -> list[Piece]:
    rings = _Groups()
    for p in pieces:
        if p.roundabout:
            rings.union(p.a, p.b)
    ring_points: dict[int, list[np.ndarray]] = {}
    for p in pieces:
        if p.roundabout:
            ring_points.setdefault(rings.find(p.a), []).append(p.points_m)
    joining, centres, groups = [], {}, _Groups()
    for root, parts in ring_points.items():
        pts = np.vstack(parts)
        centre = (pts.min(axis=0) + pts.max(axis=0)) / 2
        if float(np.linalg.norm(pts - centre, axis=1).max()) > ROUNDABOUT_RADIUS_M:
            continue  # a large ring: a road of its own, with junctions at its exits
        ring = [p for p in pieces if p.roundabout and rings.find(p.a) == root]
        joining += ring
        for p in ring:
            groups.union(p.a, p.b)
        centres[groups.find(root)] = centre
    if not joining:
        return pieces
    centres = {groups.find(k): v for k, v in centres.items()}
    return _contract(nodes, pieces, joining, centres, groups)


# --- rule 3: slip roads -------------------------------------------------------------------
def _reach(adjacent: dict[int, list[tuple[int, float]]], start: int, limit_m: float) -> dict[int, float]:
    """Nodes within ``limit_m`` of ``start`` along the graph ``adjacent`` (Dijkstra)."""
    best = {start: 0.0}
    frontier = [(0.0, start)]
    while frontier:
        frontier.sort()
        d, n = frontier.pop(0)
        if d > best.get(n, math.inf):
            continue
        for m, length in adjacent.get(n, ()):
            nd = d + length
            if nd <= limit_m and nd < best.get(m, math.inf):
                best[m] = nd
                frontier.append((nd, m))
    return best


def _drop_slip_roads(pieces: list[Piece]) -> list[Piece]:
    adjacent: dict[int, list[tuple[int, float]]] = {}
    for p in pieces:
        if not p.link:
            adjacent.setdefault(p.a, []).append((p.b, p.length_m))
            adjacent.setdefault(p.b, []).append((p.a, p.length_m))
    degree = _degrees(pieces)
    out = []
    for p in pieces:
        if p.link and p.a != p.b and p.length_m <= SLIP_MAX_M and p.a in adjacent and p.b in adjacent:
            shared = set(_reach(adjacent, p.a, SLIP_REACH_M)) & set(_reach(adjacent, p.b, SLIP_REACH_M))
            if any(degree[n] >= 3 and n not in (p.a, p.b) for n in shared):
                continue
        out.append(p)
    return out


# --- rule 4: stubs ------------------------------------------------------------------------
def _drop_stubs(pieces: list[Piece]) -> list[Piece]:
    while True:
        degree = _degrees(pieces)
        stubs = {id(p) for p in pieces if p.length_m < STUB_M and p.a != p.b
                 and sorted((degree[p.a], degree[p.b]))[0] == 1 and max(degree[p.a], degree[p.b]) >= 3}
        if not stubs:
            return pieces
        pieces = [p for p in pieces if id(p) not in stubs]


# --- rule 5: junction clusters --------------------------------------------------------------
def _cluster_junctions(nodes: dict[int, np.ndarray], pieces: list[Piece]) -> list[Piece]:
    degree = _degrees(pieces)
    short = sorted((p for p in pieces if p.a != p.b and p.length_m <= CLUSTER_M
                    and degree[p.a] >= 3 and degree[p.b] >= 3), key=lambda p: (p.length_m, p.a, p.b))
    groups, members, joining = _Groups(), {}, []
    for p in short:
        ra, rb = groups.find(p.a), groups.find(p.b)
        if ra == rb:
            joining.append(p)
            continue
        together = members.get(ra, [p.a]) + members.get(rb, [p.b])
        where = np.array([nodes[n] for n in together])
        span = float(np.max(np.linalg.norm(where[:, None] - where[None], axis=2)))
        if span > CLUSTER_SPAN_M:
            continue
        groups.union(ra, rb)
        members[groups.find(ra)] = together
        joining.append(p)
    return _contract(nodes, pieces, joining, {}, groups) if joining else pieces


# --- rule 6: dual carriageways ---------------------------------------------------------------
def _resampled(pts: np.ndarray, samples: int = 21) -> np.ndarray:
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
    at = np.linspace(0.0, arc[-1], samples)
    return np.column_stack([np.interp(at, arc, pts[:, 0]), np.interp(at, arc, pts[:, 1])])


def _merge_parallel(pieces: list[Piece]) -> list[Piece]:
    by_pair: dict[tuple[int, int], list[int]] = {}
    for k, p in enumerate(pieces):
        if p.a != p.b:
            by_pair.setdefault((min(p.a, p.b), max(p.a, p.b)), []).append(k)
    merged: dict[int, Piece] = {}
    gone: set[int] = set()
    for (a, _), ks in by_pair.items():
        if len(ks) < 2:
            continue
        oriented = [pieces[k] if pieces[k].a == a else pieces[k].reversed() for k in ks]
        base, base_k = oriented[0], ks[0]
        for p, k in zip(oriented[1:], ks[1:]):
            line_a, line_b = _resampled(base.points_m), _resampled(p.points_m)
            gaps = np.linalg.norm(line_a - line_b, axis=1)
            limit = PARALLEL_M if base.oneway and p.oneway else ISLAND_M
            if gaps.max() > limit:
                continue
            middle = (line_a + line_b) / 2
            middle[0], middle[-1] = base.points_m[0], base.points_m[-1]
            width = min(MAX_WIDTH_M, float(gaps.max()) + (base.attrs["width_m"] + p.attrs["width_m"]) / 2)
            wider = base if base.attrs["width_m"] >= p.attrs["width_m"] else p
            attrs = {**wider.attrs, "width_m": max(width, wider.attrs["width_m"]),
                     "lanes": base.attrs["lanes"] + p.attrs["lanes"]}
            base = replace(wider, a=base.a, b=base.b, points_m=middle, attrs=attrs, oneway=False)
            gone.add(k)
        merged[base_k] = base
    return [merged.get(k, p) for k, p in enumerate(pieces) if k not in gone]


# --- rule 7: pass-through nodes ---------------------------------------------------------------
def _same_road(p: Piece, q: Piece) -> bool:
    return p.attrs == q.attrs and p.highway == q.highway and p.roundabout == q.roundabout


def _leaving_heading(points: np.ndarray, look_m: float = 5.0) -> float:
    dist = np.linalg.norm(points - points[0], axis=1)
    beyond = np.nonzero(dist >= look_m)[0]
    target = points[beyond[0]] if len(beyond) else points[-1]
    return math.atan2(target[1] - points[0][1], target[0] - points[0][0])


def _turn_rad(arriving: Piece, leaving: Piece) -> float:
    """How much the way on turns [rad, 0 = straight] from ``arriving`` (ending at the node) into
    ``leaving`` (starting there), over each one's first 5 m (as :meth:`RoadNetwork.corners`)."""
    back = _leaving_heading(arriving.points_m[::-1])
    on = _leaving_heading(leaving.points_m)
    return math.pi - abs(math.remainder(back - on, 2 * math.pi))


def _join_pass_through(pieces: list[Piece]) -> list[Piece]:
    alive = dict(enumerate(pieces))
    at: dict[int, set[int]] = {}
    for k, p in alive.items():
        at.setdefault(p.a, set()).add(k)
        at.setdefault(p.b, set()).add(k)
    next_id = len(pieces)
    for node in sorted(at):
        ks = at[node]
        if len(ks) != 2:
            continue
        k1, k2 = sorted(ks)
        p, q = alive[k1], alive[k2]
        if p.a == p.b or q.a == q.b or not _same_road(p, q):
            continue
        if (p.a == node) + (p.b == node) != 1 or (q.a == node) + (q.b == node) != 1:
            continue
        first = p if p.b == node else p.reversed()
        second = q if q.a == node else q.reversed()
        if _turn_rad(first, second) >= CORNER_MIN_TURN_RAD:
            continue
        joined = replace(first, b=second.b, points_m=np.vstack([first.points_m, second.points_m[1:]]),
                         oneway=first.oneway and second.oneway)
        for k in (k1, k2):
            del alive[k]
            for end in (p.a, p.b, q.a, q.b):
                at[end].discard(k)
        alive[next_id] = joined
        at.setdefault(joined.a, set()).add(next_id)
        at.setdefault(joined.b, set()).add(next_id)
        at[node] = set()
        next_id += 1
    return [alive[k] for k in sorted(alive)]
