import math
from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from uavpatrol.control.command import HOLD
from uavpatrol.messages import Telemetry
from uavpatrol.control.config import ControllerConfig
from uavpatrol.control.controller import (
    PatrolController, choose_candidate, confidence, instructed_side_candidates, lone_component_mean_density,
    patrol_target,
)
from uavpatrol.control.instructions import Button, Instruction
from uavpatrol.control.state_machine import PatrolState
from uavpatrol.geometry.conventions import body_to_world_velocity, wrap_angle_rad
from uavpatrol.models.mixture import Mixture, candidates

NORTH = math.pi / 2
LONE = Mixture(np.array([1.0, 0.0, 0.0]), np.array([0.2, -0.5, 0.5]))
SIDE_T = Mixture(np.array([0.5, 0.5, 0.0]), np.array([0.0, 0.9, -0.5]))   # straight on + a road to the left
END_T = Mixture(np.array([0.5, 0.5, 0.0]), np.array([0.9, -0.9, 0.0]))    # the road ends: left or right
CROSS = Mixture(np.array([0.34, 0.33, 0.33]), np.array([0.0, 0.9, -0.9]))  # X-intersection


def prediction(mixture, translation=0.0):
    return SimpleNamespace(mixture=mixture, translation=translation)


def patrolling(config=None, home=(0.0, 0.0)):
    controller = PatrolController(config or ControllerConfig(), home)
    controller.handle("start")
    return controller


def test_known_mixture_gives_known_candidate_and_target():
    (cand,) = candidates(LONE, 0.3)
    # threshold 0.3 <=> |x - 0.2| < 0.05 sqrt(2 ln(1/0.3)) = 0.0776: grid points 56..63
    assert cand.start == pytest.approx(-1 + 56 * 2 / 99)
    assert cand.end == pytest.approx(-1 + 63 * 2 / 99)
    assert cand.direction == pytest.approx(0.2020202)
    assert cand.mean_density == pytest.approx(0.6948646, abs=1e-6)
    assert lone_component_mean_density(0.3) == pytest.approx(0.7101718, abs=1e-6)
    assert confidence(cand, 0.3) == pytest.approx(0.9626809, abs=1e-6)
    target = patrol_target(cand, 0.125, ControllerConfig())
    assert target.forward_mps == pytest.approx(8.0 * (0.2 + 0.8 * 0.9626809), abs=1e-5)  # 7.76116
    assert target.yaw_rate_rps == pytest.approx(0.6 * 0.2020202 * math.pi / 2)  # 0.190400 rad/s, left
    assert target.right_mps == pytest.approx(1.5)  # 12 m/s per unit translation x 0.125


def test_known_mixture_gives_known_commands_from_rest():
    controller = patrolling()
    commands = [controller.step(Telemetry.at_position(0.1 * i, (0, 0), NORTH), prediction(LONE, 0.125), 0.1 * i).command
                for i in range(200)]
    # step 1: low-pass 0.1 x 7.761 = 0.776 m/s capped by 3 m/s^2 -> 0.3; lateral by 4 m/s^2 -> 0.4;
    # yaw rate 0.6/s x 0.3173 rad = 0.1904 rad/s, within 3 rad/s^2 x 0.1 s
    assert commands[0].as_tuple() == pytest.approx((0.3, 0.4, 0.1903996))
    assert commands[1].as_tuple() == pytest.approx((0.6, 0.8, 0.1903996))
    assert commands[-1].as_tuple() == pytest.approx((7.761158, 1.5, 0.1903996), abs=1e-5)


def step_with(controller, mixture, yaw=NORTH, position=(0.0, 0.0), t=0.0):
    return controller.step(Telemetry.at_position(t, position, yaw), prediction(mixture), t)


