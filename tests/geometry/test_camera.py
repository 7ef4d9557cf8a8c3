import math

import numpy as np
import pytest

from uavpatrol.geometry.camera import (
    CameraIntrinsics, CameraPose, frame_to_frame_homography, ground_from_image,
    ground_sample_distance_m, image_from_ground, project_ground_points,
)
from uavpatrol.geometry.conventions import direction_from_displacement
from uavpatrol.geometry.homography import apply_homography, homography_distance_px, normalize_homography

INTR = CameraIntrinsics.from_hfov(1920, 1080, 70.0)


def test_intrinsics_from_fov():
    assert INTR.focal_px == pytest.approx(960.0 / math.tan(math.radians(35.0)))
    assert INTR.hfov_deg == pytest.approx(70.0)
    with pytest.raises(ValueError):
        CameraIntrinsics.from_hfov(1920, 1080, 180.0)


def test_nadir_camera_sees_ahead_at_image_top():
    pose = CameraPose(10.0, 20.0, 60.0, yaw_rad=math.pi / 2)  # facing north
    centre, ahead, right = project_ground_points(INTR, pose, [(10.0, 20.0), (10.0, 30.0), (15.0, 20.0)])
    assert centre == pytest.approx((INTR.cx_px, INTR.cy_px))
    f = INTR.focal_px
    assert ahead == pytest.approx((INTR.cx_px, INTR.cy_px - f * 10.0 / 60.0))
    assert right == pytest.approx((INTR.cx_px + f * 5.0 / 60.0, INTR.cy_px))
    assert direction_from_displacement(*(ahead - centre)) == 0.0


def test_ground_sample_distance():
    pose = CameraPose(0.0, 0.0, 60.0, 0.0)
    assert ground_sample_distance_m(INTR, pose) == pytest.approx(60.0 / INTR.focal_px)


def test_oblique_camera_centre_ray_hits_ground_ahead():
    pose = CameraPose(0.0, 0.0, 60.0, yaw_rad=0.0, pitch_from_nadir_rad=math.radians(45))
    ground = apply_homography(ground_from_image(INTR, pose), (INTR.cx_px, INTR.cy_px))
    assert ground == pytest.approx((60.0, 0.0))  # 45 deg forward along east


def test_frame_to_frame_homography_maps_ground_points():
    a = CameraPose(0.0, 0.0, 60.0, 0.3, math.radians(20))
    b = CameraPose(1.5, -0.4, 61.0, 0.34, math.radians(21))
    h = frame_to_frame_homography(INTR, a, b)
    pts = np.array([(10.0, 3.0), (-4.0, 8.0), (25.0, -6.0)])
    in_b = project_ground_points(INTR, b, pts)
    in_a = project_ground_points(INTR, a, pts)
    np.testing.assert_allclose(apply_homography(h, in_b), in_a, atol=1e-6)
    assert homography_distance_px(h, image_from_ground(INTR, a) @ np.linalg.inv(image_from_ground(INTR, b)),
                                  1920, 1080) < 1e-6


def test_bad_pose_and_homography_rejected():
    with pytest.raises(ValueError):
        CameraPose(0, 0, -1.0, 0)
    with pytest.raises(ValueError):
        normalize_homography(np.zeros((3, 3)))


def test_scaled_intrinsics_keep_field_of_view():
    small = INTR.scaled(400, 225)
    assert small.hfov_deg == pytest.approx(70.0)
    assert small.cx_px == pytest.approx(199.5)
