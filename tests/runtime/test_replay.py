import json
import math

import pytest

from uavpatrol.control.config import ControllerConfig
from uavpatrol.errors import UserError
from uavpatrol.runtime.flightlog import flight_header
from uavpatrol.runtime.flightlog import FlightLogWriter, read_flight_log
from uavpatrol.messages import FrameInfo, Operator, PredictionInfo, Telemetry
from uavpatrol.runtime.pilot import Pilot
from uavpatrol.runtime.replay import replay_log, replay_messages
from uavpatrol.runtime.watchdog import WatchdogConfig


def synthetic_flight(pilot: Pilot, ticks: int = 80):
    """What the loop would publish: per tick operator, frame, prediction, telemetry, command.
    Frames stop at ticks 50-59 (stale: hold); the operator stops at 20 and resumes at 30."""
    messages = []
    for i in range(ticks):
        now = 0.1 * i
        operator = [Operator(action="stop", time_s=now)] if i == 20 else (
            [Operator(action="resume", time_s=now)] if i == 30 else [])
        messages += operator
        frame = None
        if not 50 <= i < 60:
            frame = FrameInfo(time_s=now, index=i, capture_time_s=max(0.0, now - 0.02), width_px=400, height_px=225, age_s=0.02)
            prediction = PredictionInfo(time_s=now, frame_index=i, weights=(1.0,), means=(0.3 * math.sin(i / 7),),
                                        sigma=0.05, translation=0.1, latency_ms=1.0)
            messages += [frame, prediction]
        latest_frame = next(m for m in reversed(messages) if isinstance(m, FrameInfo))
        latest_prediction = next(m for m in reversed(messages) if isinstance(m, PredictionInfo))
        telemetry = Telemetry(time_s=now, x_m=4.0 * now, y_m=0.0, altitude_m=60.0, yaw_rad=0.0, forward_mps=4.0,
                              right_mps=0.0, battery_percent=90.0, link_age_s=0.05)
        messages.append(telemetry)
        result = pilot.tick(now, telemetry, latest_frame.capture_time_s, latest_frame.index, latest_prediction,
                            operator)
        messages.append(result.command)
    return messages


def header():
    return flight_header("test", ControllerConfig(), WatchdogConfig(), 0.1, (0.0, 0.0), ())


def test_replay_gives_the_same_commands_and_sees_a_changed_controller(tmp_path):
    messages = synthetic_flight(Pilot(ControllerConfig(), WatchdogConfig(), 0.1))
    sources = [m.source for m in messages if m.kind == "command"]
    assert sources[1:20] == ["policy"] * 19 and set(sources[20:30]) == {"stop"}
    assert set(sources[53:60]) == {"hold"} and sources[-1] == "policy"
    path = tmp_path / "flight.jsonl"
    writer = FlightLogWriter(path, header())
    for m in messages:
        writer.write(m)
    writer.close()
    result = replay_log(path)
    assert result.commands == 80 and result.identical
    slower = replay_messages(header(), messages, ControllerConfig(cruise_speed_mps=5.0))
    assert len(slower.diffs) > 30 and slower.diffs[0].replayed.forward_mps < slower.diffs[0].logged.forward_mps


def test_flight_log_reader_skips_a_torn_last_line_and_names_bad_ones(tmp_path):
    path = tmp_path / "flight.jsonl"
    writer = FlightLogWriter(path, header())
    writer.write(Operator(action="stop"))
    writer.close()
    with path.open("a") as f:
        f.write('{"kind": "comm')
    head, messages = read_flight_log(path)
    assert head["link"] == "test" and [m.kind for m in messages] == ["operator"]
    path.write_text(json.dumps({"log": "uavpatrol-flight", "version": 1}) + "\n" + '{"kind": "nope"}\n{}\n')
    with pytest.raises(UserError, match=":2: unknown message kind"):
        read_flight_log(path)
    path.write_text('{"log": "something else"}\n')
    with pytest.raises(UserError, match="not a uavpatrol flight log of version 1, 2"):
        read_flight_log(path)


def test_a_version_1_log_reads_and_replays_to_the_same_commands(tmp_path):
    messages = synthetic_flight(Pilot(ControllerConfig(), WatchdogConfig(), 0.1))
    lines = [json.dumps({"log": "uavpatrol-flight", "version": 1, **header()})]
    chosen = []
    for m in messages:   # what version 1 wrote: no chosen direction, no instruction id
        d = m.to_dict()
        if d["kind"] == "command":
            chosen.append(d.pop("chosen_direction"))
            assert d.pop("instruction_id") is None
        lines.append(json.dumps(d))
    # the controller chose on each of the 62 policy ticks (not while stopped or holding)
    sources = [m.source for m in messages if m.kind == "command"]
    assert [c is not None for c in chosen] == [s == "policy" for s in sources] and sources.count("policy") == 62
    path = tmp_path / "v1.jsonl"
    path.write_text("\n".join(lines) + "\n")
    head, logged = read_flight_log(path)
    assert head["version"] == 1 and len(logged) == len(messages)
    assert all(m.chosen_direction is None for m in logged if m.kind == "command")
    result = replay_log(path)
    assert result.commands == 80 and result.identical


def test_replay_command_line_says_identical_and_lists_what_a_changed_controller_would_do(tmp_path, capsys):
    from uavpatrol.cli.main import main

    path = tmp_path / "flight.jsonl"
    writer = FlightLogWriter(path, header())
    for m in synthetic_flight(Pilot(ControllerConfig(), WatchdogConfig(), 0.1)):
        writer.write(m)
    writer.close()
    assert main(["replay", str(path)]) == 0
    assert capsys.readouterr().out == "80 commands replayed: identical to the log\n"

    slower = tmp_path / "slower.json"
    slower.write_text('{"cruise_speed_mps": 5.0}')
    assert main(["replay", str(path), "--controller", str(slower), "--show", "2"]) == 0
    out = capsys.readouterr().out.splitlines()
    expected = len(replay_messages(header(), read_flight_log(path)[1], ControllerConfig(cruise_speed_mps=5.0)).diffs)
    assert out[0] == f"80 commands replayed: {expected} differ (changed controller)"
    assert len(out) == 5 and out[-1] == f"... and {expected - 2} more"

    # a log the pilot does not give back (here: one command edited) exits 1 and lists it
    lines = path.read_text().splitlines()
    k = next(i for i, line in enumerate(lines) if '"kind":"command"' in line and '"source":"policy"' in line)
    edited = json.loads(lines[k])
    edited["forward_mps"] = 9.5
    lines[k] = json.dumps(edited, separators=(",", ":"))
    path.write_text("\n".join(lines) + "\n")
    assert main(["replay", str(path)]) == 1
    out = capsys.readouterr().out.splitlines()
    assert out[0] == "80 commands replayed: 1 differ (the pilot no longer gives what was flown)"
    assert "  9.50 " in out[2] and len(out) == 3

    bad = tmp_path / "bad.json"
    bad.write_text('{"cruise_speed": 5.0}')
    assert main(["replay", str(path), "--controller", str(bad)]) == 2
    assert "unknown key(s) cruise_speed" in capsys.readouterr().err