@pytest.mark.parametrize("mixture,turn,expected", [
    (SIDE_T, math.pi / 2, 0.899),    # T with a road to the left: left -> the left road
    (SIDE_T, 0.0, 0.0),              # straight on
    (SIDE_T, -math.pi / 2, 0.0),     # right is not offered: the nearest, straight on
    (END_T, math.pi / 2, 0.899),     # the road ends: left
    (END_T, -math.pi / 2, -0.899),   # ... or right
    (CROSS, math.pi / 2, 0.899),     # X: left, straight, right
    (CROSS, 0.0, 0.0),
    (CROSS, -math.pi / 2, -0.899),
])
def test_map_instruction_picks_the_branch(mixture, turn, expected):
    controller = patrolling()
    junction = (0.0, 40.0)
    controller.handle(Instruction(yaw_rad=NORTH + turn, point_m=junction))
    out = step_with(controller, mixture, position=(0.0, 0.0))
    assert out.desired_direction == pytest.approx(turn / (math.pi / 2))
    assert out.chosen.direction == pytest.approx(expected, abs=1e-3)
    assert out.command.yaw_rate_rps == pytest.approx(math.copysign(min(0.3, abs(expected) * math.pi / 2), expected))


@pytest.mark.parametrize("button,expected", [(Button.LEFT, 0.899), (Button.STRAIGHT, 0.0), (Button.RIGHT, -0.899)])
def test_button_picks_the_branch_at_an_x(button, expected):
    controller = patrolling()
    controller.handle(button)
    assert step_with(controller, CROSS).chosen.direction == pytest.approx(expected, abs=1e-3)


def test_without_instruction_the_straightest_is_picked():
    for mixture, expected in [(CROSS, 0.0), (SIDE_T, 0.0), (LONE, 0.202)]:
        assert step_with(patrolling(), mixture).chosen.direction == pytest.approx(expected, abs=1e-3)
    skewed = Mixture(np.array([0.5, 0.5, 0.0]), np.array([0.7, -0.85, 0.0]))
    assert choose_candidate(candidates(skewed, 0.3), None).direction == pytest.approx(0.697, abs=1e-3)
    assert choose_candidate([], None) is None


def test_equally_straight_candidates_go_to_the_first_in_grid_order():
    """A sharp bend seen at +-70 deg (0.778): exactly as far from straight either way (the grid
    is symmetric), so the first one in grid order, the right one, is taken without an
    instruction; an instruction decides."""
    bend = Mixture(np.array([2 / 3, 1 / 3, 0.0]), np.array([0.778, -0.778, 0.0]))
    right, left = candidates(bend, 0.3)
    assert right.direction == pytest.approx(-left.direction) and left.mean_density > right.mean_density
    assert choose_candidate([right, left], None) is right
    assert choose_candidate([right, left], 0.9) is left
    assert step_with(patrolling(), bend).chosen.direction == pytest.approx(right.direction)


def test_no_candidate_stops_forward_motion_but_keeps_centring():
    flat = Mixture(np.array([0.25, 0.25, 0.25, 0.25]), np.array([-0.6, -0.2, 0.2, 0.6]))
    assert candidates(flat, 0.3) == []
    config = ControllerConfig(speed_smoothing=0.0, max_lateral_accel_mps2=50.0)
    out = patrolling(config).step(Telemetry.at_position(0, (0, 0), NORTH), prediction(flat, -0.1), 0.0)
    assert out.command.as_tuple() == pytest.approx((0.0, -1.2, 0.0))


def test_keeps_its_speed_in_a_zone_before_the_instructed_branch_is_seen():
    config = ControllerConfig(speed_smoothing=0.0, cruise_speed_mps=4.0, max_forward_accel_mps2=50.0,
                              turn_at_point=False)
    full = 4.0 * (0.2 + 0.8 * 0.9626809)
    plain = patrolling(config)
    assert step_with(plain, LONE).command.forward_mps == pytest.approx(full, abs=1e-5)
    zoned = patrolling(config)
    zoned.handle(Instruction(turn_rad=math.pi / 2, point_m=(0.0, 30.0)))
    assert step_with(zoned, LONE).command.forward_mps == pytest.approx(full, abs=1e-5)
    seen = patrolling(config)
    seen.handle(Instruction(turn_rad=math.pi / 2, point_m=(0.0, 30.0)))
    assert step_with(seen, SIDE_T).chosen.direction == pytest.approx(0.899, abs=1e-3)


