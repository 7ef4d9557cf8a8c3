"""The tile pyramid: level choice, footprints, mosaics, the LRU cache."""

import math

import numpy as np
import pytest

from uavpatrol.geometry.camera import CameraIntrinsics, CameraPose, image_from_ground
from uavpatrol.sim.ground import TiledGround, footprint_m, level_for_gsd, view_gsd_m
from uavpatrol.sim.surfaces import BASE_GSD_M, MAX_LEVEL, TILE_PX


class IndexTiles:
    """A tile source whose pixels encode where they are: (level, global column mod 256, global row mod 256)."""

    def __init__(self):
        self.calls = []

    def draw(self, level, tx, ty):
        self.calls.append((level, tx, ty))
        cols = (tx * TILE_PX + np.arange(TILE_PX)) % 256
        rows = (-(ty + 1) * TILE_PX + np.arange(TILE_PX)) % 256
        tile = np.empty((TILE_PX, TILE_PX, 3), np.uint8)
        tile[..., 0] = level
        tile[..., 1] = cols[None, :]
        tile[..., 2] = rows[:, None]
        return tile


def test_level_follows_the_ground_sample_distance():
    assert [level_for_gsd(g) for g in (0.01, 0.04, 0.044, 0.06, 0.21, 0.42, 100.0)] == [0, 0, 0, 1, 2, 3, MAX_LEVEL]
    camera = CameraIntrinsics.from_hfov(1920, 1080, 70.0)
    h = image_from_ground(camera, CameraPose(10.0, 20.0, 60.0, 0.3))
    assert view_gsd_m(h, 1920, 1080) == pytest.approx(2 * 60 * math.tan(math.radians(35)) / 1920, rel=1e-3)
    corners = footprint_m(h, 1920, 1080)
    width = np.linalg.norm(corners[1] - corners[0])
    assert width == pytest.approx(2 * 60 * math.tan(math.radians(35)), rel=1e-3)  # 84.0 m across


def test_a_view_above_the_horizon_is_refused():
    camera = CameraIntrinsics.from_hfov(640, 480, 100.0)
    h = image_from_ground(camera, CameraPose(0.0, 0.0, 50.0, 0.0, math.radians(60)))
    with pytest.raises(ValueError, match="horizon"):
        footprint_m(h, 640, 480)


def test_every_view_pixel_samples_the_right_global_texel():
    source = IndexTiles()
    ground = TiledGround(source)
    g = BASE_GSD_M * 2  # a nadir, north-up view with one level-1 texel per pixel
    x0, y1 = -1000 * g, 37 * g  # straddles tiles in both directions
    h = np.array([[1 / g, 0, -x0 / g - 0.5], [0, -1 / g, y1 / g - 0.5], [0, 0, 1.0]])
    view = ground.render(h, 1500, 600)
    assert np.all(view[..., 0] == 1)
    np.testing.assert_array_equal(view[0, :, 1], (np.arange(1500) - 1000) % 256)
    np.testing.assert_array_equal(view[:, 0, 2], (np.arange(600) - 37) % 256)
    assert sorted({(tx, ty) for _, tx, ty in source.calls}) == [(-1, -1), (-1, 0), (0, -1), (0, 0)]


def test_lru_cache_keeps_its_byte_budget():
    source = IndexTiles()
    tile_bytes = TILE_PX * TILE_PX * 3
    ground = TiledGround(source, cache_bytes=3 * tile_bytes)
    for tx in range(5):
        ground.tile(0, tx, 0)
    ground.tile(0, 4, 0)
    assert ground.tiles_drawn == 5 and len(source.calls) == 5  # the last one was cached
    ground.tile(0, 0, 0)  # evicted: drawn again
    assert ground.tiles_drawn == 6
    assert not ground.tile(0, 0, 0).flags.writeable
