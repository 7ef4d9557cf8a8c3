"""The walker ``simulate-serve --walker`` films: its pace (exact numbers), its place in the
served frames and its truth."""
import math

import numpy as np
import pytest

from uavpatrol.sim.env import EnvConfig, GpsConfig, PatrolEnv
from uavpatrol.sim.lead_walker import LeadWalkerConfig, ahead_of_m, paced_speed_mps
from uavpatrol.sim.server import WALKER_TRUTH_COLUMNS, ServeConfig, SimServer


def test_the_walker_keeps_its_place_at_the_drones_pace():
    config = LeadWalkerConfig(keep_ahead_m=-4.0, catch_up_s=2.0, max_speed_mps=15.0)
    assert paced_speed_mps(config, -4.0, 8.0) == 8.0  # in place: the drone's speed
    assert paced_speed_mps(config, -8.0, 8.0) == 10.0  # 4 m behind its place: 2 m/s faster
    assert paced_speed_mps(config, 0.0, 1.0) == 0.0  # far ahead of a slow drone: it waits
    assert paced_speed_mps(config, -100.0, 10.0) == 15.0  # never above the top speed
    assert ahead_of_m((3.0, 4.0), (0.0, 0.0), math.pi / 2) == pytest.approx(4.0)


def test_bad_walker_settings_are_refused():
    with pytest.raises(ValueError, match="ahead of the drone"):
        LeadWalkerConfig(keep_ahead_m=500.0)
    with pytest.raises(ValueError, match="top speed"):
        LeadWalkerConfig(max_speed_mps=0.0)


def test_the_served_frame_shows_the_walker_where_its_truth_says(world, tmp_path):
    env = PatrolEnv(world, EnvConfig(altitude_m=30.0, gps=GpsConfig(enabled=False), observation_order="bgr"))
    server = SimServer(env, ServeConfig(sim_port=None, mavlink=None, walker=LeadWalkerConfig()), seed=0)
    server.open()
    plain = server._state.image_bgr.copy()
    filmed = server._film_walker(server._state)
    row = server.walker_truth[0]
    changed = np.argwhere(np.any(filmed != plain, axis=2))  # (v, u) of the walker's pixels
    u, v = changed[:, 1], changed[:, 0]
    # within the truth's box, give or take the 2 px of anti-aliasing, and filling most of it
    assert row["box_x"] - 2 <= u.min() and u.max() <= row["box_x"] + row["box_w"] + 2
    assert row["box_y"] - 2 <= v.min() and v.max() <= row["box_y"] + row["box_h"] + 2
    assert u.max() - u.min() >= 0.8 * row["box_w"] and v.max() - v.min() >= 0.8 * row["box_h"]
    assert (row["step"], row["time_s"], row["direction"]) == (0, 0.0, None)  # labelled with the next step
    path = server.write_walker_truth(tmp_path / "truth.csv")
    assert path.read_text().splitlines()[0] == ",".join(WALKER_TRUTH_COLUMNS)


def test_without_a_walker_there_is_no_walker_truth(world, tmp_path):
    env = PatrolEnv(world, EnvConfig(gps=GpsConfig(enabled=False), observation_order="bgr"))
    server = SimServer(env, ServeConfig(sim_port=None, mavlink=None), seed=0)
    with pytest.raises(ValueError, match="films no walker"):
        server.write_walker_truth(tmp_path / "truth.csv")