def test_a_retired_controller_key_reads_at_its_neutral_value_only():
    """An earlier flight log's header names keys the controller no longer has."""
    assert ControllerConfig.from_dict({"straightest_tie": 0.0, "branch_hidden_speed_fraction": 1.0}) == ControllerConfig()
    with pytest.raises(ValueError, match="straightest_tie is gone"):
        ControllerConfig.from_dict({"straightest_tie": 0.1})


@pytest.mark.parametrize("age_s,holds", [(0.29, False), (0.31, True), (5.0, True)])
def test_stale_prediction_gives_a_hold(age_s, holds):
    controller = patrolling()
    for i in range(20):
        controller.step(Telemetry.at_position(0.1 * i, (0, 0), NORTH), prediction(LONE), 0.1 * i)
    out = controller.step(Telemetry.at_position(2.0 + age_s, (0, 0), NORTH), prediction(LONE), 2.0)
    assert (out.command == HOLD) is holds
    assert out.mode.startswith("hold: stale prediction") is holds
    assert out.state is PatrolState.PATROLLING
    assert patrolling().step(Telemetry.at_position(0, (0, 0), NORTH)).command == HOLD  # no prediction at all


mixtures = st.builds(
    lambda w, m, s: Mixture(np.asarray(w) / max(sum(w), 1e-9), np.asarray(m), s),
    st.lists(st.floats(0.0, 1.0), min_size=3, max_size=3).filter(lambda w: sum(w) > 0.01),
    st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3), st.floats(0.02, 0.3))


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(mixtures, st.floats(-3.0, 3.0), st.sampled_from([None, "left", "right", "stale"])),
                min_size=1, max_size=25),
       st.sampled_from([ControllerConfig(), ControllerConfig(max_forward_mps=5.0, cruise_speed_mps=5.0, return_speed_mps=5.0,
                                                             max_lateral_mps=1.0, max_yaw_rate_rps=0.5,
                                                             yaw_gain_per_s=4.0, lateral_gain_mps=20.0)]))
def test_limits_and_accelerations_are_never_exceeded(frames, config):
    controller = patrolling(config)
    previous = HOLD
    for i, (mixture, translation, extra) in enumerate(frames):
        if extra in ("left", "right"):
            controller.handle(Button(extra))
        t = 0.1 * i
        heading = float(wrap_angle_rad(NORTH + 0.3 * i))  # as a drone reports it
        out = controller.step(Telemetry.at_position(t, (0, 0), heading), prediction(mixture, translation),
                              t - (1.0 if extra == "stale" else 0.0))
        c = out.command
        assert abs(c.forward_mps) <= config.max_forward_mps
        assert abs(c.right_mps) <= config.max_lateral_mps
        assert abs(c.yaw_rate_rps) <= config.max_yaw_rate_rps
        if c != HOLD:
            assert abs(c.forward_mps - previous.forward_mps) <= config.max_forward_accel_mps2 * 0.1 + 1e-9
            assert abs(c.right_mps - previous.right_mps) <= config.max_lateral_accel_mps2 * 0.1 + 1e-9
            assert abs(c.yaw_rate_rps - previous.yaw_rate_rps) <= config.max_yaw_accel_rps2 * 0.1 + 1e-9
        previous = c


@pytest.mark.parametrize("config,position,reason", [
    (ControllerConfig(geofence_m=((-100, -100), (100, -100), (100, 100), (-100, 100))), (150.0, 0.0),
     "returning: outside the geofence"),
    (ControllerConfig(max_distance_from_home_m=500.0), (300.0, 450.0), "returning: 541 m from home (limit 500 m)"),
])
def test_geofence_and_distance_limit_send_the_drone_home(config, position, reason):
    controller = patrolling(config)
    assert step_with(controller, LONE, position=(50.0, 0.0)).state is PatrolState.PATROLLING
    out = step_with(controller, LONE, position=position, t=0.1)
    assert out.state is PatrolState.RETURNING
    assert out.mode == reason


def fly_home(controller, position, yaw, battery=1.0, steps=600):
    """Integrate the commands with ideal kinematics until the drone lands; return (steps, position)."""
    x, y = position
    for i in range(steps):
        out = controller.step(Telemetry.at_position(0.1 * i, (x, y), yaw, battery), prediction(LONE), 0.1 * i)
        if out.state is PatrolState.LANDED:
            return i, (x, y), out
        east, north = body_to_world_velocity(out.command.forward_mps, out.command.right_mps, yaw)
        x, y, yaw = x + 0.1 * east, y + 0.1 * north, yaw + 0.1 * out.command.yaw_rate_rps
    raise AssertionError("never landed")


