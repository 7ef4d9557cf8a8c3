"""The navigator: a person walking the roads like a pedestrian patrolling them. Pure numpy.

The navigator keeps near a road's centre line (with a small, smooth lateral wander), at
a walking speed drawn per walk from 1.0-1.8 m/s with a slight slow variation. A *weaving*
walk (``NavigatorConfig.weave_m``) crosses from side to side of the road every few
seconds instead, so that the walking direction swings continually: footage where a
direction label must follow the walker's heading, not the road's. At a
junction they take a random branch (never straight back) or follow a given route of
node ids; at a dead end they turn around. Steering is pure pursuit of a point
``lookahead_m`` ahead on the centre line, so corners are cut smoothly like a walker's
and the heading changes continuously. Positions are world ENU metres, headings radians
CCW from east (:mod:`uavpatrol.geometry.conventions`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from uavpatrol.errors import UserError
from uavpatrol.geometry.conventions import wrap_angle_rad
from uavpatrol.sim.roads import RoadNetwork

CARROT_SEARCH_M = 12.0
"""How far ahead of the pursuit point [m] the next one is looked for (> 3 x lookahead)."""
CARROT_STEP_M = 0.01
"""Resolution [m] of that search."""
SHARP_TURN_RAD = math.pi / 3
"""Beyond this angle to the pursuit point the walker slows almost to a stop and turns on the spot."""
WEAVE_MAX_WIDTH_SHARE = 0.3
"""A weaving walk sways at most this share of the road width to either side of the centre line."""


@dataclass(frozen=True)
class Leg:
    """A road walked in one direction: start -> end if ``from_start``."""

    road_id: int
    from_start: bool

    def end_node(self, roads: RoadNetwork) -> int:
        road = roads.road(self.road_id)
        return road.end_node if self.from_start else road.start_node

    def start_node(self, roads: RoadNetwork) -> int:
        road = roads.road(self.road_id)
        return road.start_node if self.from_start else road.end_node

    def points_m(self, roads: RoadNetwork) -> np.ndarray:
        pts = roads.road(self.road_id).points_m
        return pts if self.from_start else pts[::-1]

    def reversed(self) -> "Leg":
        return Leg(self.road_id, not self.from_start)


STRAIGHT_ON_RAD = math.pi / 6
"""A branch within this angle of the arriving heading goes straight on (for ``straight_on``)."""


def next_leg(roads: RoadNetwork, leg: Leg, rng: np.random.Generator, straight_on: float = 0.0) -> Leg:
    """The leg a walker takes after ``leg``: a random branch at its end node other than
    straight back, or back along ``leg`` at a dead end. With chance ``straight_on`` (0-1)
    the branch nearest straight on instead, if one lies within :data:`STRAIGHT_ON_RAD`."""
    node = leg.end_node(roads)
    back = leg.reversed()
    at_node = roads.branches(node)
    branches = [b for b in at_node if Leg(b.road_id, b.from_start) != back]
    if not branches:
        return back
    if straight_on > 0.0:
        arrival = next(b.heading_rad for b in at_node if Leg(b.road_id, b.from_start) == back) + math.pi
        turn = [abs(float(wrap_angle_rad(b.heading_rad - arrival))) for b in branches]
        k = int(np.argmin(turn))
        if turn[k] <= STRAIGHT_ON_RAD and rng.random() < straight_on:
            return Leg(branches[k].road_id, branches[k].from_start)
    pick = branches[int(rng.integers(len(branches)))]
    return Leg(pick.road_id, pick.from_start)


def legs_from_nodes(roads: RoadNetwork, node_ids) -> list[Leg]:
    """The legs joining consecutive nodes of a route; UserError if two are not joined by a road."""
    node_ids = [int(n) for n in node_ids]
    if len(node_ids) < 2:
        raise UserError(f"a route needs at least two node ids, got {node_ids}; give e.g. --route 3,7,12")
    for n in node_ids:
        if n not in roads.nodes:
            raise UserError(f"route node {n} is not in the world; choose node ids the world has")
    legs = []
    for a, b in zip(node_ids, node_ids[1:]):
        joining = [Leg(br.road_id, br.from_start) for br in roads.branches(a) if br.other_node == b]
        if not joining:
            raise UserError(f"route nodes {a} and {b} are not joined by a road; give consecutive neighbours")
        legs.append(joining[0])
    return legs


def random_route(roads: RoadNetwork, rng: np.random.Generator, first: Leg, min_length_m: float) -> list[Leg]:
    """Legs from ``first`` on, chosen as a walker would, until they add up to ``min_length_m``."""
    legs, length = [first], roads.road(first.road_id).length_m
    while length < min_length_m:
        legs.append(next_leg(roads, legs[-1], rng))
        length += roads.road(legs[-1].road_id).length_m
    return legs


def random_start_leg(roads: RoadNetwork, rng: np.random.Generator) -> Leg:
    """A random road (chance proportional to its length), walked in a random direction."""
    lengths = np.array([r.length_m for r in roads.roads])
    road = roads.roads[int(rng.choice(len(lengths), p=lengths / lengths.sum()))]
    return Leg(road.id, bool(rng.integers(2)))


BEND_MIN_TURN_RAD = math.pi / 4
"""A node where exactly two roads meet is a *bend* when walking through it turns by at least this."""

LEAD_TARGETS = ("junction", "bend", "side-path")
"""What a lead start (``Navigator(junction_lead_m=..., lead_into=...)``) walks into: a
junction (>= 3 branches), a sharp bend, or a junction where a side path leaves
(:func:`side_path_branch`), which the walk then takes."""

SIDE_PATH_TURN_RAD = (math.radians(15), math.radians(60))
"""How far [rad] from the arriving heading a side path turns off (a shallow fork)."""
SIDE_PATH_NEIGHBOUR_RAD = math.radians(60)
"""A side path runs within this angle [rad] of a wider road leaving the same junction ..."""
SIDE_PATH_WIDTH_RATIO = 1.5
"""... that is at least this many times wider: the fork a patrol misreads, where a narrow
path leaves a wide road at a shallow angle and the wide road stays in view for tens of metres."""


def bend_turn_rad(roads: RoadNetwork, node_id: int) -> float:
    """How far [rad, 0..pi] a walk through a node of degree 2 turns (0 = straight on); 0 for any other node."""
    branches = roads.branches(node_id)
    if len(branches) != 2:
        return 0.0
    return math.pi - abs(wrap_angle_rad(branches[0].heading_rad - branches[1].heading_rad))


def side_path_branch(roads: RoadNetwork, leg: Leg) -> Leg | None:
    """The narrowest side path at the end of ``leg``, as a leg, or None: a branch turning off
    the arriving heading by :data:`SIDE_PATH_TURN_RAD` with another branch (not back along
    ``leg``) within :data:`SIDE_PATH_NEIGHBOUR_RAD` of it at least
    :data:`SIDE_PATH_WIDTH_RATIO` times wider."""
    node, back = leg.end_node(roads), leg.reversed()
    at_node = roads.branches(node)
    arrival = next(b.heading_rad for b in at_node if Leg(b.road_id, b.from_start) == back) + math.pi
    others = [b for b in at_node if Leg(b.road_id, b.from_start) != back]
    lo, hi = SIDE_PATH_TURN_RAD
    found = []
    for b in others:
        width = roads.road(b.road_id).width_m
        if not lo <= abs(float(wrap_angle_rad(b.heading_rad - arrival))) <= hi:
            continue
        if any(o is not b and abs(float(wrap_angle_rad(o.heading_rad - b.heading_rad))) <= SIDE_PATH_NEIGHBOUR_RAD
               and roads.road(o.road_id).width_m >= SIDE_PATH_WIDTH_RATIO * width for o in others):
            found.append((width, b.road_id, Leg(b.road_id, b.from_start)))
    return min(found)[2] if found else None


def _ends_in(roads: RoadNetwork, leg: Leg, target: str) -> bool:
    node_id = leg.end_node(roads)
    if target == "junction":
        return roads.degree(node_id) >= 3
    if target == "side-path":
        return roads.degree(node_id) >= 3 and side_path_branch(roads, leg) is not None
    return bend_turn_rad(roads, node_id) >= BEND_MIN_TURN_RAD


def random_leg_into(roads: RoadNetwork, rng: np.random.Generator, min_length_m: float,
                    target: str = "junction") -> Leg:
    """A random leg at least ``min_length_m`` long that ends at a ``target`` node: a junction
    (>= 3 branches), a bend (two roads turning by >= :data:`BEND_MIN_TURN_RAD`) or a
    junction with a side path (:func:`side_path_branch`), chance proportional to its
    length; a plain :func:`random_start_leg` if there is none."""
    if target not in LEAD_TARGETS:
        raise ValueError(f"a lead walks into one of {LEAD_TARGETS}, got {target!r}")
    legs = [Leg(r.id, forward) for r in roads.roads if r.length_m >= min_length_m for forward in (True, False)]
    legs = [leg for leg in legs if _ends_in(roads, leg, target)]
    if not legs:
        return random_start_leg(roads, rng)
    lengths = np.array([roads.road(leg.road_id).length_m for leg in legs])
    return legs[int(rng.choice(len(legs), p=lengths / lengths.sum()))]


class WalkPath:
    """The centre line ahead: legs joined end to end, extended on demand.

    Arc length ``s`` [m] runs from the walk's start. New legs come from the route, then
    from :func:`next_leg`.
    """

    def __init__(self, roads: RoadNetwork, first: Leg, start_arc_m: float, planned, rng, straight_on: float = 0.0):
        self._roads, self._rng, self._planned, self._straight_on = roads, rng, list(planned), straight_on
        pts = first.points_m(roads)
        cum = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
        keep = cum > start_arc_m
        start, _ = roads.point_at(first.road_id, start_arc_m if first.from_start else cum[-1] - start_arc_m)
        self._x, self._y, self._s = [start[0]], [start[1]], [0.0]
        self._widths, self._leg_starts, self.legs = [], [], []
        self._append(first, pts[keep] if keep.any() else pts[-1:])

    def _append(self, leg: Leg, points: np.ndarray) -> None:
        self.legs.append(leg)
        self._leg_starts.append(self._s[-1])
        self._widths.append(self._roads.road(leg.road_id).width_m)
        for x, y in points:
            step = math.hypot(x - self._x[-1], y - self._y[-1])
            if step > 1e-9:
                self._x.append(float(x))
                self._y.append(float(y))
                self._s.append(self._s[-1] + step)
        self._xa, self._ya, self._sa = np.array(self._x), np.array(self._y), np.array(self._s)

    @property
    def length_m(self) -> float:
        return self._s[-1]

    def ensure(self, arc_m: float) -> None:
        """Extend the path until it reaches ``arc_m``."""
        while self.length_m < arc_m:
            leg = (self._planned.pop(0) if self._planned
                   else next_leg(self._roads, self.legs[-1], self._rng, self._straight_on))
            self._append(leg, leg.points_m(self._roads)[1:])

    def points(self, arcs_m) -> np.ndarray:
        """Points ``(N, 2)`` [m] at arc lengths ``arcs_m`` (N,)."""
        return np.stack([np.interp(arcs_m, self._sa, self._xa), np.interp(arcs_m, self._sa, self._ya)], axis=1)

    def tangent(self, arc_m: float) -> np.ndarray:
        """Unit direction of the segment containing ``arc_m``."""
        k = int(np.clip(np.searchsorted(self._sa, arc_m, side="right") - 1, 0, len(self._sa) - 2))
        d = np.array([self._xa[k + 1] - self._xa[k], self._ya[k + 1] - self._ya[k]])
        return d / np.linalg.norm(d)

    def width_m(self, arc_m: float) -> float:
        return self._widths[int(np.searchsorted(self._leg_starts, arc_m, side="right") - 1)]


@dataclass(frozen=True)
class NavigatorConfig:
    """How the navigator walks. Speeds [m/s], lengths [m], times [s], rates [rad/s]."""

    speed_min_mps: float = 1.0
    speed_max_mps: float = 1.8
    speed_variation: float = 0.05
    """Relative amplitude of the slow change of walking speed."""
    wander_m: float = 0.4
    """Largest lateral wander from the centre line; never above 15 % of the road width."""
    wander_period_s: tuple[float, float] = (15.0, 60.0)
    lookahead_m: float = 2.0
    max_turn_rate_rps: float = math.pi / 2
    straight_on: float = 0.0
    """Chance [0-1] that at a junction the walker goes straight on, where a road does
    (:func:`next_leg`); otherwise, and at 0, a random branch."""
    weave_m: float = 0.0
    """Amplitude [m] of a weaving walk: a side-to-side sway of the pursuit point across the
    road, on top of the wander, never above :data:`WEAVE_MAX_WIDTH_SHARE` of the road width;
    0 = a plain walk."""
    weave_period_s: tuple[float, float] = (4.0, 8.0)
    """Range [s] from which each weaving walk draws the period of one full sway (left and back)."""

    def __post_init__(self):
        if not 0.1 <= self.speed_min_mps <= self.speed_max_mps <= 5.0:
            raise ValueError(f"walking speeds must satisfy 0.1 <= min <= max <= 5 m/s, got "
                             f"{self.speed_min_mps}..{self.speed_max_mps}")
        if not 0.0 <= self.speed_variation < 0.5:
            raise ValueError(f"speed_variation must lie in [0, 0.5), got {self.speed_variation}")
        if self.wander_m < 0.0:
            raise ValueError(f"wander_m must be >= 0, got {self.wander_m}")
        if not 0.0 < self.wander_period_s[0] <= self.wander_period_s[1]:
            raise ValueError(f"wander_period_s must be an increasing positive pair, got {self.wander_period_s}")
        if not 0.2 <= self.lookahead_m <= CARROT_SEARCH_M / 3:
            raise ValueError(f"lookahead_m must lie in [0.2, {CARROT_SEARCH_M / 3}], got {self.lookahead_m}")
        if not self.max_turn_rate_rps > 0:
            raise ValueError(f"max_turn_rate_rps must be positive, got {self.max_turn_rate_rps}")
        if not 0.0 <= self.straight_on <= 1.0:
            raise ValueError(f"straight_on must lie in [0, 1], got {self.straight_on}")
        if self.weave_m < 0.0:
            raise ValueError(f"weave_m must be >= 0, got {self.weave_m}")
        if not 0.0 < self.weave_period_s[0] <= self.weave_period_s[1]:
            raise ValueError(f"weave_period_s must be an increasing positive pair, got {self.weave_period_s}")


@dataclass(frozen=True)
class NavigatorState:
    time_s: float
    position_m: np.ndarray
    """(x, y) [m] of the navigator's ground position (the centre of the calibration board)."""
    heading_rad: float
    """Walking direction, CCW from east, wrapped to [-pi, pi)."""
    speed_mps: float


