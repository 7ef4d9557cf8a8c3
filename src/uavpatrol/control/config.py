"""Every constant of the patrol controller, with its unit, in one validated dataclass.

Defaults follow the authors' flight script where it was right (threshold 0.3 on the
100-point grid, speed low-pass 0.9 old + 0.1 new, 10 Hz, the paper's command ranges) and
add what it lacked: bounded accelerations, a stale-prediction hold, a geofence, a
maximum distance from home, and a slowdown near a map instruction whose branch is not
yet in view.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields

from uavpatrol.messages import CONTROL_RATE_HZ, STALE_INPUT_S

PAPER_MAX_FORWARD_MPS = 10.0
PAPER_MAX_YAW_RATE_RPS = math.pi / 2
PAPER_MAX_LATERAL_MPS = 3.0


RETIRED_KEYS = {"straightest_tie": 0.0, "branch_hidden_speed_fraction": 1.0}
"""Keys earlier controllers had, with the value at which they changed nothing."""


@dataclass(frozen=True)
class ControllerConfig:
    """Constants of :class:`uavpatrol.control.controller.PatrolController`.

    Raises ValueError from ``__post_init__`` for a value outside its range; the limits
    can be tightened below the paper's ranges but never widened beyond them.
    """

    # --- timing ---------------------------------------------------------------------
    rate_hz: float = CONTROL_RATE_HZ
    """Control rate [Hz]; one command per period."""
    stale_prediction_s: float = STALE_INPUT_S
    """A prediction older than this [s] gives a zero-velocity hold."""

    # --- candidates -------------------------------------------------------------------
    grid_points: int = 100
    """Points of the direction grid over [-1, 1]."""
    candidate_threshold: float = 0.3
    """Relative density a run of grid points must exceed to be a candidate direction."""

    # --- heading speed ------------------------------------------------------------------
    cruise_speed_mps: float = 8.0
    """Forward speed [m/s] for a fully confident candidate (mean relative density 1)."""
    min_speed_fraction: float = 0.2
    """Fraction of cruise speed for a candidate barely above the threshold (slow when unsure)."""
    speed_smoothing: float = 0.9
    """Weight of the previous speed in the low-pass: new = s * old + (1 - s) * target."""

    # --- steering ---------------------------------------------------------------------------
    yaw_gain_per_s: float = 0.6
    """Yaw rate [rad/s] per radian of chosen direction (the paper's alpha); below 1 so that the
    network's frame-to-frame direction noise becomes less heading wander (docs/controller.md)."""
    turn_yaw_gain_per_s: float = 2.0
    """Yaw rate [rad/s] per radian of chosen direction while an instructed turn is under way
    (``turn_commit_s``): its heading is known, so it is flown briskly."""
    turn_speed_mps: float = 4.0
    """Forward speed limit [m/s] while an instructed turn is under way (faster, the drone
    swings past a narrow road's edge)."""
    lateral_gain_mps: float = 12.0
    """Lateral speed [m/s] for a predicted translation of 1 (road at the image edge, ~42 m at
    60 m): a ~3.5 s time constant, saturating at the 3 m/s limit beyond ~10 m (docs/controller.md)."""

    # --- limits (never exceeded) ------------------------------------------------------------
    max_forward_mps: float = PAPER_MAX_FORWARD_MPS
    max_yaw_rate_rps: float = PAPER_MAX_YAW_RATE_RPS
    max_lateral_mps: float = PAPER_MAX_LATERAL_MPS
    max_forward_accel_mps2: float = 3.0
    """Largest change of the forward command per second [m/s^2]."""
    max_lateral_accel_mps2: float = 4.0
    max_yaw_accel_rps2: float = 3.0
    """Largest change of the yaw-rate command per second [rad/s^2]."""

    # --- instructions -------------------------------------------------------------------------
    instruction_radius_m: float = 60.0
    """Default effect-zone radius [m] of a map instruction (around its point)."""
    instruction_exit_margin_m: float = 15.0
    """A map instruction is missed once the drone is this far [m] outside its zone (GPS noise)."""
    instruction_match_rad: float = math.radians(30)
    """A candidate within this angle [rad] of the instruction's direction is its branch."""
    instruction_done_rad: float = math.radians(20)
    """An instruction is carried out once the heading is within this angle [rad] of it ..."""
    instruction_pass_m: float = 10.0
    """... and (map instructions) the drone is this far [m] past the point along the heading."""
    instruction_candidate_threshold: float = 0.05
    """Within ``instruction_turn_radius_m`` of a map instruction's point, a weaker run of
    relative density above this [0-1] on the instructed side also counts as a candidate: the
    user says a branch is there, so the network's faint evidence for it is enough."""
    instruction_turn_radius_m: float = 25.0
    """How near [m] the (noisy) position must be to a map instruction's point for weak
    candidates and committed turns (farther out a faint side run is more likely a field edge)."""
    instruction_min_turn: float = 0.15
    """... if it is at least this far from straight (normalised direction, 0.15 = 13.5 deg)."""
    turn_commit_s: float = 3.0
    """Once the instructed branch has been chosen, keep turning towards the instruction for
    up to this long [s] when the branch drops out of the next frames (it leaves the view as
    the drone turns into it), until the heading is within ``instruction_done_rad``."""
    turn_commit_done_rad: float = math.radians(5)
    """A committed turn ends once the heading is within this angle [rad] of the
    instruction's: finer than ``instruction_done_rad``, so the network is not handed a drone
    still looking across the junction (docs/controller.md)."""
    map_turn_lead_m: float = 10.0
    """Near a map instruction that asks for a turn, commit to it once its point is this
    close [m] ahead along the heading (or passed), even while the network shows no branch on
    that side: the user's map says the branch is there; room for ~2 m of GPS bias and the
    turn itself (docs/controller.md)."""
    turn_at_point: bool = True
    """Take a map instruction's branch only once its point is within ``map_turn_lead_m``
    ahead (before that, the straightest candidate), not as soon as the network shows it up to
    ~20 m before the junction, which cuts the corner (docs/controller.md)."""
    turn_hold_s: float = 12.0
    """For this long [s] after a map instruction's turn has reached the heading the
    instruction gives (``yaw_rad``; a plain left/right gives none), the instructed branch is
    held: the candidate closest to the branch's heading where the drone is (the 15 m chord
    of its line on the map, :mod:`uavpatrol.control.branch`) is followed, steered at most
    ``turn_hold_rad`` away from it (0: no hold), so that a neighbouring branch or a wide road
    beside a narrow path is not taken for the road; past the line's far end the hold ends
    (docs/controller.md)."""
    turn_hold_rad: float = math.radians(10)
    """Largest angle [rad] the drone is steered away from the held branch's heading."""
    turn_hold_line_gain_mps_per_m: float = 0.2
    """While a branch is held (``turn_hold_s``), sideways speed [m/s] per metre the branch's
    line (the instruction's ``path_m``, else the line through its point along its heading)
    lies aside of the (noisy, GPS) position, added to the translation command (0: none): the
    user's map says where the new road runs (docs/controller.md)."""
    turn_hold_translation_weight: float = 0.0
    """Weight [0-1] of the network's translation while a branch is held; 0: the
    sideways command is the line's alone (``turn_hold_line_gain_mps_per_m``), since past a
    shallow fork the network's translation points at the wide road beside the path. Set 1 when
    your map points are rough (docs/flying-safely.md, docs/controller.md)."""
    turn_commit_direction: float = 0.5
    """Largest normalised direction (0.5 = 45 deg) steered while committed to a turn."""
    junction_min_frames: int = 3
    """Frames with two or more candidates that make a junction (fewer are noise)."""
    junction_clear_frames: int = 5
    """Consecutive frames with one candidate or fewer after which a junction counts as passed."""
    junction_settle_frames: int = 30
    """Frames after a junction within which the heading must reach an instruction given now."""

    # --- safety -----------------------------------------------------------------------------------
    geofence_m: tuple[tuple[float, float], ...] | None = None
    """Polygon (x, y) [m], world ENU, at least 3 vertices; leaving it sends the drone home."""
    max_distance_from_home_m: float = 3000.0
    low_battery_fraction: float = 0.2
    """Battery fraction in [0, 1] below which the drone returns home."""
    return_speed_mps: float = 8.0
    home_radius_m: float = 5.0
    """Within this distance [m] of home a returning drone lands."""
    return_slow_radius_m: float = 20.0
    """A returning drone slows linearly to zero over this distance [m] from home."""

    def __post_init__(self):
        def check(name, ok, what):
            if not ok:
                raise ValueError(f"controller config: {name} = {getattr(self, name)!r} must be {what}")

        check("rate_hz", 0 < self.rate_hz <= 100, "in (0, 100] Hz")
        check("stale_prediction_s", 0 < self.stale_prediction_s <= 5, "in (0, 5] s")
        check("grid_points", isinstance(self.grid_points, int) and self.grid_points >= 3, "an integer >= 3")
        check("candidate_threshold", 0 < self.candidate_threshold < 1, "in (0, 1)")
        check("cruise_speed_mps", 0 < self.cruise_speed_mps <= self.max_forward_mps, "in (0, max_forward_mps]")
        check("min_speed_fraction", 0 <= self.min_speed_fraction <= 1, "in [0, 1]")
        check("speed_smoothing", 0 <= self.speed_smoothing < 1, "in [0, 1)")
        check("yaw_gain_per_s", self.yaw_gain_per_s > 0, "positive")
        check("turn_yaw_gain_per_s", self.turn_yaw_gain_per_s > 0, "positive")
        check("turn_speed_mps", 0 < self.turn_speed_mps <= self.max_forward_mps, "in (0, max_forward_mps]")
        check("turn_hold_s", self.turn_hold_s >= 0, ">= 0 s")
        check("turn_hold_rad", 0 < self.turn_hold_rad <= math.pi / 2, "in (0, pi/2] rad")
        check("turn_hold_line_gain_mps_per_m", 0 <= self.turn_hold_line_gain_mps_per_m <= 10, "in [0, 10] m/s per m")
        check("turn_hold_translation_weight", 0 <= self.turn_hold_translation_weight <= 1, "in [0, 1]")
        check("lateral_gain_mps", self.lateral_gain_mps > 0, "positive")
        check("max_forward_mps", 0 < self.max_forward_mps <= PAPER_MAX_FORWARD_MPS, "in (0, 10] m/s")
        check("max_yaw_rate_rps", 0 < self.max_yaw_rate_rps <= PAPER_MAX_YAW_RATE_RPS, "in (0, pi/2] rad/s")
        check("max_lateral_mps", 0 < self.max_lateral_mps <= PAPER_MAX_LATERAL_MPS, "in (0, 3] m/s")
        for name in ("max_forward_accel_mps2", "max_lateral_accel_mps2", "max_yaw_accel_rps2"):
            check(name, 0 < getattr(self, name) <= 50, "in (0, 50]")
        check("instruction_radius_m", self.instruction_radius_m > 0, "positive")
        check("instruction_exit_margin_m", self.instruction_exit_margin_m >= 0, ">= 0")
        check("instruction_match_rad", 0 < self.instruction_match_rad < math.pi / 2, "in (0, pi/2)")
        check("instruction_done_rad", 0 < self.instruction_done_rad < math.pi / 2, "in (0, pi/2)")
        check("instruction_pass_m", self.instruction_pass_m >= 0, ">= 0")
        check("instruction_candidate_threshold", 0 < self.instruction_candidate_threshold <= self.candidate_threshold,
              "in (0, candidate_threshold]")
        check("instruction_min_turn", 0 <= self.instruction_min_turn < 1, "in [0, 1)")
        check("turn_commit_s", 0 <= self.turn_commit_s <= 30, "in [0, 30] s")
        check("instruction_turn_radius_m", self.instruction_turn_radius_m > 0, "positive")
        check("turn_commit_done_rad", 0 < self.turn_commit_done_rad < math.pi / 2, "in (0, pi/2)")
        check("map_turn_lead_m", self.map_turn_lead_m >= -self.instruction_turn_radius_m,
              ">= -instruction_turn_radius_m")
        check("turn_commit_direction", 0 < self.turn_commit_direction <= 1, "in (0, 1]")
        for name in ("junction_min_frames", "junction_clear_frames", "junction_settle_frames"):
            check(name, isinstance(getattr(self, name), int) and getattr(self, name) >= 1, "an integer >= 1")
        check("junction_settle_frames", self.junction_settle_frames >= self.junction_clear_frames,
              ">= junction_clear_frames")
        if self.geofence_m is not None:
            fence = tuple(tuple(float(c) for c in p) for p in self.geofence_m)
            check("geofence_m", len(fence) >= 3 and all(len(p) == 2 for p in fence),
                  "None or at least 3 (x, y) vertices")
            object.__setattr__(self, "geofence_m", fence)
        check("max_distance_from_home_m", self.max_distance_from_home_m > 0, "positive")
        check("low_battery_fraction", 0 <= self.low_battery_fraction < 1, "in [0, 1)")
        check("return_speed_mps", 0 < self.return_speed_mps <= self.max_forward_mps, "in (0, max_forward_mps]")
        check("home_radius_m", self.home_radius_m > 0, "positive")
        check("return_slow_radius_m", self.return_slow_radius_m > self.home_radius_m, "> home_radius_m")

    @property
    def dt_s(self) -> float:
        """Control period [s]."""
        return 1.0 / self.rate_hz

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, values: dict) -> "ControllerConfig":
        """A config from a dict (a ``--controller`` file, a flight log's header); ValueError
        names an unknown key. A key of :data:`RETIRED_KEYS` is taken at the value the
        controller flies without it (an earlier flight log replays) and refused otherwise."""
        values = dict(values)
        for key, value in RETIRED_KEYS.items():
            if key in values and values.pop(key) != value:
                raise ValueError(f"controller config: {key} is gone (the controller flies as with {value})")
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(values) - known)
        if unknown:
            raise ValueError(f"controller config: unknown key(s) {', '.join(unknown)}; known: {', '.join(sorted(known))}")
        return cls(**values)
