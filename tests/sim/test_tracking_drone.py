import math

import numpy as np
import pytest

from networks import cross_network, ring_network
from uavpatrol.geometry.camera import CameraIntrinsics, project_ground_points
from uavpatrol.geometry.conventions import wrap_angle_rad
from uavpatrol.sim.navigator import Leg, Navigator, NavigatorConfig
from uavpatrol.sim.tracking_drone import LOOSE_TRACKING, TrackerConfig, TrackingDrone
from uavpatrol.sim.truth import road_at

INTR = CameraIntrinsics.from_hfov(480, 270, 70.0)
DT = 1 / 30
STILL = NavigatorConfig(wander_m=0.0, speed_variation=0.0)


def fly(roads, tracker, seconds, seed=0, nav_config=NavigatorConfig(), start=None):
    nav = Navigator(roads, nav_config, np.random.default_rng(seed), start=start, start_arc_m=0.0 if start else None)
    drone = TrackingDrone(INTR, tracker, np.random.default_rng(seed + 1), nav.state)
    out = []
    for _ in range(round(seconds / DT)):
        n = nav.step(DT)
        out.append((drone.step(n, DT), n))
    return out


def test_perfect_tracker_holds_the_navigator_on_the_target_point_facing_the_walk():
    for pitch in (0.0, 30.0):
        tracker = TrackerConfig(perfect=True, pitch_from_nadir_rad=math.radians(pitch))
        for pose, nav in fly(cross_network(), tracker, 20.0)[::37]:
            seen = project_ground_points(INTR, pose, nav.position_m[None])[0]
            assert seen == pytest.approx((239.5, 0.75 * 269), abs=1e-9)
            assert pose.yaw_rad == pytest.approx(nav.heading_rad, abs=1e-12)
            assert pose.altitude_m == 60.0


def test_yaw_lags_a_steady_turn_by_rate_times_time_constant():
    radius = 30.0
    tracker = TrackerConfig(yaw_time_constant_s=(2.0, 2.0), yaw_drift_rad=0.0, target_drift_frac=(0.0, 0.0),
                            altitude_jitter_m=0.0, position_noise_m=0.0, yaw_noise_rad=0.0)
    run = fly(ring_network(radius), tracker, 40.0, nav_config=STILL, start=Leg(0, True))
    lags = [float(wrap_angle_rad(n.heading_rad - p.yaw_rad)) for p, n in run[-300:]]
    rate = run[-1][1].speed_mps / radius
    assert np.mean(lags) == pytest.approx(rate * 2.0, rel=0.03)


@pytest.mark.slow
def test_imperfect_tracker_keeps_the_navigator_in_view_from_many_angles():
    angles, rows, cols = [], [], []
    roads = cross_network(arm_m=150.0)
    for seed in (0, 10):
        for pose, nav in fly(roads, TrackerConfig(), 200.0, seed=seed)[::3]:
            u, v = project_ground_points(INTR, pose, nav.position_m[None])[0]
            cols.append(u / 479)
            rows.append(v / 269)
            road = road_at(roads, nav.position_m, nav.heading_rad)
            angles.append(math.degrees(float(wrap_angle_rad(pose.yaw_rad - road.heading_rad))))
    angles, rows, cols = np.abs(angles), np.array(rows), np.array(cols)
    assert 0.2 < cols.min() and cols.max() < 0.8 and 0.5 < rows.min() and rows.max() < 0.9
    assert 0.65 < np.median(rows) < 0.78 and abs(np.median(cols) - 0.5) < 0.05
    assert 5.0 < np.median(angles) < 15.0  # observation angles: mostly small ...
    assert 20.0 < np.percentile(angles, 95) < 35.0  # ... up to about 30 deg (beyond: U-turns)


@pytest.mark.slow
def test_loose_tracking_lets_the_navigator_wander_across_the_frame():
    spread = {}
    for name, tracker in (("close", TrackerConfig()), ("loose", TrackerConfig(**LOOSE_TRACKING))):
        cols, angles = [], []
        for seed in (0, 10):
            for pose, nav in fly(cross_network(arm_m=150.0), tracker, 200.0, seed=seed)[::3]:
                cols.append(project_ground_points(INTR, pose, nav.position_m[None])[0][0] / 479)
                angles.append(abs(math.degrees(float(wrap_angle_rad(pose.yaw_rad - nav.heading_rad)))))
        spread[name] = (float(np.std(cols)), float(np.percentile(angles, 90)))
    # the navigator's column: SD ~5 % of the width when tracked closely, ~3x that when loose
    assert spread["close"][0] < 0.07 and spread["loose"][0] > 2.5 * spread["close"][0]
    assert 0.05 < min(cols) and max(cols) < 0.95  # still in view
    assert spread["loose"][1] > spread["close"][1] + 5.0  # and seen at larger angles to the walk


def test_altitude_jitters_a_little_and_same_seed_flies_the_same():
    a = fly(cross_network(), TrackerConfig(), 30.0, seed=4)
    b = fly(cross_network(), TrackerConfig(), 30.0, seed=4)
    assert [p for p, _ in a] == [p for p, _ in b]
    altitudes = np.array([p.altitude_m for p, _ in a])
    assert 0.01 < altitudes.std() < 1.0 and np.abs(altitudes - 60.0).max() < 2.0


def test_bad_tracker_settings_are_refused():
    with pytest.raises(ValueError, match="pitch"):
        TrackerConfig(pitch_from_nadir_rad=math.radians(50.0))
    with pytest.raises(ValueError, match="target point"):
        TrackerConfig(target_row_frac=1.2)