class Navigator:
    """A walker on ``roads``. ``route`` (node ids) fixes the first legs; then random turns.

    ``start`` is the first leg and ``start_arc_m`` how far along it (from its start
    node, in walking direction) the walk begins; both random when None.
    ``junction_lead_m = (a, b)`` (with no route and no start) instead starts a random
    ``U(a, b)`` metres before the end of a leg that ends at a junction, so that a short
    walk crosses one: footage of junctions, which a walk from a random point rarely reaches.
    ``lead_into="bend"`` makes that a sharp bend (:func:`bend_turn_rad`) instead: footage
    of L-corners, which walks started before junctions rarely reach. ``lead_into="side-path"``
    a junction where a narrow path forks off a wider road at a shallow angle, and the walk
    takes the path (:func:`side_path_branch`): footage of the forks where a patrol told
    to take the path drifts back to the wide road.
    """

    def __init__(self, roads: RoadNetwork, config: NavigatorConfig, rng: np.random.Generator,
                 route=(), start: Leg | None = None, start_arc_m: float | None = None,
                 junction_lead_m: tuple[float, float] | None = None, lead_into: str = "junction"):
        self.config, self._rng = config, rng
        planned = legs_from_nodes(roads, route) if len(route) else []
        then = []  # a lead into a side path takes the path next
        if junction_lead_m is not None and not planned and start is None and start_arc_m is None:
            lo, hi = junction_lead_m
            if not 0.0 <= lo <= hi:
                raise ValueError(f"junction_lead_m must be (a, b) with 0 <= a <= b, got {junction_lead_m}")
            start = random_leg_into(roads, rng, hi, lead_into)
            start_arc_m = max(0.0, roads.road(start.road_id).length_m - float(rng.uniform(lo, hi)))
            side = side_path_branch(roads, start) if lead_into == "side-path" else None
            then = [side] if side is not None else []
        first = planned.pop(0) if planned else (start or random_start_leg(roads, rng))
        length = roads.road(first.road_id).length_m
        if start_arc_m is None:
            start_arc_m = 0.0 if route else float(rng.uniform(0.0, 0.5)) * length
        self.path = WalkPath(roads, first, float(np.clip(start_arc_m, 0.0, length)), planned + then, rng,
                             config.straight_on)
        self._base_speed = float(rng.uniform(config.speed_min_mps, config.speed_max_mps))
        self._speed_period_s = float(rng.uniform(20.0, 60.0))
        self._speed_phase = float(rng.uniform(0, 2 * math.pi))
        self._wander_periods = rng.uniform(*config.wander_period_s, size=2)
        self._wander_phases = rng.uniform(0, 2 * math.pi, size=2)
        self._weave_period_s, self._weave_phase = math.inf, 0.0
        if config.weave_m > 0.0:  # drawn only for weaving walks: plain walks keep their random streams
            self._weave_period_s = float(rng.uniform(*config.weave_period_s))
            self._weave_phase = float(rng.uniform(0, 2 * math.pi))
        self._carrot_arc = 0.0
        self._position = self.path.points([0.0])[0]
        self.path.ensure(CARROT_SEARCH_M)
        t = self.path.tangent(0.0)
        self._heading = math.atan2(t[1], t[0])
        self._time = 0.0
        self._speed = self.speed_mps(0.0)
        self._advance_carrot()

    @property
    def state(self) -> NavigatorState:
        return NavigatorState(self._time, self._position.copy(), float(wrap_angle_rad(self._heading)),
                              self._speed)

    def speed_mps(self, time_s: float) -> float:
        wave = math.sin(2 * math.pi * time_s / self._speed_period_s + self._speed_phase)
        return self._base_speed * (1.0 + self.config.speed_variation * wave)

    def wander_m(self, time_s: float, road_width_m: float) -> float:
        """Lateral offset [m] (positive = right of the walking direction) of the pursuit point: wander plus weave."""
        amplitude = min(self.config.wander_m, 0.15 * road_width_m)
        waves = np.sin(2 * math.pi * time_s / self._wander_periods + self._wander_phases)
        wander = float(amplitude * waves.sum() / 2.0)
        if self.config.weave_m > 0.0:
            sway = min(self.config.weave_m, WEAVE_MAX_WIDTH_SHARE * road_width_m)
            wander += sway * math.sin(2 * math.pi * time_s / self._weave_period_s + self._weave_phase)
        return wander

    def _advance_carrot(self) -> None:
        """Move the pursuit point forward until it lies ``lookahead_m`` from the navigator."""
        self.path.ensure(self._carrot_arc + CARROT_SEARCH_M)
        arcs = self._carrot_arc + np.arange(0.0, CARROT_SEARCH_M, CARROT_STEP_M)
        dist = np.linalg.norm(self.path.points(arcs) - self._position, axis=1)
        far = np.nonzero(dist >= self.config.lookahead_m)[0]
        self._carrot_arc = float(arcs[far[0]] if len(far) else arcs[-1])

    def step(self, dt_s: float) -> NavigatorState:
        """Walk for ``dt_s`` seconds; returns the new state."""
        self._advance_carrot()
        carrot = self.path.points([self._carrot_arc])[0]
        tangent = self.path.tangent(self._carrot_arc)
        wander = self.wander_m(self._time, self.path.width_m(self._carrot_arc))
        target = carrot + wander * np.array([tangent[1], -tangent[0]])
        to_target = target - self._position
        alpha = float(wrap_angle_rad(math.atan2(to_target[1], to_target[0]) - self._heading))
        max_rate = self.config.max_turn_rate_rps
        if abs(alpha) <= SHARP_TURN_RAD:
            # Pure pursuit: curvature 2 sin(alpha) / distance to the pursuit point.
            speed = self.speed_mps(self._time) * max(0.2, math.cos(alpha))
            distance = max(float(np.linalg.norm(to_target)), 1e-6)
            turn_rate = float(np.clip(speed * 2.0 * math.sin(alpha) / distance, -max_rate, max_rate))
        else:
            # The way on lies far to the side or behind (a dead end): turn almost on the spot.
            speed = self.speed_mps(self._time) * 0.1
            turn_rate = math.copysign(max_rate, alpha)
        dheading = turn_rate * dt_s
        mid = self._heading + dheading / 2.0
        self._position = self._position + speed * dt_s * np.array([math.cos(mid), math.sin(mid)])
        self._heading += dheading
        self._speed = speed
        self._time += dt_s
        return self.state


