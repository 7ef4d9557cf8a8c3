"""Patrol routes: generated from a world's road network, their JSON form, and progress on truth.

A route is a start pose on a road and the roads flown after it (``legs``), cut at
``length_m``. At every junction crossed the route goes the clearly straightest way unless
it carries an instruction there (a map instruction: the junction's position and the
heading of the branch to take); a junction with an instruction is crossed only once (a
map instruction is a place: crossed twice, it would ask for the turn both times).
:func:`generate_route` first draws random routes; where none of them holds (a real town's
streets, where most crossings are not straight), it searches every start road and every
choice at every junction, and where no route exists it says what the network holds
instead. Pure: no file access (the CLI reads and writes the JSON).

Route JSON (``route.json``, format ``uavpatrol-route/1``)::

    {
      "format": "uavpatrol-route/1",
      "start": {"point_m": [x, y], "yaw_deg": 90.0,    # world ENU metres, yaw CCW from east
                "arc_m": 35.0},                        # how far along the first leg it lies
      "legs": [{"road": 3, "from_start": true}, ...],  # roads in order; from_start: walked start -> end
      "end_m": [x, y],
      "length_m": 1000.0,
      "instructions": [{"point_m": [x, y], "yaw_deg": 180.0, "radius_m": 60.0, "label": "...",
                        "path_m": [[x, y], ...]}],             # the branch's first 100 m
      "junctions": [{"node": 17, "arc_m": 212.5, "instruction": 0}]  # every junction crossed; null = none
    }

``instructions`` use the instruction-file form of
:func:`uavpatrol.control.instructions.instruction_from_dict`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from uavpatrol.control.instructions import Instruction, instruction_from_dict
from uavpatrol.geometry.conventions import wrap_angle_rad
from uavpatrol.sim.roads import CORNER_MIN_TURN_RAD, RoadNetwork

ROUTE_FORMAT = "uavpatrol-route/1"
STRAIGHT_MAX_RAD = math.radians(30)
"""A junction is passed without an instruction only if one branch is within this of straight ..."""
STRAIGHT_MARGIN_RAD = math.radians(30)
"""... and every other branch bends at least this much more."""
MAX_TURN_RAD = math.radians(110)
"""Sharper turns are never asked for."""
DISTINCT_RAD = math.radians(30)
"""A branch is asked for only if it lies this far from every other (directions seen clip at 90 deg)."""
MIN_RADIUS_M = 25.0
SAMPLE_M = 2.0
END_CLEAR_M = 60.0
"""A route never ends within this [m] after a junction: its end would not say whether it was taken."""
SEARCH_START_ROAD_M = 30.0
"""The search starts routes on roads at least this long [m], ..."""
SEARCH_START_ARC_M = 15.0
"""... this far [m] (or a third of the road) along them."""
SEARCH_STEPS = 60000
"""Junction and bend choices the search tries in all before it gives up."""
LEG_SEARCH_M = 10.0
"""How far [m] from the legs' summed lengths :meth:`Route.leg_start_arcs_m` looks for a leg's start."""
JUNCTION_PLACEMENT_M = 8.0
"""A map instruction's point farther than this [m] from every junction is reported."""
BRANCH_PATH_M = 100.0
"""A route's map instruction carries the route's next this many metres after its point (up to
the next instruction's) as its branch's path: the branch as the map has it, which a turn
held after the instruction follows (:mod:`uavpatrol.control.branch`); a 12 s hold covers
at most ~96 m at the 8 m/s cruise speed."""
BRANCH_PATH_STEP_M = 5.0
"""Spacing [m] of a branch path's points."""


@dataclass(frozen=True)
class Junction:
    node: int
    arc_m: float
    """Distance along the route from its start [m]."""
    instruction: int | None


