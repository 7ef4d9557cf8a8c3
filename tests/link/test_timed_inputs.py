"""An instructions file's timed entries in a real flight: the simulator over loopback,
``fly`` with a stop at 1 s and a resume at 2 s read from the file, each applied on the
first tick at or after its time, logged and replayed."""
import json

import pytest

from uavpatrol.policy.oracle import OraclePolicy
from uavpatrol.errors import UserError
from uavpatrol.link.sim import SimLink
from uavpatrol.runtime.bus import MessageBus
from uavpatrol.runtime.flight import FlightPlan, fly
from uavpatrol.runtime.operator_inputs import load_instructions
from uavpatrol.runtime.flightlog import read_flight_log
from uavpatrol.runtime.loop import LoopConfig
from uavpatrol.messages import Command, Operator
from uavpatrol.policy.oracle import TelemetryOraclePolicy
from uavpatrol.runtime.replay import replay_messages

from link_helpers import sim_server


def test_a_file_stop_at_1_s_and_resume_at_2_s_hold_the_drone_in_between(world, tmp_path):
    path = tmp_path / "inputs.json"
    path.write_text(json.dumps([{"time_s": 2.0, "phrase": "carry on"}, {"time_s": 1.0, "button": "stop"},
                                {"time_s": 2.5, "phrase": "turn left at the next crossing"}]))
    map_instructions, timed = load_instructions(path)
    assert map_instructions == [] and [t.time_s for t in timed] == [1.0, 2.0, 2.5]
    # neither a point nor a time: given from take-off on, as the instruction files always allowed
    path.with_name("at-once.json").write_text(json.dumps([{"turn_deg": -90, "label": "right at the next junction"},
                                                          {"point_m": [1, 2], "yaw_deg": 90}]))
    at_once, first = load_instructions(path.with_name("at-once.json"))
    assert [i.point_m for i in at_once] == [(1.0, 2.0)] and [(t.time_s, t.value.label) for t in first] == [
        (0.0, "right at the next junction")]
    bus = MessageBus()
    messages = bus.subscribe(maxlen=100_000)
    with sim_server(world) as server:
        link = SimLink("127.0.0.1", server.sim_server.port)
        plan = FlightPlan(timed=tuple(timed), loop=LoopConfig(duration_s=4.0, preview_every=0),
                          log_path=str(tmp_path / "flight.jsonl"))
        fly(link, TelemetryOraclePolicy(OraclePolicy(world.roads)), plan, bus)
    sent = messages.drain()
    operators = [m for m in sent if isinstance(m, Operator)]
    assert [m.action for m in operators] == ["stop", "resume", "instruction"]
    assert [round(m.time_s - at, 2) <= 0.1 for m, at in zip(operators, (1.0, 2.0, 2.5))] == [True] * 3
    assert all(m.time_s >= at for m, at in zip(operators, (1.0, 2.0, 2.5)))
    assert json.loads(operators[2].instruction)["turn_deg"] == pytest.approx(90.0)
    commands = [m for m in sent if isinstance(m, Command)]
    stop_s, resume_s = operators[0].time_s, operators[1].time_s
    held = [c for c in commands if stop_s < c.time_s < resume_s]
    assert {c.source for c in held} == {"stop"}  # the operator stop holds the drone
    assert all((c.forward_mps, c.right_mps, c.yaw_rate_rps) == (0.0, 0.0, 0.0) for c in held)
    assert any(c.source == "policy" for c in commands if c.time_s < stop_s)
    assert any(c.source == "policy" for c in commands if c.time_s > resume_s + 0.5)
    header, logged = read_flight_log(tmp_path / "flight.jsonl")
    assert [m.action for m in logged if isinstance(m, Operator)][:3] == ["stop", "resume", "instruction"]
    assert replay_messages(header, logged).identical


@pytest.mark.parametrize("entries,message", [
    ([{"time_s": 3, "phrase": "start the patrol"}], "starts the patrol itself on take-off"),
    ([{"time_s": 3, "phrase": "do a barrel roll"}], "entry 0"),
    ([{"time_s": -1, "button": "stop"}], "time_s must be >= 0"),
])
def test_an_input_a_flight_cannot_take_is_refused_naming_the_file(tmp_path, entries, message):
    path = tmp_path / "bad-inputs.json"
    path.write_text(json.dumps(entries))
    with pytest.raises(UserError, match=message) as info:
        load_instructions(path)
    assert "bad-inputs.json" in str(info.value)
