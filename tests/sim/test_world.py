"""Procedural worlds: views match the world's geometry, frames agree, renders are deterministic."""

import math

import cv2
import numpy as np
import pytest

from uavpatrol.errors import UserError
from uavpatrol.geometry.camera import CameraIntrinsics, CameraPose, frame_to_frame_homography, image_from_ground
from uavpatrol.geometry.homography import apply_homography
from uavpatrol.sim.surfaces import BASE_GSD_M, TILE_PX
from uavpatrol.sim.world import World, load_world

CAMERA = CameraIntrinsics.from_hfov(960, 540, 70.0)


@pytest.fixture(scope="module")
def world() -> World:
    return load_world(0)


def straight_stretch(world, surface="asphalt", min_width=6.0):
    """Middle of the longest straight 2-point road of a surface: (point, heading, road)."""
    roads = [r for r in world.roads.roads if r.surface == surface and r.width_m >= min_width and len(r.points_m) == 2]
    road = max(roads, key=lambda r: r.length_m)
    point, heading = world.roads.point_at(road.id, road.length_m / 2)
    return point, heading, road


def test_road_centre_line_projects_onto_road_pixels(world):
    point, heading, road = straight_stretch(world)
    pose = CameraPose(point[0], point[1], 60.0, heading)
    h = image_from_ground(CAMERA, pose)
    img = world.render_view(h, CAMERA.width_px, CAMERA.height_px).astype(int)
    along = np.array([math.cos(heading), math.sin(heading)])
    normal = np.array([-along[1], along[0]])
    arcs = np.linspace(-15.0, 15.0, 61)
    on_road = point + arcs[:, None] * along + 0.3 * road.width_m * normal
    off_road = point + arcs[:, None] * along + (road.width_m / 2 + road.sidewalk_m + 12.0) * normal

    def colours(points):
        uv = np.round(apply_homography(h, points)).astype(int)
        return img[uv[:, 1], uv[:, 0]]

    road_px, off_px = colours(on_road), colours(off_road)
    spread = road_px.max(axis=1) - road_px.min(axis=1)  # asphalt is grey: channels within a few levels
    assert np.mean(spread < 25) >= 0.9, spread
    assert 40 <= np.median(road_px) <= 140
    assert np.mean(np.abs(off_px - np.median(road_px, axis=0)).sum(axis=1) > 40) >= 0.8


def test_a_nadir_view_at_level_scale_reproduces_the_tiles_exactly(world):
    """A view whose pixels coincide with level-0 texels is a byte-exact cut of four tiles."""
    g = BASE_GSD_M
    corner_x, corner_y = 3 * TILE_PX * g, 2 * TILE_PX * g  # where tiles (2..3, 1..2) meet
    w = h = 400
    x0, y1 = corner_x - 200 * g, corner_y + 200 * g
    image_from_ground_m = np.array([[1 / g, 0, -x0 / g - 0.5], [0, -1 / g, y1 / g - 0.5], [0, 0, 1.0]])
    view = world.render_view(image_from_ground_m, w, h)
    nw, ne = world.ground.tile(0, 2, 2), world.ground.tile(0, 3, 2)
    sw, se = world.ground.tile(0, 2, 1), world.ground.tile(0, 3, 1)
    expected = np.vstack([np.hstack([nw[-200:, -200:], ne[-200:, :200]]), np.hstack([sw[:200, -200:], se[:200, :200]])])
    assert np.array_equal(view, expected)


