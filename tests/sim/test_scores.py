import math

import numpy as np
import pytest

from uavpatrol.geometry.camera import CameraIntrinsics, CameraPose
from uavpatrol.sim.scores import direction_score, frame_scores, image_centre_on_ground, translation_score
from uavpatrol.sim.roads import Road, RoadNetwork

EAST_ROAD = RoadNetwork({0: np.array([-500.0, 0.0]), 1: np.array([500.0, 0.0])},
                        [Road(0, 0, 1, np.array([[-500.0, 0.0], [500.0, 0.0]]), 8.0)])
CAMERA = CameraIntrinsics.from_hfov(400, 225, 90.0)


@pytest.mark.parametrize("road,yaw,expected", [
    (0.0, 0.0, 1.0), (0.0, math.pi / 4, 0.5), (0.0, math.pi / 2, 0.0), (0.0, -math.pi / 2, 0.0),
    (0.0, math.pi, 1.0),            # flown the other way: still on the road's line
    (0.0, 3 * math.pi / 4, 0.5), (math.pi / 2, math.pi / 3, 1 - 30 / 90),
])
def test_direction_score(road, yaw, expected):
    assert direction_score(road, yaw) == pytest.approx(expected)


@pytest.mark.parametrize("d,w,expected", [(0, 100, 1.0), (25, 100, 0.5), (-25, 100, 0.5), (50, 100, 0.0),
                                          (80, 100, 0.0), (6, 120, 0.9)])
def test_translation_score(d, w, expected):
    assert translation_score(d, w) == pytest.approx(expected)
    with pytest.raises(ValueError):
        translation_score(1.0, 0.0)


def test_nadir_image_centre_and_width():
    centre, width = image_centre_on_ground(CAMERA, CameraPose(10.0, 20.0, 60.0, 0.3))
    assert centre == pytest.approx([10.0, 20.0])
    assert width == pytest.approx(120.0)  # 2 x 60 m x tan(45 deg)


def test_hand_made_poses():
    # nadir, 15 m north of an east-west road, heading 30 deg off it
    assert frame_scores(EAST_ROAD, CAMERA, CameraPose(0.0, 15.0, 60.0, math.pi / 6)) == pytest.approx(
        (1 - 30 / 90, 1 - 15 / 60))
    # tilted 30 deg forward, heading north across the road from 20 m south of it: the image
    # centre looks 60 tan 30 = 34.64 m ahead (14.64 m north of the road); the image is
    # 2 x (60 / cos 30) x tan 45 = 138.56 m wide there
    pose = CameraPose(0.0, -20.0, 60.0, math.pi / 2, math.radians(30))
    centre, width = image_centre_on_ground(CAMERA, pose)
    assert centre == pytest.approx([0.0, 60 * math.tan(math.radians(30)) - 20.0])
    assert width == pytest.approx(2 * 60 / math.cos(math.radians(30)))
    d_score, t_score = frame_scores(EAST_ROAD, CAMERA, pose)
    assert d_score == pytest.approx(0.0)
    assert t_score == pytest.approx(1 - 14.641016 / 69.282032, abs=1e-6)