def test_low_battery_and_return_command_fly_home_and_land():
    controller = patrolling(home=(10.0, -20.0))
    out = controller.step(Telemetry.at_position(0.0, (200.0, 100.0), 0.0, 0.15), prediction(LONE), 0.0)
    assert out.state is PatrolState.RETURNING and out.mode == "returning: battery 15%"
    steps, (x, y), landed = fly_home(controller, (200.0, 100.0), 0.0, battery=0.15)
    assert math.dist((x, y), (10.0, -20.0)) <= 5.0
    assert landed.command == HOLD and landed.mode == "landed"
    assert 240 < steps < 400  # 225 m at <= 8 m/s with turning and slowing: about 30 s
    controller = patrolling()
    controller.handle(Button.RETURN_HOME)
    assert fly_home(controller, (-60.0, 0.0), NORTH)[2].state is PatrolState.LANDED


def test_operator_stop_holds_even_on_the_way_home():
    controller = patrolling()
    controller.step(Telemetry.at_position(0.0, (100.0, 0.0), 0.0, 0.1), prediction(LONE), 0.0)
    assert controller.state is PatrolState.RETURNING
    controller.handle(Button.STOP)
    for i in range(1, 5):  # the low battery does not fire again and override the stop
        out = controller.step(Telemetry.at_position(0.1 * i, (100.0, 0.0), 0.0, 0.1), prediction(LONE), 0.1 * i)
        assert out.state is PatrolState.PAUSED and out.command == HOLD
    controller.handle(Button.RESUME)
    assert controller.step(Telemetry.at_position(1.0, (100.0, 0.0), 0.0, 0.1)).state is PatrolState.RETURNING


def test_config_validation_names_the_field():
    with pytest.raises(ValueError, match="max_forward_mps"):
        ControllerConfig(max_forward_mps=12.0)
    with pytest.raises(ValueError, match="geofence_m"):
        ControllerConfig(geofence_m=((0, 0), (1, 1)))
    with pytest.raises(ValueError, match="unknown key"):
        ControllerConfig.from_dict({"speed": 3})
    assert ControllerConfig.from_dict(ControllerConfig().to_dict()) == ControllerConfig()


AS_SEEN = ControllerConfig(turn_at_point=False)
"""Take an instructed branch as soon as the network shows it, not only at the point."""
FAINT_LEFT = Mixture(np.array([0.92, 0.06, 0.02]), np.array([0.0, 0.45, -0.5]))
"""Straight on, plus the faint left branch a trained mixture gives a junction (6 % weight)."""


def test_near_an_instructed_turn_a_faint_branch_on_its_side_is_taken():
    # relative density of the left run peaks at 0.06 (> 0.05); the right one at 0.02 (< 0.05)
    (side,) = instructed_side_candidates(FAINT_LEFT, 1.0, candidates(FAINT_LEFT, 0.3), ControllerConfig())
    assert side.direction == pytest.approx(0.4545, abs=1e-3) and 0.05 < side.mean_density < 0.06
    assert instructed_side_candidates(FAINT_LEFT, -1.0, candidates(FAINT_LEFT, 0.3), ControllerConfig()) == []
    assert instructed_side_candidates(FAINT_LEFT, 0.1, [], ControllerConfig()) == []  # not a turn

    near = patrolling(AS_SEEN)
    near.handle(Instruction(yaw_rad=NORTH + math.pi / 2, point_m=(0.0, 20.0)))  # 20 m ahead: within 25 m
    assert step_with(near, FAINT_LEFT).chosen.direction == pytest.approx(0.4545, abs=1e-3)
    far = patrolling(AS_SEEN)
    far.handle(Instruction(yaw_rad=NORTH + math.pi / 2, point_m=(0.0, 40.0)))  # in the zone, not yet near
    assert step_with(far, FAINT_LEFT).chosen.direction == pytest.approx(0.0, abs=1e-3)
    assert step_with(patrolling(AS_SEEN), FAINT_LEFT).chosen.direction == pytest.approx(0.0, abs=1e-3)


