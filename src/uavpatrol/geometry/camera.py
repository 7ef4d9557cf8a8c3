"""Pinhole camera over a flat ground: intrinsics, pose, and ground <-> image maps.

Conventions (see :mod:`uavpatrol.geometry.conventions`): world ENU metres, ground
``z = 0``; the camera hangs below a drone at ``(x_m, y_m, altitude_m)`` facing
``yaw_rad``. ``pitch_from_nadir_rad = 0`` looks straight down with image-up
pointing along the heading; a positive pitch tilts the optical axis forward (45 deg
= oblique). The camera is gimbal-stabilised: no roll.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from uavpatrol.geometry.homography import apply_homography, normalize_homography


@dataclass(frozen=True)
class CameraIntrinsics:
    """Pinhole intrinsics; ``width_px`` x ``height_px`` image, square pixels."""

    width_px: int
    height_px: int
    focal_px: float
    cx_px: float
    cy_px: float

    def __post_init__(self):
        if self.width_px <= 0 or self.height_px <= 0:
            raise ValueError(f"camera resolution must be positive, got {self.width_px}x{self.height_px}")
        if not self.focal_px > 0:
            raise ValueError(f"focal length must be positive, got {self.focal_px}")

    @classmethod
    def from_hfov(cls, width_px: int, height_px: int, hfov_deg: float) -> "CameraIntrinsics":
        """Intrinsics from the horizontal field of view [deg] in (1, 170); principal point centred."""
        if not 1.0 < hfov_deg < 170.0:
            raise ValueError(f"horizontal field of view must lie in (1, 170) deg, got {hfov_deg}")
        focal = (width_px / 2.0) / math.tan(math.radians(hfov_deg) / 2.0)
        return cls(int(width_px), int(height_px), focal, (width_px - 1) / 2.0, (height_px - 1) / 2.0)

    @property
    def matrix(self) -> np.ndarray:
        """3x3 calibration matrix K."""
        return np.array(
            [[self.focal_px, 0.0, self.cx_px], [0.0, self.focal_px, self.cy_px], [0.0, 0.0, 1.0]]
        )

    @property
    def hfov_deg(self) -> float:
        return math.degrees(2.0 * math.atan((self.width_px / 2.0) / self.focal_px))

    def scaled(self, width_px: int, height_px: int) -> "CameraIntrinsics":
        """The same camera resampled to another resolution (same field of view)."""
        sx, sy = width_px / self.width_px, height_px / self.height_px
        return CameraIntrinsics(
            int(width_px), int(height_px), self.focal_px * sx,
            (self.cx_px + 0.5) * sx - 0.5, (self.cy_px + 0.5) * sy - 0.5,
        )

    def to_dict(self) -> dict:
        return {
            "width_px": self.width_px, "height_px": self.height_px, "focal_px": self.focal_px,
            "cx_px": self.cx_px, "cy_px": self.cy_px, "hfov_deg": self.hfov_deg,
        }


@dataclass(frozen=True)
class CameraPose:
    """Camera position [m] and orientation [rad] in the world frame."""

    x_m: float
    y_m: float
    altitude_m: float
    yaw_rad: float
    pitch_from_nadir_rad: float = 0.0

    def __post_init__(self):
        if not self.altitude_m > 0:
            raise ValueError(f"camera altitude must be above the ground, got {self.altitude_m} m")
        if not 0.0 <= self.pitch_from_nadir_rad <= math.radians(60):
            raise ValueError(
                f"camera pitch must lie between nadir (0) and 60 deg, got "
                f"{math.degrees(self.pitch_from_nadir_rad):.1f} deg"
            )

    def rotation_world_to_camera(self) -> np.ndarray:
        """3x3 rotation whose rows are the camera's x (right), y (down), z (optical) axes."""
        c, s = math.cos(self.yaw_rad), math.sin(self.yaw_rad)
        forward = np.array([c, s, 0.0])
        right = np.array([s, -c, 0.0])
        up = np.array([0.0, 0.0, 1.0])
        cp, sp = math.cos(self.pitch_from_nadir_rad), math.sin(self.pitch_from_nadir_rad)
        optical = -cp * up + sp * forward
        down = -cp * forward - sp * up
        return np.stack([right, down, optical])

    @property
    def centre_m(self) -> np.ndarray:
        return np.array([self.x_m, self.y_m, self.altitude_m])


def image_from_ground(intrinsics: CameraIntrinsics, pose: CameraPose) -> np.ndarray:
    """3x3 homography mapping ground points ``(x_m, y_m, 1)`` to pixels ``(u, v, 1)``."""
    rotation = pose.rotation_world_to_camera()
    translation = -rotation @ pose.centre_m
    extrinsic = np.column_stack([rotation[:, 0], rotation[:, 1], translation])
    return normalize_homography(intrinsics.matrix @ extrinsic)


def ground_from_image(intrinsics: CameraIntrinsics, pose: CameraPose) -> np.ndarray:
    """3x3 homography mapping pixels to ground points [m] (inverse of :func:`image_from_ground`)."""
    return normalize_homography(np.linalg.inv(image_from_ground(intrinsics, pose)))


def project_ground_points(intrinsics: CameraIntrinsics, pose: CameraPose, points_m) -> np.ndarray:
    """Pixels ``(N, 2)`` of ground points ``(N, 2)`` [m]."""
    return apply_homography(image_from_ground(intrinsics, pose), points_m)


def ground_sample_distance_m(intrinsics: CameraIntrinsics, pose: CameraPose) -> float:
    """Ground distance [m] covered by one pixel at the image centre."""
    ground_to_pixels = ground_from_image(intrinsics, pose)
    centre = np.array([[intrinsics.cx_px, intrinsics.cy_px], [intrinsics.cx_px + 1.0, intrinsics.cy_px]])
    a, b = apply_homography(ground_to_pixels, centre)
    return float(np.linalg.norm(b - a))


def frame_to_frame_homography(
    intrinsics: CameraIntrinsics, earlier: CameraPose, later: CameraPose
) -> np.ndarray:
    """Homography mapping pixels of the ``later`` frame into the ``earlier`` frame (ground plane)."""
    return normalize_homography(
        image_from_ground(intrinsics, earlier) @ ground_from_image(intrinsics, later)
    )
