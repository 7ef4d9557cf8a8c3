import math

import numpy as np
import pytest

from uavpatrol.geometry.conventions import wrap_angle_rad
from uavpatrol.sim.env import EnvConfig, GpsConfig, PatrolEnv, StartPose
from uavpatrol.sim.photometric import PhotometricConfig
from uavpatrol.sim.world import load_world


@pytest.fixture(scope="module")
def world():
    return load_world(7)


@pytest.fixture(scope="module")
def junction_road(world):
    """A road of at least 60 m whose end node is a junction."""
    roads = world.roads
    return next(r for r in roads.roads if r.length_m > 60 and roads.degree(r.end_node) >= 3
                and r.start_node != r.end_node)


def test_reset_starts_aligned_on_a_road_at_the_start_of_a_long_route(world):
    env = PatrolEnv(world)
    observation, info = env.reset(seed=11)
    assert observation.shape == (225, 400, 3) and observation.dtype == np.uint8
    truth = info["truth"]
    assert truth["road_id"] == env.route[0].road_id and abs(truth["offset_m"]) < 1e-6
    assert abs(float(wrap_angle_rad(truth["road_heading_rad"] - info["pose"]["yaw_rad"]))) < 1e-6
    lengths = [world.roads.road(leg.road_id).length_m for leg in env.route]
    assert sum(lengths) >= 1000.0 and sum(lengths[:-1]) < 1000.0
    assert info["battery_pct"] == 100.0 and info["time_s"] == 0.0


def test_forward_command_flies_along_the_heading_at_the_commanded_speed(world, junction_road):
    env = PatrolEnv(world, EnvConfig(photometric=PhotometricConfig(enabled=False), gps=GpsConfig(enabled=False)))
    env.reset(seed=1, start=StartPose(road_id=junction_road.id, arc_m=5.0))
    yaw = env.state.yaw_rad
    for _ in range(50):  # 5 s = 10 velocity time constants
        env.step((4.0, 0.0, 0.0))
    x0, y0 = env.state.x_m, env.state.y_m
    for _ in range(20):
        _, reward, terminated, truncated, info = env.step((4.0, 0.0, 0.0))
    moved = (env.state.x_m - x0, env.state.y_m - y0)
    assert math.hypot(*moved) == pytest.approx(8.0, rel=1e-3)
    assert math.atan2(moved[1], moved[0]) == pytest.approx(yaw, abs=1e-9)
    assert info["pose"]["forward_mps"] == pytest.approx(4.0, rel=1e-4)
    assert info["gps"] is None and not truncated


def test_positive_yaw_rate_turns_left(world, junction_road):
    env = PatrolEnv(world)
    env.reset(seed=2, start=StartPose(road_id=junction_road.id, arc_m=5.0))
    yaw0 = env.state.yaw_rad
    for _ in range(20):
        env.step((0.0, 0.0, 0.4))
    turned = float(wrap_angle_rad(env.state.yaw_rad - yaw0))
    assert 0.55 < turned < 0.8  # 2 s at 0.4 rad/s, less the 0.25 s lag
    _, _, _, _, info = env.step((0.0, 0.0, 0.4))
    assert info["pose"]["yaw_rate_rps"] > 0.39


def test_truth_gives_offset_and_the_next_intersection_ahead(world, junction_road):
    env = PatrolEnv(world)
    _, info = env.reset(seed=3, start=StartPose(road_id=junction_road.id, arc_m=20.0, offset_m=1.5))
    truth = info["truth"]
    assert truth["road_id"] == junction_road.id and truth["offset_m"] == pytest.approx(1.5, abs=1e-6)
    assert truth["road_width_m"] == junction_road.width_m
    ahead = truth["next_intersection"]
    assert ahead["node_id"] == junction_road.end_node and ahead["kind"] == "junction"
    assert ahead["distance_m"] == pytest.approx(junction_road.length_m - 20.0, abs=0.05)
    expected = sorted(b.heading_rad for b in world.roads.branches(junction_road.end_node)
                      if b.road_id != junction_road.id)
    assert sorted(ahead["branch_headings_rad"]) == pytest.approx(expected)


