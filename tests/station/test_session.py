import json
import math

import numpy as np
import pytest

from uavpatrol.control.instructions import instruction_from_dict
from uavpatrol.runtime.bus import MessageBus
from uavpatrol.station.session import Mission


def place(mission, kind="left", x=10.0, y=20.0, radius=40.0, yaw=None):
    msg = {"type": "instruction_place", "kind": kind, "x_m": x, "y_m": y, "radius_m": radius}
    if yaw is not None:
        msg["yaw_deg"] = yaw
    return mission.handle(msg)


def sent(bus):
    return [(m.action, None if m.instruction is None else json.loads(m.instruction)) for m in bus.take_operator()]


def test_instructions_before_a_flight_are_kept_and_not_sent():
    mission = Mission()
    changes = []
    mission.on_change = changes.append
    assert place(mission) == (True, "instruction #1 left placed at (10, 20) m")
    assert place(mission, "heading", 5, 6, 30, yaw=135) == (True, "instruction #2 heading 135 deg placed at (5, 6) m")
    assert mission.handle({"type": "instruction_move", "id": 1, "x_m": 11.0, "y_m": 21.0})[0]
    assert mission.handle({"type": "instruction_delete", "id": 7}) == (False, "there is no instruction #7")
    views = mission.instruction_views()
    assert [(v["id"], v["x_m"], v["kind"], v["status"]) for v in views] == [(1, 11.0, "left", "pending"),
                                                                           (2, 5.0, "heading", "pending")]
    assert changes == ["instructions"] * 3
    assert mission.handle({"type": "button", "name": "stop"}) == (False, "no flight is running; start a patrol first")


def test_a_map_instruction_reaches_the_runtime_as_the_controllers_instruction():
    bus = MessageBus()
    mission = Mission(bus=bus)
    place(mission, "right", 100.0, -50.0, 60.0)
    [(action, entry)] = sent(bus)
    assert action == "instruction"
    ins = instruction_from_dict(entry)
    assert ins.turn_rad == pytest.approx(-math.pi / 2) and ins.point_m == (100.0, -50.0) and ins.radius_m == 60.0
    assert ins.label == "#1 right"
    place(mission, "heading", 0.0, 0.0, 30.0, yaw=90)
    heading = instruction_from_dict(sent(bus)[0][1])
    assert heading.yaw_rad == pytest.approx(math.pi / 2) and heading.turn_rad is None


def test_moving_or_deleting_during_a_flight_resends_the_open_instructions():
    bus = MessageBus()
    mission = Mission(bus=bus)
    for k in range(3):
        place(mission, "left", 10.0 * k, 0.0)
    sent(bus)
    mission.mark(1, "done")
    assert mission.handle({"type": "instruction_move", "id": 1, "x_m": 0, "y_m": 0}) == (
        False, "instruction #1 left was already carried out")
    assert mission.handle({"type": "instruction_move", "id": 3, "x_m": 99.0, "y_m": 9.0})[0]
    resent = sent(bus)
    assert resent[0] == ("instruction", None)                  # clear the runtime's queue first
    assert [e["label"] for _, e in resent[1:]] == ["#2 left", "#3 left"]
    assert resent[2][1]["point_m"] == [99.0, 9.0]
    assert mission.handle({"type": "instruction_delete", "id": 2}) == (True, "instruction #2 left deleted")
    assert [e and e["label"] for _, e in sent(bus)] == [None, "#3 left"]


def test_buttons_and_phrases_become_operator_messages():
    bus = MessageBus()
    mission = Mission(bus=bus)
    assert mission.handle({"type": "button", "name": "stop"}) == (True, "stop: holding position")
    assert mission.handle({"type": "button", "name": "resume"}) == (True, "resuming the patrol")
    assert mission.handle({"type": "button", "name": "return_home"}) == (True, "returning home")
    assert mission.handle({"type": "button", "name": "left"}) == (True, "left at the next crossing")
    messages = sent(bus)
    assert [a for a, _ in messages] == ["stop", "resume", "return", "instruction"]
    assert messages[3][1]["turn_deg"] == pytest.approx(90.0)
    ok, text = mission.handle({"type": "phrase", "text": "Take the second right, please"})
    assert ok and text.startswith("understood: ")
    [(action, entry)] = sent(bus)
    assert action == "instruction" and entry["turn_deg"] == pytest.approx(-90.0) and entry["ordinal"] == 2
    assert mission.handle({"type": "phrase", "text": "come back home"}) == (True, "understood: returning home")
    assert sent(bus) == [("return", None)]
    ok, text = mission.handle({"type": "phrase", "text": "do a barrel roll"})
    assert not ok and "do a barrel roll" in text
    assert sent(bus) == []


def test_patrol_control_without_a_simulator():
    mission = Mission(bus=MessageBus())
    assert mission.handle({"type": "patrol_start", "world": 0, "model": "oracle", "altitude_m": 60.0}) == (
        False, "this station follows an external flight; it cannot start a patrol")
    assert mission.handle({"type": "patrol_stop"}) == (False, "no patrol is running")
    assert mission.session_view() == {"running": False, "external": True}


