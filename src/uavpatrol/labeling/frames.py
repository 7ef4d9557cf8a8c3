"""Frames to label: a video file or a folder of images, decoded in a background thread.

I/O edge. A :class:`FrameSource` yields ``(index, bgr, gray)`` for each frame in order
(``bgr``: ``(H, W, 3)`` uint8, ``gray``: ``(H, W)`` uint8). Decoding and the grayscale
conversion run in a separate thread (FFmpeg and OpenCV release the GIL), so they overlap
with the labelling work. A damaged or truncated video ends the iteration at its last
good frame; :attr:`FrameSource.error` then says what went wrong.
"""

from __future__ import annotations

import queue
import threading
from pathlib import Path

import cv2
import numpy as np

from uavpatrol.errors import UserError
from uavpatrol.video import read_frames, video_info

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff")
_END = object()


def image_files(folder: Path) -> list[Path]:
    """The image files of a folder, sorted by name."""
    return sorted(p for p in Path(folder).iterdir() if p.suffix.lower() in IMAGE_SUFFIXES and p.is_file())


def _read_folder(folder: Path):
    for index, path in enumerate(image_files(folder)):
        bgr = cv2.imread(str(path), cv2.IMREAD_COLOR)
        if bgr is None:
            raise UserError(f"image {path} cannot be read; replace or remove it")
        yield index, bgr


class FrameSource:
    """Frames of ``path`` (a video file or a folder of images); iterate once.

    Raises UserError at construction when the path is missing, is not a video FFmpeg can
    open or is an empty folder.
    """

    def __init__(self, path, queue_size: int = 6):
        self.path = Path(path)
        self.error = ""
        if self.path.is_dir():
            files = image_files(self.path)
            if not files:
                raise UserError(f"folder {self.path} holds no images ({', '.join(IMAGE_SUFFIXES)}); "
                                "give a video file or a folder of frames")
            first = cv2.imread(str(files[0]), cv2.IMREAD_COLOR)
            if first is None:
                raise UserError(f"image {files[0]} cannot be read; replace or remove it")
            self.height_px, self.width_px = first.shape[:2]
            self.fps = 30.0
            self.frame_count = len(files)
            self._frames = _read_folder(self.path)
        else:
            info = video_info(self.path)
            self.width_px, self.height_px = info["width_px"], info["height_px"]
            self.fps = info["fps"]
            self.frame_count = info["frames"]
            self._frames = read_frames(self.path)
        self._queue: queue.Queue = queue.Queue(maxsize=queue_size)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._decode, name="frame-decoder", daemon=True)
        self._thread.start()

    def _decode(self):
        try:
            for index, bgr in self._frames:
                if bgr.shape[:2] != (self.height_px, self.width_px):
                    raise UserError(f"frame {index} of {self.path} is {bgr.shape[1]}x{bgr.shape[0]}, "
                                    f"not {self.width_px}x{self.height_px}; all frames must have one size")
                gray = cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY)
                while not self._stop.is_set():
                    try:
                        self._queue.put((index, bgr, gray), timeout=0.1)
                        break
                    except queue.Full:
                        continue
                if self._stop.is_set():
                    return
        except UserError as exc:
            self.error = str(exc)
        finally:
            self._queue.put(_END)

    def __iter__(self):
        while True:
            item = self._queue.get()
            if item is _END:
                return
            yield item

    def close(self):
        """Stop the decoder thread (when the caller stops early)."""
        self._stop.set()
        while self._thread.is_alive():
            try:
                self._queue.get(timeout=0.1)
            except queue.Empty:
                pass
        self._thread.join()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False

