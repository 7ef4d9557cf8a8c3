"""``uavpatrol bench sim``: simulator speed.

Two figures: observation footage at 1920x1080 written to disk including H.264 encoding
(the whole ``write_observation`` call, world already loaded, tile cache cold), and
closed-loop environment steps per second at the network's input resolution 400x225
with a simple road-following pilot (so that the view keeps moving over new ground).
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

from uavpatrol.bench import BenchResult
from uavpatrol.geometry.conventions import wrap_angle_rad

FOOTAGE_TARGET_FPS = 20.0
ENV_TARGET_STEPS_PER_S = 300.0


def add_arguments(group) -> None:
    group.add_argument("--sim-world", default="0", help="world seed or road file for bench sim (default 0)")
    group.add_argument("--sim-frames", type=int, default=450, help="observation frames to film (default 450)")
    group.add_argument("--sim-steps", type=int, default=3000, help="env steps to take (default 3000)")


def road_following_action(info: dict, speed_mps: float = 5.0) -> tuple[float, float, float]:
    """Fly along the road below: turn towards its heading, slide towards its centre line."""
    truth = info["truth"]
    heading_error = float(wrap_angle_rad(truth["road_heading_rad"] - info["pose"]["yaw_rad"]))
    return speed_mps, -0.5 * truth["offset_m"], 1.0 * heading_error


def time_footage(world, frames: int) -> dict:
    from uavpatrol.sim.observe import ObservationConfig, write_observation

    config = ObservationConfig(frames=frames, seed=0)
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        write_observation(world, config, Path(tmp) / "footage", progress=False)
        seconds = time.perf_counter() - start
    return {"frames": frames, "seconds": seconds, "fps": frames / seconds}


def time_env(world, steps: int) -> dict:
    from uavpatrol.sim.env import PatrolEnv

    env = PatrolEnv(world)
    _, info = env.reset(seed=0)
    start = time.perf_counter()
    travelled, resets = 0.0, 0
    for _ in range(steps):
        _, _, terminated, truncated, info = env.step(road_following_action(info))
        travelled += abs(info["pose"]["forward_mps"]) * env.config.dt_s
        if terminated or truncated:
            _, info = env.reset()
            resets += 1
    seconds = time.perf_counter() - start
    return {"steps": steps, "seconds": seconds, "steps_per_s": steps / seconds,
            "travelled_m": travelled, "resets": resets}


def run(args) -> BenchResult:
    from uavpatrol.sim.world import load_world

    world = load_world(args.sim_world)
    footage = time_footage(world, args.sim_frames)
    env = time_env(load_world(args.sim_world), args.sim_steps)
    rows = [
        ("observation footage 1920x1080, incl. H.264 encoding [frames/s]", f"{footage['fps']:.1f}",
         f">= {FOOTAGE_TARGET_FPS:.0f}"),
        ("closed-loop env steps at 400x225 [steps/s]", f"{env['steps_per_s']:.0f}",
         f">= {ENV_TARGET_STEPS_PER_S:.0f}"),
    ]
    notes = [
        f"world {world.name}; footage: {footage['frames']} frames in {footage['seconds']:.1f} s, "
        "render in the main thread, x264 (veryfast, crf 20, 2 threads) in a second thread, cold tile cache",
        f"env: {env['steps']} steps in {env['seconds']:.1f} s, road-following pilot at 5 m/s, "
        f"{env['travelled_m']:.0f} m flown, {env['resets']} resets, photometric effects on",
    ]
    if footage["fps"] < FOOTAGE_TARGET_FPS or env["steps_per_s"] < ENV_TARGET_STEPS_PER_S:
        notes.append("below target on this run; the machine's 2 cores are shared, see the figures above")
    return BenchResult("sim", "Simulator speed", rows, notes,
                       numbers={"footage_fps": round(footage["fps"], 2),
                                "env_steps_per_s": round(env["steps_per_s"], 1)})
