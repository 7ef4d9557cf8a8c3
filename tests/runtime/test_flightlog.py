import base64

from uavpatrol.runtime.flightlog import FlightLogWriter, read_flight_log
from uavpatrol.messages import FrameInfo

PREVIEW = base64.b64encode(b"\xff\xd8 a preview \xff\xd9").decode()


def frames(count, preview_every):
    return [FrameInfo(time_s=0.1 * i + 0.004 * (i % 3), index=i, capture_time_s=0.1 * i, width_px=640,
                      height_px=360, age_s=0.01, jpeg_base64=PREVIEW if i % preview_every == 0 else None)
            for i in range(count)]


def logged_previews(tmp_path, messages):
    writer = FlightLogWriter(tmp_path / "flight.jsonl", {"link": "test"})
    for m in messages:
        writer.write(m)
    writer.close()
    _, logged = read_flight_log(tmp_path / "flight.jsonl")
    assert [m.index for m in logged] == [m.index for m in messages]
    return [m.index for m in logged if m.jpeg_base64 is not None]


def test_log_keeps_two_previews_a_second_when_every_frame_has_one(tmp_path):
    assert logged_previews(tmp_path, frames(50, 1)) == list(range(0, 50, 5))


def test_log_keeps_every_preview_of_the_loops_default(tmp_path):
    assert logged_previews(tmp_path, frames(50, 5)) == list(range(0, 50, 5))