BOARD_LENGTH_M = 0.6
"""Calibration board extent along the walking direction [m]."""
BOARD_WIDTH_M = 0.8
"""Calibration board extent across the walking direction [m]."""
BOARD_SQUARES = (3, 4)
"""Checkerboard squares (along, across)."""


def _ellipse(forward_m: float, along_m: float, across_m: float, count: int = 20) -> np.ndarray:
    t = np.linspace(0.0, 2 * math.pi, count, endpoint=False)
    return np.stack([forward_m + along_m * np.cos(t), across_m * np.sin(t)], axis=1)


FIGURE_BODY_M = {
    "shoulders": _ellipse(0.2, 0.14, 0.3),
    "head": _ellipse(0.3, 0.11, 0.11),
    "board": np.array([(-0.3, -0.4), (0.3, -0.4), (0.3, 0.4), (-0.3, 0.4)]),
}
"""The navigator seen from above, in body metres ``(forward, right)`` from the ground
position, which is the centre of the calibration board on their back. Drawn in this
order (the board lies over the shoulders)."""


def body_to_world_m(points_body_m, position_m, heading_rad: float) -> np.ndarray:
    """World points ``(N, 2)`` [m] of body points ``(forward, right)`` at a position and heading."""
    c, s = math.cos(heading_rad), math.sin(heading_rad)
    pts = np.asarray(points_body_m, float)
    return np.asarray(position_m, float) + np.stack(
        [pts[:, 0] * c + pts[:, 1] * s, pts[:, 0] * s - pts[:, 1] * c], axis=1)


def figure_world_m(state: NavigatorState) -> dict[str, np.ndarray]:
    """The figure's polygons in world metres."""
    return {name: body_to_world_m(pts, state.position_m, state.heading_rad) for name, pts in FIGURE_BODY_M.items()}


def board_squares_world_m(state: NavigatorState) -> list[tuple[np.ndarray, bool]]:
    """The checkerboard's squares as (polygon (4, 2) [m], is_black)."""
    along, across = BOARD_SQUARES
    fs = np.linspace(-BOARD_LENGTH_M / 2, BOARD_LENGTH_M / 2, along + 1)
    rs = np.linspace(-BOARD_WIDTH_M / 2, BOARD_WIDTH_M / 2, across + 1)
    squares = []
    for i in range(along):
        for j in range(across):
            quad = [(fs[i], rs[j]), (fs[i + 1], rs[j]), (fs[i + 1], rs[j + 1]), (fs[i], rs[j + 1])]
            squares.append((body_to_world_m(quad, state.position_m, state.heading_rad), (i + j) % 2 == 0))
    return squares
