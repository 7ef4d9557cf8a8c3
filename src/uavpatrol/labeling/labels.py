"""Labels from navigator centres: the geometry of Algorithm 1. Pure numpy, no I/O.

A label belongs to frame ``i``. It is computed from the navigator centre ``c`` in frame
``i`` and the tracked centre of a later frame ``j`` warped into frame ``i`` by the
inter-frame homography, ``c'``. Direction and translation follow
:mod:`uavpatrol.geometry.conventions`, exactly as the simulator's truth does:

* direction = ``direction_from_displacement(c' - c)``;
* translation = ``translation_label(c, c', bottom_row, W)`` with ``bottom_row`` the last
  row of :func:`uavpatrol.geometry.view.view_ahead_of_navigator`.

The paper's rules, scaled with the frame width (their numbers are for 1920 px):

* minimum motion: the pair frame ``j`` is the first later frame whose warped centre lies
  at least 20 px from ``c``; nearer frames give too short a line for a stable angle;
* stop rule: labelling stops when the navigator centre lies more than 1100 px from the
  bottom-centre of the frame;
* smoothing: the direction is averaged over 3 labelled frames.

Exact at turns: the line from ``c`` to ``c'`` is the walk's direction about halfway
between the two frames, not at frame ``i``: where the walker turns, it leads the walk by
~10 frames (at a 90 deg corner over 3 m, ~10 deg). :func:`tangent_from_track` instead fits
a quadratic in time to the tracked centres around frame ``i`` (half the minimum motion
behind and ahead, all warped into frame ``i``) and takes its slope at frame ``i``: the
walk's direction there, without that lead. Where no earlier centres exist (the first
frames of a track), the fit runs over the frames ahead only; the label then needs the
full minimum motion ahead. The smoothing window is centred on the frame for the same
reason (a trailing mean lags).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from uavpatrol.geometry import conventions
from uavpatrol.geometry.view import view_ahead_of_navigator

REFERENCE_WIDTH_PX = 1920
"""Frame width [px] the paper's pixel thresholds were chosen for."""
MIN_MOTION_PX_AT_REFERENCE = 20.0
STOP_DISTANCE_PX_AT_REFERENCE = 1100.0


@dataclass(frozen=True)
class LabelRules:
    """The pixel thresholds of Algorithm 1 for one frame size.

    ``min_motion_px``: shortest warped displacement that makes a pair (> 0).
    ``stop_distance_px``: navigator distance from the bottom-centre that stops labelling.
    ``smoothing_window``: number of directions averaged (1 = none).
    """

    min_motion_px: float
    stop_distance_px: float
    smoothing_window: int = 3

    def __post_init__(self):
        if not self.min_motion_px > 0:
            raise ValueError(f"minimum motion must be positive, got {self.min_motion_px} px")
        if not self.stop_distance_px > 0:
            raise ValueError(f"stop distance must be positive, got {self.stop_distance_px} px")
        if self.smoothing_window < 1:
            raise ValueError(f"smoothing window must be at least 1, got {self.smoothing_window}")

    @classmethod
    def for_width(cls, frame_width_px: int, smoothing_window: int = 3,
                  min_motion_px_at_1920: float = MIN_MOTION_PX_AT_REFERENCE) -> "LabelRules":
        """The paper's thresholds scaled from 1920 px to ``frame_width_px``."""
        scale = frame_width_px / REFERENCE_WIDTH_PX
        return cls(min_motion_px_at_1920 * scale, STOP_DISTANCE_PX_AT_REFERENCE * scale, smoothing_window)


