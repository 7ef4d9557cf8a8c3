"""The training image of a frame: the band ahead of the navigator, resized for the network.

The band is :func:`uavpatrol.geometry.view.view_ahead_of_navigator`: the full frame width,
the network view's height, its bottom edge one navigator-box height above the navigator's
centre, so the navigator is never in it. A band reaching outside the frame gives no crop.
The band is resized by :func:`uavpatrol.data.preprocess.resize_view`, the same function
that prepares the flight view, so training and flight images are made alike.
"""

from __future__ import annotations

import numpy as np

from uavpatrol.data.preprocess import resize_view
from uavpatrol.geometry.view import ViewRect, view_ahead_of_navigator


def crop_rect(frame_width_px: int, frame_height_px: int, centre_px, box_height_px: float) -> ViewRect:
    """The band of a frame (see the module docstring); may extend outside the frame."""
    return view_ahead_of_navigator(frame_width_px, frame_height_px, centre_px[1], box_height_px)


def crop_ahead(frame: np.ndarray, centre_px, box_height_px: float):
    """``(image, reason)``: the band resized to 400x100 (``(100, 400, C)`` uint8) and ``""``,
    or ``None`` and why there is no crop."""
    height, width = frame.shape[:2]
    rect = crop_rect(width, height, centre_px, box_height_px)
    if not rect.inside(width, height):
        return None, f"crop ahead of the navigator leaves the image (rows {rect.y0}..{rect.bottom_row})"
    band = frame[rect.y0:rect.y0 + rect.height, rect.x0:rect.x0 + rect.width]
    return resize_view(band), ""