def test_consecutive_frames_agree_through_the_ground_homography(world):
    point, heading, _ = straight_stretch(world)
    earlier = CameraPose(point[0], point[1], 60.0, heading, math.radians(20))
    later = CameraPose(point[0] + 1.2, point[1] - 0.7, 61.0, heading + 0.05, math.radians(22))
    a = world.render_view(image_from_ground(CAMERA, earlier), 960, 540)
    b = world.render_view(image_from_ground(CAMERA, later), 960, 540)
    later_to_earlier = frame_to_frame_homography(CAMERA, earlier, later)
    b_in_a = cv2.warpPerspective(b, later_to_earlier, (960, 540), flags=cv2.INTER_LINEAR)
    valid = cv2.warpPerspective(np.full((540, 960), 255, np.uint8), later_to_earlier, (960, 540)) == 255
    valid = cv2.erode(valid.astype(np.uint8), np.ones((5, 5), np.uint8)) > 0
    diff = np.abs(a.astype(int) - b_in_a.astype(int)).max(axis=2)[valid]
    assert valid.mean() > 0.8
    assert np.median(diff) <= 3 and np.mean(diff) < 6


def test_features_match_between_frames_with_subpixel_homography_error(world):
    point, heading, _ = straight_stretch(world)
    p0 = CameraPose(point[0], point[1], 60.0, heading)
    p1 = CameraPose(point[0] + 1.0 * math.cos(heading), point[1] + 1.0 * math.sin(heading), 60.0, heading + 0.03)
    a = cv2.cvtColor(world.render_view(image_from_ground(CAMERA, p0), 960, 540), cv2.COLOR_BGR2GRAY)
    b = cv2.cvtColor(world.render_view(image_from_ground(CAMERA, p1), 960, 540), cv2.COLOR_BGR2GRAY)
    sift = cv2.SIFT_create(2500)
    ka, da = sift.detectAndCompute(a, None)
    kb, db = sift.detectAndCompute(b, None)
    assert len(ka) >= 1000
    matches = cv2.BFMatcher(cv2.NORM_L2, crossCheck=True).match(db, da)
    src = np.float32([kb[m.queryIdx].pt for m in matches])
    dst = np.float32([ka[m.trainIdx].pt for m in matches])
    estimate, inliers = cv2.findHomography(src, dst, cv2.RANSAC, 2.0)
    assert inliers.sum() >= 500
    truth = frame_to_frame_homography(CAMERA, p0, p1)
    grid = np.stack(np.meshgrid(np.linspace(50, 910, 8), np.linspace(50, 490, 5)), -1).reshape(-1, 2)
    error = np.linalg.norm(apply_homography(estimate, grid) - apply_homography(truth, grid), axis=1)
    assert error.max() < 0.5


def test_same_seed_gives_identical_views_whatever_was_rendered_before():
    first, second = load_world(7), load_world(7)
    node = first.roads.junctions()[0]
    x, y = first.roads.nodes[node]
    pose = CameraPose(x, y, 80.0, 0.7, math.radians(30))
    h = image_from_ground(CAMERA, pose)
    second.render_view(image_from_ground(CAMERA, CameraPose(x + 13.0, y - 9.0, 70.0, 2.0)), 960, 540)
    assert np.array_equal(first.render_view(h, 960, 540), second.render_view(h, 960, 540))
    small = image_from_ground(CAMERA.scaled(400, 225), pose)
    assert np.array_equal(first.render_view(small, 400, 225), second.render_view(small, 400, 225))


def test_meta_and_georeference(world):
    meta = world.to_meta()
    assert meta["seed"] == 0 and meta["spec"] == "0" and meta["source"] == "procedural"
    assert meta["roads"] == len(world.roads.roads) and meta["junctions"] == len(world.roads.junctions())
    assert meta["ground_cover"]["buildings"] > 100 and meta["ground_cover"]["trees"] > 1000
    assert meta["ground_cover"]["cars"] > 50 and meta["ground_cover"]["fields"] > 20
    lat, lon = world.lat_lon_from_xy(100.0, -50.0)
    assert world.xy_from_lat_lon(lat, lon) == pytest.approx((100.0, -50.0), abs=1e-6)
    assert world.lat_lon_from_xy(0.0, 0.0) == pytest.approx(world.origin_lat_lon)


def test_seed_specs_and_their_errors():
    assert load_world("12").seed == 12
    with pytest.raises(UserError, match="negative"):
        load_world(-3)
    with pytest.raises(UserError, match="road file"):
        load_world("5", orthophoto="photo.tif")