def test_same_seed_same_rollout(world):
    runs = []
    for _ in range(2):
        env = PatrolEnv(world)
        obs, info = env.reset(seed=21)
        frames = [obs]
        for k in range(10):
            obs, reward, *_, info = env.step((3.0, 0.5 * math.sin(k), 0.1))
            frames.append(obs)
        runs.append((frames, info))
    assert all(np.array_equal(a, b) for a, b in zip(runs[0][0], runs[1][0]))
    assert runs[0][1] == runs[1][1]


def test_gps_is_a_few_metres_off_and_the_battery_drains(world):
    env = PatrolEnv(world, EnvConfig(photometric=PhotometricConfig(enabled=False), width_px=64, height_px=36))
    env.reset(seed=4)
    errors = []
    for _ in range(600):
        *_, info = env.step((0.0, 0.0, 0.0))
        errors.append((info["gps"]["x_m"] - info["pose"]["x_m"], info["gps"]["y_m"] - info["pose"]["y_m"]))
    radial = np.linalg.norm(errors, axis=1)
    assert 0.5 < np.median(radial) < 5.0 and radial.max() < 15.0
    assert info["battery_pct"] == pytest.approx(100.0 - 60.0 * 100.0 / (25 * 60), rel=1e-6)
    lat, lon = world.lat_lon_from_xy(info["gps"]["x_m"], info["gps"]["y_m"])
    assert (info["gps"]["lat_deg"], info["gps"]["lon_deg"]) == (lat, lon)


def test_malformed_actions_are_refused(world):
    env = PatrolEnv(world)
    with pytest.raises(RuntimeError, match="reset"):
        env.step((1.0, 0.0, 0.0))
    env.reset(seed=0)
    with pytest.raises(ValueError, match="shape"):
        env.step((1.0, 0.0))
    with pytest.raises(ValueError, match="finite"):
        env.step((1.0, float("nan"), 0.0))


def test_the_episode_end_says_why_it_ended(world, junction_road):
    """Sideways off the road until farther than ``max_road_distance_m`` from every centre
    line: terminated, and ``info["end_reason"]`` says so; a short ``max_time_s`` truncates."""
    quiet = dict(photometric=PhotometricConfig(enabled=False), gps=GpsConfig(enabled=False))
    env = PatrolEnv(world, EnvConfig(max_road_distance_m=6.0, **quiet))
    env.reset(seed=1, start=StartPose(road_id=junction_road.id, arc_m=5.0))
    ends = []
    for _ in range(100):   # 3 m/s sideways: 6 m within ~3 s (nearer roads only lengthen it)
        _, _, terminated, truncated, info = env.step((0.0, 3.0, 0.0))
        ends.append((terminated, truncated, info["end_reason"]))
        if terminated:
            break
    assert ends[-1] == (True, False, "over 6 m from every road") and abs(info["truth"]["offset_m"]) > 6.0
    assert all(reason is None for _, _, reason in ends[:-1])
    env = PatrolEnv(world, EnvConfig(max_time_s=1.0, **quiet))
    env.reset(seed=1, start=StartPose(road_id=junction_road.id, arc_m=5.0))
    reasons = [env.step((2.0, 0.0, 0.0))[4]["end_reason"] for _ in range(10)]   # 10 Hz
    assert reasons == [None] * 9 + ["time limit (1 s)"]


def test_a_start_heading_picks_the_way_along_a_curved_road():
    from dataclasses import replace

    from uavpatrol.sim.roads import Road, RoadNetwork

    # a road east 100 m, then north 100 m: 15 m from either end it heads east or south
    road = Road(0, 0, 1, np.array([(0.0, 0.0), (100.0, 0.0), (100.0, 100.0)]), 7.0)
    bend = replace(load_world(7), roads=RoadNetwork({0: (0.0, 0.0), 1: (100.0, 100.0)}, [road]))
    env = PatrolEnv(bend, EnvConfig(gps=GpsConfig(enabled=False)))
    _, info = env.reset(seed=0, start=StartPose(road_id=0, heading_rad=-math.pi / 2, arc_m=15.0))
    assert (info["pose"]["x_m"], info["pose"]["y_m"]) == pytest.approx((100.0, 85.0), abs=1e-6)
    _, info = env.reset(seed=0, start=StartPose(road_id=0, heading_rad=0.3, arc_m=15.0))
    assert (info["pose"]["x_m"], info["pose"]["y_m"]) == pytest.approx((15.0, 0.0), abs=1e-6)
