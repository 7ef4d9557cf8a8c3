"""Camera previews for the page: each JPEG paired with the prediction made from it and the
direction the controller chose from that prediction, drawn with the paper's Fig. 6 overlay
(:func:`uavpatrol.evaluation.overlay.draw_prediction`, the same drawing as the patrol's
video), re-encoded as one binary WebSocket message.

Frames, predictions and commands arrive as separate runtime messages; the loop publishes a
frame's command right after its prediction, in the same tick. A frame is ready when the
first command answering it is in (its ``chosen_direction`` is the yellow line; None draws
none), or when a command for a newer frame shows that its own will not come (it is then
sent with its prediction but no choice, or without overlay). Only the newest ready frame is
composed: older ones are dropped, so a slow machine shows fewer frames, never stale ones.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass

import cv2
import numpy as np

from uavpatrol.evaluation.overlay import draw_prediction_on_frame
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
    chosen_direction: float | None = None


class FrameComposer:
    """Pairs frames with their predictions and chosen directions (thread-safe) and draws them."""

    def __init__(self):
        self._lock = threading.Lock()
        self._frames: dict[int, tuple[float, bytes]] = {}
        self._predictions: dict[int, dict] = {}
        self._chosen: dict[int, float | None] = {}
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

    def add_command(self, frame_index: int, chosen_direction: float | None) -> None:
        """The controller's choice for frame ``frame_index`` (the first command answering it counts)."""
        if frame_index < 0:
            return
        with self._lock:
            self._chosen.setdefault(frame_index, chosen_direction)
            _trim(self._chosen)

    def take_ready(self) -> FrameJob | None:
        """The newest ready frame (removing it and every older one), or None."""
        with self._lock:
            newest_command = max(self._chosen, default=-1)
            ready = [i for i in self._frames if i <= newest_command]
            if not ready:
                return None
            index = max(ready)
            time_s, jpeg = self._frames[index]
            job = FrameJob(index, time_s, jpeg, self._predictions.get(index), self._chosen.get(index))
            older = [i for i in self._frames if i <= index]
            self.dropped += len(older) - 1
            for table in (self._frames, self._predictions, self._chosen):
                for i in [i for i in table if i <= index]:
                    del table[i]
            return job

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
            image = draw_prediction_on_frame(image, mixture, p["translation"], chosen_direction=job.chosen_direction,
                                             threshold=FLIGHT_THRESHOLD, straightest_if_none=False)
        ok, encoded = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, JPEG_QUALITY])
        if not ok:
            raise ValueError(f"frame {job.index}: JPEG encoding failed")
        self.composed += 1
        return encode_frame(job.index, job.time_s, encoded.tobytes())


def _trim(items: dict) -> None:
    while len(items) > KEPT:
        del items[min(items)]
