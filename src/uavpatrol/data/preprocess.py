"""THE preprocessing: camera frame or 4:1 view -> the network's 3x100x400 input.

Training, evaluation, ``uavpatrol predict`` and flight all call these functions, so the
network sees in flight exactly what it saw in training (the authors' way: resize, keep
BGR channel order as OpenCV decodes it, pixels / 255, no mean subtraction).

Two steps, kept separate so that the training set can be held in memory as uint8:

* :func:`resize_view`: any BGR view (H, W, 3) uint8 -> (100, 400, 3) uint8, ``cv2.INTER_AREA``.
* :func:`to_network_input`: (..., 100, 400, 3) uint8 -> (..., 3, 100, 400) float32 in [0, 1].

:func:`preprocess_view` is both; :func:`preprocess_frame` first cuts
:func:`uavpatrol.geometry.view.flight_view` out of a camera frame.
"""

from __future__ import annotations

import cv2
import numpy as np

from uavpatrol.geometry.view import NETWORK_INPUT_HEIGHT_PX, NETWORK_INPUT_WIDTH_PX, flight_view

INPUT_SHAPE = (3, NETWORK_INPUT_HEIGHT_PX, NETWORK_INPUT_WIDTH_PX)
"""(channels, rows, columns) of one network input."""
PIXEL_SCALE = np.float32(1.0 / 255.0)


def _check_bgr(image: np.ndarray, what: str) -> None:
    if not isinstance(image, np.ndarray) or image.ndim != 3 or image.shape[2] != 3 or image.dtype != np.uint8:
        shape = getattr(image, "shape", None)
        dtype = getattr(image, "dtype", None)
        raise ValueError(f"{what} must be a BGR uint8 array of shape (H, W, 3), got shape {shape} dtype {dtype}")


def resize_view(view_bgr: np.ndarray) -> np.ndarray:
    """A BGR uint8 view of any size (ideally 4:1) -> (100, 400, 3) uint8 (INTER_AREA).

    Large views are first halved (exact 2x2 box averages, OpenCV's fast INTER_AREA path)
    while they stay at least twice the target size, then area-resized once: the same
    box-filter result as one INTER_AREA call to within rounding, about 5x faster for
    a 1920x480 band (0.6 ms instead of 3 ms on this machine).
    Raises ValueError for anything that is not an (H, W, 3) uint8 array.
    """
    _check_bgr(view_bgr, "a view")
    target_h, target_w = NETWORK_INPUT_HEIGHT_PX, NETWORK_INPUT_WIDTH_PX
    view = view_bgr
    while view.shape[0] >= 2 * target_h and view.shape[1] >= 2 * target_w:
        view = cv2.resize(view, (view.shape[1] // 2, view.shape[0] // 2), interpolation=cv2.INTER_AREA)
    if view.shape[:2] == (target_h, target_w):
        return np.ascontiguousarray(view)
    return cv2.resize(view, (target_w, target_h), interpolation=cv2.INTER_AREA)


def to_network_input(views_uint8: np.ndarray) -> np.ndarray:
    """(..., 100, 400, 3) uint8 -> (..., 3, 100, 400) float32 = pixels / 255, channels BGR."""
    views_uint8 = np.asarray(views_uint8)
    out = np.ascontiguousarray(np.moveaxis(views_uint8, -1, -3), dtype=np.float32)
    out *= PIXEL_SCALE
    return out


def preprocess_view(view_bgr: np.ndarray) -> np.ndarray:
    """One BGR view -> (3, 100, 400) float32 network input."""
    return to_network_input(resize_view(view_bgr))


def cut_flight_view(frame_bgr: np.ndarray) -> np.ndarray:
    """The band of a camera frame that the network sees in flight (a view, not a copy)."""
    _check_bgr(frame_bgr, "a camera frame")
    h, w = frame_bgr.shape[:2]
    rect = flight_view(w, h)
    return frame_bgr[rect.y0:rect.y0 + rect.height, rect.x0:rect.x0 + rect.width]


def preprocess_frame(frame_bgr: np.ndarray) -> np.ndarray:
    """One BGR camera frame (any size) -> (3, 100, 400) float32 network input."""
    return preprocess_view(cut_flight_view(frame_bgr))


def preprocess_views(views_bgr) -> np.ndarray:
    """A list of BGR views -> (B, 3, 100, 400) float32."""
    return to_network_input(np.stack([resize_view(v) for v in views_bgr]))


def preprocess_frames(frames_bgr) -> np.ndarray:
    """A list of BGR camera frames -> (B, 3, 100, 400) float32."""
    return to_network_input(np.stack([resize_view(cut_flight_view(f)) for f in frames_bgr]))
