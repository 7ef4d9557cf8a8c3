"""Camera previews for the page: each JPEG paired with the prediction made from it and
drawn with the paper's Fig. 6 overlay (:func:`uavpatrol.evaluation.overlay.draw_prediction`,
the same drawing as the patrol's video), re-encoded as one binary WebSocket message.

Frames and predictions arrive as separate runtime messages, in either order; a frame is
ready when its prediction is in, or when a newer prediction shows that its own will not
come (it is then sent without overlay). Only the newest ready frame is composed: older
ones are dropped, so a slow machine shows fewer frames, never stale ones.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass

import cv2
import numpy as np

from uavpatrol.evaluation.overlay import draw_prediction
from uavpatrol.models.mixture import Mixture
from uavpatrol.station.protocol import encode_frame
from uavpatrol.station.state import FLIGHT_THRESHOLD

JPEG_QUALITY = 80
KEPT = 8
"""Frames (and predictions) waiting for their partner, at most."""


@dataclass(frozen=True)
class FrameJob:
    index: int
    time_s: float
    jpeg: bytes
    prediction: dict | None


class FrameComposer:
    """Pairs frames with predictions (thread-safe) and draws them."""

    def __init__(self):
        self._lock = threading.Lock()
        self._frames: dict[int, tuple[float, bytes]] = {}
        self._predictions: dict[int, dict] = {}
        self.composed = 0
        self.dropped = 0

    def add_frame(self, index: int, time_s: float, jpeg: bytes) -> None:
        with self._lock:
            self._frames[index] = (time_s, jpeg)
            _trim(self._frames)

    def add_prediction(self, prediction: dict) -> None:
        """``prediction``: the station's prediction view (``frame_index``, ``weights``,
        ``means``, ``sigma``, ``translation``, ``direction``)."""
        with self._lock:
            self._predictions[prediction["frame_index"]] = prediction
            _trim(self._predictions)

    def take_ready(self) -> FrameJob | None:
        """The newest ready frame (removing it and every older one), or None."""
        with self._lock:
            newest_prediction = max(self._predictions, default=-1)
            ready = [i for i in self._frames if i in self._predictions or i < newest_prediction]
            if not ready:
                return None
            index = max(ready)
            time_s, jpeg = self._frames[index]
            prediction = self._predictions.get(index)
            older = [i for i in self._frames if i <= index]
            self.dropped += len(older) - 1
            for i in older:
                del self._frames[i]
            for i in [i for i in self._predictions if i <= index]:
                del self._predictions[i]
            return FrameJob(index, time_s, jpeg, prediction)

    def compose(self, job: FrameJob) -> bytes:
        """The binary page message of one job: the frame with its overlay, as JPEG.

        Raises ValueError if the frame's bytes are not a decodable image.
        """
        image = cv2.imdecode(np.frombuffer(job.jpeg, np.uint8), cv2.IMREAD_COLOR)
        if image is None:
            raise ValueError(f"frame {job.index}: preview is not a decodable image")
        if job.prediction is not None:
            p = job.prediction
            mixture = Mixture(np.array(p["weights"]), np.array(p["means"]), p["sigma"])
            image = draw_prediction(image, mixture, p["translation"], chosen_direction=p["direction"],
                                    threshold=FLIGHT_THRESHOLD)
        ok, encoded = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, JPEG_QUALITY])
        if not ok:
            raise ValueError(f"frame {job.index}: JPEG encoding failed")
        self.composed += 1
        return encode_frame(job.index, job.time_s, encoded.tobytes())


def _trim(items: dict) -> None:
    while len(items) > KEPT:
        del items[min(items)]
