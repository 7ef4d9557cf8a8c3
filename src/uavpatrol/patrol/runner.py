"""Closed-loop patrols: the flight's loop flies the simulator's drone along a route at 10 Hz.

Each period is one tick of the :class:`~uavpatrol.runtime.loop.RuntimeLoop` that
``uavpatrol fly`` runs: the camera frame -> the policy's prediction -> the
:class:`~uavpatrol.runtime.pilot.Pilot` (watchdog, operator inputs, the controller, which
sees only the noisy GPS fix, the heading and the battery, and the safety limits) -> one
command -> :class:`~uavpatrol.patrol.env_link.EnvLink` -> :class:`uavpatrol.sim.env.PatrolEnv`.
The frame is scored against the truth (:mod:`uavpatrol.sim.scores`) and the route's
progress tracked on the true position (:class:`uavpatrol.patrol.route.RouteProgress`).

The patrol ends when the route is completed, the drone has landed, it is farther than
``off_route_abort_m`` from the route for ``off_route_abort_s``, the env ends the episode,
or ``max_time_s`` has passed.

Instructions file (``--instructions FILE``): :mod:`uavpatrol.control.instruction_file`.
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from uavpatrol.control.command import Command
from uavpatrol.control.config import ControllerConfig
from uavpatrol.control.controller import ControlStep
from uavpatrol.control.instruction_file import TimedInput
from uavpatrol.control.instructions import Instruction
from uavpatrol.control.state_machine import PatrolState
from uavpatrol.models.decode import Prediction
from uavpatrol.patrol.env_link import EnvLink
from uavpatrol.patrol.route import Route, RouteProgress
from uavpatrol.policy.base import Policy
from uavpatrol.policy.oracle import TruthPolicy
from uavpatrol.runtime.bus import MessageBus
from uavpatrol.runtime.flightlog import FlightLogWriter, flight_header
from uavpatrol.runtime.loop import LoopConfig, RuntimeLoop
from uavpatrol.runtime.operator_inputs import timed_operator
from uavpatrol.runtime.pilot import Pilot, TickResult, prediction_from_info
from uavpatrol.runtime.watchdog import WatchdogConfig
from uavpatrol.sim.env import PatrolEnv, StartPose
from uavpatrol.sim.scores import frame_scores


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


def run_patrol(env: PatrolEnv, route: Route, policy: Policy, controller_config: ControllerConfig,
               map_instructions: list[Instruction], timed: list[TimedInput] = (),
               config: PatrolConfig | None = None, seed: int = 0,
               on_frame: Callable[[np.ndarray, Prediction | None, ControlStep], None] | None = None,
               on_progress: Callable[[float], None] | None = None,
               bus: MessageBus | None = None, flight_log: Path | None = None) -> PatrolResult:
    """Fly ``route`` once through the flight's loop (:class:`~uavpatrol.runtime.loop.RuntimeLoop`
    and :class:`~uavpatrol.runtime.pilot.Pilot`) over :class:`~uavpatrol.patrol.env_link.EnvLink`.
    ``on_frame`` sees every frame with the prediction the controller used (None when the
    policy failed on it) and the decision, ``on_progress`` the route progress [m] after every
    step; every runtime message goes to ``bus``, and to the flight log ``flight_log`` when
    given (it replays with ``uavpatrol replay``)."""
    config = config or PatrolConfig()
    leg_road, _ = route.legs[0]
    frame, info = env.reset(seed=seed, start=StartPose(road_id=leg_road, heading_rad=route.start_yaw_rad,
                                                       arc_m=route.start_arc_m))
    if isinstance(policy, TruthPolicy):
        policy.fly_in(env)
    link = EnvLink(env)
    link.observe(frame, info)
    home_m = (info["pose"]["x_m"], info["pose"]["y_m"])
    pilot = Pilot(controller_config, WatchdogConfig(), link.expected_telemetry_period_s, home_m,
                  list(map_instructions))
    bus = bus or MessageBus()
    loop = RuntimeLoop(link, policy, pilot, bus, LoopConfig(rate_hz=1.0 / env.config.dt_s, preview_every=0),
                       [timed_operator(entry) for entry in timed], clock=link.clock)
    track = _Track(env, route, config)
    max_time = config.max_time_s or 3.0 * route.length_m / controller_config.cruise_speed_mps + 60.0
    end_reason = f"time limit ({max_time:.0f} s)"
    with contextlib.ExitStack() as closing:
        if flight_log is not None:
            writer = FlightLogWriter(flight_log, flight_header(link.name, controller_config, pilot.watchdog.config,
                                                              link.expected_telemetry_period_s, home_m,
                                                              map_instructions))
            closing.callback(writer.close)
            bus.add_callback(writer.write)
        loop.start()
        for _ in range(int(math.ceil(max_time / env.config.dt_s)) + 1):
            result = loop.tick(link.latest_frame())
            decision = result.step or _held_step(result, pilot)
            prediction_info = loop.prediction
            fresh = prediction_info is not None and prediction_info.frame_index == link.latest_frame().index
            prediction = prediction_from_info(prediction_info) if fresh else None
            if on_frame is not None:
                on_frame(frame, prediction, decision)
            track.add(info, link.telemetry(), decision, prediction, prediction_info.latency_ms if fresh else None)
            if on_progress is not None:
                on_progress(track.progress.progress_m)
            end_reason = track.end_reason(pilot.state == PatrolState.LANDED.value, link.handed_over)
            if end_reason is not None:
                break
            frame, _, terminated, truncated, info = env.step(link.command)
            link.observe(frame, info)
            if terminated or truncated:
                end_reason = info["end_reason"]
                break
        else:
            end_reason = f"time limit ({max_time:.0f} s)"
    report = track.report(end_reason)
    report.update({"instruction_outcomes": pilot.controller.instruction_summary(),
                   "policy": {"name": policy.name, "latency_ms": _percentiles(track.latencies_ms)},
                   "controller": controller_config.to_dict()})
    return PatrolResult(track.rows, report, track.notes)


class _Track:
    """What a patrol flew, frame by frame, scored against the simulator's truth."""

    def __init__(self, env: PatrolEnv, route: Route, config: PatrolConfig):
        self.env, self.route, self.config = env, route, config
        self.progress = RouteProgress(route, env.world.roads)
        self.rows: list[dict] = []
        self.notes: list[tuple[float, str]] = []
        self.latencies_ms: list[float] = []
        self.distance_m, self.off_road_frames, self.off_route_since_s = 0.0, 0, None

    def add(self, info: dict, telemetry, decision: ControlStep, prediction: Prediction | None,
            latency_ms: float | None) -> None:
        pose, now, truth = info["pose"], float(info["time_s"]), info["truth"]
        xy = (pose["x_m"], pose["y_m"])
        if self.rows:
            self.distance_m += math.dist((self.rows[-1]["x_m"], self.rows[-1]["y_m"]), xy)
        if latency_ms is not None:
            self.latencies_ms.append(latency_ms)
        self.notes += [(now, n) for n in decision.notes]
        d_score, t_score = frame_scores(self.env.world.roads, self.env.intrinsics, self.env.pose)
        on_road = abs(truth["offset_m"]) <= truth["road_width_m"] / 2.0
        self.off_road_frames += not on_road
        route_distance = self.progress.update(xy)
        c = decision.command
        self.rows.append({
            "step": len(self.rows), "time_s": round(now, 3), "x_m": pose["x_m"], "y_m": pose["y_m"],
            "yaw_deg": math.degrees(pose["yaw_rad"]), "gps_x_m": telemetry.x_m, "gps_y_m": telemetry.y_m,
            "battery_pct": info["battery_pct"], "forward_mps": c.forward_mps, "right_mps": c.right_mps,
            "yaw_rate_rps": c.yaw_rate_rps, "state": decision.state.value, "mode": decision.mode,
            "candidates": " ".join(f"{cand.direction:.3f}" for cand in decision.candidates),
            "chosen": "" if decision.chosen is None else round(decision.chosen.direction, 4),
            "desired": "" if decision.desired_direction is None else round(decision.desired_direction, 4),
            "instruction": "" if decision.instruction_id is None else decision.instruction_id,
            "translation": "" if prediction is None else round(prediction.translation, 4),
            "direction_score": d_score, "translation_score": t_score, "road_offset_m": truth["offset_m"],
            "on_road": int(on_road), "route_progress_m": round(self.progress.progress_m, 2),
            "route_distance_m": round(self.progress.distance_m, 2),
            "policy_ms": "" if latency_ms is None else round(latency_ms, 3),
        })
        self.off_route_since_s = None if route_distance <= self.config.off_route_abort_m else (
            now if self.off_route_since_s is None else self.off_route_since_s)

    def end_reason(self, landed: bool, handed_over: str | None) -> str | None:
        """Why the patrol ends after the latest frame (None: it goes on); ``landed``: the
        pilot's state, ``handed_over``: ``return`` / ``land`` when the loop gave the drone to
        its autopilot."""
        config = self.config
        if self.progress.completed:
            return "route completed"
        if landed or handed_over == "land":
            return "landed"
        if handed_over == "return":
            return "returned home (failsafe)"
        now = self.rows[-1]["time_s"]
        if self.off_route_since_s is not None and now - self.off_route_since_s >= config.off_route_abort_s:
            return f"left the route (over {config.off_route_abort_m:.0f} m away)"
        return None

    def report(self, end_reason: str) -> dict:
        followed = self.progress.followed()
        patrolling = [r for r in self.rows if r["state"] == PatrolState.PATROLLING.value] or self.rows
        return {
            "direction_score": float(np.mean([r["direction_score"] for r in patrolling])),
            "translation_score": float(np.mean([r["translation_score"] for r in patrolling])),
            "distance_m": round(self.distance_m, 2),
            "completed": bool(self.progress.completed),
            "instructions_followed": int(sum(followed)),
            "instructions_total": len(self.route.instructions),
            "followed": followed,
            "off_road_s": round(self.off_road_frames * self.env.config.dt_s, 2),
            "duration_s": round(self.rows[-1]["time_s"], 2),
            "frames": len(self.rows),
            "end_reason": end_reason,
            "route_length_m": self.route.length_m,
            "route_progress_m": round(self.progress.progress_m, 2),
        }


def _percentiles(values_ms: list[float]) -> dict:
    if not values_ms:
        return {"p50": None, "p99": None}
    return {"p50": float(np.percentile(values_ms, 50)), "p99": float(np.percentile(values_ms, 99))}


def _held_step(result: TickResult, pilot: Pilot) -> ControlStep:
    """The decision of a tick the pilot held without the controller (operator stop, watchdog)."""
    c = result.command
    return ControlStep(Command(c.forward_mps, c.right_mps, c.yaw_rate_rps), pilot.controller.state, c.source)