def test_a_turn_into_the_branch_goes_on_when_the_branch_leaves_the_view():
    controller = patrolling(AS_SEEN)
    controller.handle(Instruction(yaw_rad=NORTH + math.pi / 2, point_m=(0.0, 20.0)))
    assert step_with(controller, FAINT_LEFT, t=0.0).chosen.direction == pytest.approx(0.4545, abs=1e-3)
    # next frames show only the road ahead: keep turning left (at most 45 deg), for 3 s
    ahead = Mixture(np.array([1.0, 0.0, 0.0]), np.array([0.0, -0.5, 0.5]))
    out = step_with(controller, ahead, yaw=NORTH + 0.3, t=1.0)
    assert out.chosen.direction == pytest.approx(0.5)
    assert step_with(controller, ahead, yaw=NORTH + 1.2, t=2.0).chosen.direction == pytest.approx(
        (math.pi / 2 - 1.2) / (math.pi / 2))  # the rest of the turn: 21.2 deg
    assert step_with(controller, ahead, yaw=NORTH + 1.3, t=2.5).chosen.direction == pytest.approx(
        (math.pi / 2 - 1.3) / (math.pi / 2))  # 15.5 deg to go
    # heading within 5 deg of the instruction: back to the network's straightest
    assert step_with(controller, ahead, yaw=NORTH + 1.5, t=2.8).chosen.direction == pytest.approx(0.0, abs=1e-3)
    late = patrolling(AS_SEEN)
    late.handle(Instruction(yaw_rad=NORTH + math.pi / 2, point_m=(0.0, 20.0)))
    step_with(late, FAINT_LEFT, t=0.0)
    assert step_with(late, ahead, yaw=NORTH + 0.3, t=3.5).chosen.direction == pytest.approx(0.0, abs=1e-3)


def test_at_the_instruction_point_the_turn_is_taken_even_without_a_visible_branch():
    ahead = Mixture(np.array([1.0, 0.0, 0.0]), np.array([0.0, -0.5, 0.5]))
    controller = patrolling()
    controller.handle(Instruction(yaw_rad=NORTH - math.pi / 2, point_m=(1.0, 20.0)))  # right, 20 m ahead
    assert step_with(controller, ahead, position=(0.0, 0.0), t=0.0).chosen.direction == pytest.approx(0.0, abs=1e-3)
    # 11 m before the point (lead 10 m): still the road ahead
    assert step_with(controller, ahead, position=(0.0, 9.0), t=1.0).chosen.direction == pytest.approx(0.0, abs=1e-3)
    # 9 m before it, though the network shows no branch: turn right, at most 45 deg
    assert step_with(controller, ahead, position=(0.0, 11.0), t=1.5).chosen.direction == pytest.approx(-0.5)
    # the instruction is consumed 10 m past the point; the turn goes on to within 5 deg
    out = step_with(controller, ahead, yaw=NORTH - 1.3, position=(11.0, 20.0), t=3.0)
    assert controller.instructions.status(1) == "done"
    assert out.chosen.direction == pytest.approx(-(math.pi / 2 - 1.3) / (math.pi / 2))
    assert step_with(controller, ahead, yaw=NORTH - 1.52, position=(13.0, 20.0), t=3.2).chosen.direction == (
        pytest.approx(0.0, abs=1e-3))
    # a point behind the drone, but a straight instruction, never forces a turn
    straight = patrolling()
    straight.handle(Instruction(yaw_rad=NORTH + 0.1, point_m=(0.0, 2.0)))
    assert step_with(straight, ahead, position=(0.0, 3.0)).chosen.direction == pytest.approx(0.0, abs=1e-3)


