"""The patrol controller: predicted mixture -> candidates -> chosen -> commands. Pure, no I/O.

Per control period (10 Hz) while patrolling:

1. candidates: the mixture's relative density on the 100-point grid, every run above the
   threshold (0.3), each run's midpoint a candidate direction
   (:func:`uavpatrol.models.mixture.candidates`);
2. choice: the candidate closest to the active instruction's desired direction (relative to
   the current heading, see :mod:`uavpatrol.control.instructions`), else the straightest. A
   map instruction's turn waits for its point (``map_turn_lead_m`` ahead), then is
   committed to, into the branch shown or, if none is, towards the instruction's heading,
   until within ``turn_commit_done_rad`` of it; for ``turn_hold_s`` afterwards the
   branch is held (for an instruction that gives a heading, not a plain left/right): the
   candidate nearest the branch's heading where the drone is (its line on the map,
   :mod:`uavpatrol.control.branch`) is followed, at most ``turn_hold_rad`` away from it;
3. commands: yaw rate = ``yaw_gain_per_s`` (``turn_yaw_gain_per_s`` during a committed
   turn) x the chosen direction's angle; forward speed from the chosen run's mean density
   (slow when unsure; at most ``turn_speed_mps`` in a turn), low-passed 0.9
   old + 0.1 new; lateral speed = ``lateral_gain_mps`` x the predicted translation (while a
   branch is held: x ``turn_hold_translation_weight``, plus
   ``turn_hold_line_gain_mps_per_m`` x how far the branch's line lies aside of the
   GPS fix); then bounded accelerations and the speed
   limits (:mod:`uavpatrol.control.safety`).

No candidate at all means the network sees no road: forward speed and yaw rate go to
zero (lateral centring stays). A missing or stale (> 300 ms) prediction gives a hold, and so
does one holding a non-finite weight, mean, sigma or translation.
Signs: direction + = left -> yaw rate + = left; translation + = road to the right ->
right_mps + (no sign flips, :mod:`uavpatrol.geometry.conventions`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from uavpatrol.control import safety
from uavpatrol.control.command import HOLD, Command
from uavpatrol.control.config import ControllerConfig
from uavpatrol.control.branch import BranchPose, branch_line, branch_pose
from uavpatrol.control.instructions import Button, Instruction, InstructionQueue, button_command
from uavpatrol.control.state_machine import PatrolEvent, PatrolState, PatrolStateMachine, Transition
from uavpatrol.geometry.conventions import DIRECTION_FULL_SCALE_RAD, wrap_angle_rad
from uavpatrol.messages import Telemetry
from uavpatrol.models.mixture import Candidate, Mixture, candidates


@dataclass(frozen=True)
class ControlStep:
    """One period's decision and the reasons for it."""

    command: Command
    state: PatrolState
    mode: str
    """``patrol``, ``hold: ...``, ``paused``, ``returning: ...``, ``idle`` or ``landed``."""
    candidates: tuple[Candidate, ...] = ()
    chosen: Candidate | None = None
    desired_direction: float | None = None
    instruction_id: int | None = None
    notes: tuple[str, ...] = ()


def choose_candidate(cands, desired_direction: float | None) -> Candidate | None:
    """The candidate closest to ``desired_direction``, or the straightest without one; None if none."""
    target = 0.0 if desired_direction is None else float(desired_direction)
    return min(cands, key=lambda c: (abs(c.direction - target), abs(c.direction)), default=None)


def on_instructed_side(direction: float, desired_direction: float, min_turn: float) -> bool:
    """Whether ``direction`` turns the way ``desired_direction`` asks, both at least
    ``min_turn`` from straight (normalised directions)."""
    return (abs(direction) >= min_turn and abs(desired_direction) >= min_turn
            and math.copysign(1.0, direction) == math.copysign(1.0, desired_direction))