@dataclass(frozen=True)
class Route:
    start_m: tuple[float, float]
    start_yaw_rad: float
    start_arc_m: float
    """Distance [m] of the start along the first leg, from the node the leg leaves."""
    legs: tuple[tuple[int, bool], ...]
    """(road id, walked from its start node)."""
    end_m: tuple[float, float]
    length_m: float
    instructions: tuple[Instruction, ...]
    junctions: tuple[Junction, ...]

    def to_dict(self) -> dict:
        return {
            "format": ROUTE_FORMAT,
            "start": {"point_m": list(self.start_m), "yaw_deg": math.degrees(self.start_yaw_rad),
                      "arc_m": self.start_arc_m},
            "legs": [{"road": r, "from_start": f} for r, f in self.legs],
            "end_m": list(self.end_m), "length_m": self.length_m,
            "instructions": [i.to_dict() for i in self.instructions],
            "junctions": [{"node": j.node, "arc_m": j.arc_m, "instruction": j.instruction} for j in self.junctions],
        }

    @classmethod
    def from_dict(cls, data: dict) -> "Route":
        """ValueError (naming the field) for a route that does not follow the format."""
        if data.get("format") != ROUTE_FORMAT:
            raise ValueError(f"not a route: format is {data.get('format')!r}, expected {ROUTE_FORMAT!r}")
        try:
            return cls(
                start_m=tuple(float(v) for v in data["start"]["point_m"]),
                start_yaw_rad=math.radians(float(data["start"]["yaw_deg"])),
                start_arc_m=float(data["start"]["arc_m"]),
                legs=tuple((int(leg["road"]), bool(leg["from_start"])) for leg in data["legs"]),
                end_m=tuple(float(v) for v in data["end_m"]), length_m=float(data["length_m"]),
                instructions=tuple(instruction_from_dict(i) for i in data.get("instructions", [])),
                junctions=tuple(Junction(int(j["node"]), float(j["arc_m"]),
                                         None if j["instruction"] is None else int(j["instruction"]))
                                for j in data.get("junctions", [])),
            )
        except (KeyError, TypeError) as exc:
            raise ValueError(f"route is missing or mistypes field {exc}") from exc

    def leg_start_arcs_m(self, roads: RoadNetwork) -> np.ndarray:
        """Where each leg begins along :meth:`polyline` [m]: 0 for the first (the start), then
        the arc of the polyline's point nearest to the node each later leg leaves, searched
        within ``LEG_SEARCH_M`` of where the legs' lengths put it (resampling shortens corners);
        legs beyond the polyline's end get none."""
        line = self.polyline(roads)
        arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(line, axis=0), axis=1))])
        starts = [0.0]
        expected = roads.road(self.legs[0][0]).length_m - self.start_arc_m
        for road_id, from_start in self.legs[1:]:
            road = roads.road(road_id)
            node = roads.nodes[road.start_node if from_start else road.end_node]
            near = np.nonzero(np.abs(arc - expected) <= LEG_SEARCH_M)[0]
            if not len(near):
                break
            k = near[int(np.argmin(np.linalg.norm(line[near] - node, axis=1)))]
            starts.append(float(arc[k]))
            expected = starts[-1] + road.length_m
        return np.array(starts)

    def polyline(self, roads: RoadNetwork) -> np.ndarray:
        """The route's centre line (N, 2) [m], from the start to the end, resampled every 2 m."""
        first = resample(leg_points(roads, *self.legs[0]), SAMPLE_M / 4)
        first = first[int(np.argmin(np.linalg.norm(first - self.start_m, axis=1))):]
        line = np.concatenate([first] + [leg_points(roads, r, f)[1:] for r, f in self.legs[1:]])
        line = resample(line, SAMPLE_M)
        arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(line, axis=0), axis=1))])
        return line[arc <= self.length_m + 1e-6]


def leg_points(roads: RoadNetwork, road_id: int, from_start: bool) -> np.ndarray:
    pts = roads.road(road_id).points_m
    return pts if from_start else pts[::-1]


def resample(line: np.ndarray, step_m: float) -> np.ndarray:
    """Points every ``step_m`` along a polyline (its last point kept)."""
    seg = np.linalg.norm(np.diff(line, axis=0), axis=1)
    keep = np.concatenate([[True], seg > 1e-9])
    line = line[keep]
    arc = np.concatenate([[0.0], np.cumsum(seg[seg > 1e-9])])
    at = np.append(np.arange(0.0, arc[-1], step_m), arc[-1])
    return np.column_stack([np.interp(at, arc, line[:, 0]), np.interp(at, arc, line[:, 1])])


