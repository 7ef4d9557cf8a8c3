import json
import math

import pytest
from hypothesis import given, settings, strategies as st

from uavpatrol.station.protocol import (
    FRAME_HEADER, MAX_CLIENT_MESSAGE_BYTES, PROTOCOL_VERSION, ProtocolError, encode_frame,
    parse_client_message, server_message,
)


def parse(obj):
    return parse_client_message(json.dumps(obj))


def test_a_valid_instruction_is_typed():
    msg = parse({"type": "instruction_place", "x_m": 12, "y_m": -3.5, "kind": "left", "radius_m": 40})
    assert msg == {"type": "instruction_place", "x_m": 12.0, "y_m": -3.5, "kind": "left", "radius_m": 40.0}
    assert isinstance(msg["x_m"], float)
    heading = parse({"type": "instruction_place", "x_m": 0, "y_m": 0, "kind": "heading", "radius_m": 40,
                     "yaw_deg": 90})
    assert heading["yaw_deg"] == 90.0


@pytest.mark.parametrize("obj, complaint", [
    ({"type": "instruction_place", "x_m": "1", "y_m": 0, "kind": "left", "radius_m": 40}, "x_m must be a number"),
    ({"type": "instruction_place", "x_m": True, "y_m": 0, "kind": "left", "radius_m": 40}, "x_m must be a number"),
    ({"type": "instruction_place", "x_m": 2e6, "y_m": 0, "kind": "left", "radius_m": 40}, "outside"),
    ({"type": "instruction_place", "x_m": 0, "y_m": 0, "kind": "left", "radius_m": 4}, "radius_m = 4 is outside 5..2000"),
    ({"type": "instruction_place", "x_m": 0, "y_m": 0, "kind": "up", "radius_m": 40}, "not one of"),
    ({"type": "instruction_place", "x_m": 0, "y_m": 0, "kind": "heading", "radius_m": 40}, "yaw_deg exactly"),
    ({"type": "instruction_place", "x_m": 0, "y_m": 0, "kind": "left", "radius_m": 40, "yaw_deg": 3}, "yaw_deg exactly"),
    ({"type": "instruction_place", "x_m": 0, "kind": "left", "radius_m": 40}, "needs the field 'y_m'"),
    ({"type": "instruction_move", "id": 1.5, "x_m": 0, "y_m": 0}, "whole number"),
    ({"type": "instruction_delete", "id": 0}, "outside 1.."),
    ({"type": "button", "name": "selfdestruct"}, "not one of left"),
    ({"type": "button", "name": "stop", "extra": 1}, "unknown fields: extra"),
    ({"type": "phrase", "text": "x" * 201}, "at most 200"),
    ({"type": "phrase", "text": "stop\u0000"}, "control characters"),
    ({"type": "patrol_start", "world": -1, "model": "oracle", "altitude_m": 60}, "seed -1 is outside"),
    ({"type": "patrol_start", "world": 3, "model": "oracle", "altitude_m": 500}, "altitude_m = 500 is outside"),
    ({"type": "patrol_start", "world": False, "model": "oracle", "altitude_m": 60}, "boolean"),
    ({"type": "launch_missiles"}, "unknown message type"),
    ([1, 2], "JSON object"),
])
def test_bad_messages_are_refused_with_the_reason(obj, complaint):
    with pytest.raises(ProtocolError, match=complaint):
        parse(obj)


def test_non_finite_syntax_and_size_are_refused():
    with pytest.raises(ProtocolError, match="outside"):
        parse_client_message('{"type": "ping", "t_ms": NaN}')
    with pytest.raises(ProtocolError, match="not valid JSON"):
        parse_client_message("{type: ping}")
    big = json.dumps({"type": "phrase", "text": "a" * (MAX_CLIENT_MESSAGE_BYTES + 1)})
    with pytest.raises(ProtocolError, match=f"larger than {MAX_CLIENT_MESSAGE_BYTES}"):
        parse_client_message(big)


def test_world_reference_seed_or_file():
    base = {"type": "patrol_start", "model": "oracle", "altitude_m": 60}
    assert parse({**base, "world": 7})["world"] == 7
    assert parse({**base, "world": "12"})["world"] == 12
    assert parse({**base, "world": "worlds/town.json"})["world"] == "worlds/town.json"


@settings(max_examples=300, deadline=None)
@given(st.recursive(st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=30),
                    lambda children: st.lists(children, max_size=4) | st.dictionaries(st.text(max_size=10), children,
                                                                                      max_size=5)))
def test_fuzzed_input_only_ever_gives_a_protocol_error(obj):
    try:
        raw = json.dumps(obj)
    except ValueError:
        return
    try:
        msg = parse_client_message(raw)
    except ProtocolError:
        return
    assert msg["type"] in ("resync", "patrol_stop")  # the only types with no required field


def test_server_messages_and_frames():
    text = server_message("telemetry", x_m=1.5, bad=math.nan, nested={"a": [math.inf, 2.0]})
    assert json.loads(text) == {"type": "telemetry", "v": PROTOCOL_VERSION, "x_m": 1.5, "bad": None,
                                "nested": {"a": [None, 2.0]}}
    frame = encode_frame(7, 1.25, b"\xff\xd8jpeg")
    assert FRAME_HEADER.size == 16
    assert FRAME_HEADER.unpack(frame[:16]) == (b"UPF1", 7, 1.25)
    assert frame[16:] == b"\xff\xd8jpeg"
