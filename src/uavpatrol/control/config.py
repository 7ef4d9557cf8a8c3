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
    """Yaw rate [rad/s] per radian of chosen direction (the paper's alpha). 0.6 rather than
    1.0: on 12 tuning worlds (900-911) the learned policy's direction score rose from 90.3 %
    to 91.9 % and its completed routes from 4 to 5 (translation 94.2 % -> 93.6 %): the
    network's frame-to-frame direction noise is turned into less heading wander."""
    turn_yaw_gain_per_s: float = 2.0
    """Yaw rate [rad/s] per radian of chosen direction while an instructed turn is under way
    (see ``turn_commit_s``): the turn's heading is known, so it is flown briskly (a 90 deg
    turn in ~1.5 s at the 90 deg/s limit) rather than with the cautious ``yaw_gain_per_s``."""
    turn_speed_mps: float = 4.0
    """Forward speed limit [m/s] while an instructed turn is under way: at 8 m/s the drone
    swung several metres past a narrow road's edge before the new road held it."""
    lateral_gain_mps: float = 12.0
    """Lateral speed [m/s] for a predicted translation of 1 (road at the image edge).

    At 60 m a translation of 1 is ~42 m, so 12 m/s closes an offset with a ~3.5 s time
    constant (and saturates at the 3 m/s limit beyond ~10 m). The authors' 3 m/s took
    ~14 s: on tuning worlds 900-905 it left the drone metres beside the road for
    seconds after every curve (translation score 87.4 % vs 89.0 % with 12)."""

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
    relative density above this [0-1] on the instructed side also counts as a candidate:
    the user says a branch is there, so the network's faint evidence for it is enough.
    (Walkers turn at few of the junctions they pass, so a trained mixture gives a side
    branch only a few per cent of its weight.)"""
    instruction_turn_radius_m: float = 25.0
    """How near [m] the (noisy) position must be to a map instruction's point for weak
    candidates and committed turns; farther out a faint side run is more likely a field
    edge than the branch (on tuning worlds a 60 m radius turned the drone into fields)."""
    instruction_min_turn: float = 0.15
    """... if it is at least this far from straight (normalised direction, 0.15 = 13.5 deg)."""
    turn_commit_s: float = 3.0
    """Once the instructed branch has been chosen, keep turning towards the instruction for
    up to this long [s] when the branch drops out of the next frames (it leaves the view as
    the drone turns into it), until the heading is within ``instruction_done_rad``."""
    turn_commit_done_rad: float = math.radians(5)
    """A committed turn ends once the heading is within this angle [rad] of the instruction's.
    5 deg rather than the 20 deg that consumes an instruction: handed back to the network 20
    deg off the new road, the drone often read the junction behind it as the road and
    left the route (tuning worlds 900-919: routes completed 11 -> 15 of 20)."""
    map_turn_lead_m: float = 10.0
    """Near a map instruction that asks for a turn, commit to it once its point is this
    close [m] ahead along the heading (or passed), even while the network shows no branch
    on that side: the user's map says the branch is there. 10 m leaves room for the GPS
    error (~2 m bias) and the turn itself; on tuning worlds 900-939 2, 5, 8 and 10 m were
    equal within the spread (29-30 of 40 completed), and the oracle at an X-junction left
    a 8 m road for 2.3 s at 5 m, never at 10 m. With ``turn_hold_s`` 6 s the network
    completed 60 of 80 tuning routes (900-979) at 10 m, 62 at 6 m, 63 at 4 m, but the
    oracle 80 of 80 at 10 m, 79 at 8 and 6 m, and 38 of 40 (900-939) at 4 m: entering
    the junction at ~7 m/s, it overshot the later turns, so 10 m stays."""
    turn_at_point: bool = True
    """Take a map instruction's branch only once its point is within ``map_turn_lead_m``
    ahead (before that, the straightest candidate), rather than as soon as the network shows
    it: it does so up to ~20 m before the junction, and turning then cut the corner across
    the fields (tuning worlds 900-939, with the two constants below: direction score 91.4 %
    -> 94.2 %, routes completed 28 -> 29 of 40, instructions 96 -> 100 of 120)."""
    turn_hold_s: float = 12.0
    """For this long [s] after a map instruction's turn has reached the heading the
    instruction gives (``yaw_rad``; a plain left/right gives none to hold), the branch
    closest to that heading is followed and steered at most ``turn_hold_rad`` away from
    it (0: no hold). Handed straight back to the network, a drone that had cut the corner
    of a junction whose branches are ~40 deg apart read the neighbouring branch as its
    road. Tuning worlds 900-939 / 940-979: routes completed 30 / 25 of 40 without the
    hold, 32 / 28 at 6 s; 2 s and 4 s held less (30, 32 / 27); 8 s (with a 4 m lead) the
    same as 6 s. The oracle completes all 80 with it. 12 s (2026-12-14, with
    ``turn_hold_translation_weight`` 0): where a 2-4 m path forks off a wide road at
    30-50 deg, the wide road stays in view for ~80 m and the network, handed back the
    drone after 6 s (~35 m), centred on it again; tuning worlds 900-979 under three
    GPS-noise draws: 226 of 240 completed against 209 at 6 s with weight 1 (20 patrols
    only it completes, 3 only the old one)."""
    turn_hold_rad: float = math.radians(10)
    """Largest angle [rad] the drone is steered away from the held heading (15 deg at 6 s:
    31 of 40 on worlds 900-939, against 32 at 10 deg)."""
    turn_hold_line_gain_mps_per_m: float = 0.2
    """While a turn's heading is held (``turn_hold_s``), sideways speed [m/s] per metre the
    instructed line (through the map instruction's point along its heading) lies aside
    of the (noisy, GPS) position, added to the network's translation command (0: none).
    Held at the edge of ``turn_hold_rad`` by a network that read the neighbouring branch
    as its road (~35 deg away), the drone flew 10 deg off the instructed road and left it
    sideways; the user's point and heading say where the new road runs. Tuning worlds
    900-979: routes completed 60 of 80 without, 64 at 0.2, 63 at 0.3 (900-939 at 0.3: 32 -> 35);
    the oracle 80 of 80 either way."""
    turn_hold_translation_weight: float = 0.0
    """Weight [0-1] of the network's translation while a turn's heading is held
    (``turn_hold_s``); the sideways command is otherwise the line's alone
    (``turn_hold_line_gain_mps_per_m``). 0: just past a shallow fork onto a narrow path
    the network's translation points at the wide road beside it (12 m/s x 0.1 = 1.2 m/s
    towards it, against 0.8 m/s back from the line 4 m off); the user's point and heading
    say where the path runs. On the 8 tuning worlds with such forks (24 patrols): 16
    completed at 0 against 7 at 1 with a 6 s hold, 24 against 23 with a 12 s hold."""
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