def _heading_along(points: np.ndarray, look_m: float) -> float:
    dist = np.linalg.norm(points - points[0], axis=1)
    beyond = np.nonzero(dist >= look_m)[0]
    target = points[beyond[0]] if len(beyond) else points[-1]
    return math.atan2(target[1] - points[0][1], target[0] - points[0][0])


def generate_route(roads: RoadNetwork, seed: int, length_m: float = 1000.0, turns: int = 3,
                   radius_m: float = 60.0, p_turn: float = 0.5, attempts: int = 400) -> Route:
    """A route of ``length_m`` with exactly ``turns`` junction instructions, deterministic per ``seed``.

    Each instruction's zone radius is ``radius_m`` or less, so that no earlier junction of
    the route lies inside it. ``attempts`` random routes are drawn first, then every start
    road and every choice is searched (:data:`SEARCH_STEPS` choices at most). Raises
    ValueError, one line saying what the network holds instead, when no such route exists.
    """
    rng = np.random.default_rng(np.random.SeedSequence([seed, 0x0C0FFEE]))
    long_roads = [r.id for r in roads.roads if r.length_m >= 60.0]
    for _ in range(attempts if long_roads else 0):
        route = _try_route(roads, rng, long_roads, length_m, turns, radius_m, p_turn)
        if route is not None:
            return with_branch_paths(route, roads)
    search = _RouteSearch(roads, rng, length_m, turns, radius_m)
    route = search.run()
    if route is not None:
        return with_branch_paths(route, roads)
    raise ValueError(search.why_not())


def _arcs(line: np.ndarray) -> np.ndarray:
    return np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(line, axis=0), axis=1))])


def _branch_path(line: np.ndarray, arcs: np.ndarray, point_m, near_arc_m: float,
                 until_arc_m: float) -> tuple[tuple[float, float], ...]:
    """The route's centre line from its vertex nearest ``point_m`` (searched within 30 m of
    ``near_arc_m`` along it) for :data:`BRANCH_PATH_M` or up to ``until_arc_m``, starting at
    ``point_m`` itself, every :data:`BRANCH_PATH_STEP_M` [m], rounded to 1 cm; empty where
    the route ends there."""
    window = np.nonzero(np.abs(arcs - near_arc_m) <= 30.0)[0]
    window = window if len(window) else np.arange(len(line))
    k = int(window[np.argmin(np.linalg.norm(line[window] - np.asarray(point_m), axis=1))])
    end = min(arcs[k] + BRANCH_PATH_M, max(until_arc_m, arcs[k] + BRANCH_PATH_STEP_M))
    ahead = line[(arcs > arcs[k]) & (arcs <= end + 1e-6)]
    if not len(ahead):
        return ()
    path = resample(np.vstack([np.asarray(point_m, float)[None], ahead]), BRANCH_PATH_STEP_M)
    return tuple((round(float(x), 2), round(float(y), 2)) for x, y in path)


def with_branch_paths(route: Route, roads: RoadNetwork) -> Route:
    """``route`` with each junction instruction's branch path (:data:`BRANCH_PATH_M`)."""
    line = route.polyline(roads)
    arcs = _arcs(line)
    at = {j.instruction: j.arc_m for j in route.junctions if j.instruction is not None}
    order = sorted(at.values())
    instructions = []
    for index, ins in enumerate(route.instructions):
        arc = at[index]
        until = next((a for a in order if a > arc), math.inf)
        path = _branch_path(line, arcs, ins.point_m, arc, until)
        instructions.append(Instruction(yaw_rad=ins.yaw_rad, point_m=ins.point_m, radius_m=ins.radius_m,
                                        label=ins.label, path_m=path if len(path) >= 2 else None))
    return Route(route.start_m, route.start_yaw_rad, route.start_arc_m, route.legs, route.end_m,
                 route.length_m, tuple(instructions), route.junctions)