def test_a_map_instructions_branch_waits_for_its_point_and_is_then_turned_into_briskly():
    config = ControllerConfig(speed_smoothing=0.0, max_yaw_accel_rps2=50.0, max_forward_accel_mps2=50.0)
    controller = patrolling(config)
    controller.handle(Instruction(yaw_rad=NORTH + math.pi / 2, point_m=(0.0, 20.0)))
    # seen 20 m (then 11 m) before the point: the road straight on is kept
    assert step_with(controller, SIDE_T, position=(0.0, 0.0), t=0.0).chosen.direction == pytest.approx(0.0, abs=1e-3)
    assert step_with(controller, SIDE_T, position=(0.0, 9.0), t=1.0).chosen.direction == pytest.approx(0.0, abs=1e-3)
    # 9 m before it: the left branch, at the turn gain 2.0 /s: 2.0 x 0.899 x 90 deg = 2.83 rad/s,
    # clipped to the 90 deg/s limit, and at most the turn speed of 4 m/s
    out = step_with(controller, SIDE_T, position=(0.0, 11.0), t=1.5)
    assert out.chosen.direction == pytest.approx(0.899, abs=1e-3)
    assert out.command.yaw_rate_rps == pytest.approx(math.pi / 2)
    # a certain branch would be flown at 8 x (0.2 + 0.8 x 0.96) = 7.7 m/s: capped at the turn speed
    only_left = Mixture(np.array([1.0, 0.0, 0.0]), np.array([0.6, -0.5, 0.5]))
    assert step_with(controller, only_left, position=(0.0, 12.0), t=1.6).command.forward_mps == pytest.approx(4.0)
    # without the instruction's turn under way the cautious gain: 0.6 x 0.1 x 90 deg
    plain = patrolling(config)
    slight = Mixture(np.array([1.0, 0.0, 0.0]), np.array([0.1, -0.5, 0.5]))
    assert step_with(plain, slight).command.yaw_rate_rps == pytest.approx(
        0.6 * step_with(patrolling(config), slight).chosen.direction * math.pi / 2)


AHEAD = Mixture(np.array([1.0, 0.0, 0.0]), np.array([0.0, -0.5, 0.5]))
RIGHT_25 = Mixture(np.array([1.0, 0.0, 0.0]), np.array([-25 / 90, -0.9, 0.9]))  # a road 25 deg right
TWO_NEAR = Mixture(np.array([0.5, 0.5, 0.0]), np.array([0.0, 0.2, -0.9]))      # straight on and 18 deg left


def turned_east(config, instruction=None):
    """A controller that has just finished a map turn east (heading 0), at t = 3.2 s."""
    controller = patrolling(config)
    controller.handle(instruction or Instruction(yaw_rad=0.0, point_m=(1.0, 20.0)))  # right, 20 m ahead
    step_with(controller, AHEAD, position=(0.0, 0.0), t=0.0)
    assert step_with(controller, AHEAD, position=(0.0, 17.0), t=1.5).chosen.direction == pytest.approx(-0.5)
    # within 5 deg of east: the turn is over, the network's road ahead (0.0) is within any hold
    assert step_with(controller, AHEAD, yaw=0.05, position=(13.0, 20.0), t=3.2).chosen.direction == (
        pytest.approx(0.0, abs=1e-3))
    return controller


def test_after_an_instructed_turn_its_heading_is_held_for_a_while():
    config = ControllerConfig(turn_hold_s=6.0)
    controller = turned_east(config)
    span = math.radians(10) / (math.pi / 2)
    # a road 25 deg to the right of east: steered at most 10 deg from east
    assert step_with(controller, RIGHT_25, yaw=0.0, position=(20.0, 20.0), t=4.0).chosen.direction == (
        pytest.approx(-span))
    # two roads, heading 0.2 rad right of east: the one nearer east (0.2, not the straightest 0.0)
    cands = sorted(c.direction for c in candidates(TWO_NEAR, config.candidate_threshold, config.grid_points))
    assert len(cands) == 2
    out = step_with(controller, TWO_NEAR, yaw=-0.2, position=(30.0, 20.0), t=5.0)
    assert out.chosen.direction == pytest.approx(cands[1])
    # 6 s after the turn ended (3.2 s): the straightest again
    out = step_with(controller, TWO_NEAR, yaw=-0.2, position=(60.0, 20.0), t=9.3)
    assert out.chosen.direction == pytest.approx(cands[0])
    # without a hold the network's road right away
    plain = turned_east(ControllerConfig(turn_hold_s=0.0))
    assert step_with(plain, RIGHT_25, yaw=0.0, position=(20.0, 20.0), t=4.0).chosen.direction == (
        pytest.approx(-25 / 90, abs=0.02))


