"""Camera video from any source OpenCV's FFmpeg backend opens, read in a background thread.

Sources: an RTSP / HTTP (MJPEG, e.g. the simulator's ``/video.mjpg``) / UDP URL
(``rtsp://``, ``http://``, ``udp://@:5600``), a camera device (``0`` or ``/dev/video0``),
or a video file (played at its own frame rate, looped). The reader hands every decoded
frame to a callback at once, so the runtime always sees the newest image; a source that
fails is reopened every :data:`REOPEN_DELAY_S` seconds until :meth:`VideoSource.stop`.

Streams are opened with FFmpeg's low-latency options (:data:`STREAM_OPTIONS`, or the
user's own ``OPENCV_FFMPEG_CAPTURE_OPTIONS``) and a read timeout of :data:`READ_TIMEOUT_S`,
so a stream that stalls with its socket open is reported and reopened within seconds
(FFmpeg's own default waits about 30 s). Files are opened without those options:
``fflags;nobuffer`` makes FFmpeg deliver no frame at all of an H.264 MP4.
"""

from __future__ import annotations

import os
import threading
import time
from pathlib import Path
from typing import Callable

import cv2
import numpy as np

from uavpatrol.errors import UserError

REOPEN_DELAY_S = 0.5
STREAM_OPTIONS = "fflags;nobuffer|flags;low_delay|rtsp_transport;tcp"
OPTIONS_VARIABLE = "OPENCV_FFMPEG_CAPTURE_OPTIONS"
"""OpenCV reads FFmpeg's options from this process-wide variable when a capture opens."""
READ_TIMEOUT_S = 2.0
OPEN_TIMEOUT_S = 5.0
_OPEN_LOCK = threading.Lock()


def describe_source(url: str) -> tuple[str | int, bool]:
    """``(what cv2.VideoCapture opens, whether it is a file to pace)`` for a --video value.

    UserError for a path that looks like a file but does not exist.
    """
    if url.isdigit():
        return int(url), False
    if "://" in url or url.startswith("/dev/"):
        return url, False
    path = Path(url)
    if not path.is_file():
        raise UserError(f"video source {url!r} is neither a URL (rtsp://, http://, udp://), a camera "
                        f"index, nor an existing file; give one of those to --video")
    return str(path), True


class VideoSource:
    """Reads ``url`` in a daemon thread and calls ``on_frame(image_bgr)`` for each frame.

    ``on_error(detail)`` is called once each time the source fails or cannot be opened.
    """

    def __init__(self, url: str, on_frame: Callable[[np.ndarray], None],
                 on_error: Callable[[str], None] = lambda detail: None):
        self.url = url
        self._target, self._is_file = describe_source(url)
        self._on_frame = on_frame
        self._on_error = on_error
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.frames_read = 0

    def start(self) -> "VideoSource":
        self._stream_options = os.environ.get(OPTIONS_VARIABLE, STREAM_OPTIONS)
        self._thread = threading.Thread(target=self._run, name=f"video {self.url}", daemon=True)
        self._thread.start()
        return self

    def stop(self, timeout_s: float = 2.0) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout_s)

    def _open(self):
        if isinstance(self._target, int):
            return cv2.VideoCapture(self._target)
        params = [] if self._is_file else [cv2.CAP_PROP_OPEN_TIMEOUT_MSEC, round(OPEN_TIMEOUT_S * 1000),
                                           cv2.CAP_PROP_READ_TIMEOUT_MSEC, round(READ_TIMEOUT_S * 1000)]
        with _OPEN_LOCK:  # the variable is shared by every capture this process opens
            saved = os.environ.get(OPTIONS_VARIABLE)
            if self._is_file:
                os.environ.pop(OPTIONS_VARIABLE, None)
            else:
                os.environ[OPTIONS_VARIABLE] = self._stream_options
            try:
                return cv2.VideoCapture(self._target, cv2.CAP_FFMPEG, params)
            finally:
                if saved is None:
                    os.environ.pop(OPTIONS_VARIABLE, None)
                else:
                    os.environ[OPTIONS_VARIABLE] = saved

    def _run(self) -> None:
        while not self._stop.is_set():
            capture = self._open()
            if not capture.isOpened():
                self._on_error(f"cannot open video {self.url}")
                self._stop.wait(REOPEN_DELAY_S)
                continue
            period = 1.0 / (capture.get(cv2.CAP_PROP_FPS) or 30.0) if self._is_file else 0.0
            next_time = time.monotonic()
            try:
                while not self._stop.is_set():
                    ok, image = capture.read()
                    if not ok:
                        if self._is_file and self.frames_read:
                            capture.set(cv2.CAP_PROP_POS_FRAMES, 0)
                            ok, image = capture.read()
                        if not ok:
                            self._on_error(f"video {self.url} stopped delivering frames")
                            break
                    if period:
                        next_time += period
                        self._stop.wait(max(0.0, next_time - time.monotonic()))
                    self.frames_read += 1
                    self._on_frame(image)
            finally:
                capture.release()
            self._stop.wait(REOPEN_DELAY_S)
