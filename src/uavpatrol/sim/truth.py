"""Exact ground truth of observation footage, from the camera and navigator poses. Pure numpy.

For the pair frame i -> frame i+1: ``c`` is the navigator's centre in frame i (its
ground position projected), ``c'`` the navigator's ground position at frame i+1
projected through frame i's camera. The labels follow
:mod:`uavpatrol.geometry.conventions`: ``direction`` from the displacement ``c' - c``,
``translation`` where the line through ``c`` and ``c'`` crosses the bottom row of the
training view ahead of the navigator (:func:`uavpatrol.geometry.view.view_ahead_of_navigator`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from uavpatrol.geometry.camera import (
    CameraIntrinsics, CameraPose, frame_to_frame_homography, project_ground_points,
)
from uavpatrol.geometry.conventions import direction_from_displacement, translation_label, wrap_angle_rad
from uavpatrol.geometry.view import view_ahead_of_navigator
from uavpatrol.sim.navigator import NavigatorState, figure_world_m
from uavpatrol.sim.roads import RoadNetwork


@dataclass(frozen=True)
class NavigatorBox:
    """The navigator in one frame [px]: centre and a box centred on it holding the whole figure."""

    centre_u_px: float
    centre_v_px: float
    x_px: float
    """Left edge."""
    y_px: float
    """Top edge."""
    width_px: float
    height_px: float


def navigator_box(intrinsics: CameraIntrinsics, pose: CameraPose, navigator: NavigatorState) -> NavigatorBox:
    """Centre = the ground position projected; half-size = the figure's largest extent from it."""
    centre = project_ground_points(intrinsics, pose, navigator.position_m[None])[0]
    outline = np.concatenate(list(figure_world_m(navigator).values()))
    extent = np.abs(project_ground_points(intrinsics, pose, outline) - centre).max(axis=0)
    return NavigatorBox(float(centre[0]), float(centre[1]), float(centre[0] - extent[0]),
                        float(centre[1] - extent[1]), float(2 * extent[0]), float(2 * extent[1]))


def pair_labels(intrinsics: CameraIntrinsics, pose: CameraPose, box: NavigatorBox,
                next_position_m) -> tuple[float, float]:
    """(direction, translation) of the walk from ``box``'s centre to ``next_position_m`` [m],
    both seen through ``pose``; each in [-1, 1]."""
    c = np.array([box.centre_u_px, box.centre_v_px])
    c_next = project_ground_points(intrinsics, pose, np.asarray(next_position_m, float)[None])[0]
    d = c_next - c
    direction = float(direction_from_displacement(d[0], d[1]))
    view = view_ahead_of_navigator(intrinsics.width_px, intrinsics.height_px, c[1], box.height_px)
    translation = translation_label(c, c_next, view.bottom_row, intrinsics.width_px)
    return direction, translation


@dataclass(frozen=True)
class RoadTruth:
    """The road at the navigator, oriented along the walking direction."""

    heading_rad: float
    """Road heading within 90 deg of the walking direction, wrapped to [-pi, pi)."""
    offset_m: float
    """Signed distance of the navigator from the centre line, positive = right of it."""
    width_m: float
    centre_m: np.ndarray


def road_at(roads: RoadNetwork, position_m, heading_rad: float) -> RoadTruth:
    nearest = roads.nearest(position_m)
    heading, offset = nearest.heading_rad, nearest.offset_m
    if abs(float(wrap_angle_rad(heading - heading_rad))) > math.pi / 2:
        heading, offset = heading + math.pi, -offset
    return RoadTruth(float(wrap_angle_rad(heading)), float(offset), nearest.width_m, nearest.point_m)


def road_width_frac(intrinsics: CameraIntrinsics, pose: CameraPose, road: RoadTruth) -> float:
    """Road width at the navigator in pixels (between its two edges, projected) over the image width."""
    normal = np.array([math.sin(road.heading_rad), -math.cos(road.heading_rad)])
    edges = road.centre_m + np.outer([-0.5, 0.5], normal) * road.width_m
    a, b = project_ground_points(intrinsics, pose, edges)
    return float(np.linalg.norm(b - a) / intrinsics.width_px)


@dataclass(frozen=True)
class FrameTruth:
    """Everything known exactly about one frame; the pair fields are None on the last frame."""

    frame: int
    time_s: float
    box: NavigatorBox
    road_width_frac: float
    navigator: NavigatorState
    pose: CameraPose
    road: RoadTruth
    direction: float | None = None
    translation: float | None = None
    homography: np.ndarray | None = None
    """3x3, maps pixels of frame+1 into this frame, h22 = 1."""


def frame_truth(intrinsics: CameraIntrinsics, roads: RoadNetwork, frame: int, time_s: float,
                pose: CameraPose, navigator: NavigatorState,
                next_pose: CameraPose | None = None, next_navigator: NavigatorState | None = None) -> FrameTruth:
    """The truth of frame ``frame``; give the next frame's pose and navigator for the pair labels."""
    box = navigator_box(intrinsics, pose, navigator)
    road = road_at(roads, navigator.position_m, navigator.heading_rad)
    pair = {}
    if next_pose is not None and next_navigator is not None:
        direction, translation = pair_labels(intrinsics, pose, box, next_navigator.position_m)
        pair = dict(direction=direction, translation=translation,
                    homography=frame_to_frame_homography(intrinsics, pose, next_pose))
    return FrameTruth(frame, time_s, box, road_width_frac(intrinsics, pose, road), navigator, pose, road, **pair)