def test_a_held_turn_flies_back_onto_the_instructed_line():
    """The line through the instruction's point (1, 20) east: the GPS fix 2 m north of it
    (left, facing east) adds 0.3 m/s per m x 2 m = 0.6 m/s to the right; a fix 12 m south
    adds 3.6 m/s left, clipped to the 3 m/s limit; none once the hold is over."""
    fast = dict(max_lateral_accel_mps2=50.0, max_yaw_accel_rps2=50.0, max_forward_accel_mps2=50.0)
    config = ControllerConfig(turn_hold_s=6.0, turn_hold_line_gain_mps_per_m=0.3, **fast)
    controller = turned_east(config)
    assert step_with(controller, AHEAD, yaw=0.0, position=(20.0, 22.0), t=4.0).command.right_mps == (
        pytest.approx(0.6))
    assert step_with(controller, AHEAD, yaw=0.0, position=(25.0, 8.0), t=4.1).command.right_mps == (
        pytest.approx(-3.0))
    assert step_with(controller, AHEAD, yaw=0.0, position=(60.0, 22.0), t=9.3).command.right_mps == (
        pytest.approx(0.0))
    # without the gain only the network's translation (0 here)
    off = turned_east(ControllerConfig(turn_hold_s=6.0, turn_hold_line_gain_mps_per_m=0.0, **fast))
    assert step_with(off, AHEAD, yaw=0.0, position=(20.0, 22.0), t=4.0).command.right_mps == pytest.approx(0.0)


@pytest.mark.parametrize("weight", [1.0, 0.5, 0.0])
def test_a_held_turn_weights_the_networks_translation(weight):
    """On the instructed line (no line term), the network's translation 0.1 (road to the right)
    asks for 12 m/s x 0.1 = 1.2 m/s right: while the turn's heading is held only ``weight`` of
    it (after a shallow fork the wide road left behind is what the network centres on), after
    the hold all of it."""
    fast = dict(max_lateral_accel_mps2=50.0, max_yaw_accel_rps2=50.0, max_forward_accel_mps2=50.0)
    controller = turned_east(ControllerConfig(turn_hold_s=6.0, turn_hold_translation_weight=weight, **fast))
    step = controller.step(Telemetry.at_position(4.0, (20.0, 20.0), 0.0), prediction(AHEAD, 0.1), 4.0)
    assert step.command.right_mps == pytest.approx(1.2 * weight)
    step = controller.step(Telemetry.at_position(9.3, (60.0, 20.0), 0.0), prediction(AHEAD, 0.1), 9.3)
    assert step.command.right_mps == pytest.approx(1.2)


def test_a_plain_left_or_right_turn_holds_no_heading():
    """A map "right" (turn_rad) is only ~90 deg: the branch may lie at 60 deg, so nothing is held."""
    controller = turned_east(ControllerConfig(turn_hold_s=6.0),
                             Instruction(turn_rad=-math.pi / 2, point_m=(1.0, 20.0)))
    assert step_with(controller, RIGHT_25, yaw=0.0, position=(20.0, 20.0), t=4.0).chosen.direction == (
        pytest.approx(-25 / 90, abs=0.02))


def test_another_instruction_ends_the_hold():
    config = ControllerConfig(turn_hold_s=6.0)
    held = turned_east(config)  # an X ahead, held east: straight on
    assert step_with(held, CROSS, yaw=0.0, position=(20.0, 20.0), t=4.0).chosen.direction == (
        pytest.approx(0.0, abs=1e-3))
    told = turned_east(config)
    told.handle(Button.LEFT)
    assert step_with(told, CROSS, yaw=0.0, position=(20.0, 20.0), t=4.0).chosen.direction == (
        pytest.approx(0.899, abs=1e-3))
    # the next map instruction's zone (25 m on) does not end it: its turn waits for its point
    nearer_east = max(c.direction for c in candidates(TWO_NEAR, config.candidate_threshold, config.grid_points))
    zoned = turned_east(config)
    zoned.handle(Instruction(yaw_rad=math.pi / 2, point_m=(55.0, 20.0)))
    out = step_with(zoned, TWO_NEAR, yaw=-0.2, position=(30.0, 20.0), t=4.0)
    assert out.instruction_id == 2 and out.chosen.direction == pytest.approx(nearer_east)


