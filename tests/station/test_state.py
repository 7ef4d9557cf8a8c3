import base64

import cv2
import numpy as np
import pytest

from uavpatrol.models.mixture import Mixture
from uavpatrol.runtime.messages import Command, Fault, FrameInfo, PredictionInfo, Status, Telemetry
from uavpatrol.station.frames import FrameComposer
from uavpatrol.station.protocol import FRAME_HEADER
from uavpatrol.station.state import FlightState, Track, chosen_direction


def telemetry(t, x=0.0, y=0.0, link_age_s=0.0):
    return Telemetry(time_s=t, x_m=x, y_m=y, altitude_m=60.0, yaw_rad=0.5, forward_mps=3.0, right_mps=4.0,
                     link_age_s=link_age_s)


def test_chosen_direction_is_the_straightest_candidate_or_the_heaviest_mean():
    two_roads = Mixture(np.array([0.5, 0.5, 0.0]), np.array([0.6, -0.2, 0.0]), 0.05)
    assert chosen_direction(two_roads) == pytest.approx(-0.19191919, abs=1e-6)
    flat = Mixture(np.array([0.25, 0.15, 0.6]), np.array([0.6, -0.2, 0.4]), 0.05)
    # the run above 0.3 around 0.4 covers grid points 67..72: midpoint (0.35354 + 0.45455) / 2
    assert chosen_direction(flat) == pytest.approx(0.40404040, abs=1e-6)
    # no grid point above 0.3 (the 0.5 peak falls between grid points): the heaviest mean
    nothing = Mixture(np.array([0.25, 0.25, 0.5]), np.array([0.9, -0.9, -0.50505]), 0.005)
    assert chosen_direction(nothing) == -0.50505


def test_track_grows_and_snapshot_decimates_keeping_the_ends():
    track = Track(capacity=4)
    for i in range(18_000):
        track.append(i * 0.5, -i * 0.25)
    assert track.size == 18_000
    snap = track.snapshot(6000)
    assert len(snap) == 6000
    assert snap[0] == [0.0, 0.0] and snap[-1] == [8999.5, -4499.75]
    assert Track().snapshot() == []


def test_flight_state_views_rates_latency_link_and_warnings():
    flight = FlightState(position_uncertainty_m=7.5)
    view = flight.on_message(telemetry(1.0, 10.0, 20.0, link_age_s=0.1))
    assert view["type"] == "telemetry" and view["ground_speed_mps"] == 5.0 and view["uncertainty_m"] == 7.5
    assert view["link"] == "ok"
    assert flight.on_message(telemetry(1.1, link_age_s=0.5))["link"] == "late"
    assert flight.on_message(telemetry(1.2, link_age_s=2.0))["link"] == "lost"
    for i in range(21):  # 10 Hz frames for 2 s
        assert flight.on_message(FrameInfo(time_s=2.0 + i * 0.1, index=i, capture_time_s=2.0 + i * 0.1,
                                           width_px=400, height_px=225, age_s=0.0)) is None
    assert flight.frame_rate_hz == pytest.approx(10.0)
    pred = flight.on_message(PredictionInfo(time_s=4.02, frame_index=20, weights=(0.5, 0.5), means=(0.6, -0.2),
                                            sigma=0.05, translation=0.25, latency_ms=6.0))
    assert pred["direction"] == pytest.approx(-0.19191919, abs=1e-6)
    assert len(pred["candidates"]) == 2
    cmd = flight.on_message(Command(time_s=4.035, forward_mps=5.0, right_mps=0.5, yaw_rate_rps=-0.1,
                                    source="policy", frame_index=20))
    assert cmd["source"] == "policy"
    assert flight.control_latency_ms == pytest.approx(35.0)
    flight.on_message(Command(time_s=4.135, forward_mps=5.0, right_mps=0.5, yaw_rate_rps=-0.1,
                              source="hold", frame_index=20))   # a later tick, no new frame
    assert flight.control_latency_ms == pytest.approx(35.0)
    status = flight.on_message(Status(time_s=5.0, state="flying", instruction="#1 left"))
    assert status["instruction"] == "#1 left"
    warning = flight.on_message(Fault(time_s=5.5, fault="stale_frame", severity="warning", detail="no frame 0.4 s"))
    assert warning == {"type": "warning", "time_s": 5.5, "fault": "stale_frame", "severity": "warning",
                       "detail": "no frame 0.4 s"}
    snap = flight.snapshot()
    assert snap["track"] == [[10.0, 20.0], [0.0, 0.0], [0.0, 0.0]]
    assert snap["history"] == [[4.02, -0.1919, 0.25]]
    assert len(snap["warnings"]) == 1 and snap["status"]["state"] == "flying"


def _jpeg(value=90):
    ok, data = cv2.imencode(".jpg", np.full((225, 400, 3), value, np.uint8))
    return data.tobytes()


def _prediction(index):
    return {"frame_index": index, "weights": [1.0], "means": [0.0], "sigma": 0.05, "translation": 0.5,
            "direction": 0.0}


def test_frame_composer_pairs_frames_with_their_prediction_and_skips_old_ones():
    comp = FrameComposer()
    comp.add_frame(1, 0.1, _jpeg())
    assert comp.take_ready() is None               # its prediction is not in yet
    comp.add_frame(2, 0.2, _jpeg())
    comp.add_prediction(_prediction(2))
    job = comp.take_ready()
    assert (job.index, job.prediction["frame_index"]) == (2, 2)
    assert comp.dropped == 1                       # frame 1 was older: skipped
    assert comp.take_ready() is None
    comp.add_frame(3, 0.3, _jpeg())
    comp.add_prediction(_prediction(4))            # frame 3's prediction will never come
    job3 = comp.take_ready()
    assert job3.index == 3 and job3.prediction is None
    data = comp.compose(job)
    magic, index, time_s = FRAME_HEADER.unpack(data[:16])
    assert (magic, index, time_s) == (b"UPF1", 2, 0.2)
    image = cv2.imdecode(np.frombuffer(data[16:], np.uint8), cv2.IMREAD_COLOR)
    assert image.shape == (225, 400, 3)
    # The straight-ahead chosen line is yellow (BGR 0, 255, 255) in the column above the origin.
    column = image[120:200, 198:202].reshape(-1, 3).astype(int)
    assert (np.abs(column - [0, 255, 255]).sum(axis=1) < 90).sum() > 100
    # The cyan translation tick sits at column_from_translation(0.5, 400) = 299.5 -> 300.
    assert np.abs(image[218, 300].astype(int) - [255, 255, 0]).sum() < 90
    plain = cv2.imdecode(np.frombuffer(comp.compose(job3)[16:], np.uint8), cv2.IMREAD_COLOR)
    assert np.abs(plain.astype(int) - 90).max() < 10   # no overlay without a prediction


def test_frame_composer_refuses_garbage_previews():
    comp = FrameComposer()
    comp.add_frame(1, 0.1, b"not a jpeg")
    comp.add_prediction(_prediction(1))
    with pytest.raises(ValueError, match="not a decodable image"):
        comp.compose(comp.take_ready())


def test_preview_base64_round_trip_is_what_the_hub_decodes():
    jpeg = _jpeg()
    info = FrameInfo(time_s=0.1, index=1, capture_time_s=0.1, width_px=400, height_px=225, age_s=0.0,
                     jpeg_base64=base64.b64encode(jpeg).decode())
    assert base64.b64decode(info.jpeg_base64, validate=True) == jpeg
