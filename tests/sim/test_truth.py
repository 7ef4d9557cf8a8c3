import math

import numpy as np
import pytest

from networks import ring_network, straight_network
from uavpatrol.geometry.camera import CameraIntrinsics, CameraPose, project_ground_points
from uavpatrol.geometry.homography import apply_homography
from uavpatrol.sim.navigator import Leg, Navigator, NavigatorConfig, NavigatorState
from uavpatrol.sim.render import draw_navigator
from uavpatrol.sim.tracking_drone import TrackerConfig, TrackingDrone
from uavpatrol.sim.truth import frame_truth, navigator_box, pair_labels

INTR = CameraIntrinsics.from_hfov(640, 360, 70.0)
DT = 1 / 30
STILL = NavigatorConfig(wander_m=0.0, speed_variation=0.0)


def perfect_footage(roads, heading_start, frames, pitch_deg=0.0, seed=0):
    nav = Navigator(roads, STILL, np.random.default_rng(seed), start=heading_start, start_arc_m=5.0)
    cfg = TrackerConfig(perfect=True, pitch_from_nadir_rad=math.radians(pitch_deg))
    drone = TrackingDrone(INTR, cfg, np.random.default_rng(seed), nav.state)
    states = [(drone.pose, nav.state)]
    for _ in range(frames):
        n = nav.step(DT)
        states.append((drone.step(n, DT), n))
    return [frame_truth(INTR, roads, i, i * DT, *states[i], *states[i + 1]) for i in range(frames)]


def test_straight_walk_with_a_perfect_tracker_gives_direction_exactly_zero():
    truths = perfect_footage(straight_network(0.0), Leg(0, True), 60)
    assert {t.direction for t in truths} == {0.0}
    assert {t.translation for t in truths} == {0.0}
    oblique = perfect_footage(straight_network(math.radians(37.0)), Leg(0, True), 60, pitch_deg=30.0)
    assert max(abs(t.direction) for t in oblique) < 1e-12
    assert max(abs(t.translation) for t in oblique) < 1e-12


def test_walk_turning_at_a_known_rate_gives_the_expected_angle():
    radius, speed, lag = 30.0, 1.5, math.radians(10.0)
    rate = speed / radius
    for i in range(5):
        t0, t1 = i * DT, (i + 1) * DT
        here = NavigatorState(t0, radius * np.array([math.cos(rate * t0), math.sin(rate * t0)]),
                              rate * t0 + math.pi / 2, speed)
        there = radius * np.array([math.cos(rate * t1), math.sin(rate * t1)])
        for yaw_lag in (0.0, lag):  # camera yaw behind the walking heading by yaw_lag
            pose = CameraPose(*(here.position_m - [0.0, 0.0]), 60.0, here.heading_rad - yaw_lag)
            direction, _ = pair_labels(INTR, pose, navigator_box(INTR, pose, here), there)
            # The chord of a circle leaves at half the turned angle from the tangent.
            assert direction == pytest.approx((yaw_lag + rate * DT / 2) / (math.pi / 2), abs=1e-9)


def test_simulated_curve_gives_half_the_turn_per_frame_left():
    truths = perfect_footage(ring_network(30.0), Leg(0, True), 400)
    expected = (truths[0].navigator.speed_mps / 30.0) * DT / 2 / (math.pi / 2)
    assert np.mean([t.direction for t in truths[200:]]) == pytest.approx(expected, rel=0.01)


def test_walk_beside_the_image_centre_gives_its_column_as_translation():
    pose = CameraPose(0.0, 0.0, 60.0, math.pi / 2)  # facing north: image right = east
    state = NavigatorState(0.0, np.array([6.0, -3.0]), math.pi / 2, 1.5)
    box = navigator_box(INTR, pose, state)
    _, translation = pair_labels(INTR, pose, box, state.position_m + [0.0, 0.05])
    assert translation == pytest.approx((box.centre_u_px - INTR.cx_px) / (INTR.width_px / 2), abs=1e-12)
    assert translation > 0


def test_box_is_centred_on_the_projected_ground_position_and_holds_the_figure():
    intr = CameraIntrinsics.from_hfov(640, 360, 20.0)  # narrow field: a large navigator
    for pitch_deg, heading in ((0.0, 0.4), (40.0, -2.0)):
        state = NavigatorState(0.0, np.array([1.0, 2.0]), heading, 1.5)
        cfg = TrackerConfig(perfect=True, altitude_m=20.0, pitch_from_nadir_rad=math.radians(pitch_deg))
        pose = TrackingDrone(intr, cfg, np.random.default_rng(0), state).aligned_pose(state, 0.3, 20.0)
        box = navigator_box(intr, pose, state)
        centre = project_ground_points(intr, pose, state.position_m[None])[0]
        assert (box.centre_u_px, box.centre_v_px) == pytest.approx(tuple(centre), abs=1e-9)
        assert box.x_px + box.width_px / 2 == pytest.approx(centre[0], abs=1e-9)
        frame = draw_navigator(np.zeros((360, 640, 3), np.uint8), intr, pose, state)
        rows, cols = np.nonzero(frame.max(axis=2) > 0)
        # Anti-aliased edges may reach one pixel out of the exact outline.
        assert cols.min() >= math.floor(box.x_px) - 1 and cols.max() <= math.ceil(box.x_px + box.width_px) + 1
        assert rows.min() >= math.floor(box.y_px) - 1 and rows.max() <= math.ceil(box.y_px + box.height_px) + 1
        assert cols.max() - cols.min() > box.width_px - 3  # and it is tight across


def test_truth_homography_maps_ground_points_of_the_next_frame_into_this_one():
    truths = perfect_footage(ring_network(30.0), Leg(0, True), 20, pitch_deg=25.0)
    ground = np.array([(x, y) for x in np.linspace(-40, 40, 9) for y in np.linspace(-40, 40, 9)])
    for this, nxt in zip(truths, truths[1:]):
        seen_next = project_ground_points(INTR, nxt.pose, ground)
        seen_here = project_ground_points(INTR, this.pose, ground)
        inside = (seen_next[:, 0] >= 0) & (seen_next[:, 0] < 640) & (seen_next[:, 1] >= 0) & (seen_next[:, 1] < 360)
        assert inside.sum() > 5
        err = np.linalg.norm(apply_homography(this.homography, seen_next[inside]) - seen_here[inside], axis=1)
        assert err.max() < 1e-6
        assert this.homography[2, 2] == 1.0


def test_road_width_fraction_at_nadir_is_width_over_ground_footprint():
    truths = perfect_footage(straight_network(0.3, width_m=8.0), Leg(0, True), 3)
    footprint_m = 2 * 60.0 * math.tan(math.radians(35.0))
    assert truths[0].road_width_frac == pytest.approx(8.0 / footprint_m, rel=1e-9)
    assert truths[0].road.heading_rad == pytest.approx(0.3)
    assert abs(truths[0].road.offset_m) < 1e-9