def test_runtime_instruction_progress_moves_the_marker_it_names():
    mission = Mission(bus=MessageBus())
    place(mission, "left", 10.0, 0.0)
    place(mission, "right", 50.0, 0.0)
    changes = []
    mission.on_change = changes.append
    for label, status in [("#2 right", "queued"), ("#2 right", "active"), ("left at the next crossing", "done"),
                          ("#1 left", "cancelled"), ("#1 left", "replaced")]:
        mission.instruction_progress(label, status)
    assert [(v["label"], v["status"]) for v in mission.instruction_views()] == [("#1 left", "missed"),
                                                                               ("#2 right", "active")]
    mission.instruction_progress("#2 right", "done")
    assert mission.instruction_views()[1]["status"] == "done"
    assert changes == ["instructions"] * 3


class RoutePatrol:
    """What a started patrol over a road file shows the mission: its bus and its planned route."""

    def __init__(self):
        self.bus, self.map, self.running = MessageBus(), None, True

    def stop(self):
        self.running = False

    def describe(self):
        return {"title": "grid", "route": {"line": [[0.0, 0.0], [0.0, 400.0]], "length_m": 400.0, "instructions": [
            {"x_m": 0.0, "y_m": 200.0, "radius_m": None, "yaw_deg": 180.0, "label": "left at (0, 200)"},
            {"x_m": 0.0, "y_m": 300.0, "radius_m": None, "yaw_deg": 0.0, "label": "right at (0, 300)"}]}}


def test_runtime_progress_of_a_planned_routes_instructions_reaches_the_page_with_the_session():
    mission = Mission(patrol_starter=lambda **kwargs: RoutePatrol(), worlds=("grid.geojson",), models=("oracle",))
    assert mission.handle({"type": "patrol_start", "world": "grid.geojson", "model": "oracle", "altitude_m": 60.0})[0]
    changes = []
    mission.on_change = changes.append

    def statuses():
        return [ins["status"] for ins in mission.session_view()["route"]["instructions"]]

    assert statuses() == ["pending", "pending"]
    for label, status in [("left at (0, 200)", "queued"), ("left at (0, 200)", "active"), ("left at (0, 200)", "active"),
                          ("somewhere else", "done")]:
        mission.instruction_progress(label, status)
    assert statuses() == ["active", "pending"] and changes == ["session"]
    mission.instruction_progress("left at (0, 200)", "done")
    mission.instruction_progress("right at (0, 300)", "replaced")
    assert statuses() == ["done", "missed"] and changes == ["session"] * 3
    # a new patrol starts with every route instruction pending again
    assert mission.handle({"type": "patrol_stop"}) == (True, "patrol stopped")
    assert mission.handle({"type": "patrol_start", "world": "grid.geojson", "model": "oracle", "altitude_m": 60.0})[0]
    assert statuses() == ["pending", "pending"]


def test_a_marker_beside_a_sharp_corner_is_snapped_onto_the_corner():
    from uavpatrol.sim.roads import Road, RoadNetwork
    from uavpatrol.station.maps import MapView

    nodes = {0: (0.0, 0.0), 1: (100.0, 0.0), 2: (100.0, 100.0)}  # one road east, then north: an L at node 1
    roads = RoadNetwork(nodes, [Road(0, 0, 1, np.array([nodes[0], nodes[1]]), 6.0),
                                Road(1, 1, 2, np.array([nodes[1], nodes[2]]), 6.0)])
    mission = Mission(map_view=MapView(roads=roads))
    assert place(mission, "left", 97.0, -4.0) == (
        True, "instruction #1 left placed at (100, 0) m (snapped 5 m onto corner 1)")


def test_a_marker_near_a_junction_of_the_worlds_map_is_snapped_onto_it_and_one_off_every_junction_warned_about():
    from uavpatrol.sim.roads import Road, RoadNetwork
    from uavpatrol.station.maps import MapView

    nodes = {0: (0.0, 0.0), 1: (100.0, 0.0), 2: (-100.0, 0.0), 3: (0.0, 100.0)}  # a T-junction at the origin
    roads = RoadNetwork(nodes, [Road(i, 0, i, np.array([nodes[0], nodes[i]]), 8.0) for i in (1, 2, 3)])
    mission = Mission(map_view=MapView(roads=roads))
    # 5 m off: a click beside the junction, put onto it
    assert place(mission, "left", 3.0, 4.0) == (True, "instruction #1 left placed at (0, 0) m (snapped 5 m onto junction 0)")
    assert (mission.instruction_views()[0]["x_m"], mission.instruction_views()[0]["y_m"]) == (0.0, 0.0)
    assert place(mission, "right", 20.0, 15.0) == (
        True, "instruction #2 right placed at (20, 15) m; warning: instruction #2 right at (20, 15) m lies 25 m "
              "from the nearest junction or sharp corner (node 0 at (0, 0) m); its turn waits for its point and "
              "then follows the line through it, so place the point on the junction or corner")
    assert mission.instruction_views()[1]["x_m"] == 20.0  # 25 m off: left where it was put
    ok, text = mission.handle({"type": "instruction_move", "id": 2, "x_m": 0.0, "y_m": -6.0})
    assert ok and text == "instruction #2 right moved to (0, 0) m (snapped 6 m onto junction 0)"
    ok, text = mission.handle({"type": "instruction_move", "id": 2, "x_m": 0.0, "y_m": 0.0})
    assert ok and text == "instruction #2 right moved to (0, 0) m"  # on it: nothing to say
    # a map image with no road network says nothing
    assert place(Mission(map_view=MapView()), "left", 500.0, 500.0) == (True, "instruction #1 left placed at (500, 500) m")