def label_from_centres(start_px, end_px, frame_width_px: int, frame_height_px: int,
                       box_height_px: float) -> tuple[float, float]:
    """``(direction, translation)`` of the walk from ``start_px`` to ``end_px`` (both ``(u, v)``
    in frame ``i``), each in ``[-1, 1]``; see the module docstring."""
    start = np.asarray(start_px, float)
    end = np.asarray(end_px, float)
    dx, dy = end - start
    direction = float(conventions.direction_from_displacement(dx, dy))
    view = view_ahead_of_navigator(frame_width_px, frame_height_px, start[1], box_height_px)
    translation = conventions.translation_label(tuple(start), tuple(end), view.bottom_row, frame_width_px)
    return direction, float(translation)


def label_from_tangent(start_px, tangent, frame_width_px: int, frame_height_px: int,
                       box_height_px: float) -> tuple[float, float]:
    """``(direction, translation)`` of a walk through ``start_px`` heading along ``tangent``
    ``(du, dv)`` (any length > 0) in frame ``i``; as :func:`label_from_centres`."""
    start = np.asarray(start_px, float)
    return label_from_centres(start, start + np.asarray(tangent, float), frame_width_px, frame_height_px,
                              box_height_px)


def tangent_from_track(times, points_px) -> np.ndarray:
    """Velocity ``(du, dv)`` [px per time unit] at time 0 of the least-squares quadratic
    through ``points_px (N, 2)`` at ``times (N,)`` (frames relative to the labelled one);
    a straight line for fewer than 4 points or less than 3 distinct times.

    Raises ValueError for fewer than 2 distinct times.
    """
    t = np.asarray(times, float)
    points = np.asarray(points_px, float)
    if points.shape != (len(t), 2):
        raise ValueError(f"points {points.shape} do not match {len(t)} times")
    distinct = len(np.unique(t))
    if distinct < 2:
        raise ValueError("a tangent needs points at two different times at least")
    degree = 2 if len(t) >= 4 and distinct >= 3 else 1
    scale = max(float(np.max(np.abs(t))), 1.0)
    design = np.vander(t / scale, degree + 1, increasing=True)
    coefficients, *_ = np.linalg.lstsq(design, points, rcond=None)
    return coefficients[1] / scale


def moved_enough(start_px, end_px, rules: LabelRules) -> bool:
    """True when the warped displacement reaches the minimum motion."""
    return math.dist(tuple(start_px), tuple(end_px)) >= rules.min_motion_px


def beyond_stop_distance(centre_px, frame_width_px: int, frame_height_px: int, rules: LabelRules) -> bool:
    """True when a navigator centre lies farther than the stop distance from the bottom-centre."""
    bottom_centre = ((frame_width_px - 1) / 2.0, frame_height_px - 1.0)
    return math.dist(tuple(centre_px), bottom_centre) > rules.stop_distance_px


def smooth_directions(frames, directions, window: int) -> np.ndarray:
    """Centred mean of each direction over the labelled frames ``f - window // 2 ..
    f + (window - 1) // 2`` (frames of that span without a label do not count; a
    trailing mean would lag behind turns).

    ``frames``: increasing frame indices ``(N,)``; ``directions``: ``(N,)`` in ``[-1, 1]``.
    Returns ``(N,)``. ``window = 1`` returns the directions unchanged.
    """
    frames = np.asarray(frames, int)
    directions = np.asarray(directions, float)
    if frames.shape != directions.shape:
        raise ValueError(f"frames {frames.shape} and directions {directions.shape} differ in shape")
    if window < 1:
        raise ValueError(f"smoothing window must be at least 1, got {window}")
    out = np.empty_like(directions)
    for k, frame in enumerate(frames):
        first = np.searchsorted(frames, frame - window // 2)
        last = np.searchsorted(frames, frame + (window - 1) // 2, side="right")
        out[k] = directions[first:last].mean()
    return out


def box_centre(box) -> tuple[float, float]:
    """Centre ``(u, v)`` [px] of a box ``(x, y, w, h)`` given by its top-left corner and size,
    ``(x + w/2, y + h/2)``: the convention of the simulator's truth.csv."""
    x, y, w, h = box
    return x + w / 2.0, y + h / 2.0
