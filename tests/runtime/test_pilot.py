"""What a tick reports besides the command: the direction the controller chose, the
instruction that chose it, and what became of each instruction."""
import json
import math

import pytest

from uavpatrol.control.config import ControllerConfig
from uavpatrol.control.instructions import Instruction
from uavpatrol.messages import Operator, PredictionInfo, Telemetry
from uavpatrol.runtime.pilot import Pilot
from uavpatrol.runtime.watchdog import WatchdogConfig

# two roads ahead: straight on (candidate midpoint 1e-16) and 54 deg left (grid midpoint 59/99)
TWO_ROADS = dict(weights=(0.5, 0.5), means=(0.0, 0.6), sigma=0.05, translation=0.0, latency_ms=1.0)
LEFT_ROAD = 59 / 99


def fly(pilot: Pilot, ticks: range, operator=None):
    """Tick ``pilot`` flying east along y = 0 at 4 m/s; ``operator``: tick -> messages."""
    out = []
    for i in ticks:
        now = 0.1 * i
        telemetry = Telemetry(time_s=now, x_m=4.0 * now, y_m=0.0, altitude_m=60.0, yaw_rad=0.0, forward_mps=4.0,
                              right_mps=0.0, link_age_s=0.05)
        prediction = PredictionInfo(time_s=now, frame_index=i, **TWO_ROADS)
        out.append((i, pilot.tick(now, telemetry, now, i, prediction, (operator or {}).get(i, [])), pilot.instruction))
    return out


def progress(results):
    return [(i, p.instruction_id, p.status, p.label) for i, r, _ in results for p in r.instructions]


def test_a_map_instruction_is_queued_steers_in_its_zone_and_is_missed_beyond_it():
    left = Instruction(turn_rad=math.pi / 2, point_m=(20.0, 0.0), radius_m=10.0, label="#1 left")
    # the branch taken as soon as it is seen (turn_at_point off), so it steers the whole zone
    results = fly(Pilot(ControllerConfig(turn_at_point=False), WatchdogConfig(), 0.1, instructions=[left]), range(120))
    # zone entered at x = 10 m (tick 25); left 10 m radius + 15 m exit margin past the point (tick 113)
    assert progress(results) == [(0, 1, "queued", "#1 left"), (25, 1, "active", "#1 left"),
                                 (113, 1, "missed", "#1 left")]
    for i, result, label in results:
        command = result.command
        assert command.source == "policy"
        if 25 <= i < 113:
            assert command.chosen_direction == pytest.approx(LEFT_ROAD, abs=1e-12)
            assert (command.instruction_id, label) == (1, "#1 left")
        else:   # no instruction steering: the straightest road
            assert abs(command.chosen_direction) < 1e-12
            assert (command.instruction_id, label) == (None, None)


def test_operator_instructions_are_cancelled_by_a_clear_and_ids_are_never_reused():
    def instruction(turn_deg, label=""):
        return [Operator(action="instruction", instruction=json.dumps({"turn_deg": turn_deg, "label": label}))]

    operator = {3: instruction(90, "left at the next crossing"), 6: [Operator(action="instruction")],
                8: instruction(90)}
    results = fly(Pilot(ControllerConfig(), WatchdogConfig(), 0.1), range(10), operator)
    assert progress(results) == [
        (3, 1, "queued", "left at the next crossing"), (3, 1, "active", "left at the next crossing"),
        (6, 1, "cancelled", "left at the next crossing"),
        (8, 2, "queued", "turn +90 deg at junction 1"), (8, 2, "active", "turn +90 deg at junction 1")]
    chosen = [round(r.command.chosen_direction, 6) for _, r, _ in results]
    assert chosen == [0.0] * 3 + [round(LEFT_ROAD, 6)] * 3 + [0.0] * 2 + [round(LEFT_ROAD, 6)] * 2
    assert [r.command.instruction_id for _, r, _ in results] == [None] * 3 + [1] * 3 + [None] * 2 + [2] * 2


def test_a_stopped_pilot_chooses_nothing_and_keeps_its_instruction():
    operator = {2: [Operator(action="instruction", instruction=json.dumps({"turn_deg": 90}))],
                4: [Operator(action="stop")]}
    results = fly(Pilot(ControllerConfig(), WatchdogConfig(), 0.1), range(6), operator)
    stopped = [r.command for i, r, _ in results if i >= 4]
    assert [(c.source, c.chosen_direction, c.instruction_id) for c in stopped] == [("stop", None, None)] * 2
    assert results[-1][2] == "turn +90 deg at junction 1"   # still the operator's instruction


def test_after_a_hold_outside_the_controller_the_speed_ramps_up_from_rest():
    pilot = Pilot(ControllerConfig(), WatchdogConfig(), 0.1)
    flying = fly(pilot, range(60))
    cruise = flying[-1][1].command.forward_mps
    assert cruise > 3.0
    # two ticks without telemetry (the link is silent): the drone is held ...
    for i in (60, 61):
        prediction = PredictionInfo(time_s=0.1 * i, frame_index=i, **TWO_ROADS)
        assert pilot.tick(0.1 * i, None, 0.1 * i, i, prediction).command.source == "hold"
    # ... so the first command after it is one acceleration step from rest (3 m/s^2 x 0.1 s),
    # not the cruise speed asked for before the hold
    (_, after, _), = fly(pilot, range(62, 63))
    assert after.command.source == "policy"
    assert after.command.forward_mps == pytest.approx(0.3)