def _try_route(roads, rng, long_roads, length_m, turns, radius_m, p_turn) -> Route | None:
    road = roads.road(int(rng.choice(long_roads)))
    from_start = bool(rng.random() < 0.5)
    pts = leg_points(roads, road.id, from_start)
    start_arc = float(rng.uniform(10.0, road.length_m - 40.0))
    line = resample(pts, 1.0)
    k = min(int(round(start_arc)), len(line) - 2)
    start, start_yaw = line[k], math.atan2(*(line[k + 1] - line[k])[::-1])
    legs = [(road.id, from_start)]
    used = {road.id}
    arc = road.length_m - start_arc
    node = road.end_node if from_start else road.start_node
    arrive_yaw = _heading_along(pts[::-1], 5.0) + math.pi
    junctions, instructions, junction_points, instruction_nodes = [], [], [], set()
    while arc < length_m:
        branches = [b for b in roads.branches(node) if b.road_id not in used]
        if roads.degree(node) == 1 or not branches:
            return None
        dev = [float(wrap_angle_rad(b.heading_rad - arrive_yaw)) for b in branches]
        order = np.argsort(np.abs(dev))
        is_junction = roads.degree(node) >= 3
        take, instruction = branches[int(order[0])], None
        if is_junction and node in instruction_nodes:
            return None  # crossing an instruction's junction twice would make the instruction ambiguous
        if is_junction:
            clear = abs(dev[order[0]]) <= STRAIGHT_MAX_RAD and (
                len(order) == 1 or abs(dev[order[1]]) >= abs(dev[order[0]]) + STRAIGHT_MARGIN_RAD)
            if len(instructions) < turns and (not clear or rng.random() < p_turn):
                if any(j.node == node for j in junctions):
                    return None
                seen = np.clip(dev, -math.pi / 2, math.pi / 2)  # the camera sees at most 90 deg aside
                options = [i for i in range(len(branches)) if abs(dev[i]) <= MAX_TURN_RAD
                           and (not clear or i != order[0])
                           and all(abs(seen[i] - seen[j]) >= DISTINCT_RAD for j in range(len(branches)) if j != i)]
                if not options:
                    return None
                take = branches[int(rng.choice(options))]
                instruction = len(instructions)
            elif not clear:
                return None
        elif abs(dev[order[0]]) > MAX_TURN_RAD:
            return None
        take_pts = leg_points(roads, take.road_id, take.from_start)
        if instruction is not None:
            here = roads.nodes[node]
            radius = min([radius_m] + [0.8 * math.dist(here, p) for p in junction_points])
            if radius < MIN_RADIUS_M:
                return None
            yaw = _heading_along(take_pts, 15.0)
            instructions.append(Instruction(yaw_rad=yaw, point_m=tuple(here), radius_m=round(radius, 1),
                                            label=f"{_turn_word(yaw - arrive_yaw)} at junction {node}"))
            instruction_nodes.add(node)
        if is_junction:
            junctions.append(Junction(int(node), round(arc, 2), instruction))
            junction_points.append(roads.nodes[node])
        legs.append((take.road_id, take.from_start))
        used.add(take.road_id)
        arc += roads.road(take.road_id).length_m
        node = take.other_node
        arrive_yaw = _heading_along(take_pts[::-1], 5.0) + math.pi
    if len(instructions) < turns:
        return None
    route = Route(tuple(float(v) for v in start), float(wrap_angle_rad(start_yaw)), float(k), tuple(legs),
                  (0.0, 0.0), float(length_m), tuple(instructions), tuple(junctions))
    line = route.polyline(roads)
    if junctions and junctions[-1].arc_m > length_m - END_CLEAR_M:
        return None  # the route would end in a junction: its end would not say whether it was taken
    return Route(route.start_m, route.start_yaw_rad, route.start_arc_m, route.legs,
                 tuple(float(v) for v in line[-1]), route.length_m, route.instructions, route.junctions)


