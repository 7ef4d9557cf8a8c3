import json

import cv2
import numpy as np
import pytest
import tifffile

from uavpatrol.errors import UserError
from uavpatrol.evaluation.real_imagery import (
    LONGMONT_CHIPS, LONGMONT_ROADS, find_dgsamples, pansharpen, prepare_longmont_grounds, tone_map,
    write_ground_geotiff,
)
from uavpatrol.sim.orthophoto import load_orthophoto, utm_to_lat_lon
from uavpatrol.sim.projection import xy_from_lat_lon
from uavpatrol.sim.world import load_world

EASTING_M, NORTHING_M = 487547.0, 4443553.0
"""The north-west corner of the Longmont chips (UTM zone 13N)."""


def test_tone_map_stretches_percentiles_to_the_full_range():
    out = tone_map(np.arange(101, dtype=np.uint16), (1.0, 99.0))
    assert out.dtype == np.uint8
    assert (out[0], out[1], out[50], out[99], out[100]) == (0, 0, 128, 255, 255)  # (50 - 1) * 255 / 98 = 127.5


def test_pansharpen_keeps_the_colour_and_takes_the_brightness():
    rgb = np.array([[[1.0, 2.0, 3.0], [0.0, 0.0, 0.0]]])
    np.testing.assert_allclose(pansharpen(np.array([[4.0, 5.0]]), rgb), [[[2.0, 4.0, 6.0], [0.0, 0.0, 0.0]]])


def test_ground_geotiff_is_placed_by_its_utm_coordinates(tmp_path):
    image = np.zeros((40, 60, 3), np.uint8)
    image[10, 20] = (255, 0, 0)  # one red pixel (RGB order), column 20, row 10
    path = write_ground_geotiff(tmp_path / "g.tif", image, (0.5, 0.5), (0.0, 0.0, 0.0, EASTING_M, NORTHING_M, 0.0))
    lat, lon = utm_to_lat_lon(np.array([EASTING_M + 10.25]), np.array([NORTHING_M - 5.25]), 13)
    origin = (float(lat[0]), float(lon[0]))  # the red pixel's centre
    ground = load_orthophoto(path, origin)
    assert ground.gsd_m == pytest.approx(0.5, rel=1e-3)
    pixel = np.linalg.solve(ground.ground_from_pixel, [0.0, 0.0, 1.0])
    np.testing.assert_allclose(pixel[:2], [20.0, 10.0], atol=0.02)
    assert ground.image[10, 20].tolist() == [0, 0, 255]  # BGR


def fake_dgsamples(root):
    """A folder laid out like the dgsamples package, with small chips tagged as its are (no UTM zone key)."""
    geokeys = (1, 1, 0, 3, 1024, 0, 1, 1, 1025, 0, 1, 1, 2048, 0, 1, 4326)
    rng = np.random.default_rng(0)
    for chip in LONGMONT_CHIPS:
        for rel, shape, gsd in ((chip.pan, (64, 64), 0.5), (chip.multispectral, (8, 16, 16), 2.0)):
            if rel is None or (root / rel).exists():
                continue
            (root / rel).parent.mkdir(parents=True, exist_ok=True)
            tie = (0.5, 0.5, 0.0, EASTING_M + gsd / 2, NORTHING_M - gsd / 2, 0.0)
            planar = {"photometric": "minisblack", "planarconfig": "separate"} if len(shape) == 3 else {}
            tifffile.imwrite(root / rel, rng.integers(100, 2000, shape).astype(np.uint16), **planar, extratags=[
                (33550, "d", 3, (gsd, gsd, 0.0), True), (33922, "d", 6, tie, True),
                (34735, "H", len(geokeys), geokeys, True)])
    return root


def test_prepare_grounds_makes_grey_and_colour_geotiffs(tmp_path):
    root = fake_dgsamples(tmp_path / "wheel" / "dgsamples")
    grounds = prepare_longmont_grounds(tmp_path / "wheel", tmp_path / "grounds")
    assert sorted(grounds) == sorted(c.name for c in LONGMONT_CHIPS)
    grey = cv2.imread(str(grounds["wv2-2014-06-20-pan"]), cv2.IMREAD_UNCHANGED)
    colour = tifffile.imread(grounds["wv2-2014-06-20-colour"])
    assert grey.shape == (64, 64) and colour.shape == (64, 64, 3) and colour.dtype == np.uint8
    lat, lon = utm_to_lat_lon(np.array([EASTING_M + 16.0]), np.array([NORTHING_M - 16.0]), 13)
    ground = load_orthophoto(grounds["wv3-2014-10-06-pan"], (float(lat[0]), float(lon[0])))
    np.testing.assert_allclose(ground.describe()["corners_m"], [[-16.0, 16.0], [16.0, -16.0]], atol=0.05)
    assert find_dgsamples(root) == root


def test_missing_dgsamples_says_how_to_install_it(tmp_path):
    with pytest.raises(UserError, match="pip download dgsamples"):
        find_dgsamples(tmp_path / "nowhere")
    with pytest.raises(UserError, match="does not hold the dgsamples Longmont chips"):
        find_dgsamples(tmp_path)


def test_traced_longmont_roads_lie_on_the_chips():
    world = load_world(str(LONGMONT_ROADS))
    assert world.junction_counts()["X"] == 1 and world.junction_counts()["T"] == 3
    lat, lon = utm_to_lat_lon(np.array([EASTING_M, EASTING_M + 1000.0]), np.array([NORTHING_M, NORTHING_M - 1000.0]), 13)
    (x0, x1), (y0, y1) = xy_from_lat_lon(lat, lon, world.origin_lat_lon)
    xmin, ymin, xmax, ymax = world.roads.bounds_m
    assert x0 - 1 <= xmin and xmax <= x1 + 1 and y1 - 1 <= ymin and ymax <= y0 + 1
    features = json.loads(LONGMONT_ROADS.read_text())["features"]
    assert all(set(f["properties"]) == {"name", "highway", "width"} for f in features)
