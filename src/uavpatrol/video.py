"""Reading and writing video files (PyAV / FFmpeg). I/O edge: frames are BGR uint8 arrays."""

from __future__ import annotations

import os
from fractions import Fraction
from pathlib import Path

import av
import numpy as np

from uavpatrol.errors import UserError


class VideoWriter:
    """H.264 MP4 writer. Writes to a temporary file; :meth:`close` renames it into place,
    :meth:`abort` (or an exception inside ``with``) deletes it."""

    def __init__(self, path, width_px: int, height_px: int, fps: float, crf: int = 20,
                 preset: str = "veryfast", threads: int = 0):
        self.path = Path(path)
        self._tmp = self.path.with_name(f".{self.path.stem}.tmp-{os.getpid()}{self.path.suffix}")
        try:
            self._container = av.open(str(self._tmp), mode="w")
        except (OSError, av.error.FFmpegError) as exc:
            raise UserError(f"cannot write video {self.path}: {exc}; choose a writable output folder") from exc
        self._stream = self._container.add_stream("libx264", rate=Fraction(fps).limit_denominator(1001))
        self._stream.width, self._stream.height = int(width_px), int(height_px)
        self._stream.pix_fmt = "yuv420p"
        self._stream.options = {"crf": str(crf), "preset": preset}
        self._stream.thread_count = threads
        self.frames_written = 0

    def write(self, frame_bgr: np.ndarray) -> None:
        frame = av.VideoFrame.from_ndarray(np.ascontiguousarray(frame_bgr), format="bgr24")
        for packet in self._stream.encode(frame):
            self._container.mux(packet)
        self.frames_written += 1

    def close(self) -> Path:
        for packet in self._stream.encode():
            self._container.mux(packet)
        self._container.close()
        os.replace(self._tmp, self.path)
        return self.path

    def abort(self) -> None:
        try:
            self._container.close()
        finally:
            if self._tmp.exists():
                self._tmp.unlink()

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        if exc_type is None:
            self.close()
        else:
            self.abort()
        return False


def open_video(path):
    """Open a video for reading; UserError naming the file if it cannot be opened."""
    path = Path(path)
    if not path.is_file():
        raise UserError(f"video {path} does not exist; give the path of a video file")
    try:
        container = av.open(str(path))
        stream = container.streams.video[0]
    except (av.error.FFmpegError, IndexError, OSError) as exc:
        raise UserError(f"cannot read video {path}: it is not a video FFmpeg can decode ({exc})") from exc
    stream.thread_type = "AUTO"
    return container, stream


def read_frames(path, stop_on_error: bool = True):
    """Yield ``(index, frame_bgr)`` for each decodable frame of a video.

    A truncated or corrupt file ends the iteration at the last good frame and, if
    ``stop_on_error`` is false, swallows the error; otherwise raises UserError after
    yielding the good frames.
    """
    container, stream = open_video(path)
    index = 0
    try:
        for frame in container.decode(stream):
            yield index, frame.to_ndarray(format="bgr24")
            index += 1
    except av.error.FFmpegError as exc:
        if stop_on_error:
            raise UserError(f"video {path} is damaged after frame {index - 1}: {exc}") from exc
    finally:
        container.close()


def video_info(path) -> dict:
    """Width, height, fps and (approximate) frame count of a video."""
    container, stream = open_video(path)
    try:
        fps = float(stream.average_rate) if stream.average_rate else 30.0
        return {"width_px": stream.codec_context.width, "height_px": stream.codec_context.height,
                "fps": fps, "frames": int(stream.frames or 0)}
    finally:
        container.close()