class _RouteSearch:
    """Depth-first search for a route: every start road (in a seeded order, both ways), and at
    every junction every choice the route rules allow (straight on where it is clear, each
    branch that can be asked for while instructions are left), keeping what blocked it."""

    def __init__(self, roads: RoadNetwork, rng, length_m: float, turns: int, radius_m: float):
        self.roads, self.rng, self.length_m, self.turns, self.radius_m = roads, rng, length_m, turns, radius_m
        self.steps = 0
        self.longest_m = 0.0
        """The longest partial route with all its instructions that the search flew [m]."""
        self.most_turns = 0
        """The most instructions a route of the full length held."""

    def run(self) -> Route | None:
        starts = [(r.id, forward) for r in self.roads.roads if r.length_m >= SEARCH_START_ROAD_M
                  for forward in (True, False)]
        self.starts = len(starts)
        for k in self.rng.permutation(len(starts)):
            if self.steps >= SEARCH_STEPS:
                return None
            road_id, forward = starts[int(k)]
            road = self.roads.road(road_id)
            pts = leg_points(self.roads, road_id, forward)
            start_arc = min(SEARCH_START_ARC_M, road.length_m / 3)
            line = resample(pts, 1.0)
            j = min(int(round(start_arc)), len(line) - 2)
            self.start = (tuple(float(v) for v in line[j]), math.atan2(*(line[j + 1] - line[j])[::-1]), float(j))
            node = road.end_node if forward else road.start_node
            found = self._extend(node, _heading_along(pts[::-1], 5.0) + math.pi, road.length_m - j,
                                 [(road_id, forward)], {road_id}, [], [])
            if found is not None:
                return found
        return None

    def _extend(self, node, arrive_yaw, arc, legs, used, junctions, instructions) -> Route | None:
        if len(instructions) == self.turns:
            self.longest_m = max(self.longest_m, min(arc, self.length_m))
        if arc >= self.length_m:
            self.most_turns = max(self.most_turns, len(instructions))
            if len(instructions) < self.turns or (junctions and junctions[-1].arc_m > self.length_m - END_CLEAR_M):
                return None
            return self._route(legs, junctions, instructions)
        self.steps += 1
        if self.steps > SEARCH_STEPS:
            return None
        roads = self.roads
        branches = [b for b in roads.branches(node) if b.road_id not in used]
        if roads.degree(node) == 1 or not branches:
            return None
        dev = [float(wrap_angle_rad(b.heading_rad - arrive_yaw)) for b in branches]
        order = np.argsort(np.abs(dev))
        choices: list[tuple[int, bool]] = []  # (branch index, with an instruction)
        crossed = {j.node for j in junctions}
        if roads.degree(node) >= 3 and any(j.node == node and j.instruction is not None for j in junctions):
            return None  # an instruction's junction is crossed once
        if roads.degree(node) >= 3:
            clear = abs(dev[order[0]]) <= STRAIGHT_MAX_RAD and (
                len(order) == 1 or abs(dev[order[1]]) >= abs(dev[order[0]]) + STRAIGHT_MARGIN_RAD)
            if len(instructions) < self.turns and node not in crossed:
                seen = np.clip(dev, -math.pi / 2, math.pi / 2)
                choices += [(i, True) for i in range(len(branches)) if abs(dev[i]) <= MAX_TURN_RAD
                            and (not clear or i != order[0])
                            and all(abs(seen[i] - seen[j]) >= DISTINCT_RAD for j in range(len(branches)) if j != i)]
                self.rng.shuffle(choices)
            if clear:
                choices.insert(int(self.rng.integers(0, len(choices) + 1)), (int(order[0]), False))
        elif abs(dev[order[0]]) <= MAX_TURN_RAD:
            choices = [(int(order[0]), False)]
        for i, asked in choices:
            take = branches[i]
            take_pts = leg_points(roads, take.road_id, take.from_start)
            new_instructions = instructions
            here = roads.nodes[node]
            if asked:
                radius = min([self.radius_m] + [0.8 * math.dist(here, roads.nodes[j.node]) for j in junctions])
                if radius < MIN_RADIUS_M:
                    continue
                yaw = _heading_along(take_pts, 15.0)
                new_instructions = instructions + [Instruction(
                    yaw_rad=yaw, point_m=tuple(here), radius_m=round(radius, 1),
                    label=f"{_turn_word(yaw - arrive_yaw)} at junction {node}")]
            new_junctions = junctions + [Junction(int(node), round(arc, 2), len(instructions) if asked else None)] \
                if roads.degree(node) >= 3 else junctions
            found = self._extend(take.other_node, _heading_along(take_pts[::-1], 5.0) + math.pi,
                                 arc + roads.road(take.road_id).length_m, legs + [(take.road_id, take.from_start)],
                                 used | {take.road_id}, new_junctions, new_instructions)
            if found is not None or self.steps > SEARCH_STEPS:
                return found
        return None

    def _route(self, legs, junctions, instructions) -> Route:
        start, yaw, start_arc = self.start
        route = Route(start, float(wrap_angle_rad(yaw)), start_arc, tuple(legs), (0.0, 0.0), float(self.length_m),
                      tuple(instructions), tuple(junctions))
        end = route.polyline(self.roads)[-1]
        return Route(route.start_m, route.start_yaw_rad, route.start_arc_m, route.legs,
                     tuple(float(v) for v in end), route.length_m, route.instructions, route.junctions)

    def why_not(self) -> str:
        """One line: what was asked, what the network holds instead, what to try."""
        roads = self.roads
        asked = f"no {self.length_m:.0f} m route with {self.turns} junction instructions"
        if not self.starts:
            return (f"{asked}: no road is {SEARCH_START_ROAD_M:.0f} m long or more to start on "
                    f"({len(roads.roads)} roads, {roads.total_length_m:.0f} m in all); give a larger road file")
        searched = ("searched every start road" if self.steps <= SEARCH_STEPS
                    else f"gave up after {SEARCH_STEPS} choices")
        network = (f"the network ({len(roads.roads)} roads, {roads.total_length_m:.0f} m, "
                   f"{len(roads.junctions())} junctions)")
        with_turns = (f"routes with {self.turns} instructions reach at most {self.longest_m:.0f} m"
                      if self.longest_m > 0 else f"no route holds {self.turns} instructions")
        holds = f"{network}: {with_turns}, routes of {self.length_m:.0f} m hold at most {self.most_turns}"
        hint = []
        if self.longest_m >= 100:
            hint.append(f"--route-length {int(self.longest_m // 50 * 50)}")
        if self.most_turns < self.turns:
            hint.append(f"--turns {self.most_turns}")
        return (f"{asked} ({searched}) in {holds} (dead ends, turns over {math.degrees(MAX_TURN_RAD):.0f} deg and "
                f"crossings without a clear way on end the others); try {' or '.join(hint) or 'a larger road file'}")


