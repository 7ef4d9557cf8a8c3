"""Per-frame patrol scores, as the paper scores its real flights (Sec. IV-C). Pure numpy.

direction score    ``1 - min(|road heading - drone heading|, 90 deg) / 90 deg``; the
                   heading error is taken modulo 180 deg
                   (:func:`uavpatrol.geometry.conventions.heading_error_rad`), so a road
                   is scored the same whichever way it is flown.
translation score  ``1 - min(d, w/2) / (w/2)``: ``d`` the ground distance [m] from the
                   image centre's ground point to the road's centre line, ``w`` the ground
                   width [m] of the image (through its centre).

Both lie in [0, 1]; 1 is perfect. The road is the one nearest the image centre.
"""

from __future__ import annotations

import math

import numpy as np

from uavpatrol.geometry.camera import CameraIntrinsics, CameraPose, ground_from_image
from uavpatrol.geometry.conventions import heading_error_rad
from uavpatrol.geometry.homography import apply_homography
from uavpatrol.sim.roads import RoadNetwork


def direction_score(road_heading_rad, drone_yaw_rad):
    """Direction score(s) in [0, 1] of drone headings over road headings [rad]."""
    return 1.0 - np.minimum(heading_error_rad(road_heading_rad, drone_yaw_rad), math.pi / 2) / (math.pi / 2)


def translation_score(distance_m, image_ground_width_m):
    """Translation score(s) in [0, 1] of a centre-line distance ``d`` [m] for an image ``w`` [m] wide.

    ValueError for a non-positive width.
    """
    w = np.asarray(image_ground_width_m, float)
    if np.any(w <= 0):
        raise ValueError(f"the image's ground width must be positive, got {image_ground_width_m}")
    half = w / 2.0
    return 1.0 - np.minimum(np.abs(np.asarray(distance_m, float)), half) / half


def image_centre_on_ground(intrinsics: CameraIntrinsics, pose: CameraPose) -> tuple[np.ndarray, float]:
    """Ground point (x, y) [m] under the image centre, and the image's ground width [m] through it."""
    homography = ground_from_image(intrinsics, pose)
    cy = intrinsics.cy_px
    left, centre, right = apply_homography(homography, np.array(
        [[-0.5, cy], [intrinsics.cx_px, cy], [intrinsics.width_px - 0.5, cy]]))
    return centre, float(np.linalg.norm(right - left))


def frame_scores(roads: RoadNetwork, intrinsics: CameraIntrinsics, pose: CameraPose) -> tuple[float, float]:
    """(direction score, translation score) of one frame taken from ``pose`` over ``roads``."""
    centre, width = image_centre_on_ground(intrinsics, pose)
    nearest = roads.nearest(centre)
    return float(direction_score(nearest.heading_rad, pose.yaw_rad)), float(
        translation_score(nearest.distance_m, width))
