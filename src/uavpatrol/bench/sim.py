"""``uavpatrol bench sim``: simulator speed.

Two figures: observation footage at 1920x1080 written to disk including H.264 encoding
(the whole ``write_observation`` call, world already loaded, tile cache cold), plain and
with the heaviest domain randomisation (:func:`full_look`: a road surface repainted,
shadows and haze in every frame), and closed-loop environment steps per second at the
network's input resolution 400x225 with a simple road-following pilot (so that the view
keeps moving over new ground).
"""

from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

from uavpatrol.bench import BenchResult

FOOTAGE_TARGET_FPS = 20.0
ENV_TARGET_STEPS_PER_S = 300.0


def full_look():
    """The costliest look `dataset build --look` can draw: every recording with a repainted road
    surface (snow, the one with the most texture work), shadows and haze."""
    from uavpatrol.sim.looks import LookConfig

    return LookConfig(surface_chance=1.0, shadow_chance=1.0, haze_chance=1.0, surfaces=("snow",))


def add_arguments(group) -> None:
    group.add_argument("--sim-world", default="0", help="world seed or road file for bench sim (default 0)")
    group.add_argument("--sim-frames", type=int, default=450, help="observation frames to film (default 450)")
    group.add_argument("--sim-steps", type=int, default=3000, help="env steps to take (default 3000)")


def road_following_action(info: dict, speed_mps: float = 5.0) -> tuple[float, float, float]:
    """Fly along the road below: turn towards its heading, slide towards its centre line."""
    from uavpatrol.geometry.conventions import wrap_angle_rad

    truth = info["truth"]
    heading_error = float(wrap_angle_rad(truth["road_heading_rad"] - info["pose"]["yaw_rad"]))
    return speed_mps, -0.5 * truth["offset_m"], 1.0 * heading_error


class Clock:
    """Wall time, CPU time of the whole process and of the calling thread [s], from creation."""

    def __init__(self):
        self.load = os.getloadavg()[0]
        self._wall, self._cpu, self._thread = time.perf_counter(), time.process_time(), time.thread_time()

    def read(self) -> dict:
        return {"seconds": time.perf_counter() - self._wall, "cpu_s": time.process_time() - self._cpu,
                "main_thread_cpu_s": time.thread_time() - self._thread, "load_before": self.load}


def time_footage(world, frames: int, look=None) -> dict:
    """Film ``frames`` frames at 1920x1080 to a temporary folder, with ``look`` (a LookConfig or
    None). ``free_2core_fps`` is what two otherwise idle cores would give: the main thread
    (rendering) and the rest (encoding) run side by side, so the slower of the main thread's
    CPU time and half the total bounds it."""
    from uavpatrol.sim.observe import ObservationConfig, write_observation

    config = ObservationConfig(frames=frames, seed=0, look=look)
    with tempfile.TemporaryDirectory() as tmp:
        clock = Clock()
        write_observation(world, config, Path(tmp) / "footage", progress=False)
        t = clock.read()
    busiest_s = max(t["main_thread_cpu_s"], t["cpu_s"] / 2)
    return {**t, "frames": frames, "fps": frames / t["seconds"], "free_2core_fps": frames / busiest_s,
            "encoder": f"x264 {config.preset}, crf {config.crf}, {config.encoder_threads} threads"}


def time_env(world, steps: int) -> dict:
    from uavpatrol.sim.env import EnvConfig, PatrolEnv

    env = PatrolEnv(world, EnvConfig(observation_order="bgr"))
    _, info = env.reset(seed=0)
    clock = Clock()
    travelled, resets = 0.0, 0
    for _ in range(steps):
        _, _, terminated, truncated, info = env.step(road_following_action(info))
        travelled += abs(info["pose"]["forward_mps"]) * env.config.dt_s
        if terminated or truncated:
            _, info = env.reset()
            resets += 1
    t = clock.read()
    return {**t, "steps": steps, "steps_per_s": steps / t["seconds"], "free_core_steps_per_s": steps / t["cpu_s"],
            "travelled_m": travelled, "resets": resets}


def run(args) -> BenchResult:
    from uavpatrol.sim.world import load_world

    world = load_world(args.sim_world)
    footage = time_footage(world, args.sim_frames)
    looked = time_footage(load_world(args.sim_world), args.sim_frames, full_look())
    env = time_env(load_world(args.sim_world), args.sim_steps)
    rows = [
        ("observation footage 1920x1080, incl. H.264 encoding, wall clock [frames/s]", f"{footage['fps']:.1f}",
         f">= {FOOTAGE_TARGET_FPS:.0f}"),
        ("  the same from CPU time, 2 free cores [frames/s]", f"{footage['free_2core_fps']:.1f}",
         f">= {FOOTAGE_TARGET_FPS:.0f}"),
        ("  CPU per frame: all threads / rendering thread [ms]",
         f"{1e3 * footage['cpu_s'] / footage['frames']:.1f} / {1e3 * footage['main_thread_cpu_s'] / footage['frames']:.1f}",
         "-"),
        ("footage as above with the full look (road surface, shadows, haze), wall clock [frames/s]",
         f"{looked['fps']:.1f}", f">= {FOOTAGE_TARGET_FPS:.0f}"),
        ("  the same from CPU time, 2 free cores [frames/s]", f"{looked['free_2core_fps']:.1f}",
         f">= {FOOTAGE_TARGET_FPS:.0f}"),
        ("  CPU per frame: all threads / rendering thread [ms]",
         f"{1e3 * looked['cpu_s'] / looked['frames']:.1f} / {1e3 * looked['main_thread_cpu_s'] / looked['frames']:.1f}",
         "-"),
        ("closed-loop env steps at 400x225, wall clock [steps/s]", f"{env['steps_per_s']:.0f}",
         f">= {ENV_TARGET_STEPS_PER_S:.0f}"),
        ("  the same from CPU time, 1 free core [steps/s]", f"{env['free_core_steps_per_s']:.0f}",
         f">= {ENV_TARGET_STEPS_PER_S:.0f}"),
    ]
    notes = [
        f"world {world.name}; footage: {footage['frames']} frames in {footage['seconds']:.1f} s "
        f"(load average {footage['load_before']:.1f} before), rendering in the main thread, {footage['encoder']} "
        "in a second thread, tile cache cold at the start; with the full look "
        f"{looked['frames']} frames in {looked['seconds']:.1f} s (load average {looked['load_before']:.1f} before)",
        f"env: {env['steps']} steps in {env['seconds']:.1f} s (load average {env['load_before']:.1f} before), "
        f"road-following pilot at 5 m/s, {env['travelled_m']:.0f} m flown, {env['resets']} resets, "
        "photometric effects on",
        "the CPU-time rows say what the code does on idle cores; the wall-clock rows what it did on the "
        "machine as shared at the time (other jobs running drive them down)",
    ]
    return BenchResult("sim", "Simulator speed", rows, notes,
                       numbers={"footage_fps": round(footage["fps"], 2),
                                "footage_free_2core_fps": round(footage["free_2core_fps"], 2),
                                "footage_look_fps": round(looked["fps"], 2),
                                "footage_look_free_2core_fps": round(looked["free_2core_fps"], 2),
                                "env_steps_per_s": round(env["steps_per_s"], 1),
                                "env_free_core_steps_per_s": round(env["free_core_steps_per_s"], 1)})
