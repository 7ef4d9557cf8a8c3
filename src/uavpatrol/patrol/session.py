"""One patrol from the command line's arguments to its output folder (the I/O around the runner).

``patrol_to_folder`` loads the world, the policy (a model file or ``oracle``), the route
(``auto``: generated from the world, see :mod:`uavpatrol.patrol.route`) and the
instructions (the route's own map instructions unless an instructions file is given,
format in :mod:`uavpatrol.patrol.runner`), flies it and writes, atomically,
``OUT/report.json``, ``track.csv``, ``route.json``, ``route.png``, ``video.mp4``, the
flight log ``flight.jsonl`` (the runtime's messages, as a flight writes them; ``uavpatrol
replay OUT/flight.jsonl`` replays it) and, when asked, ``OUT/views/``: the views the
network saw, labelled from the route (:mod:`uavpatrol.patrol.flight_views`), a dataset
folder ``uavpatrol train`` reads.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from uavpatrol.control.config import ControllerConfig
from uavpatrol.errors import UserError
from uavpatrol.evaluation.views import write_view_folder
from uavpatrol.fileio import atomic_output_dir, read_json
from uavpatrol.policy.loading import load_policy
from uavpatrol.policy.road_edges import DEFAULT_EDGE_REFINEMENT, EdgeRefinementConfig
from uavpatrol.patrol.flight_views import FlightViewRecorder
from uavpatrol.patrol.report import OverlayVideo, draw_route, write_outputs
from uavpatrol.patrol.route import Route, corner_instructions, generate_route, instruction_placement_warnings
from uavpatrol.patrol.runner import PatrolConfig, PatrolResult, run_patrol
from uavpatrol.runtime.operator_inputs import load_instructions
from uavpatrol.sim.env import EnvConfig, PatrolEnv
from uavpatrol.sim.map_render import render_map

VIEWS = "views"
"""The folder of the patrol's labelled views, when recorded."""
FLIGHT_LOG = "flight.jsonl"
"""The patrol's flight log in its folder, as ``uavpatrol fly --log`` writes one (``uavpatrol replay`` reads it)."""


def load_route(spec: str, world, seed: int, length_m: float = 1000.0, turns: int = 3) -> Route:
    """``auto`` (generated, deterministic per ``seed``) or a route.json path; UserError otherwise."""
    if spec == "auto":
        try:
            return generate_route(world.roads, seed, length_m=length_m, turns=turns)
        except ValueError as exc:
            raise UserError(f"world {world.name}: {exc}") from exc
    try:
        route = Route.from_dict(read_json(spec, "route"))
        route.polyline(world.roads)
    except (ValueError, KeyError, IndexError) as exc:
        raise UserError(f"route {spec}: {exc}; give a route.json written for this world or --route auto") from exc
    return route


def route_instructions(path: str | None, route: Route):
    """(map instructions, timed inputs): the route's own unless ``path`` names an
    instructions file (:func:`uavpatrol.runtime.operator_inputs.load_instructions`)."""
    if path is None:
        return list(route.instructions), []
    return load_instructions(path)


def fly(world, policy, route: Route, map_instructions, timed, controller_config: ControllerConfig,
        env_config: EnvConfig, seed: int, on_frame=None, on_progress=None, flight_log: Path | None = None,
        recorder: FlightViewRecorder | None = None) -> PatrolResult:
    env = PatrolEnv(world, env_config)
    if recorder is not None:
        recorder.fly_in(env)
        on_frame = recorder.frame_seen if on_frame is None else _both(on_frame, recorder.frame_seen)
    result = run_patrol(env, route, policy, controller_config, map_instructions, timed, PatrolConfig(), seed,
                        on_frame=on_frame, on_progress=on_progress, flight_log=flight_log)
    result.report["world"] = world.to_meta()
    result.report["env"] = {"altitude_m": env_config.altitude_m, "hfov_deg": env_config.hfov_deg,
                            "gps_noise": env_config.gps.enabled, "frame_px": [env_config.width_px,
                                                                              env_config.height_px]}
    result.report["seed"] = seed
    return result


def _both(first, second):
    def on_frame(*frame):
        first(*frame)
        second(*frame)
    return on_frame


