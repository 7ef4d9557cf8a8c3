"""``uavpatrol simulate observe|map|serve``: observation footage, top-down maps and the served
drone of the built-in simulator (``serve``: :mod:`uavpatrol.cli.simulate_serve`)."""

from __future__ import annotations

import argparse
import math

from pathlib import Path

from uavpatrol.cli import simulate_serve
from uavpatrol.cli.common import add_quiet
from uavpatrol.errors import UserError
from uavpatrol.fileio import ensure_writable_parent


def register(subparsers) -> None:
    parser = subparsers.add_parser("simulate", help="the built-in simulator: observation footage, maps, a served drone")
    commands = parser.add_subparsers(dest="simulate_command", metavar="WHAT", required=True)

    observe = commands.add_parser(
        "observe", help="film a navigator walking the roads: video.mp4, truth.csv, meta.json",
        description="A follow-me drone films the navigator walking a world's roads: OUT/video.mp4, the exact "
                    "labels and homographies of every frame (truth.csv) and meta.json. Label the video with "
                    "`uavpatrol label run OUT/video.mp4 --box-from-truth OUT/truth.csv --out DATASET`.")
    _world_arguments(observe)
    observe.add_argument("--seed", type=int, default=0, help="observation seed: walk, tracker, camera effects")
    observe.add_argument("--frames", type=int, default=300, help="number of frames (default 300)")
    observe.add_argument("--out", required=True, help="output folder (replaced if it exists)")
    observe.add_argument("--fps", type=float, default=30.0, help="frames per second of the video (default 30)")
    observe.add_argument("--width", type=int, default=1920, help="frame width [px] (even)")
    observe.add_argument("--height", type=int, default=1080, help="frame height [px] (even)")
    observe.add_argument("--hfov", type=float, default=70.0, help="horizontal field of view [deg]")
    observe.add_argument("--altitude", type=float, default=60.0, help="flight altitude [m]")
    observe.add_argument("--pitch", type=float, default=0.0, help="camera pitch from nadir [deg], 0..45")
    observe.add_argument("--no-photometric", action="store_true", help="no exposure, blur, noise or colour effects")
    observe.add_argument("--perfect-tracker", action="store_true",
                         help="the drone holds the navigator exactly on the target point, facing the walk")
    observe.add_argument("--route", help="comma-separated node ids the navigator walks first, e.g. 3,7,12")
    observe.add_argument("--weave", type=float, default=0.0, metavar="METRES",
                         help="a weaving walk: sway this far to either side of the road every 4-8 s (default 0: none)")
    add_quiet(observe)
    observe.set_defaults(handler=run_observe)

    draw = commands.add_parser("map", help="draw the world top-down as a PNG (+ a .json with its transform)")
    _world_arguments(draw)
    draw.add_argument("--out", required=True, help="output .png")
    draw.add_argument("--metres-per-px", type=float, help="map scale (default: fit into 2048 px)")
    draw.set_defaults(handler=run_map)

    simulate_serve.register_serve(commands)


def _world_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--world", default="0",
                        help="world seed (0-999 train/tune, >= 1000 evaluation) or road file (.osm, .osm.pbf, "
                             ".geojson, .shp, .gpkg, .graphml)")
    parser.add_argument("--highways", default="default", metavar="CLASSES",
                        help="highway classes of a road file: 'default' (all but motorways and steps), 'all', "
                             "or a comma-separated list such as default,motorway")
    parser.add_argument("--orthophoto", help="GeoTIFF or PNG used as the ground (with a road file)")
    parser.add_argument("--gsd", type=float, help="ground sample distance [m/px] of a PNG orthophoto")


def _route(text: str | None) -> tuple[int, ...]:
    if not text:
        return ()
    try:
        return tuple(int(v) for v in text.split(","))
    except ValueError:
        raise UserError(f"--route {text!r} is not a list of node ids; write e.g. --route 3,7,12") from None


def _load_world(args):
    from uavpatrol.sim.world import load_world
    from uavpatrol.sim.road_import import parse_highways

    try:
        highways = parse_highways(args.highways)
    except ValueError as exc:
        raise UserError(f"--highways: {exc}") from None
    return load_world(args.world, orthophoto=args.orthophoto, gsd_m=args.gsd, highways=highways)


def observation_config(args):
    """The :class:`ObservationConfig` of the command line; UserError naming a bad option."""
    from uavpatrol.sim.navigator import NavigatorConfig
    from uavpatrol.sim.observe import ObservationConfig
    from uavpatrol.sim.photometric import PhotometricConfig
    from uavpatrol.sim.tracking_drone import TrackerConfig

    if args.frames <= 0:
        raise UserError(f"--frames {args.frames}: give a positive number of frames")
    if not 0.0 <= args.pitch <= 45.0:
        raise UserError(f"--pitch {args.pitch}: the camera pitch must lie in 0..45 deg from nadir")
    if not args.weave >= 0.0:
        raise UserError(f"--weave {args.weave}: give the sway to either side in metres, 0 or more")
    try:
        tracker = TrackerConfig(altitude_m=args.altitude, pitch_from_nadir_rad=math.radians(args.pitch),
                                perfect=args.perfect_tracker)
        return ObservationConfig(
            frames=args.frames, seed=args.seed, fps=args.fps, width_px=args.width, height_px=args.height,
            hfov_deg=args.hfov, tracker=tracker, photometric=PhotometricConfig(enabled=not args.no_photometric),
            route=_route(args.route), navigator=NavigatorConfig(weave_m=args.weave),
        )
    except ValueError as exc:
        raise UserError(f"{exc}; fix that option") from exc


def run_observe(args) -> int:
    from uavpatrol.sim.observe import write_observation

    config = observation_config(args)
    ensure_writable_parent(Path(args.out))
    world = _load_world(args)
    out = write_observation(world, config, args.out, progress=not args.quiet)
    print(f"wrote {config.frames} frames of {world.name} to {out}/ (video.mp4, truth.csv, meta.json)")
    return 0


def run_map(args) -> int:
    from uavpatrol.sim.map_render import write_map

    world = _load_world(args)
    out = write_map(world, args.out, metres_per_px=args.metres_per_px)
    print(f"wrote the map of {world.name} to {out} (transform in {out.with_suffix('.json')})")
    return 0