def corner_instructions(route: Route, roads: RoadNetwork,
                        min_turn_rad: float = CORNER_MIN_TURN_RAD) -> tuple[Instruction, ...]:
    """A map instruction on every sharp corner (:meth:`RoadNetwork.corners`) the route turns
    at, pointing along the road after it (its first 15 m), with the route after it as its
    branch's path (:data:`BRANCH_PATH_M`), in route order: what a user who
    knows the road gives besides the junction turns, since at a corner of one road the
    network often shows the road straight ahead until the drone is over it."""
    corners = set(roads.corners(min_turn_rad))
    line = route.polyline(roads)
    arcs = _arcs(line)
    found = []  # (arc along the route [m], node, yaw)
    arc = roads.road(route.legs[0][0]).length_m - route.start_arc_m
    for (road_id, from_start), (next_id, next_from_start) in zip(route.legs[:-1], route.legs[1:]):
        road = roads.road(road_id)
        node = road.end_node if from_start else road.start_node
        if node in corners:
            yaw = _heading_along(leg_points(roads, next_id, next_from_start), 15.0)
            found.append((arc, node, float(wrap_angle_rad(yaw))))
        arc += roads.road(next_id).length_m
    stops = sorted([j.arc_m for j in route.junctions if j.instruction is not None] + [a for a, _, _ in found])
    out = []
    for arc, node, yaw in found:
        x, y = (float(v) for v in roads.nodes[node])
        path = _branch_path(line, arcs, (x, y), arc, next((a for a in stops if a > arc), math.inf))
        out.append(Instruction(yaw_rad=yaw, point_m=(x, y), label=f"corner {node}",
                               path_m=path if len(path) >= 2 else None))
    return tuple(out)


def _turn_word(turn_rad: float) -> str:
    turn = math.degrees(float(wrap_angle_rad(turn_rad)))
    if abs(turn) <= 30:
        return "straight"
    return ("left" if turn > 0 else "right") + (f" {abs(turn):.0f} deg" if abs(turn) < 60 or abs(turn) > 120 else "")