@dataclass(frozen=True)
class PatrolRequest:
    """What one patrol flies and what its folder keeps (``uavpatrol patrol``'s options)."""

    policy: str
    """``oracle`` (at the true pose) or a model file / RUN folder."""
    route: str = "auto"
    """``auto`` (generated from the world and ``seed``) or a route.json path."""
    instructions: str | None = None
    """An instructions file; None: the route's own map instructions."""
    seed: int | None = None
    """Route and GPS-noise seed; None: the world's seed (0 for a road file)."""
    route_length_m: float = 1000.0
    turns: int = 3
    """Junction instructions of an ``auto`` route."""
    corners: bool = False
    """A map instruction on every sharp corner of the route as well (listed under
    ``corner_instructions`` in the report)."""
    edges: EdgeRefinementConfig | None = DEFAULT_EDGE_REFINEMENT
    """The road-edge refinement of a model's prediction (None: the network alone)."""
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    env: EnvConfig = field(default_factory=lambda: EnvConfig(observation_order="bgr"))
    video: bool = True
    """Write ``video.mp4`` with the prediction overlay."""
    map_px: int = 1024
    """Size of ``route.png`` (0: none)."""
    threads: int | None = None
    """ONNX Runtime's intra-op threads (None: its default)."""
    progress: bool = True
    """Show a progress bar."""
    record_views_every: int = 0
    """Keep every so many frames' view, labelled from the route, in ``OUT/views/`` (0: none)."""


def patrol_to_folder(world, request: PatrolRequest, out: Path, on_warning=None) -> dict:
    """Fly one patrol and write its folder; returns the report. ``on_warning`` is given
    each warning (a sentence) before the flight; the report keeps them under ``warnings``."""
    seed = (world.seed or 0) if request.seed is None else request.seed
    controller_config, env_config = request.controller, request.env
    video, map_px, progress, policy_spec = request.video, request.map_px, request.progress, request.policy
    policy = load_policy(request.policy, world, request.threads, request.edges, oracle_at="truth")
    route = load_route(request.route, world, seed, request.route_length_m, request.turns)
    map_instructions, timed = route_instructions(request.instructions, route)
    at_corners = list(corner_instructions(route, world.roads)) if request.corners else []
    map_instructions = list(map_instructions) + at_corners
    warnings = instruction_placement_warnings(map_instructions, world.roads)
    for warning in warnings if on_warning is not None else ():
        on_warning(warning)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=round(route.length_m), unit="m", desc=f"patrol {world.name} {policy.name}")

    def advance(progress_m):
        bar.update(round(progress_m) - bar.n)

    with atomic_output_dir(out) as folder:
        sink = OverlayVideo(folder / "video.mp4", env_config.width_px, env_config.height_px,
                            round(1.0 / env_config.dt_s), controller_config.candidate_threshold,
                            env_config.dt_s) if video else None
        recorder = (FlightViewRecorder(route, world.roads, request.record_views_every)
                    if request.record_views_every else None)
        try:
            result = fly(world, policy, route, map_instructions, timed, controller_config, env_config, seed,
                         on_frame=sink, on_progress=advance if bar is not None else None,
                         flight_log=folder / FLIGHT_LOG, recorder=recorder)
        except BaseException:
            if sink is not None:
                sink.abort()
            raise
        finally:
            if bar is not None:
                bar.close()
        if sink is not None:
            sink.close()
        result.report["warnings"] = warnings
        result.report["corner_instructions"] = [i.to_dict() for i in at_corners]
        used = getattr(policy, "edges", None)
        result.report["model"] = {"spec": policy_spec, "source": getattr(getattr(policy, "predictor", None),
                                                                         "source", policy_spec),
                                  "edge_refinement": None if used is None else used.to_dict()}
        picture = None
        if map_px > 0:
            image, transform = render_map(world, max_size_px=map_px)
            track = [(r["x_m"], r["y_m"]) for r in result.rows]
            picture = draw_route(image, transform, route.polyline(world.roads), route, track, map_instructions)
        if recorder is not None:
            result.report["views"] = write_view_folder(
                folder / VIEWS, recorder.views,
                {"world": world.to_meta(), "patrol": {"policy": policy_spec, "seed": seed,
                                                      "every_frames": request.record_views_every}})
        write_outputs(folder, result.report, result.rows, picture, route)
    return result.report
