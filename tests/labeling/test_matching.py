"""Known homographies are recovered (to < 0.5 px over the whole image)."""

import cv2
import numpy as np
import pytest

from uavpatrol.geometry.homography import homography_distance_px
from uavpatrol.labeling.matching import FlowConfig, FlowMatcher, SiftMatcher, box_mask, grid_corners, scale_matrix
from uavpatrol.video import read_frames

from .synthetic import render


@pytest.fixture(scope="module")
def decoded(tmp_path_factory):
    """A 12-frame clip with a turning, drifting camera, through the real encoder and decoder."""
    footage = render(frames=12, camera_turn_deg=0.4, camera_drift_px=(2.5, -1.5), seed=3)
    path = footage.write(tmp_path_factory.mktemp("m") / "clip.mp4")
    grays = [cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY) for _, bgr in read_frames(path)]
    return footage, grays


def test_flow_recovers_each_consecutive_homography(decoded):
    footage, grays = decoded
    matcher = FlowMatcher(FlowConfig())
    assert matcher.add(grays[0], footage.box(0)) is None
    for k in range(1, len(grays)):
        pair = matcher.add(grays[k], footage.box(k - 1))
        error = homography_distance_px(pair.matrix, footage.into_previous[k], 640, 360)
        assert error < 0.5, (k, error)
        assert pair.inliers >= 100 and pair.reprojection_px < 0.5


def test_sift_recovers_a_large_camera_move(decoded):
    footage, grays = decoded
    matcher = SiftMatcher()
    matcher.add(grays[0], footage.box(0))
    pair = matcher.add(grays[10], footage.box(10))
    truth = np.linalg.inv(footage.ground_from_frame[0]) @ footage.ground_from_frame[10]
    assert homography_distance_px(pair.matrix, truth, 640, 360) < 0.5
    assert pair.matches >= 100


def test_featureless_frames_give_no_homography_and_a_reason():
    black = np.zeros((360, 640), np.uint8)
    for matcher in (FlowMatcher(), SiftMatcher()):
        matcher.add(black)
        pair = matcher.add(black)
        assert pair.matrix is None
        assert "featureless" in pair.reason or "only" in pair.reason


def test_scale_matrix_maps_pixel_centres():
    s = scale_matrix(0.25)
    # full-res pixels 0..3 average into small pixel 0, whose centre is full-res 1.5
    np.testing.assert_allclose(s @ [1.5, 1.5, 1.0], [0.0, 0.0, 1.0], atol=1e-12)


def test_box_mask_blanks_the_grown_box():
    mask = box_mask((100, 100), (40, 40, 10, 10), margin=0.5)
    assert mask[35:55, 35:55].max() == 0
    assert mask[34, 34] == 255 and mask[55, 55] == 255


def test_grid_corners_cover_every_cell_where_the_strongest_corners_crowd_on_one_side():
    """Real aerial frames: strong corners (roofs) on one side, faint texture (a car park) on
    the other. Corners by strength alone all fall on the strong side; the grid spreads them."""
    rng = np.random.default_rng(0)
    texture = cv2.GaussianBlur(rng.integers(0, 255, (120, 160), dtype=np.uint8), (0, 0), 1.5).astype(np.float32)
    image = texture.copy()
    image[:, 80:] = 128 + (texture[:, 80:] - 128) * 0.2  # the right half at a fifth of the contrast
    image = image.astype(np.uint8)
    mask = np.full(image.shape, 255, np.uint8)
    mask[50:70, 20:40] = 0
    strongest = grid_corners(image, mask, 64, 1).reshape(-1, 2)
    assert len(strongest) == 64 and strongest[:, 0].max() < 80
    spread = grid_corners(image, mask, 64, 4).reshape(-1, 2)
    cells = {(int(v // 30), int(u // 40)) for u, v in spread}
    assert len(spread) == 64 and cells == {(i, j) for i in range(4) for j in range(4)}
    assert not np.any((spread[:, 0] >= 20) & (spread[:, 0] < 40) & (spread[:, 1] >= 50) & (spread[:, 1] < 70))
