"""The paper's Fig. 6 overlay: a prediction drawn onto the image it was made from.

Pure drawing on a BGR ``uint8`` array (cv2 primitives, no file I/O), fast enough for every
frame of a 10 Hz flight (well under 3 ms on 400x225). Layout, in image pixels
(geometry.conventions: u right, v down; direction = angle from image-up, positive left):

- origin: the bottom-centre pixel ``((W - 1) / 2, H - 1)``;
- density fan: one dot per point of the 100-point direction grid, at angle
  ``direction * 90 deg`` from up around the origin, at radius
  ``r_min + (r_max - r_min) * relative_density`` (a polar plot of the density, clipped to
  [0, 1]); green where the density exceeds ``threshold``, purple elsewhere;
- candidate lines: one per run of green dots, from the origin to radius ``r_max`` along
  the run's midpoint; the chosen direction in yellow, the others in green;
- translation: a cyan horizontal bar along the bottom from the centre column to the
  translation column (``conventions.column_from_translation``), with a vertical cyan tick
  at that column;
- optional label: a white arrow of length ``LABEL_ARROW_FRACTION * r_max`` along the label
  direction and a white tick, above the cyan one, at the label's translation column.

``r_max = min(H - 1, (W - 1) / 2) - MARGIN_PX`` and ``r_min = R_MIN_FRACTION * r_max``.
"""

from __future__ import annotations

import cv2
import numpy as np

from uavpatrol.geometry.conventions import angle_from_direction, column_from_translation
from uavpatrol.geometry.view import flight_view
from uavpatrol.models.mixture import Mixture, candidates, direction_grid, relative_density, straightest

GREEN = (0, 220, 0)
PURPLE = (200, 0, 160)
YELLOW = (0, 255, 255)
CYAN = (255, 255, 0)
WHITE = (255, 255, 255)
"""Colours, BGR."""

MARGIN_PX = 4
R_MIN_FRACTION = 0.3
LABEL_ARROW_FRACTION = 0.6
DOT_RADIUS_PX = 2
LINE_THICKNESS_PX = 2
TICK_HEIGHT_PX = 12
BAR_THICKNESS_PX = 3
LABEL_TICK_HEIGHT_PX = 8

_GRID = direction_grid()
_GRID_ANGLE_RAD = angle_from_direction(_GRID)
_GRID_SIN, _GRID_COS = np.sin(_GRID_ANGLE_RAD), np.cos(_GRID_ANGLE_RAD)


def fan_geometry(width_px: int, height_px: int) -> tuple[tuple[float, float], float, float]:
    """``(origin (u, v), r_min, r_max)`` [px] of the overlay on a ``width_px`` x ``height_px`` image."""
    r_max = max(2.0, min(height_px - 1, (width_px - 1) / 2) - MARGIN_PX)
    return ((width_px - 1) / 2.0, float(height_px - 1)), R_MIN_FRACTION * r_max, r_max


def point_along(origin, direction: float, radius_px: float) -> tuple[int, int]:
    """Rounded pixel ``(u, v)`` at ``radius_px`` from ``origin`` along a normalised direction."""
    angle = float(angle_from_direction(direction))
    return (int(round(origin[0] - radius_px * np.sin(angle))), int(round(origin[1] - radius_px * np.cos(angle))))


def draw_prediction(
    image_bgr: np.ndarray,
    mixture: Mixture,
    translation: float | None,
    chosen_direction: float | None = None,
    threshold: float = 0.3,
    label_direction: float | None = None,
    label_translation: float | None = None,
    straightest_if_none: bool = True,
) -> np.ndarray:
    """A copy of ``image_bgr`` (H x W x 3, uint8) with the prediction drawn on it.

    ``chosen_direction`` defaults to the candidate closest to straight (unless
    ``straightest_if_none`` is false: a flight's controller that chose nothing); with no
    candidate above ``threshold`` and no ``chosen_direction`` no line is drawn. ``translation`` None
    (a model without a translation head) draws no cyan marks; NaN labels are skipped.
    Raises ValueError for an image that is not H x W x 3 uint8.
    """
    if image_bgr.ndim != 3 or image_bgr.shape[2] != 3 or image_bgr.dtype != np.uint8:
        raise ValueError(f"expected an H x W x 3 uint8 BGR image, got {image_bgr.shape} {image_bgr.dtype}")
    out = image_bgr.copy()
    height, width = out.shape[:2]
    origin, r_min, r_max = fan_geometry(width, height)
    density = np.clip(relative_density(mixture, _GRID), 0.0, 1.0)
    radius = r_min + (r_max - r_min) * density
    us = np.rint(origin[0] - radius * _GRID_SIN).astype(int)
    vs = np.rint(origin[1] - radius * _GRID_COS).astype(int)
    for u, v, above in zip(us.tolist(), vs.tolist(), (density > threshold).tolist()):
        cv2.circle(out, (u, v), DOT_RADIUS_PX, GREEN if above else PURPLE, -1, cv2.LINE_8)

    start = (int(round(origin[0])), int(round(origin[1])))
    cands = candidates(mixture, threshold)
    for cand in cands:
        cv2.line(out, start, point_along(origin, cand.direction, r_max), GREEN, LINE_THICKNESS_PX, cv2.LINE_8)
    if chosen_direction is None and cands and straightest_if_none:
        chosen_direction = straightest(cands).direction
    if chosen_direction is not None:
        cv2.line(out, start, point_along(origin, chosen_direction, r_max), YELLOW, LINE_THICKNESS_PX, cv2.LINE_8)

    bottom = height - 1
    if translation is not None and np.isfinite(translation):
        column = int(round(float(column_from_translation(np.clip(translation, -1, 1), width))))
        bar_row = bottom - BAR_THICKNESS_PX // 2
        cv2.line(out, (start[0], bar_row), (column, bar_row), CYAN, BAR_THICKNESS_PX, cv2.LINE_8)
        cv2.line(out, (column, bottom), (column, bottom - TICK_HEIGHT_PX), CYAN, LINE_THICKNESS_PX, cv2.LINE_8)
    if label_direction is not None and np.isfinite(label_direction):
        tip = point_along(origin, label_direction, LABEL_ARROW_FRACTION * r_max)
        cv2.arrowedLine(out, start, tip, WHITE, 1, cv2.LINE_8, tipLength=0.2)
    if label_translation is not None and np.isfinite(label_translation):
        column = int(round(float(column_from_translation(np.clip(label_translation, -1, 1), width))))
        top = bottom - TICK_HEIGHT_PX - 2
        cv2.line(out, (column, top), (column, top - LABEL_TICK_HEIGHT_PX), WHITE, LINE_THICKNESS_PX, cv2.LINE_8)
    return out


def draw_prediction_on_frame(frame_bgr: np.ndarray, mixture: Mixture, translation: float | None,
                             **options) -> np.ndarray:
    """:func:`draw_prediction` on the network's band of a whole camera frame
    (:func:`uavpatrol.geometry.view.flight_view`), so that the fan starts at the drone's own
    ground point (the frame centre for a downward camera); a copy of the frame."""
    height, width = frame_bgr.shape[:2]
    band = flight_view(width, height)
    out = frame_bgr.copy()
    rows = slice(band.y0, band.y0 + band.height)
    out[rows] = draw_prediction(frame_bgr[rows], mixture, translation, **options)
    return out