class RouteProgress:
    """How far along its route a drone has flown, judged on its TRUE position.

    Progress only grows while the drone is within ``on_route_m`` of the route's centre
    line, searched in a window around the last progress (so a route crossing itself is
    followed in order). An instruction at a junction counts as followed once progress is
    ``followed_past_m`` beyond it (or the route is completed): a wrong branch leaves the
    route well before that.
    """

    def __init__(self, route: Route, roads: RoadNetwork, on_route_m: float = 12.0, followed_past_m: float = 50.0,
                 end_radius_m: float = 15.0, window_back_m: float = 30.0, window_ahead_m: float = 80.0):
        self.route = route
        self.line = route.polyline(roads)
        self.arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(self.line, axis=0), axis=1))])
        self.on_route_m, self.followed_past_m, self.end_radius_m = on_route_m, followed_past_m, end_radius_m
        self.window_back_m, self.window_ahead_m = window_back_m, window_ahead_m
        self.progress_m = 0.0
        self.distance_m = 0.0

    def update(self, position_m) -> float:
        """Advance with one true position (x, y) [m]; returns the distance to the route [m]."""
        lo = np.searchsorted(self.arc, self.progress_m - self.window_back_m)
        hi = np.searchsorted(self.arc, self.progress_m + self.window_ahead_m, side="right")
        d = np.linalg.norm(self.line[lo:hi] - np.asarray(position_m, float), axis=1)
        k = int(np.argmin(d))
        self.distance_m = float(d[k])
        if self.distance_m <= self.on_route_m:
            self.progress_m = max(self.progress_m, float(self.arc[lo + k]))
        return self.distance_m

    @property
    def completed(self) -> bool:
        """Reached the route's end along the route."""
        return self.progress_m >= self.arc[-1] - self.end_radius_m and self.distance_m <= self.end_radius_m

    def followed(self) -> list[bool]:
        """For each of the route's instructions, in order: taken the way the route goes."""
        end = self.arc[-1] - self.end_radius_m
        reached = {j.instruction: bool(self.progress_m >= min(j.arc_m + self.followed_past_m, end))
                   for j in self.route.junctions if j.instruction is not None}
        return [bool(reached.get(i, False)) for i in range(len(self.route.instructions))]


def instruction_placement_warnings(instructions, roads: RoadNetwork,
                                   max_m: float = JUNCTION_PLACEMENT_M) -> list[str]:
    """A sentence for each map instruction whose point lies more than ``max_m`` from every
    junction and sharp corner of ``roads`` (see :func:`placement_warning`)."""
    warnings = []
    for number, instruction in enumerate(instructions, start=1):
        if instruction.point_m is None:
            continue
        name = f"map instruction {number}" + (f" ({instruction.label})" if instruction.label else "")
        warning = placement_warning(name, instruction.point_m, roads, max_m)
        if warning is not None:
            warnings.append(warning)
    return warnings


def nearest_turn_point(point_m, roads: RoadNetwork) -> tuple[int, tuple[float, float], float, str] | None:
    """``(node, (x, y) [m], distance [m], "junction" | "corner")`` of the junction or sharp
    corner (:meth:`RoadNetwork.corners`) of ``roads`` nearest the point (x, y) [m]: the places
    a map instruction's turn belongs. None for a network with neither."""
    nodes = [(n, "junction") for n in roads.junctions()] + [(n, "corner") for n in roads.corners()]
    if not nodes:
        return None
    where = np.array([roads.nodes[n] for n, _ in nodes], float)
    distances = np.linalg.norm(where - np.asarray(point_m, float), axis=1)
    k = int(np.argmin(distances))
    return int(nodes[k][0]), (float(where[k][0]), float(where[k][1])), float(distances[k]), nodes[k][1]


def placement_warning(name: str, point_m, roads: RoadNetwork, max_m: float = JUNCTION_PLACEMENT_M) -> str | None:
    """Why the map point ``point_m`` (x, y) [m] of the instruction called ``name`` is badly
    placed, or None: more than ``max_m`` from every junction and sharp corner of ``roads``,
    its turn waits for the point and the drone is then steered onto the line through it, so
    a point beside the junction flies the drone beside the road. None for a network with
    neither."""
    nearest = nearest_turn_point(point_m, roads)
    if nearest is None or nearest[2] <= max_m:
        return None
    node, (jx, jy), distance, _ = nearest
    x, y = point_m
    return (f"{name} at ({x:.0f}, {y:.0f}) m lies {distance:.0f} m from the nearest "
            f"junction or sharp corner (node {node} at ({jx:.0f}, {jy:.0f}) m); its turn waits for its point "
            f"and then follows the line through it, so place the point on the junction or corner")
