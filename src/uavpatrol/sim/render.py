"""A camera frame of the simulated world: the ground view, the navigator drawn on it, camera effects.

The navigator lies flat on the ground plane (seen from above: shoulders, head and the
calibration board on their back), so it is warped by the same ground homography as
everything else and its box centre is exactly its ground position projected.
"""

from __future__ import annotations

import cv2
import numpy as np

from uavpatrol.geometry.camera import CameraIntrinsics, CameraPose, image_from_ground
from uavpatrol.geometry.homography import apply_homography
from uavpatrol.sim.ground import footprint_m
from uavpatrol.sim.looks import Look
from uavpatrol.sim.navigator import NavigatorState, board_squares_world_m, figure_world_m
from uavpatrol.sim.photometric import Photometric

SUBPIXEL_BITS = 4
"""Fractional bits of the polygon vertices given to OpenCV (1/16 px)."""
FIGURE_COLOURS_BGR = {"shoulders": (150, 70, 40), "head": (40, 50, 70)}
"""Jacket (dark blue) and hair (dark brown)."""
BOARD_COLOURS_BGR = {True: (20, 20, 20), False: (235, 235, 235)}
"""Checkerboard squares: black and white."""


def _polygon_px(homography: np.ndarray, points_m: np.ndarray) -> np.ndarray:
    return np.round(apply_homography(homography, points_m) * (1 << SUBPIXEL_BITS)).astype(np.int32)


def draw_navigator(frame_bgr: np.ndarray, intrinsics: CameraIntrinsics, pose: CameraPose,
                   navigator: NavigatorState) -> np.ndarray:
    """Draw the navigator into ``frame_bgr`` (in place, anti-aliased) and return it."""
    homography = image_from_ground(intrinsics, pose)
    figure = figure_world_m(navigator)
    for part in ("shoulders", "head"):
        cv2.fillPoly(frame_bgr, [_polygon_px(homography, figure[part])], FIGURE_COLOURS_BGR[part],
                     cv2.LINE_AA, SUBPIXEL_BITS)
    for square, black in board_squares_world_m(navigator):
        cv2.fillPoly(frame_bgr, [_polygon_px(homography, square)], BOARD_COLOURS_BGR[black],
                     cv2.LINE_AA, SUBPIXEL_BITS)
    return frame_bgr


def render_frame(world, intrinsics: CameraIntrinsics, pose: CameraPose, navigator: NavigatorState | None = None,
                 photometric: Photometric | None = None, dt_s: float = 0.0, look: Look | None = None) -> np.ndarray:
    """The frame ``(height_px, width_px, 3)`` uint8 BGR seen from ``pose``.

    ``world`` is a :class:`uavpatrol.sim.world.World` (its view is a new array, drawn on in
    place); ``look`` (domain randomisation: colour, shadows, haze, vignetting) applies to the
    scene with the navigator, then ``photometric`` (stateful) advances by ``dt_s`` seconds per frame.
    """
    homography = image_from_ground(intrinsics, pose)
    frame = world.render_view(homography, intrinsics.width_px, intrinsics.height_px)
    if navigator is not None:
        draw_navigator(frame, intrinsics, pose, navigator)
    if look is not None:
        frame = look.apply(frame, homography, footprint_m(homography, intrinsics.width_px, intrinsics.height_px))
    if photometric is not None:
        frame = photometric.apply(frame, dt_s)
    return frame
