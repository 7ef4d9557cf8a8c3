"""Top-down maps: the picture, its transform and the sidecar."""

import json

import cv2
import numpy as np
import pytest

from uavpatrol.errors import UserError
from uavpatrol.sim.map_render import MAP_MARGIN_M, MapTransform, render_map, write_map
from uavpatrol.sim.world import load_world


@pytest.fixture(scope="module")
def world():
    return load_world(4)


def test_transform_round_trip_and_homography():
    t = MapTransform(0.5, -100.0, 200.0, 400, 600)
    u, v = t.px_from_xy(-100.0, 200.0)
    assert (u, v) == (-0.5, -0.5)  # the top-left corner of pixel (0, 0)
    x, y = t.xy_from_px(*t.px_from_xy(12.3, -45.6))
    assert (x, y) == pytest.approx((12.3, -45.6))
    h = t.image_from_ground
    p = h @ np.array([12.3, -45.6, 1.0])
    assert p[:2] == pytest.approx(np.array(t.px_from_xy(12.3, -45.6)))
    assert MapTransform.from_dict(t.to_dict()) == t


def test_map_covers_the_roads_and_shows_them(world, tmp_path):
    image, t = render_map(world, max_size_px=1024)
    xmin, ymin, xmax, ymax = world.roads.bounds_m
    assert max(image.shape[:2]) == 1024
    assert t.metres_per_px == pytest.approx((max(xmax - xmin, ymax - ymin) + 2 * MAP_MARGIN_M) / 1024)
    highway = max(world.roads.roads, key=lambda r: r.width_m)
    mid, _ = world.roads.point_at(highway.id, highway.length_m / 3)
    u, v = (int(round(float(c))) for c in t.px_from_xy(*mid))
    b, g, r = image[v, u].astype(int)
    assert max(b, g, r) - min(b, g, r) < 25  # grey asphalt under the highway's centre line
    out = write_map(world, tmp_path / "map.png", max_size_px=512)
    written = cv2.imread(str(out))
    assert max(written.shape[:2]) == 512
    sidecar = json.loads((tmp_path / "map.json").read_text())
    assert MapTransform.from_dict(sidecar["transform"]).width_px == written.shape[1]
    assert sidecar["world"]["seed"] == 4


def test_bad_map_requests(world, tmp_path):
    with pytest.raises(UserError, match=r"\.png"):
        write_map(world, tmp_path / "map.jpg")
    with pytest.raises(ValueError, match="coarser scale"):
        render_map(world, metres_per_px=0.05, max_size_px=2048)
