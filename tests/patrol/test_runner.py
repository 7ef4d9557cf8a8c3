"""Short closed-loop patrols through the real simulator env on a small T-junction world."""

import math

import numpy as np
import pytest

from uavpatrol.control.config import ControllerConfig
from uavpatrol.control.instructions import Instruction
from uavpatrol.policy.oracle import OraclePolicy
from uavpatrol.control.state_machine import PatrolEvent
from uavpatrol.patrol.route import Junction, Route
from uavpatrol.control.instruction_file import TimedInput, parse_instruction_entries
from uavpatrol.patrol.runner import PatrolConfig, run_patrol
from uavpatrol.policy.oracle import TruthPolicy
from uavpatrol.sim.env import EnvConfig, PatrolEnv
from uavpatrol.sim.ground import TiledGround
from uavpatrol.sim.ground_cover import build_ground_cover
from uavpatrol.sim.roads import Road, RoadNetwork
from uavpatrol.sim.tiles import TileDrawer
from uavpatrol.sim.world import DEFAULT_ORIGIN_LAT_LON, World

NORTH = math.pi / 2


@pytest.fixture(scope="module")
def world():
    """A 150 m road from the west into an X-junction at (150, 0), arms to the N, E and S."""
    nodes = {0: (0.0, 0.0), 1: (150.0, 0.0), 2: (300.0, 0.0), 3: (150.0, 150.0), 4: (150.0, -150.0)}
    roads = [Road(0, 0, 1, np.array([nodes[0], nodes[1]]), 8.0), Road(1, 1, 3, np.array([nodes[1], nodes[3]]), 8.0),
             Road(2, 1, 2, np.array([nodes[1], nodes[2]]), 8.0), Road(3, 1, 4, np.array([nodes[1], nodes[4]]), 8.0)]
    network = RoadNetwork(nodes, roads)
    ground = TiledGround(TileDrawer(network, build_ground_cover(network, 7), 7))
    return World("test-x", None, network, ground, DEFAULT_ORIGIN_LAT_LON)


LEFT_AT_X = Route(start_m=(20.0, 0.0), start_yaw_rad=0.0, start_arc_m=20.0, legs=((0, True), (1, True)),
                  end_m=(150.0, 120.0), length_m=250.0,
                  instructions=(Instruction(yaw_rad=NORTH, point_m=(150.0, 0.0), radius_m=40.0),),
                  junctions=(Junction(1, 130.0, 0),))


def fly(world, route, instructions, timed=(), max_time_s=60.0):
    env = PatrolEnv(world, EnvConfig(observation_order="bgr"))
    return run_patrol(env, route, TruthPolicy(OraclePolicy(world.roads)), ControllerConfig(), instructions,
                      list(timed), PatrolConfig(max_time_s=max_time_s), seed=3)


def test_oracle_completes_the_route_and_turns_left_at_the_junction(world):
    result = fly(world, LEFT_AT_X, list(LEFT_AT_X.instructions))
    report = result.report
    assert report["completed"] and report["end_reason"] == "route completed"
    assert (report["instructions_followed"], report["instructions_total"]) == (1, 1)
    assert report["instruction_outcomes"] == {"done": 1}
    assert report["direction_score"] > 0.95 and report["translation_score"] > 0.95
    assert report["off_road_s"] <= 1.0
    assert 200.0 < report["distance_m"] < 250.0
    assert 200 < report["frames"] < 450  # 235 m at up to 8 m/s, slowed at the junction
    last = result.rows[-1]
    assert math.dist((last["x_m"], last["y_m"]), LEFT_AT_X.end_m) <= 15.0
    notes = [n for _, n in result.notes]
    assert notes[:3] == ["instruction 1 queued: yaw 90 deg at (150, 0) m", "idle --start--> patrolling (runtime)",
                         "instruction 1 activated"]
    assert "instruction 1 done" in notes


def test_without_the_instruction_it_goes_straight_and_leaves_the_route(world):
    report = fly(world, LEFT_AT_X, [], max_time_s=45.0).report
    assert not report["completed"]
    assert report["instructions_followed"] == 0
    assert report["end_reason"] in ("left the route (over 60 m away)", "time limit (45 s)")
    assert report["direction_score"] > 0.9  # it patrols the road fine, just not the route


def test_timed_stop_and_resume_hold_the_drone(world):
    timed = [TimedInput(3.0, PatrolEvent.STOP, "stop"), TimedInput(6.0, PatrolEvent.RESUME, "resume")]
    result = fly(world, LEFT_AT_X, list(LEFT_AT_X.instructions), timed, max_time_s=8.0)
    paused = [r for r in result.rows if r["state"] == "paused"]
    assert [r["time_s"] for r in paused][0] == pytest.approx(3.0)
    assert len(paused) == 30 and all(r["forward_mps"] == 0.0 for r in paused)
    assert result.rows[-1]["state"] == "patrolling"


def test_instruction_file_entries():
    before, during = parse_instruction_entries({"instructions": [
        {"point_m": [150, 0], "yaw_deg": 90, "radius_m": 40},
        {"time_s": 12, "button": "stop"},
        {"time_s": 5, "phrase": "turn left at the next crossing"},
        {"time_s": 7, "turn_deg": -90},
    ]})
    assert before == [Instruction(yaw_rad=NORTH, point_m=(150.0, 0.0), radius_m=40.0)]
    assert [(t.time_s, t.text) for t in during] == [(5.0, "turn left at the next crossing"), (7.0, "instruction"),
                                                    (12.0, "stop")]
    assert during[0].value.turn_rad == pytest.approx(NORTH) and during[2].value is PatrolEvent.STOP
    before, during = parse_instruction_entries([{"turn_deg": 90}])  # no point, no time: from the start
    assert before == [] and [(t.time_s, t.value.turn_rad) for t in during] == [(0.0, pytest.approx(NORTH))]
    for bad, message in [([{"time_s": 1, "phrase": "fly to the moon"}], "instruction entry 0: cannot understand"),
                         ([{"time_s": 1, "button": "up"}], "instruction entry 0: 'up' is not a valid Button"),
                         ([{"time_s": -1, "button": "stop"}], "instruction entry 0: time_s must be >= 0"),
                         ([{"time_s": 1, "button": "stop", "x": 1}], "instruction entry 0: unexpected key(s) x"),
                         ("nope", "instructions must be a JSON list")]:
        with pytest.raises(ValueError) as info:
            parse_instruction_entries(bad)
        assert str(info.value).startswith(message)


def test_a_patrol_writes_a_flight_log_that_replays_identically(world, tmp_path):
    """The patrol runs the flight's loop: its log replays through a fresh pilot command for command."""
    from uavpatrol.runtime.replay import replay_log

    env = PatrolEnv(world, EnvConfig(observation_order="bgr"))
    timed = [TimedInput(3.0, PatrolEvent.STOP, "stop"), TimedInput(4.0, PatrolEvent.RESUME, "resume")]
    result = run_patrol(env, LEFT_AT_X, TruthPolicy(OraclePolicy(world.roads)), ControllerConfig(),
                        list(LEFT_AT_X.instructions), timed, PatrolConfig(max_time_s=20.0), seed=3,
                        flight_log=tmp_path / "flight.jsonl")
    replayed = replay_log(tmp_path / "flight.jsonl")
    assert replayed.commands == len(result.rows) == 201
    assert replayed.identical
    sources = [r["mode"] for r in result.rows]
    assert sources.count("stop") == 10  # held by the pilot's operator stop from 3 s to 4 s
