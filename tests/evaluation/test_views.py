import csv
import json
import math

import cv2
import numpy as np
import pytest

from uavpatrol.evaluation.real_imagery import write_ground_geotiff
from uavpatrol.evaluation.testset import load_test_set
from uavpatrol.evaluation.views import (
    VIEW_COLUMNS, ViewsConfig, flight_pose, flight_view_labels, nearest_on_polyline, walk_views, write_views,
)
from uavpatrol.geometry.camera import CameraIntrinsics, CameraPose, project_ground_points
from uavpatrol.geometry.view import flight_view
from uavpatrol.sim.looks import LookConfig
from uavpatrol.sim.orthophoto import utm_to_lat_lon
from uavpatrol.sim.roads import Road, RoadNetwork
from uavpatrol.sim.world import load_world

INTRINSICS = CameraIntrinsics.from_hfov(1920, 1080, 70.0)


def east_road():
    return RoadNetwork({0: (0.0, 0.0), 1: (200.0, 0.0)}, [Road(0, 0, 1, np.array([[0.0, 0.0], [200.0, 0.0]]), 8.0)])


def test_labels_of_a_nadir_view_beside_a_straight_road():
    pose = CameraPose(50.0, -10.0, 60.0, 0.0)  # facing east, 10 m right of the road
    labels = flight_view_labels(east_road(), INTRINSICS, pose, flight_view(1920, 1080), (50.0, 0.5), 0.0)
    assert labels.direction == 0.0
    assert labels.translation == pytest.approx(-1 / (6 * math.tan(math.radians(35.0))))  # 10 m left at 60 m
    assert labels.road_width_frac == pytest.approx(8 / 60 * INTRINSICS.focal_px / 1920)
    north = CameraPose(50.0, -10.0, 60.0, math.pi / 2)  # facing north while walking east: the road runs right
    assert flight_view_labels(east_road(), INTRINSICS, north, flight_view(1920, 1080), (50.0, 0.0), 0.0).direction \
        == pytest.approx(-1.0)


def test_flight_pose_aims_the_optical_axis_at_the_ground_point():
    pose = flight_pose((30.0, 40.0), math.radians(60.0), 80.0, math.radians(25.0))
    centre = project_ground_points(INTRINSICS, pose, np.array([[30.0, 40.0]]))[0]
    np.testing.assert_allclose(centre, [INTRINSICS.cx_px, INTRINSICS.cy_px], atol=1e-6)


def test_nearest_point_on_a_polyline():
    point, heading = nearest_on_polyline(np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0]]), (12.0, 4.0))
    np.testing.assert_allclose(point, [10.0, 4.0])
    assert heading == pytest.approx(math.pi / 2)


def photo_world_of(tmp_path, name: str, dark_px, lines_m):
    """A 300 m square photo in UTM zone 13N (grey, 0.5 m a pixel) with the rectangles ``dark_px`` (row and column
    slices) painted dark, under the roads ``lines_m``: polylines [m] east and north of the photo's centre."""
    east0, north0, gsd = 487500.0, 4443500.0, 0.5
    image = np.full((600, 600, 3), 110, np.uint8)
    for rows, cols in dark_px:
        image[rows, cols] = 60
    tif = write_ground_geotiff(tmp_path / "ground.tif", image, (gsd, gsd), (0.0, 0.0, 0.0, east0, north0, 0.0))
    centre_e, centre_n = east0 + 150.0, north0 - 150.0
    features = []
    for line in lines_m:
        line = np.asarray(line, float)
        lat, lon = utm_to_lat_lon(centre_e + line[:, 0], centre_n + line[:, 1], 13)
        features.append({"type": "Feature", "properties": {"width": "10"},
                         "geometry": {"type": "LineString", "coordinates": np.stack([lon, lat], 1).tolist()}})
    roads = tmp_path / f"{name}.geojson"
    roads.write_text(json.dumps({"type": "FeatureCollection", "features": features}))
    return load_world(str(roads), orthophoto=str(tif))


