"""The branch a map instruction asks for, as a line on the map: where a drone holding the
turn should fly. Pure, no I/O.

A map instruction gives its junction's point and the heading of the branch to take
(over the branch's first metres); it may also give ``path_m``, the branch's centre line
from the point on, as the map has it (a route planned on a road map gives the branch's
first :data:`uavpatrol.patrol.route.BRANCH_PATH_M` metres). Without a path the branch is
the straight line from the point along the heading. While a turn is held
(:class:`uavpatrol.control.controller.PatrolController`) the drone steers along the
branch where it is, not along the heading at the junction: real streets bend or kink a
few tens of metres after a crossing, and a heading held there flew the drone off the road.

:func:`branch_pose` projects the (noisy) position onto the line and gives

- ``heading_rad``: the direction of the chord from that projection to the line's point
  ``look_m`` further on (the last ``look_m`` of the line near its end), so that a bend is
  met as it comes into the chord and a kink of a few metres is smoothed over;
- ``right_m``: how far the line lies to the drone's right (its right axis; negative: to
  its left), as :func:`uavpatrol.control.instructions.line_right_m` for a straight line;
- ``along_m`` and ``beyond_end``: how far along the line the projection lies (negative
  before its start: the first segment runs on backwards, the last forwards), and whether
  the drone has left the line's far end behind (the map says nothing past it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

LOOK_M = 15.0
"""Chord length [m] of the held heading: the branch heading of a route's instruction is
measured over the branch's first 15 m too, so at the junction the two agree."""
STRAIGHT_LINE_M = 10_000.0
"""Length [m] of the straight line of an instruction without a path (longer than any hold)."""


@dataclass(frozen=True)
class BranchPose:
    """Where the drone is relative to the branch line (see the module docstring)."""

    heading_rad: float
    right_m: float
    along_m: float
    beyond_end: bool


def branch_line(point_m, yaw_rad: float, path_m=None) -> tuple[tuple[float, float], ...]:
    """The branch as a polyline (x, y) [m]: ``path_m`` when given (at least two points), else
    the straight line from ``point_m`` along ``yaw_rad`` for :data:`STRAIGHT_LINE_M`."""
    if path_m is not None:
        return tuple((float(x), float(y)) for x, y in path_m)
    x, y = float(point_m[0]), float(point_m[1])
    return ((x, y), (x + STRAIGHT_LINE_M * math.cos(yaw_rad), y + STRAIGHT_LINE_M * math.sin(yaw_rad)))


def _point_at(line, arcs, along_m: float) -> tuple[float, float]:
    """The line's point ``along_m`` [m] from its start (clamped to its ends)."""
    along_m = min(max(along_m, 0.0), arcs[-1])
    for k in range(1, len(line)):
        if arcs[k] >= along_m or k == len(line) - 1:
            seg = arcs[k] - arcs[k - 1]
            f = 0.0 if seg <= 0 else (along_m - arcs[k - 1]) / seg
            (x0, y0), (x1, y1) = line[k - 1], line[k]
            return x0 + f * (x1 - x0), y0 + f * (y1 - y0)
    return line[-1]


def branch_pose(line, position_m, yaw_rad: float, look_m: float = LOOK_M) -> BranchPose:
    """The drone at ``position_m`` (x, y) [m] facing ``yaw_rad`` against the polyline ``line``
    (at least two points, :func:`branch_line`); ValueError for a shorter or zero-length line."""
    if len(line) < 2:
        raise ValueError(f"a branch line needs at least two points, got {len(line)}")
    arcs = [0.0]
    for (x0, y0), (x1, y1) in zip(line[:-1], line[1:]):
        arcs.append(arcs[-1] + math.hypot(x1 - x0, y1 - y0))
    if arcs[-1] <= 0:
        raise ValueError("a branch line needs a positive length")
    px, py = float(position_m[0]), float(position_m[1])
    segments = [k for k in range(1, len(line)) if arcs[k] > arcs[k - 1]]
    best = None  # (squared distance, along, nearest point)
    for k in segments:
        (x0, y0), (x1, y1) = line[k - 1], line[k]
        seg = arcs[k] - arcs[k - 1]
        f = ((px - x0) * (x1 - x0) + (py - y0) * (y1 - y0)) / (seg * seg)
        # the first segment runs on backwards (a drone that cut the corner is beside the
        # branch before its point) and the last one forwards (to say how far past its end)
        f = min(math.inf if k == segments[-1] else 1.0, max(-math.inf if k == segments[0] else 0.0, f))
        nx, ny = x0 + f * (x1 - x0), y0 + f * (y1 - y0)
        d2 = (nx - px) ** 2 + (ny - py) ** 2
        if best is None or d2 < best[0]:
            best = (d2, arcs[k - 1] + f * seg, (nx, ny))
    _, along, (nx, ny) = best
    start = min(max(along, 0.0), max(0.0, arcs[-1] - look_m))
    (ax, ay), (bx, by) = _point_at(line, arcs, start), _point_at(line, arcs, start + look_m)
    heading = math.atan2(by - ay, bx - ax)
    dx, dy = nx - px, ny - py
    right = dx * math.sin(yaw_rad) - dy * math.cos(yaw_rad)
    return BranchPose(heading, right, along, along > arcs[-1])
