"""Closed-loop patrols: a policy and the controller fly the simulator's drone along a route at 10 Hz.

Each period: the camera frame -> the policy's prediction -> the
:class:`~uavpatrol.control.controller.PatrolController` (which sees only the noisy GPS
fix, the heading and the battery) -> one command -> :class:`uavpatrol.sim.env.PatrolEnv`.
The frame is scored against the truth (:mod:`uavpatrol.patrol.scores`) and the route's
progress tracked on the true position (:class:`uavpatrol.patrol.route.RouteProgress`).

The patrol ends when the route is completed, the drone has landed, it is farther than
``off_route_abort_m`` from the route for ``off_route_abort_s``, the env ends the episode,
or ``max_time_s`` has passed.

Instructions file (``--instructions FILE``): :mod:`uavpatrol.control.instruction_file`.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from uavpatrol.control.command import Telemetry
from uavpatrol.control.config import ControllerConfig
from uavpatrol.control.controller import ControlStep, PatrolController
from uavpatrol.control.instruction_file import TimedInput
from uavpatrol.control.instructions import Instruction
from uavpatrol.control.oracle import OraclePolicy
from uavpatrol.control.state_machine import PatrolEvent, PatrolState
from uavpatrol.geometry.camera import CameraPose
from uavpatrol.models.decode import Prediction
from uavpatrol.patrol.route import Route, RouteProgress
from uavpatrol.patrol.scores import frame_scores
from uavpatrol.sim.env import PatrolEnv, StartPose


class PatrolPolicy(Protocol):
    name: str

    def predict(self, frame_bgr: np.ndarray, pose: CameraPose) -> Prediction:
        """One prediction for the frame taken from ``pose`` (only the oracle may read the pose)."""


class TruthPolicy:
    """The oracle (:class:`uavpatrol.control.oracle.OraclePolicy`) on the true pose."""

    name = "oracle"

    def __init__(self, oracle: OraclePolicy):
        self.oracle = oracle

    def predict(self, frame_bgr: np.ndarray, pose: CameraPose) -> Prediction:
        return self.oracle.predict(pose.x_m, pose.y_m, pose.yaw_rad)


@dataclass(frozen=True)
class PatrolConfig:
    max_time_s: float | None = None
    """Patrol time limit [s]; None: 3 x the route at cruise speed + 60 s."""
    off_route_abort_m: float = 60.0
    off_route_abort_s: float = 5.0

    def __post_init__(self):
        if self.max_time_s is not None and not self.max_time_s > 0:
            raise ValueError(f"max_time_s must be positive, got {self.max_time_s}")
        if not self.off_route_abort_m > 0 or not self.off_route_abort_s > 0:
            raise ValueError("off-route abort distance and time must be positive")


TRACK_FIELDS = ("step", "time_s", "x_m", "y_m", "yaw_deg", "gps_x_m", "gps_y_m", "battery_pct",
                "forward_mps", "right_mps", "yaw_rate_rps", "state", "mode", "candidates", "chosen",
                "desired", "instruction", "translation", "direction_score", "translation_score",
                "road_offset_m", "on_road", "route_progress_m", "route_distance_m", "policy_ms")


@dataclass
class PatrolResult:
    rows: list[dict]
    """One dict per frame, keys :data:`TRACK_FIELDS`."""
    report: dict
    notes: list[tuple[float, str]] = field(default_factory=list)
    """(time [s], what the controller said)."""


def run_patrol(env: PatrolEnv, route: Route, policy: PatrolPolicy, controller_config: ControllerConfig,
               map_instructions: list[Instruction], timed: list[TimedInput] = (),
               config: PatrolConfig | None = None, seed: int = 0,
               on_frame: Callable[[np.ndarray, Prediction, ControlStep], None] | None = None,
               on_progress: Callable[[float], None] | None = None) -> PatrolResult:
    """Fly ``route`` once; ``on_frame`` sees every frame with its prediction and decision,
    ``on_progress`` the route progress [m] after every step."""
    config = config or PatrolConfig()
    roads = env.world.roads
    leg_road, _ = route.legs[0]
    frame, info = env.reset(seed=seed, start=StartPose(road_id=leg_road, heading_rad=route.start_yaw_rad,
                                                       arc_m=route.start_arc_m))
    controller = PatrolController(controller_config, home_m=(info["pose"]["x_m"], info["pose"]["y_m"]))
    for instruction in map_instructions:
        controller.handle(instruction)
    controller.handle(PatrolEvent.START)
    progress = RouteProgress(route, roads)
    max_time = config.max_time_s or 3.0 * route.length_m / controller_config.cruise_speed_mps + 60.0
    pending = list(timed)
    rows, notes, latencies = [], [], []
    distance, off_road_frames, off_route_since = 0.0, 0, None
    end_reason = f"time limit ({max_time:.0f} s)"
    dt = env.config.dt_s
    previous_xy = None
    for step in range(int(math.ceil(max_time / dt)) + 1):
        pose, now = info["pose"], float(info["time_s"])
        xy = (pose["x_m"], pose["y_m"])
        while pending and pending[0].time_s <= now + 1e-9:
            given = pending.pop(0)
            controller.handle(given.value, given.text)
        camera = env.pose
        tic = time.perf_counter()
        prediction = policy.predict(frame, camera)
        latencies.append((time.perf_counter() - tic) * 1e3)
        gps = info["gps"] or {"x_m": xy[0], "y_m": xy[1]}
        telemetry = Telemetry(now, (gps["x_m"], gps["y_m"]), pose["yaw_rad"], info["battery_pct"] / 100.0)
        out = controller.step(telemetry, prediction, now)
        notes += [(now, n) for n in out.notes]
        if on_frame is not None:
            on_frame(frame, prediction, out)
        d_score, t_score = frame_scores(roads, env.intrinsics, camera)
        truth = info["truth"]
        on_road = abs(truth["offset_m"]) <= truth["road_width_m"] / 2.0
        off_road_frames += not on_road
        if previous_xy is not None:
            distance += math.dist(previous_xy, xy)
        previous_xy = xy
        route_distance = progress.update(xy)
        rows.append(_row(step, now, pose, gps, info["battery_pct"], out, prediction, d_score, t_score,
                         truth["offset_m"], on_road, progress, latencies[-1]))
        if on_progress is not None:
            on_progress(progress.progress_m)
        off_route_since = None if route_distance <= config.off_route_abort_m else (
            now if off_route_since is None else off_route_since)
        if progress.completed:
            end_reason = "route completed"
            break
        if out.state is PatrolState.LANDED:
            end_reason = "landed"
            break
        if off_route_since is not None and now - off_route_since >= config.off_route_abort_s:
            end_reason = f"left the route (over {config.off_route_abort_m:.0f} m away)"
            break
        frame, _, terminated, truncated, info = env.step(out.command.as_tuple())
        if terminated or truncated:
            end_reason = info["end_reason"]
            break
    followed = progress.followed()
    patrolling = [r for r in rows if r["state"] == PatrolState.PATROLLING.value] or rows
    report = {
        "direction_score": float(np.mean([r["direction_score"] for r in patrolling])),
        "translation_score": float(np.mean([r["translation_score"] for r in patrolling])),
        "distance_m": round(distance, 2),
        "completed": bool(progress.completed),
        "instructions_followed": int(sum(followed)),
        "instructions_total": len(route.instructions),
        "followed": followed,
        "off_road_s": round(off_road_frames * dt, 2),
        "duration_s": round(rows[-1]["time_s"], 2),
        "frames": len(rows),
        "end_reason": end_reason,
        "route_length_m": route.length_m,
        "route_progress_m": round(progress.progress_m, 2),
        "instruction_outcomes": controller.instruction_summary(),
        "policy": {"name": policy.name, "latency_ms": {
            "p50": float(np.percentile(latencies, 50)), "p99": float(np.percentile(latencies, 99))}},
        "controller": controller_config.to_dict(),
    }
    return PatrolResult(rows, report, notes)


def _row(step, now, pose, gps, battery_pct, out: ControlStep, prediction: Prediction, d_score, t_score,
         offset_m, on_road, progress: RouteProgress, policy_ms) -> dict:
    c = out.command
    return {
        "step": step, "time_s": round(now, 3), "x_m": pose["x_m"], "y_m": pose["y_m"],
        "yaw_deg": math.degrees(pose["yaw_rad"]), "gps_x_m": gps["x_m"], "gps_y_m": gps["y_m"],
        "battery_pct": battery_pct, "forward_mps": c.forward_mps, "right_mps": c.right_mps,
        "yaw_rate_rps": c.yaw_rate_rps, "state": out.state.value, "mode": out.mode,
        "candidates": " ".join(f"{cand.direction:.3f}" for cand in out.candidates),
        "chosen": "" if out.chosen is None else round(out.chosen.direction, 4),
        "desired": "" if out.desired_direction is None else round(out.desired_direction, 4),
        "instruction": "" if out.instruction_id is None else out.instruction_id,
        "translation": "" if prediction.translation is None else round(prediction.translation, 4),
        "direction_score": d_score, "translation_score": t_score, "road_offset_m": offset_m,
        "on_road": int(on_road), "route_progress_m": round(progress.progress_m, 2),
        "route_distance_m": round(progress.distance_m, 2), "policy_ms": round(policy_ms, 3),
    }