LEFT_25 = Mixture(np.array([1.0, 0.0, 0.0]), np.array([25 / 90, -0.9, 0.9]))  # a road 25 deg left
# The instructed branch: east from the junction (1, 20) for 30 m, then north-east.
BENDING = ((1.0, 20.0), (31.0, 20.0), (31.0 + 50 / math.sqrt(2), 20.0 + 50 / math.sqrt(2)))


def test_a_held_turn_follows_its_branch_as_it_bends():
    """At (25, 20), 24 m along the branch, the held heading is the 15 m chord's from there to
    9 m up the north-east leg: atan2(9/sqrt2, 6 + 9/sqrt2) = 27.2 deg left of east. A road
    25 deg left is within 10 deg of it and is flown; held on the junction's heading (east,
    no path) it was clipped at 10 deg and the drone left the bending road."""
    config = ControllerConfig(turn_hold_s=6.0)
    path = Instruction(yaw_rad=0.0, point_m=(1.0, 20.0), path_m=BENDING)
    held = turned_east(config, path)
    chord = math.atan2(9 / math.sqrt(2), 6 + 9 / math.sqrt(2))
    assert math.degrees(chord) == pytest.approx(27.24, abs=0.01)
    out = step_with(held, LEFT_25, yaw=0.0, position=(25.0, 20.0), t=4.0)
    assert out.chosen.direction == pytest.approx(candidates(LEFT_25, 0.3)[0].direction)
    # facing along the chord, the same road 25 deg left of it: steered at most 10 deg from the chord
    out = step_with(held, LEFT_25, yaw=chord, position=(25.0, 20.0), t=4.1)
    assert out.chosen.direction == pytest.approx(math.radians(10) / (math.pi / 2))
    straight = turned_east(config)
    assert step_with(straight, LEFT_25, yaw=0.0, position=(25.0, 20.0), t=4.0).chosen.direction == (
        pytest.approx(math.radians(10) / (math.pi / 2)))


def test_a_held_turn_flies_back_onto_its_bending_branch():
    """2 m left of the north-east leg (10 m up it), facing along it: 0.3 m/s per m x 2 m to
    the right; the junction's straight line (y = 20, 8.5 m south: 6 m along the drone's right
    axis) would have asked for 1.8 m/s."""
    fast = dict(max_lateral_accel_mps2=50.0, max_yaw_accel_rps2=50.0, max_forward_accel_mps2=50.0)
    config = ControllerConfig(turn_hold_s=6.0, turn_hold_line_gain_mps_per_m=0.3, **fast)
    held = turned_east(config, Instruction(yaw_rad=0.0, point_m=(1.0, 20.0), path_m=BENDING))
    s = 1 / math.sqrt(2)
    beside = (31.0 + 10 * s - 2 * s, 20.0 + 10 * s + 2 * s)
    assert step_with(held, AHEAD, yaw=math.pi / 4, position=beside, t=4.0).command.right_mps == pytest.approx(0.6)
    straight = turned_east(config)
    assert step_with(straight, AHEAD, yaw=math.pi / 4, position=beside, t=4.0).command.right_mps == (
        pytest.approx(1.8))


def test_the_hold_ends_past_its_branch_s_end():
    """The branch of a route's instruction ends where the map stops saying where it runs:
    1 m past it the hold is over within its 6 s, and the straightest road is flown."""
    config = ControllerConfig(turn_hold_s=6.0)
    short = ((1.0, 20.0), (41.0, 20.0))
    held = turned_east(config, Instruction(yaw_rad=0.0, point_m=(1.0, 20.0), path_m=short))
    cands = sorted(c.direction for c in candidates(TWO_NEAR, config.candidate_threshold, config.grid_points))
    assert step_with(held, TWO_NEAR, yaw=-0.2, position=(40.0, 20.0), t=4.0).chosen.direction == (
        pytest.approx(cands[1]))
    assert step_with(held, TWO_NEAR, yaw=-0.2, position=(42.0, 20.0), t=4.1).chosen.direction == (
        pytest.approx(cands[0]))
