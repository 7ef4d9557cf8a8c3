"""PatrolEnv through Gymnasium's API: the checker, the registered id, seeds, colour order, options."""

import math
import warnings

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import uavpatrol  # noqa: F401  (registers uavpatrol/Patrol-v0)
from uavpatrol.sim.env import EnvConfig, PatrolEnv, StartPose
from uavpatrol.sim.gym import PATROL_ENV_ID

SMALL = {"width_px": 96, "height_px": 54}
NORMALISE_ADVICE = "we recommend using a symmetric and normalized space"
"""check_env's advice for Box actions outside [-1, 1]: ours are in m/s and rad/s on purpose."""


@pytest.fixture(scope="module")
def world():
    """World 7, made from its seed through the registered id, its ground drawn once."""
    env = gymnasium.make(PATROL_ENV_ID, world=7, **SMALL)
    env.reset(seed=0)
    assert env.unwrapped.world.seed == 7
    return env.unwrapped.world


def checker_warnings(env) -> list[str]:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env)
    return [str(w.message) for w in caught if NORMALISE_ADVICE not in str(w.message)]


def test_check_env_passes_on_the_registered_env(world):
    env = gymnasium.make(PATROL_ENV_ID, world=world, render_mode="rgb_array", **SMALL)
    assert checker_warnings(env.unwrapped) == []
    wrapped = checker_warnings(env)
    assert len(wrapped) == 1 and "different from the unwrapped version" in wrapped[0]
    env.close()


def test_the_spaces_are_the_frame_and_the_papers_command_ranges(world):
    env = gymnasium.make(PATROL_ENV_ID, world=world, **SMALL)
    assert env.observation_space == gymnasium.spaces.Box(0, 255, (54, 96, 3), np.uint8)
    assert env.action_space.high.tolist() == pytest.approx([10.0, 3.0, math.pi / 2], abs=1e-6)
    assert env.action_space.low.tolist() == pytest.approx([-10.0, -3.0, -math.pi / 2], abs=1e-6)
    assert env.metadata["render_modes"] == ["rgb_array"] and env.metadata["render_fps"] == 10.0


def rollout(env, seed: int, steps: int):
    observation, _ = env.reset(seed=seed)
    frames, rewards = [observation], []
    for _ in range(steps):
        observation, reward, *_ = env.step(np.array([6.0, 0.0, 0.05], np.float32))
        frames.append(observation)
        rewards.append(reward)
    return np.stack(frames), rewards


def test_same_seed_same_rollout_exactly(world):
    a = rollout(gymnasium.make(PATROL_ENV_ID, world=world, **SMALL), 5, 15)
    b = rollout(gymnasium.make(PATROL_ENV_ID, world=world, **SMALL), 5, 15)
    assert np.array_equal(a[0], b[0]) and a[1] == b[1]
    c = rollout(gymnasium.make(PATROL_ENV_ID, world=world, **SMALL), 6, 15)
    assert not np.array_equal(a[0], c[0])


def test_rgb_observations_are_the_bgr_frames_reversed_and_render_is_rgb(world):
    rgb = PatrolEnv(world, EnvConfig(**SMALL), render_mode="rgb_array")
    bgr = PatrolEnv(world, EnvConfig(**SMALL, observation_order="bgr"))
    frame_rgb, _ = rgb.reset(seed=2)
    frame_bgr, _ = bgr.reset(seed=2)
    assert np.array_equal(frame_rgb, frame_bgr[:, :, ::-1]) and not np.array_equal(frame_rgb, frame_bgr)
    assert np.array_equal(rgb.render(), frame_rgb) and rgb.render() is not rgb.render()
    assert bgr.render() is None
    with pytest.raises(ValueError, match="observation_order"):
        EnvConfig(observation_order="RGB")
    with pytest.raises(ValueError, match="render_mode"):
        PatrolEnv(world, render_mode="human")


def test_the_start_option_is_the_start_keyword(world):
    road = world.roads.roads[0].id
    env = PatrolEnv(world, EnvConfig(**SMALL))
    _, by_option = env.reset(seed=1, options={"start": {"road_id": road, "arc_m": 5.0}})
    _, by_keyword = env.reset(seed=1, start=StartPose(road_id=road, arc_m=5.0))
    assert by_option == by_keyword and by_option["truth"]["road_id"] == road
    with pytest.raises(ValueError, match="unknown reset options"):
        env.reset(options={"route": 3})
    with pytest.raises(ValueError, match="not both"):
        env.reset(options={"start": StartPose()}, start=StartPose())


def test_the_flights_consumers_refuse_rgb_frames(world):
    from uavpatrol.patrol.env_link import EnvLink
    from uavpatrol.sim.server import ServeConfig, SimServer

    env = PatrolEnv(world, EnvConfig(**SMALL))
    with pytest.raises(ValueError, match='observation_order="bgr"'):
        EnvLink(env)
    with pytest.raises(ValueError, match='observation_order="bgr"'):
        SimServer(env, ServeConfig(host="127.0.0.1", sim_port=0, mavlink=None))
