import base64

import cv2
import numpy as np
import pytest

from uavpatrol.messages import Command, Fault, FrameInfo, PredictionInfo, Status, Telemetry
from uavpatrol.station.frames import FrameComposer
from uavpatrol.station.protocol import FRAME_HEADER
from uavpatrol.station.state import FlightState, Track


def telemetry(t, x=0.0, y=0.0, link_age_s=0.0):
    return Telemetry(time_s=t, x_m=x, y_m=y, altitude_m=60.0, yaw_rad=0.5, forward_mps=3.0, right_mps=4.0,
                     link_age_s=link_age_s)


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
    assert pred["direction"] is None        # the controller has not chosen yet
    assert pred["candidates"] == pytest.approx([-0.19191919, 0.5959596], abs=1e-6)
    # an instruction picked the left road (0.596), not the straightest (-0.192)
    cmd = flight.on_message(Command(time_s=4.035, forward_mps=5.0, right_mps=0.5, yaw_rate_rps=0.6,
                                    source="policy", frame_index=20, chosen_direction=0.5959596, instruction_id=2))
    assert (cmd["source"], cmd["chosen_direction"], cmd["instruction_id"]) == ("policy", 0.5959596, 2)
    assert cmd["chart"] == [4.02, 0.596, 0.25]
    assert flight.prediction["direction"] == 0.5959596
    assert flight.control_latency_ms == pytest.approx(35.0)
    later = flight.on_message(Command(time_s=4.135, forward_mps=5.0, right_mps=0.5, yaw_rate_rps=-0.1,
                                      source="hold", frame_index=20))   # a later tick, no new frame
    assert later["chart"] is None and flight.prediction["direction"] == 0.5959596
    assert flight.control_latency_ms == pytest.approx(35.0)
    status = flight.on_message(Status(time_s=5.0, state="flying", instruction="#1 left"))
    assert status["instruction"] == "#1 left"
    warning = flight.on_message(Fault(time_s=5.5, fault="stale_frame", severity="warning", detail="no frame 0.4 s"))
    assert warning == {"type": "warning", "time_s": 5.5, "fault": "stale_frame", "severity": "warning",
                       "detail": "no frame 0.4 s"}
    snap = flight.snapshot()
    assert snap["track"] == [[10.0, 20.0], [0.0, 0.0], [0.0, 0.0]]
    assert snap["history"] == [[4.02, 0.596, 0.25]]
    assert len(snap["warnings"]) == 1 and snap["status"]["state"] == "flying"


def _jpeg(value=90):
    ok, data = cv2.imencode(".jpg", np.full((225, 400, 3), value, np.uint8))
    return data.tobytes()


def _prediction(index):
    return {"frame_index": index, "weights": [0.5, 0.5], "means": [0.0, 0.6], "sigma": 0.05, "translation": 0.5,
            "direction": None}


def yellow_pixels(image, direction):
    """How many pixels along the ray of ``direction`` from the fan's origin are yellow (BGR 0, 255, 255)."""
    from uavpatrol.evaluation.overlay import fan_geometry, point_along

    origin, r_min, r_max = fan_geometry(image.shape[1], image.shape[0])
    count = 0
    for r in np.linspace(r_min + 5, r_max - 5, 40):
        u, v = point_along(origin, direction, r)
        count += int(np.abs(image[v, u].astype(int) - [0, 255, 255]).sum() < 90)
    return count


def test_frame_composer_pairs_frames_with_their_prediction_and_choice_and_skips_old_ones():
    comp = FrameComposer()
    comp.add_frame(1, 0.1, _jpeg())
    comp.add_prediction(_prediction(1))
    assert comp.take_ready() is None               # the controller's choice is not in yet
    comp.add_frame(2, 0.2, _jpeg())
    comp.add_prediction(_prediction(2))
    comp.add_command(2, 0.5959596)                 # an instruction chose the left road
    comp.add_command(2, None)                      # a later hold answering frame 2 changes nothing
    job = comp.take_ready()
    assert (job.index, job.prediction["frame_index"], job.chosen_direction) == (2, 2, 0.5959596)
    assert comp.dropped == 1                       # frame 1 was older: skipped
    assert comp.take_ready() is None
    comp.add_frame(3, 0.3, _jpeg())
    comp.add_prediction(_prediction(3))
    comp.add_command(3, None)                      # the controller chose nothing (holding)
    job3 = comp.take_ready()
    comp.add_frame(4, 0.4, _jpeg())
    comp.add_command(5, 0.0)                       # frame 4's prediction and command will never come
    job4 = comp.take_ready()
    assert job4.index == 4 and job4.prediction is None and job4.chosen_direction is None
    data = comp.compose(job)
    magic, index, time_s = FRAME_HEADER.unpack(data[:16])
    assert (magic, index, time_s) == (b"UPF1", 2, 0.2)
    image = cv2.imdecode(np.frombuffer(data[16:], np.uint8), cv2.IMREAD_COLOR)
    assert image.shape == (225, 400, 3)
    # The overlay is drawn on the network's band, rows 12-111: its fan starts at the drone's
    # ground point (the centre row). The chosen line is yellow along the left road, the
    # straight candidate stays green.
    band = image[12:112]
    assert yellow_pixels(band, 0.5959596) >= 35 and yellow_pixels(band, 0.0) == 0
    # The cyan translation tick sits at column_from_translation(0.5, 400) = 299.5 -> 300.
    assert np.abs(band[93, 300].astype(int) - [255, 255, 0]).sum() < 90
    holding = cv2.imdecode(np.frombuffer(comp.compose(job3)[16:], np.uint8), cv2.IMREAD_COLOR)[12:112]
    assert yellow_pixels(holding, 0.5959596) == 0 and yellow_pixels(holding, 0.0) == 0   # nothing chosen
    plain = cv2.imdecode(np.frombuffer(comp.compose(job4)[16:], np.uint8), cv2.IMREAD_COLOR)
    assert np.abs(plain.astype(int) - 90).max() < 10   # no overlay without a prediction


def test_frame_composer_refuses_garbage_previews():
    comp = FrameComposer()
    comp.add_frame(1, 0.1, b"not a jpeg")
    comp.add_prediction(_prediction(1))
    comp.add_command(1, 0.0)
    with pytest.raises(ValueError, match="not a decodable image"):
        comp.compose(comp.take_ready())


def test_preview_base64_round_trip_is_what_the_hub_decodes():
    jpeg = _jpeg()
    info = FrameInfo(time_s=0.1, index=1, capture_time_s=0.1, width_px=400, height_px=225, age_s=0.0,
                     jpeg_base64=base64.b64encode(jpeg).decode())
    assert base64.b64decode(info.jpeg_base64, validate=True) == jpeg
