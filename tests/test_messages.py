import json
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from uavpatrol.messages import (
    MESSAGE_TYPES, MESSAGES_VERSION, Command, Fault, FrameInfo, InstructionProgress, MessageError, Operator,
    PredictionInfo, Status, Telemetry, decode_message,
)

SAMPLES = [
    Telemetry(time_s=1.5, x_m=3.0, y_m=-4.0, altitude_m=60.0, yaw_rad=0.5, forward_mps=5.0, right_mps=-0.5,
              lat_deg=22.3, lon_deg=114.2, battery_percent=87.0, mode="OFFBOARD", armed=True),
    FrameInfo(time_s=2.0, index=7, capture_time_s=1.95, width_px=640, height_px=360, age_s=0.05),
    PredictionInfo(time_s=2.0, frame_index=7, weights=(0.2, 0.3, 0.5), means=(-0.5, 0.0, 0.5), sigma=0.05,
                   translation=-0.25, latency_ms=4.0),
    Command(time_s=2.0, forward_mps=4.0, right_mps=0.5, yaw_rate_rps=-0.2, source="policy", frame_index=7),
    Status(time_s=3.0, state="flying", controller_state="follow", instruction="left", ticks=30),
    Fault(time_s=3.0, fault="stale_frame", severity="warning", detail="no frame for 0.31 s"),
    Operator(action="stop"),
    Command(time_s=2.1, forward_mps=3.0, right_mps=0.0, yaw_rate_rps=0.4, source="policy", frame_index=8,
            chosen_direction=0.5454545, instruction_id=3),
    InstructionProgress(time_s=4.0, instruction_id=3, status="active", label="#2 left"),
]


@pytest.mark.parametrize("message", SAMPLES, ids=lambda m: m.kind)
def test_round_trip_is_exact(message):
    assert decode_message(message.to_json()) == message
    assert type(message).from_json(message.to_json()) == message


def test_table_lists_every_kind_with_its_rate():
    assert {k: c.rate_hz for k, c in MESSAGE_TYPES.items()} == {
        "telemetry": 10.0, "frame": 10.0, "prediction": 10.0, "command": 10.0, "status": 1.0,
        "instruction": None, "fault": None, "operator": None,
    }


@pytest.mark.parametrize("patch, needle", [
    ({"forward_mps": 1e9}, "forward_mps"),
    ({"forward_mps": "fast"}, "must be a number"),
    ({"forward_mps": True}, "must be a number"),
    ({"source": "autopilot"}, "source"),
    ({"frame_index": 1.5}, "integer"),
    ({"extra": 1}, "unknown field"),
    ({"kind": "nonsense"}, "unknown message kind"),
])
def test_refuses_bad_fields(patch, needle):
    d = json.loads(SAMPLES[3].to_json())
    d.update(patch)
    with pytest.raises(MessageError, match=needle):
        decode_message(json.dumps(d))


def test_refuses_missing_field_nan_and_oversize():
    d = json.loads(SAMPLES[3].to_json())
    del d["yaw_rate_rps"]
    with pytest.raises(MessageError, match="missing"):
        decode_message(json.dumps(d))
    with pytest.raises(MessageError, match="NaN"):
        decode_message(SAMPLES[3].to_json().replace('"right_mps":0.5', '"right_mps":NaN'))
    with pytest.raises(MessageError, match="exceeds"):
        decode_message(b" " * 1_000_001)
    with pytest.raises(MessageError, match="UTF-8"):
        decode_message(b"\xff\xfe{}")
    with pytest.raises(MessageError, match="sum to"):
        PredictionInfo(time_s=0, frame_index=0, weights=(0.0, 0.0), means=(0, 0), sigma=0.05, translation=0,
                       latency_ms=0)


def test_version_1_commands_decode_to_the_same_values_without_a_chosen_direction():
    assert MESSAGES_VERSION == 3
    v1 = ('{"time_s":2.0,"forward_mps":4.0,"right_mps":0.5,"yaw_rate_rps":-0.2,"source":"policy",'
          '"frame_index":7,"up_mps":0.0,"sent":true,"kind":"command"}')
    assert decode_message(v1) == SAMPLES[3]
    assert (SAMPLES[3].chosen_direction, SAMPLES[3].instruction_id) == (None, None)


@pytest.mark.parametrize("patch, needle", [
    ({"chosen_direction": 1.5}, "chosen_direction = 1.5 outside"),
    ({"chosen_direction": "left"}, "chosen_direction must be a number"),
    ({"instruction_id": 0}, "instruction_id = 0 outside"),
    ({"instruction_id": 2.0}, "instruction_id must be an integer"),
])
def test_refuses_bad_chosen_direction_and_instruction(patch, needle):
    d = {**json.loads(SAMPLES[7].to_json()), **patch}
    with pytest.raises(MessageError, match=needle):
        decode_message(json.dumps(d))


@pytest.mark.parametrize("patch, needle", [
    ({"status": "finished"}, "status = 'finished' not one of queued, active, done, missed, replaced, cancelled"),
    ({"instruction_id": -1}, "instruction_id = -1 outside"),
    ({"label": "x" * 201}, "label longer than 200"),
])
def test_refuses_bad_instruction_progress(patch, needle):
    d = {**json.loads(SAMPLES[8].to_json()), **patch}
    with pytest.raises(MessageError, match=needle):
        decode_message(json.dumps(d))


@settings(max_examples=300, deadline=None)
@given(st.one_of(st.binary(max_size=300), st.text(max_size=300)))
def test_decoder_fuzz_raises_only_message_error(data):
    try:
        decode_message(data)
    except MessageError:
        pass


json_values = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats(allow_nan=False) | st.text(max_size=10),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner, max_size=4),
    max_leaves=12,
)


@settings(max_examples=300, deadline=None)
@given(st.sampled_from(SAMPLES), st.dictionaries(st.text(max_size=12), json_values, max_size=3))
def test_structured_fuzz_decodes_to_valid_message_or_refuses(message, patch):
    d = json.loads(message.to_json())
    d.update(patch)
    try:
        decoded = decode_message(json.dumps(d))
    except MessageError:
        return
    for name, value in decoded.to_dict().items():
        if isinstance(value, float):
            assert math.isfinite(value)
    assert decode_message(decoded.to_json()) == decoded


def test_a_prediction_keeps_the_policys_own_weights():
    """The oracle's roads at a crossing are each certain (weight 1): the message keeps them so."""
    info = PredictionInfo(time_s=0, frame_index=0, weights=(1.0, 1.0, 1.0), means=(0.9, 0.0, -0.9), sigma=0.05,
                          translation=0, latency_ms=0)
    assert decode_message(info.to_json()).weights == (1.0, 1.0, 1.0)