def instructed_side_candidates(mixture: Mixture, desired_direction: float, strong, config) -> list[Candidate]:
    """Weak runs (relative density above ``config.instruction_candidate_threshold``) on the
    side of ``desired_direction``, at least ``instruction_min_turn`` from straight and not
    overlapping a ``strong`` candidate: the branches an instruction may take."""
    if abs(desired_direction) < config.instruction_min_turn:
        return []
    weak = candidates(mixture, config.instruction_candidate_threshold, config.grid_points)
    return [c for c in weak
            if on_instructed_side(c.direction, desired_direction, config.instruction_min_turn)
            and not any(s.start <= c.end and c.start <= s.end for s in strong)]


def lone_component_mean_density(threshold: float) -> float:
    """Mean relative density over the run above ``threshold`` of one component carrying all the weight.

    The run spans ``|z| < z_t`` with ``z_t = sqrt(2 ln(1 / threshold))`` standard deviations, and
    the mean of ``exp(-z^2 / 2)`` over it is ``sqrt(pi / 2) erf(z_t / sqrt 2) / z_t`` (0.710 at 0.3):
    the most certain a candidate can look.
    """
    z_t = math.sqrt(2.0 * math.log(1.0 / threshold))
    return math.sqrt(math.pi / 2) * math.erf(z_t / math.sqrt(2)) / z_t


def confidence(candidate: Candidate, threshold: float) -> float:
    """How sure the network is of a candidate, in [0, 1]: its mean relative density mapped
    linearly from the threshold (0) to a lone unit-weight component's (1), clipped."""
    top = lone_component_mean_density(threshold)
    return min(1.0, max(0.0, (candidate.mean_density - threshold) / (top - threshold)))


def patrol_target(chosen: Candidate | None, translation: float, config: ControllerConfig,
                  turning: bool = False) -> Command:
    """The command the network asks for, before smoothing and limits.

    ``translation`` None (a model without a translation output, e.g. DroNet) gives no
    lateral motion. ``turning``: an instructed turn is under way, steered with
    ``turn_yaw_gain_per_s`` instead of ``yaw_gain_per_s`` and at most ``turn_speed_mps``.
    """
    right = 0.0 if translation is None else config.lateral_gain_mps * float(translation)
    if chosen is None:
        return Command(0.0, right, 0.0)
    sure = confidence(chosen, config.candidate_threshold)
    speed = config.cruise_speed_mps * (config.min_speed_fraction + (1 - config.min_speed_fraction) * sure)
    gain = config.turn_yaw_gain_per_s if turning else config.yaw_gain_per_s
    yaw = gain * chosen.direction * DIRECTION_FULL_SCALE_RAD
    return Command(min(speed, config.turn_speed_mps) if turning else speed, right, yaw)


@dataclass(frozen=True)
class TurnCommitment:
    """An instructed turn the controller is committed to flying."""

    instruction_id: int
    until_s: float
    """When the commitment ends [s, telemetry clock] unless renewed or carried out first."""
    heading_rad: float
    """The heading the turn flies to [rad, CCW from east]."""


@dataclass(frozen=True)
class TurnHold:
    """The branch held after an instructed turn (:mod:`uavpatrol.control.branch`)."""

    instruction_id: int
    until_s: float
    """When the hold ends [s, telemetry clock] unless the branch line ends or another instruction takes over first."""
    line: tuple[tuple[float, float], ...]
    """The branch's centre line (x, y) [m]: the instruction's path, or its straight line."""


