"""Orthophotos as the ground: GeoTIFF georeference, PNG plus scale, and their errors."""

import json
import math

import cv2
import numpy as np
import pytest
import tifffile

from uavpatrol.errors import UserError
from uavpatrol.geometry.camera import CameraIntrinsics, CameraPose, image_from_ground
from uavpatrol.sim.orthophoto import utm_to_lat_lon
from uavpatrol.sim.projection import metres_per_degree
from uavpatrol.sim.world import load_world

LON0, LAT0 = 8.0, 47.0  # north-west corner of the photo
SCALE_DEG = 1e-5  # per pixel: 0.761 m east, 1.112 m north


def pattern(h, w):
    """A picture whose pixel (c, r) is BGR (c mod 256, r mod 256, 77)."""
    img = np.empty((h, w, 3), np.uint8)
    img[..., 0] = (np.arange(w) % 256)[None, :]
    img[..., 1] = (np.arange(h) % 256)[:, None]
    img[..., 2] = 77
    return img


@pytest.fixture
def roads(tmp_path):
    """A road across the photo's middle, so the world's origin lies in the photo."""
    path = tmp_path / "roads.geojson"
    coords = [[LON0 + 50 * SCALE_DEG, LAT0 - 150 * SCALE_DEG], [LON0 + 350 * SCALE_DEG, LAT0 - 150 * SCALE_DEG]]
    path.write_text(json.dumps({"type": "LineString", "coordinates": coords}))
    return path


def write_geotiff(path, bgr, georeferenced=True):
    geokeys = (1, 1, 0, 3, 1024, 0, 1, 2, 1025, 0, 1, 1, 2048, 0, 1, 4326)  # geographic, PixelIsArea, WGS84
    tags = [(33550, "d", 3, (SCALE_DEG, SCALE_DEG, 0.0), False),
            (33922, "d", 6, (0.0, 0.0, 0.0, LON0, LAT0, 0.0), False),
            (34735, "H", len(geokeys), geokeys, False)]
    tifffile.imwrite(path, np.ascontiguousarray(bgr[..., ::-1]), photometric="rgb", extratags=tags if georeferenced else [])
    return path


def pixel_seen_below(world, x_m, y_m, gsd_m):
    """The colour at the centre of a small nadir view above (x, y)."""
    camera = CameraIntrinsics.from_hfov(41, 41, 2 * math.degrees(math.atan(41 * gsd_m / 2 / 50.0)))
    view = world.render_view(image_from_ground(camera, CameraPose(x_m, y_m, 50.0, 0.0)), 41, 41)
    return view[20, 20].astype(int)


def test_geotiff_orthophoto_is_placed_by_its_coordinates(tmp_path, roads):
    photo = write_geotiff(tmp_path / "photo.tif", pattern(300, 400))
    world = load_world(str(roads), orthophoto=str(photo))
    meta = world.to_meta()["orthophoto"]
    assert meta["size_px"] == [400, 300]
    assert meta["gsd_m"] == pytest.approx(math.sqrt(0.7606 * 1.1117), rel=1e-3)
    for col, row in ((123, 45), (300, 250), (10, 290)):
        lat = LAT0 - (row + 0.5) * SCALE_DEG
        lon = LON0 + (col + 0.5) * SCALE_DEG
        x, y = world.xy_from_lat_lon(lat, lon)
        b, g, r = pixel_seen_below(world, x, y, 0.8)
        assert (abs(b - col % 256), abs(g - row % 256), r) <= (1, 1, 77) and r == 77


def test_png_orthophoto_with_a_scale_is_centred_on_the_roads(tmp_path, roads):
    photo = tmp_path / "photo.png"
    cv2.imwrite(str(photo), pattern(201, 301))
    world = load_world(str(roads), orthophoto=str(photo), gsd_m=0.5)
    b, g, _ = pixel_seen_below(world, 0.0, 0.0, 0.5)
    assert (b, g) == (150, 100)  # the middle pixel (150, 100) lies at the origin
    b, g, _ = pixel_seen_below(world, 20.0, -10.0, 0.5)
    assert (b, g) == (190, 120)  # 40 px east, 20 px south


def test_orthophoto_errors(tmp_path, roads):
    png = tmp_path / "photo.png"
    cv2.imwrite(str(png), pattern(20, 20))
    with pytest.raises(UserError, match="no scale.*--gsd"):
        load_world(str(roads), orthophoto=str(png))
    bare = write_geotiff(tmp_path / "bare.tif", pattern(20, 20), georeferenced=False)
    with pytest.raises(UserError, match="bare.tif has no scale"):
        load_world(str(roads), orthophoto=str(bare))
    with pytest.raises(UserError, match="does not exist"):
        load_world(str(roads), orthophoto=str(tmp_path / "nowhere.tif"))
    with pytest.raises(UserError, match="positive"):
        load_world(str(roads), orthophoto=str(png), gsd_m=0.0)
    junk = tmp_path / "junk.png"
    junk.write_bytes(b"not an image")
    with pytest.raises(UserError, match="junk.png"):
        load_world(str(roads), orthophoto=str(junk), gsd_m=0.5)


def test_utm_inverse_on_the_central_meridian_and_symmetric_off_it():
    a, f = 6378137.0, 1 / 298.257223563
    e2 = f * (2 - f)
    phi = np.linspace(0.0, math.radians(47.0), 200001)
    arc = np.trapezoid(a * (1 - e2) / (1 - e2 * np.sin(phi) ** 2) ** 1.5, phi)  # meridian arc to 47 deg
    lat, lon = utm_to_lat_lon(500000.0, 0.9996 * arc, 32)
    assert (float(lat), float(lon)) == pytest.approx((47.0, 9.0), abs=1e-8)
    lat_e, lon_e = utm_to_lat_lon(520000.0, 5200000.0, 32)
    lat_w, lon_w = utm_to_lat_lon(480000.0, 5200000.0, 32)
    assert float(lat_e) == pytest.approx(float(lat_w), abs=1e-10)
    assert float(lon_e) - 9.0 == pytest.approx(9.0 - float(lon_w), abs=1e-10)
    east_per_deg, _ = metres_per_degree(float(lat_e))
    assert float(lon_e) - 9.0 == pytest.approx(20000.0 / 0.9996 / east_per_deg, rel=1e-4)