@pytest.fixture
def photo_world(tmp_path):
    """A dark crossing of four 120 m roads at the photo's centre."""
    return photo_world_of(tmp_path, "cross", [(slice(290, 310), slice(60, 540)), (slice(60, 540), slice(290, 310))],
                          [[(0, 0), (de, dn)] for de, dn in ((120, 0), (-120, 0), (0, 120), (0, -120))])


def test_views_of_a_photo_world_are_a_test_folder(tmp_path, photo_world):
    config = ViewsConfig(walks=3, views_per_walk=4, altitude_m=(40.0, 45.0), junction_share=1.0,
                         junction_lead_m=(5.0, 10.0), hfov_deg=(60.0, 80.0), look=LookConfig(), seed=3)
    count = write_views(photo_world, config, tmp_path / "views", progress=False)
    with open(tmp_path / "views" / "labels.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == count > 0 and tuple(rows[0]) == VIEW_COLUMNS
    assert cv2.imread(str(tmp_path / "views" / rows[0]["image"])).shape == (100, 400, 3)
    junction_rows = [r for r in rows if r["junction_degree"]]
    assert junction_rows and all(r["junction_degree"] == "4" for r in junction_rows)
    assert any(len(r["branches"].split()) >= 2 for r in junction_rows)
    assert all(40.0 <= float(r["altitude_m"]) <= 45.0 and 0.0 <= float(r["pitch_deg"]) <= 30.0 for r in rows)
    test_set = load_test_set([tmp_path / "views"])
    assert len(test_set) == count and np.all(np.abs(test_set.labels.translation) <= 1.0)
    again = write_views(photo_world, config, tmp_path / "again", progress=False)
    assert again == count and (tmp_path / "again" / "labels.csv").read_text() == \
        (tmp_path / "views" / "labels.csv").read_text()
    meta = json.loads((tmp_path / "views" / "meta.json").read_text())
    assert meta["views"] == count and meta["config"]["look"]["greyscale_chance"] == LookConfig().greyscale_chance


def test_views_config_refuses_bad_ranges():
    with pytest.raises(ValueError):
        ViewsConfig(walks=1, pitch_deg=(0.0, 60.0))
    with pytest.raises(ValueError):
        ViewsConfig(walks=0)


@pytest.fixture
def corner_world(tmp_path):
    """One L-corner: a road from the west turning north at the photo's centre."""
    return photo_world_of(tmp_path, "corner", [(slice(290, 310), slice(40, 310)), (slice(40, 310), slice(290, 310))],
                          [[(-130, 0), (0, 0), (0, 130)]])


def _directions(world, **config):
    base = dict(walks=6, views_per_walk=8, view_every_s=1.0, altitude_m=(50.0, 50.0), pitch_deg=(0.0, 0.0),
                max_yaw_error_deg=0.0, max_offset_frac=0.0, junction_share=0.0, bend_share=1.0,
                bend_lead_m=(2.0, 4.0), seed=5)
    views = [row for walk in range(base["walks"])
             for _, row in walk_views(world, ViewsConfig(**{**base, **config}), walk)]
    return np.array([float(row["direction"]) for row in views])


def test_a_lagging_yaw_shows_the_corner_across_the_view(corner_world):
    # Camera along the walker: the road under the band turns with it, never far from straight ahead.
    # Facing where the walker faced up to 4 s before: some views see the new road at 60 deg or more.
    now, lagging = _directions(corner_world), _directions(corner_world, max_yaw_lag_s=4.0)
    assert len(now) >= 30 and len(lagging) >= 30
    assert np.max(np.abs(now)) < 0.5 <= np.max(np.abs(lagging))
    assert np.sum(np.abs(lagging) >= 2 / 3) >= 3


def test_views_config_refuses_shares_above_one():
    with pytest.raises(ValueError, match="bend_share"):
        ViewsConfig(walks=1, junction_share=0.6, bend_share=0.5)
    with pytest.raises(ValueError, match="max_yaw_lag_s"):
        ViewsConfig(walks=1, max_yaw_lag_s=-1.0)
    with pytest.raises(ValueError, match="straight_on"):
        ViewsConfig(walks=1, straight_on=1.5)
