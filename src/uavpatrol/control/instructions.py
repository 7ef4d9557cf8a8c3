"""User instructions: map instructions, buttons, and how they steer and are consumed. Pure.

An :class:`Instruction` says which way to go: a ``turn_rad`` relative to the drone's
heading when it takes effect (+ = left), or an absolute ``yaw_rad`` (world ENU, CCW from
east). It takes effect either

- on the map: while the drone's APPROXIMATE (noisy) position lies within ``radius_m`` of
  ``point_m`` (the effect zone; map positions and GPS are both approximate), or
- now (a button or a phrase): at once, until carried out at the next junction
  (``ordinal`` = n: at the n-th junction that offers that way).

Each frame the :class:`InstructionQueue` turns the steering instruction into a desired
direction *relative to the current heading* (normalised as in
:mod:`uavpatrol.geometry.conventions`), so that as the drone turns, the branch it asked for
drifts towards straight ahead and stays the candidate chosen. An instruction is consumed
once carried out: the heading is within ``instruction_done_rad`` of the desired one and,
for a map instruction, the drone is ``instruction_pass_m`` past its point along that
heading; for one given now, a junction has been passed. A map instruction whose zone is
left (by more than ``instruction_exit_margin_m``, so that GPS noise at the zone's edge does
not end it) before that is *missed*. A new instruction given now replaces an earlier one given
now; map instructions stay queued.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum

from uavpatrol.control.config import ControllerConfig
from uavpatrol.control.state_machine import PatrolEvent
from uavpatrol.geometry.conventions import DIRECTION_FULL_SCALE_RAD, wrap_angle_rad
from uavpatrol.messages import Telemetry

LEFT_RAD = math.pi / 2
RIGHT_RAD = -math.pi / 2


@dataclass(frozen=True)
class Instruction:
    """Which way to go, and where (``point_m``) or from now on (no point).

    Exactly one of ``turn_rad`` (relative, |turn| <= pi/2, + = left) and ``yaw_rad``
    (absolute) is set. ``radius_m`` (None = the config's default) only with a point;
    ``ordinal`` >= 1 only without one. ``path_m``: the branch's centre line (x, y) [m] from
    the point on, at least two points, only with a point and a ``yaw_rad`` (a turn held after
    the instruction follows it, :mod:`uavpatrol.control.branch`). ValueError otherwise.
    """

    turn_rad: float | None = None
    yaw_rad: float | None = None
    point_m: tuple[float, float] | None = None
    radius_m: float | None = None
    ordinal: int = 1
    label: str = ""
    path_m: tuple[tuple[float, float], ...] | None = None

    def __post_init__(self):
        if (self.turn_rad is None) == (self.yaw_rad is None):
            raise ValueError("an instruction needs exactly one of a turn (relative) and a yaw (absolute)")
        if self.turn_rad is not None and not abs(self.turn_rad) <= LEFT_RAD + 1e-9:
            raise ValueError(f"turn {math.degrees(self.turn_rad):.0f} deg is beyond 90 deg left/right; "
                             "the camera sees no road behind the drone")
        if self.yaw_rad is not None:
            object.__setattr__(self, "yaw_rad", float(wrap_angle_rad(self.yaw_rad)))
        if self.point_m is not None:
            point = tuple(float(v) for v in self.point_m)
            if len(point) != 2 or not all(math.isfinite(v) for v in point):
                raise ValueError(f"an instruction point must be two finite metres (x, y), got {self.point_m!r}")
            object.__setattr__(self, "point_m", point)
            if self.ordinal != 1:
                raise ValueError("a map instruction acts at its own point; an ordinal needs an instruction without one")
        elif self.radius_m is not None:
            raise ValueError("an effect-zone radius needs a map point")
        if self.radius_m is not None and not self.radius_m > 0:
            raise ValueError(f"effect-zone radius must be positive, got {self.radius_m} m")
        if not (isinstance(self.ordinal, int) and self.ordinal >= 1):
            raise ValueError(f"ordinal must be an integer >= 1, got {self.ordinal!r}")
        if self.path_m is not None:
            if self.point_m is None or self.yaw_rad is None:
                raise ValueError("a branch path needs a map point and a heading (yaw)")
            try:
                path = tuple((float(x), float(y)) for x, y in self.path_m)
            except (TypeError, ValueError):
                raise ValueError(f"a branch path must be a list of [x, y] metres, got {self.path_m!r}") from None
            if len(path) < 2 or not all(math.isfinite(v) for p in path for v in p):
                raise ValueError("a branch path needs at least two finite [x, y] points")
            object.__setattr__(self, "path_m", path)

    @property
    def on_map(self) -> bool:
        return self.point_m is not None

    def describe(self) -> str:
        if self.label:
            return self.label
        way = (f"turn {math.degrees(self.turn_rad):+.0f} deg" if self.turn_rad is not None
               else f"yaw {math.degrees(self.yaw_rad):.0f} deg")
        where = (f" at ({self.point_m[0]:.0f}, {self.point_m[1]:.0f}) m" if self.on_map
                 else f" at junction {self.ordinal}")
        return way + where

    def to_dict(self) -> dict:
        """The instructions-file form (degrees): see :func:`instruction_from_dict`."""
        out = {"label": self.label} if self.label else {}
        if self.turn_rad is not None:
            out["turn_deg"] = math.degrees(self.turn_rad)
        else:
            out["yaw_deg"] = math.degrees(self.yaw_rad)
        if self.on_map:
            out["point_m"] = list(self.point_m)
            if self.radius_m is not None:
                out["radius_m"] = self.radius_m
            if self.path_m is not None:
                out["path_m"] = [list(p) for p in self.path_m]
        elif self.ordinal != 1:
            out["ordinal"] = self.ordinal
        return out


def instruction_from_dict(entry: dict) -> Instruction:
    """An instruction from ``{"turn_deg" | "yaw_deg", "point_m"?, "radius_m"?, "path_m"?, "ordinal"?, "label"?}``.

    ``turn_deg`` + = left; ``yaw_deg`` CCW from east (world ENU); ``path_m`` the branch's
    centre line ``[[x, y], ...]`` [m] from the point on. ValueError on anything else.
    """
    allowed = {"turn_deg", "yaw_deg", "point_m", "radius_m", "path_m", "ordinal", "label"}
    unknown = sorted(set(entry) - allowed)
    if unknown:
        raise ValueError(f"unknown instruction key(s) {', '.join(unknown)}; allowed: {', '.join(sorted(allowed))}")
    turn = entry.get("turn_deg")
    yaw = entry.get("yaw_deg")
    return Instruction(
        turn_rad=None if turn is None else math.radians(float(turn)),
        yaw_rad=None if yaw is None else math.radians(float(yaw)),
        point_m=entry.get("point_m"), radius_m=entry.get("radius_m"), path_m=entry.get("path_m"),
        ordinal=entry.get("ordinal", 1), label=str(entry.get("label", "")),
    )


class Button(str, Enum):
    """The operator's buttons."""

    LEFT = "left"
    STRAIGHT = "straight"
    RIGHT = "right"
    STOP = "stop"
    RESUME = "resume"
    RETURN_HOME = "return_home"


def button_command(button: Button) -> Instruction | PatrolEvent:
    """What a button means: a turn at the next junction, or a patrol event."""
    button = Button(button)
    turns = {Button.LEFT: LEFT_RAD, Button.STRAIGHT: 0.0, Button.RIGHT: RIGHT_RAD}
    if button in turns:
        return Instruction(turn_rad=turns[button], label=f"{button.value} at the next junction")
    return {Button.STOP: PatrolEvent.STOP, Button.RESUME: PatrolEvent.RESUME,
            Button.RETURN_HOME: PatrolEvent.RETURN_HOME}[button]


def point_ahead_m(telemetry: Telemetry, point_m) -> float:
    """How far [m] ``point_m`` lies ahead of ``telemetry``'s position along its heading
    (negative: behind)."""
    x, y = telemetry.position_m
    return (point_m[0] - x) * math.cos(telemetry.yaw_rad) + (point_m[1] - y) * math.sin(telemetry.yaw_rad)


@dataclass
class _Progress:
    """Book-keeping of one queued instruction."""

    id: int
    instruction: Instruction
    status: str = "pending"  # pending -> active -> done | missed | replaced; or cancelled
    desired_yaw_rad: float | None = None
    skips_left: int = 0
    junction_frames: int = 0
    clear_frames: int = 0
    branch_seen: bool = False


@dataclass(frozen=True)
class Guidance:
    """What the instructions ask of this frame."""

    desired_direction: float | None
    """Normalised direction in [-1, 1] relative to the current heading; None = fly straightest."""
    instruction_id: int | None
    in_map_zone: bool
    """Inside a steering map instruction's zone (near its junction)."""
    events: tuple[tuple[str, int], ...] = ()
    """(``activated`` | ``done`` | ``missed`` | ``replaced``, instruction id), this frame."""
    distance_m: float | None = None
    """For a steering map instruction: the (noisy) distance [m] from the drone to its point."""
    ahead_m: float | None = None
    """For a steering map instruction: how far [m] its point lies ahead of the drone along the
    current heading (negative once passed), from the same noisy position."""


@dataclass
class InstructionQueue:
    """The instructions given so far and their progress; advanced once per frame by :meth:`update`."""

    config: ControllerConfig
    _items: list[_Progress] = field(default_factory=list)
    _next_id: int = 1

    def add(self, instruction: Instruction) -> tuple[int, list[tuple[str, int]]]:
        """Queue an instruction; returns its id and the ids it replaced."""
        events = []
        if not instruction.on_map:
            for item in self._items:
                if not item.instruction.on_map and item.status in ("pending", "active"):
                    item.status = "replaced"
                    events.append(("replaced", item.id))
        item = _Progress(self._next_id, instruction, skips_left=instruction.ordinal - 1)
        self._items.append(item)
        self._next_id += 1
        return item.id, events

    def status(self, instruction_id: int) -> str:
        return next(i.status for i in self._items if i.id == instruction_id)

    def instruction(self, instruction_id: int) -> Instruction:
        """The instruction queued under ``instruction_id``; KeyError if none was."""
        for item in self._items:
            if item.id == instruction_id:
                return item.instruction
        raise KeyError(f"no instruction {instruction_id} was queued")

    def cancel_open(self) -> list[int]:
        """Cancel every pending or active instruction; returns their ids."""
        cancelled = [item.id for item in self._items if item.status in ("pending", "active")]
        for item in self._items:
            if item.id in cancelled:
                item.status = "cancelled"
        return cancelled

    def summary(self) -> dict[str, int]:
        """How many instructions ended in each status."""
        counts: dict[str, int] = {}
        for item in self._items:
            counts[item.status] = counts.get(item.status, 0) + 1
        return counts

    def update(self, telemetry: Telemetry, candidate_directions) -> Guidance:
        """Advance every open instruction with this frame; return the guidance for it.

        ``candidate_directions``: the frame's candidate directions (normalised, relative to
        the heading), used to notice junctions and whether a branch is in view.
        """
        cfg = self.config
        events: list[tuple[str, int]] = []
        count = len(candidate_directions)
        match = cfg.instruction_match_rad / DIRECTION_FULL_SCALE_RAD
        steering: _Progress | None = None
        steering_now: _Progress | None = None
        for item in self._items:
            if item.status not in ("pending", "active"):
                continue
            ins = item.instruction
            if ins.on_map:
                radius = ins.radius_m if ins.radius_m is not None else cfg.instruction_radius_m
                distance = math.dist(telemetry.position_m, ins.point_m)
                if item.status == "pending" and distance <= radius:
                    self._activate(item, telemetry, events)
                elif item.status == "active" and distance > radius + cfg.instruction_exit_margin_m:
                    item.status = "missed"
                    events.append(("missed", item.id))
                    continue
                if item.status != "active":
                    continue
                if self._carried_out_on_map(item, telemetry):
                    item.status = "done"
                    events.append(("done", item.id))
                elif steering is None:
                    steering = item
                continue
            if item.status == "pending":
                self._activate(item, telemetry, events)
            desired = self._relative_direction(item, telemetry)
            if count >= 2:
                item.junction_frames += 1
                item.clear_frames = 0
                item.branch_seen |= any(abs(c - desired) <= match for c in candidate_directions)
            elif item.junction_frames >= cfg.junction_min_frames:
                # The junction is behind once it has been out of view for a few frames; the
                # turn may still be under way then, so the heading has a while to settle.
                item.clear_frames += 1
                if item.clear_frames >= cfg.junction_clear_frames:
                    if item.skips_left == 0 and self._heading_error(item, telemetry) <= cfg.instruction_done_rad:
                        item.status = "done"
                        events.append(("done", item.id))
                        continue
                    if item.skips_left > 0 or item.clear_frames >= cfg.junction_settle_frames:
                        if item.skips_left > 0 and item.branch_seen:
                            item.skips_left -= 1
                        item.junction_frames = item.clear_frames = 0
                        item.branch_seen = False
            else:
                item.junction_frames = 0
            steering_now = item
        # An instruction given now is the operator's latest intent: it overrides the map.
        chosen = steering_now if steering_now is not None else steering
        if chosen is None or chosen.skips_left > 0:
            return Guidance(None, None if chosen is None else chosen.id, False, tuple(events))
        distance = ahead = None
        if chosen.instruction.on_map:
            distance = math.dist(telemetry.position_m, chosen.instruction.point_m)
            ahead = point_ahead_m(telemetry, chosen.instruction.point_m)
        return Guidance(self._relative_direction(chosen, telemetry), chosen.id,
                        chosen.instruction.on_map, tuple(events), distance, ahead)

    # --- helpers ----------------------------------------------------------------------------
    @staticmethod
    def _activate(item: _Progress, telemetry: Telemetry, events: list) -> None:
        ins = item.instruction
        item.desired_yaw_rad = ins.yaw_rad if ins.yaw_rad is not None else float(
            wrap_angle_rad(telemetry.yaw_rad + ins.turn_rad))
        item.status = "active"
        events.append(("activated", item.id))

    @staticmethod
    def _signed_error(item: _Progress, telemetry: Telemetry) -> float:
        return float(wrap_angle_rad(item.desired_yaw_rad - telemetry.yaw_rad))

    def _heading_error(self, item: _Progress, telemetry: Telemetry) -> float:
        return abs(self._signed_error(item, telemetry))

    def _relative_direction(self, item: _Progress, telemetry: Telemetry) -> float:
        return max(-1.0, min(1.0, self._signed_error(item, telemetry) / DIRECTION_FULL_SCALE_RAD))

    def _carried_out_on_map(self, item: _Progress, telemetry: Telemetry) -> bool:
        if self._heading_error(item, telemetry) > self.config.instruction_done_rad:
            return False
        px, py = item.instruction.point_m
        x, y = telemetry.position_m
        along = (x - px) * math.cos(item.desired_yaw_rad) + (y - py) * math.sin(item.desired_yaw_rad)
        return along >= self.config.instruction_pass_m