class PatrolController:
    """Patrol state, instructions and the command of every period.

    ``home_m`` (x, y) [m] is where a return flies to. Feed operator input through
    :meth:`handle` and one :meth:`step` per control period.
    """

    def __init__(self, config: ControllerConfig | None = None, home_m=(0.0, 0.0)):
        self.config = config or ControllerConfig()
        self.home_m = (float(home_m[0]), float(home_m[1]))
        self.machine = PatrolStateMachine()
        self.instructions = InstructionQueue(self.config)
        self.previous = HOLD
        self.return_reason = ""
        self._battery_was_low = False
        self._breach_was = None
        self._notes: list[str] = []
        self._instruction_events: list[tuple[str, int]] = []
        self._commit: TurnCommitment | None = None
        """The instructed turn under way."""
        self._hold: TurnHold | None = None
        """The branch held after an instructed turn reached its heading."""

    @property
    def state(self) -> PatrolState:
        return self.machine.state

    def take_instruction_events(self) -> tuple[tuple[str, int], ...]:
        """What became of instructions since the last call, oldest first: (``queued`` |
        ``activated`` | ``done`` | ``missed`` | ``replaced`` | ``cancelled``, instruction id)."""
        events, self._instruction_events = tuple(self._instruction_events), []
        return events

    def clear_instructions(self) -> None:
        """Drop every open instruction (each is ``cancelled``); ids go on from where they were."""
        cancelled = self.instructions.cancel_open()
        self._instruction_events += [("cancelled", i) for i in cancelled]
        self._notes += [f"instruction {i} cancelled" for i in cancelled]

    def held(self) -> None:
        """The drone was held by something other than this controller (a watchdog hold,
        missing telemetry, the operator's stop): the next command ramps up from rest
        within the acceleration limits, not from the last command this controller gave."""
        self.previous = HOLD

    def handle(self, user_input: PatrolEvent | Instruction | Button | str, reason: str = "") -> Transition:
        """Apply an operator or safety input: an event, an instruction, or a button."""
        if isinstance(user_input, Button):
            user_input = button_command(user_input)
        if isinstance(user_input, Instruction):
            result = self.machine.handle(PatrolEvent.INSTRUCTION)
            if result.accepted:
                ident, replaced = self.instructions.add(user_input)
                self._notes.append(f"instruction {ident} queued: {user_input.describe()}")
                self._notes += [f"instruction {i} {what}" for what, i in replaced]
                self._instruction_events += [("queued", ident), *replaced]
            else:
                self._notes.append(result.note)
            return result
        before = self.machine.state
        result = self.machine.handle(PatrolEvent(user_input))
        if result.state is PatrolState.RETURNING and before is not PatrolState.RETURNING:
            self.return_reason = reason or PatrolEvent(user_input).value.replace("_", " ")
        self._notes.append(result.note + (f" ({reason})" if reason else ""))
        return result

    def step(self, telemetry: Telemetry, prediction=None, prediction_time_s: float | None = None) -> ControlStep:
        """The command for this period.

        ``prediction`` has ``mixture`` (:class:`Mixture`) and ``translation`` (float in
        [-1, 1], or None); ``prediction_time_s`` is when its frame was taken, on ``telemetry.time_s``'s clock.
        """
        self.check_limits(telemetry)
        state = self.machine.state
        if state is PatrolState.PATROLLING:
            out = self._patrol(telemetry, prediction, prediction_time_s)
        elif state is PatrolState.RETURNING:
            out = self._return(telemetry)
        else:
            self.previous = HOLD
            out = ControlStep(HOLD, self.machine.state, state.value)
        notes, self._notes = tuple(self._notes), []
        return ControlStep(out.command, self.machine.state, out.mode, out.candidates, out.chosen,
                           out.desired_direction, out.instruction_id, notes)

    # --- per state ----------------------------------------------------------------------
    def check_limits(self, telemetry: Telemetry) -> None:
        """Start the return home on low battery or a geofence / distance breach (once per
        breach); :meth:`step` calls it, and a runtime holding the drone calls it itself."""
        low = safety.battery_low(telemetry, self.config)
        if low and not self._battery_was_low and self.machine.flying:
            self.handle(PatrolEvent.LOW_BATTERY, f"battery {telemetry.battery_fraction:.0%}")
        self._battery_was_low = low
        breach = safety.limit_breach(telemetry, self.home_m, self.config)
        if breach and not self._breach_was and self.machine.flying:
            self.handle(PatrolEvent.RETURN_HOME, breach)
        self._breach_was = breach

    def _patrol(self, telemetry: Telemetry, prediction, prediction_time_s) -> ControlStep:
        cfg = self.config
        if prediction is None or safety.is_stale(telemetry.time_s, prediction_time_s, cfg.stale_prediction_s):
            self.previous = HOLD
            age = "none" if prediction_time_s is None else f"{(telemetry.time_s - prediction_time_s) * 1e3:.0f} ms old"
            return ControlStep(HOLD, PatrolState.PATROLLING, f"hold: stale prediction ({age})")
        if not safety.is_finite_prediction(prediction):
            self.previous = HOLD
            return ControlStep(HOLD, PatrolState.PATROLLING, "hold: non-finite prediction")
        mixture: Mixture = prediction.mixture
        cands = tuple(candidates(mixture, cfg.candidate_threshold, cfg.grid_points))
        guidance = self.instructions.update(telemetry, [c.direction for c in cands])
        self._notes += [f"instruction {i} {what}" for what, i in guidance.events]
        self._instruction_events += guidance.events
        desired = guidance.desired_direction
        near_turn = (guidance.in_map_zone and desired is not None and guidance.distance_m is not None
                     and guidance.distance_m <= cfg.instruction_turn_radius_m)
        if near_turn:
            cands = cands + tuple(instructed_side_candidates(mixture, desired, cands, cfg))
        # A map instruction's turn waits for its point: the network shows a side branch as
        # soon as it enters the view (up to ~20 m ahead), and taking it then cuts the corner.
        early = (near_turn and cfg.turn_at_point and guidance.ahead_m is not None
                 and guidance.ahead_m > cfg.map_turn_lead_m and self._commit is None)
        chosen = choose_candidate(cands, None if early else desired)
        chosen = self._committed_turn(telemetry, guidance, chosen, near_turn)
        pose = None
        if self._commit is None and self._hold is not None:
            chosen, pose = self._held_turn(telemetry, guidance, cands, chosen)
        translation = prediction.translation
        if pose is not None and translation is not None:
            translation = cfg.turn_hold_translation_weight * translation
        target = patrol_target(chosen, translation, cfg, turning=self._commit is not None)
        if pose is not None and cfg.turn_hold_line_gain_mps_per_m > 0:
            target = Command(target.forward_mps, target.right_mps + cfg.turn_hold_line_gain_mps_per_m * pose.right_m,
                             target.yaw_rate_rps)
        smoothed = Command(cfg.speed_smoothing * self.previous.forward_mps
                           + (1 - cfg.speed_smoothing) * target.forward_mps,
                           target.right_mps, target.yaw_rate_rps)
        command = safety.clip_command(safety.limit_acceleration(self.previous, smoothed, cfg), cfg)
        self.previous = command
        return ControlStep(command, PatrolState.PATROLLING, "patrol", cands, chosen,
                           guidance.desired_direction, guidance.instruction_id)

    def _committed_turn(self, telemetry: Telemetry, guidance, chosen: Candidate | None,
                        near_turn: bool) -> Candidate | None:
        """``chosen``, or while a turn asked for by a map instruction is under way and this
        frame offers nothing on that side, a steering target towards the instruction.

        A turn is committed to near a map instruction's point (``near_turn``) once the
        network shows a branch on the instructed side, or once the (noisy) position is
        within ``map_turn_lead_m`` of the point along the heading even if it shows none
        (the user says the branch is there). It lasts until the heading is within
        ``turn_commit_done_rad`` of the instruction's, ``turn_commit_s`` after the last
        frame that renewed it, or once the instruction is missed, cancelled or replaced.
        """
        cfg = self.config
        now_s, desired = telemetry.time_s, guidance.desired_direction
        if near_turn and abs(desired) >= cfg.instruction_min_turn:
            on_side = chosen is not None and on_instructed_side(chosen.direction, desired, cfg.instruction_min_turn)
            at_point = guidance.ahead_m is not None and guidance.ahead_m <= cfg.map_turn_lead_m
            if on_side or at_point:
                target_yaw = float(wrap_angle_rad(telemetry.yaw_rad + desired * DIRECTION_FULL_SCALE_RAD))
                self._commit = TurnCommitment(guidance.instruction_id, now_s + cfg.turn_commit_s, target_yaw)
                if on_side:
                    return chosen
        commit = self._commit
        if commit is None:
            return chosen
        remaining = float(wrap_angle_rad(commit.heading_rad - telemetry.yaw_rad)) / DIRECTION_FULL_SCALE_RAD
        abandoned = self.instructions.status(commit.instruction_id) not in ("active", "done")  # missed, cancelled, replaced
        reached = abs(remaining) * DIRECTION_FULL_SCALE_RAD <= cfg.turn_commit_done_rad
        if abandoned or now_s > commit.until_s or reached:
            self._commit = None
            # only a heading the user gave is the branch's; "left" is just ~90 deg
            instruction = self.instructions.instruction(commit.instruction_id)
            if reached and not abandoned and cfg.turn_hold_s > 0 and instruction.yaw_rad is not None:
                line = branch_line(instruction.point_m, instruction.yaw_rad, instruction.path_m)
                self._hold = TurnHold(commit.instruction_id, now_s + cfg.turn_hold_s, line)
            return chosen
        if chosen is not None and on_instructed_side(chosen.direction, remaining, cfg.instruction_min_turn):
            return chosen
        direction = max(-cfg.turn_commit_direction, min(cfg.turn_commit_direction, remaining))
        return Candidate(direction=direction, mean_density=cfg.candidate_threshold, start=direction, end=direction)

    def _held_turn(self, telemetry: Telemetry, guidance, cands,
                   chosen: Candidate | None) -> tuple[Candidate | None, BranchPose | None]:
        """Within ``turn_hold_s`` of a finished instructed turn, while the drone is on the
        branch's line (:func:`uavpatrol.control.branch.branch_pose`): the candidate closest
        to the branch's heading where the drone is, steered at most ``turn_hold_rad`` away
        from that heading, and the drone's pose on the line (None once the hold is over).
        A button or phrase taking over ends the hold, and so does leaving the line's far
        end behind; the next map instruction's zone does not (its own turn waits for its
        point, and replaces the hold when committed)."""
        hold = self._hold
        other = guidance.instruction_id not in (None, hold.instruction_id)
        pose = branch_pose(hold.line, telemetry.position_m, telemetry.yaw_rad)
        if (telemetry.time_s > hold.until_s or pose.beyond_end
                or (other and not self.instructions.instruction(guidance.instruction_id).on_map)):
            self._hold = None
            return chosen, None
        if chosen is None:
            return None, pose
        offset = float(wrap_angle_rad(pose.heading_rad - telemetry.yaw_rad)) / DIRECTION_FULL_SCALE_RAD
        best = choose_candidate(cands, offset) or chosen
        span = self.config.turn_hold_rad / DIRECTION_FULL_SCALE_RAD
        direction = max(offset - span, min(offset + span, best.direction))
        return Candidate(direction=direction, mean_density=best.mean_density, start=best.start, end=best.end), pose

    def _return(self, telemetry: Telemetry) -> ControlStep:
        target, distance = safety.return_home_command(telemetry, self.home_m, self.config)
        if distance <= self.config.home_radius_m:
            self.handle(PatrolEvent.LANDED, f"{distance:.1f} m from home")
            self.previous = HOLD
            return ControlStep(HOLD, self.machine.state, "landed")
        command = safety.clip_command(safety.limit_acceleration(self.previous, target, self.config), self.config)
        self.previous = command
        return ControlStep(command, PatrolState.RETURNING, f"returning: {self.return_reason}")

    def instruction_summary(self) -> dict[str, int]:
        return self.instructions.summary()
