"""The camera reader on real sources: an H.264 MP4 written by uavpatrol's own VideoWriter
(what `simulate observe` records) delivers its frames, and a stalled MJPEG stream whose
socket stays open is reported within seconds, not FFmpeg's ~30 s."""
import threading
import time

import cv2
import numpy as np

from uavpatrol.link.mjpeg_server import MjpegServer
from uavpatrol.link.video import READ_TIMEOUT_S, VideoSource
from uavpatrol.video import VideoWriter


def test_an_h264_file_delivers_its_frames(tmp_path):
    path = tmp_path / "recording.mp4"
    rng = np.random.default_rng(0)
    base = rng.integers(0, 255, (540, 960, 3), dtype=np.uint8)
    with VideoWriter(path, 960, 540, 30) as writer:
        for i in range(30):
            writer.write(np.roll(base, 8 * i, axis=1))
    frames = []
    source = VideoSource(str(path), frames.append).start()
    time.sleep(1.5)  # 30 fps, looped
    source.stop()
    assert len(frames) >= 30 and frames[0].shape == (540, 960, 3)  # 0 frames with fflags;nobuffer


def test_a_stalled_stream_is_reported_within_seconds():
    server = MjpegServer("127.0.0.1", 0).start()
    ok, jpeg = cv2.imencode(".jpg", np.zeros((120, 160, 3), np.uint8))
    stop = threading.Event()

    def publish():
        for _ in range(20):  # 2 s of video, then the sender stalls with the socket open
            server.publish(jpeg.tobytes())
            time.sleep(0.1)
        stop.wait()

    threading.Thread(target=publish, daemon=True).start()
    frames, errors = [], []
    source = VideoSource(server.url, lambda image: frames.append(time.monotonic()),
                         lambda detail: errors.append((time.monotonic(), detail))).start()
    try:
        deadline = time.monotonic() + 15.0
        while not errors and time.monotonic() < deadline:
            time.sleep(0.05)
        assert frames, "the stream delivered nothing"
        assert errors and errors[0][0] - frames[-1] <= READ_TIMEOUT_S + 1.5, (errors, frames[-1])
    finally:
        stop.set()
        source.stop()
        server.close()
