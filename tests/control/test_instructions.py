import math

import pytest

from uavpatrol.messages import Telemetry
from uavpatrol.control.config import ControllerConfig
from uavpatrol.control.instructions import (
    Button, Instruction, InstructionQueue, button_command, instruction_from_dict,
)
from uavpatrol.control.safety import point_in_polygon
from uavpatrol.control.state_machine import PatrolEvent

NORTH, WEST = math.pi / 2, math.pi


def at(x, y, yaw, t=0.0):
    return Telemetry.at_position(t, (x, y), yaw)


def test_map_instruction_activates_in_its_zone_and_is_consumed_after_the_turn():
    queue = InstructionQueue(ControllerConfig(instruction_radius_m=60.0))
    ident, _ = queue.add(Instruction(yaw_rad=WEST, point_m=(0.0, 100.0)))
    assert queue.update(at(0.0, 30.0, NORTH), [0.0]).desired_direction is None  # 70 m away
    g = queue.update(at(0.0, 45.0, NORTH), [0.0])
    assert g.events == (("activated", ident),) and g.in_map_zone
    assert g.desired_direction == pytest.approx(1.0)
    # half-way through the turn, at the junction: wanted direction is relative to the heading
    assert queue.update(at(0.0, 100.0, NORTH + math.pi / 4), [0.9, 0.0]).desired_direction == pytest.approx(0.5)
    # heading west but only 5 m past the point: not yet
    assert queue.update(at(-5.0, 100.0, WEST), [0.0]).events == ()
    g = queue.update(at(-12.0, 100.0, WEST + 0.1), [0.0])
    assert g.events == (("done", ident),) and g.desired_direction is None
    assert queue.summary() == {"done": 1}


def test_map_instruction_left_without_turning_is_missed():
    queue = InstructionQueue(ControllerConfig())
    ident, _ = queue.add(Instruction(turn_rad=math.pi / 2, point_m=(0.0, 100.0), radius_m=30.0))
    assert queue.update(at(0.0, 80.0, NORTH), [0.0]).desired_direction == pytest.approx(1.0)
    assert queue.update(at(0.0, 145.0, NORTH), [0.0]).events == ()  # within the 15 m exit margin
    assert queue.update(at(0.0, 146.0, NORTH), [0.0]).events == (("missed", ident),)
    assert queue.status(ident) == "missed"


def junction(queue, yaw_in, yaw_out, cands, frames_in=4, frames_out=5):
    """Feed a junction: frames with several candidates, then the turn, then one candidate."""
    events = []
    for _ in range(frames_in):
        events += queue.update(at(0, 0, yaw_in), cands).events
    for _ in range(frames_out):
        events += queue.update(at(0, 0, yaw_out), [0.0]).events
    return events


def test_button_turn_is_consumed_once_a_junction_is_passed_that_way():
    queue = InstructionQueue(ControllerConfig())
    ident, _ = queue.add(button_command(Button.LEFT))
    assert queue.update(at(0, 0, 0.0), [0.0]).desired_direction == pytest.approx(1.0)
    assert junction(queue, 0.0, NORTH, [0.0, 0.9]) == [("done", ident)]


def test_turn_still_under_way_when_the_junction_clears_is_waited_for():
    queue = InstructionQueue(ControllerConfig(junction_clear_frames=2, junction_settle_frames=10))
    ident, _ = queue.add(button_command(Button.RIGHT))
    assert junction(queue, 0.0, -0.8, [0.0, -0.9], frames_out=6) == [("activated", ident)]
    assert queue.update(at(0, 0, -NORTH), [0.0]).events == (("done", ident),)


def test_take_the_second_right_skips_the_first():
    queue = InstructionQueue(ControllerConfig())
    ident, _ = queue.add(Instruction(turn_rad=-math.pi / 2, ordinal=2))
    assert queue.update(at(0, 0, 0.0), [0.0]).desired_direction is None  # skipping: fly straightest
    assert junction(queue, 0.0, 0.0, [0.0, -0.9]) == []                # first right, passed straight
    assert queue.update(at(0, 0, 0.0), [0.0]).desired_direction == pytest.approx(-1.0)
    assert junction(queue, 0.0, -NORTH, [0.0, -0.9]) == [("done", ident)]


def test_junction_without_the_asked_branch_does_not_count():
    queue = InstructionQueue(ControllerConfig())
    queue.add(Instruction(turn_rad=-math.pi / 2, ordinal=2))
    junction(queue, 0.0, 0.0, [0.0, 0.9])  # a left branch only
    assert queue.update(at(0, 0, 0.0), [0.0]).desired_direction is None


def test_a_noise_blip_is_not_a_junction():
    queue = InstructionQueue(ControllerConfig())
    ident, _ = queue.add(button_command(Button.STRAIGHT))
    assert junction(queue, 0.0, 0.0, [0.0, 0.9], frames_in=2, frames_out=10) == [("activated", ident)]
    assert junction(queue, 0.0, 0.0, [0.0, 0.9], frames_in=3) == [("done", ident)]


def test_new_button_replaces_old_and_overrides_the_map():
    queue = InstructionQueue(ControllerConfig())
    map_id, _ = queue.add(Instruction(yaw_rad=WEST, point_m=(0.0, 0.0)))
    left, _ = queue.add(button_command(Button.LEFT))
    right, replaced = queue.add(button_command(Button.RIGHT))
    assert replaced == [("replaced", left)]
    g = queue.update(at(0, 0, NORTH), [0.0])
    assert g.instruction_id == right and g.desired_direction == pytest.approx(-1.0)
    assert queue.status(map_id) == "active"


def test_buttons_map_to_turns_and_events():
    assert button_command(Button.LEFT).turn_rad == pytest.approx(math.pi / 2)
    assert button_command("straight").turn_rad == 0.0
    assert button_command(Button.RIGHT).turn_rad == pytest.approx(-math.pi / 2)
    assert button_command(Button.STOP) is PatrolEvent.STOP
    assert button_command(Button.RESUME) is PatrolEvent.RESUME
    assert button_command(Button.RETURN_HOME) is PatrolEvent.RETURN_HOME


def test_instruction_validation_and_file_form():
    with pytest.raises(ValueError, match="exactly one"):
        Instruction()
    with pytest.raises(ValueError, match="beyond 90 deg"):
        Instruction(turn_rad=math.radians(120))
    with pytest.raises(ValueError, match="needs a map point"):
        Instruction(turn_rad=0.0, radius_m=20.0)
    with pytest.raises(ValueError, match="ordinal"):
        Instruction(turn_rad=0.0, point_m=(1, 2), ordinal=2)
    with pytest.raises(ValueError, match="unknown instruction key"):
        instruction_from_dict({"turn": 90})
    ins = instruction_from_dict({"yaw_deg": 180, "point_m": [10, 20], "radius_m": 40})
    assert ins.yaw_rad == pytest.approx(-math.pi) and ins.point_m == (10.0, 20.0)
    assert instruction_from_dict(ins.to_dict()) == ins


@pytest.mark.parametrize("point,inside", [
    ((5, 5), True), ((0, 5), True), ((10, 10), True), ((11, 5), False), ((5, -0.1), False), ((15, 15), False),
    ((2, 8), False),  # in the notch of the L
])
def test_point_in_polygon(point, inside):
    l_shape = [(0, 0), (10, 0), (10, 10), (5, 10), (5, 5), (0, 5)]
    expected = inside and not (point[0] < 5 and point[1] > 5)
    assert point_in_polygon(point, l_shape) is expected
