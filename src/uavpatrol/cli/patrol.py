"""``uavpatrol patrol run`` (one closed-loop patrol), ``patrol bench`` (the side-by-side table) and
``patrol compare`` (two bench runs, patrol by patrol)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from uavpatrol.cli.common import add_quiet, default_model


def register(subparsers) -> None:
    group = subparsers.add_parser("patrol", help="closed-loop patrols in the simulator: one, a bench, a comparison",
                                  description="`patrol run` flies one patrol (`uavpatrol patrol --world ...` "
                                              "means the same), `patrol bench` flies every policy on held-out "
                                              "worlds, `patrol compare` pairs two benches patrol by patrol.")
    commands = group.add_subparsers(dest="patrol_command", metavar="WHAT", required=True)
    parser = commands.add_parser(
        "run", help="fly one patrol in the simulator: policy + controller along a route",
        description="A policy (a model, or 'oracle' on simulator truth) and the controller fly the simulated "
                    "drone at 10 Hz along a route with junction instructions. Writes OUT/report.json, "
                    "track.csv, route.json, route.png and video.mp4 (Fig. 6 overlay).")
    parser.add_argument("--world", required=True, metavar="SEED_OR_FILE",
                        help="world seed (0-999 train/tune, >= 1000 evaluation) or road file (.osm, .osm.pbf, "
                             ".geojson, .shp, .gpkg, .graphml)")
    _highways_argument(parser)
    parser.add_argument("--model", default=None, metavar="RUN_OR_FILE|oracle",
                        help="RUN folder, .pt checkpoint, .onnx export, or 'oracle' (default: the shipped model)")
    parser.add_argument("--route", default="auto", metavar="FILE|auto",
                        help="route.json (see uavpatrol.patrol.route), or auto: 1 km with 3 junction instructions")
    parser.add_argument("--route-length", type=float, default=1000.0, help="auto route length [m] (default 1000)")
    parser.add_argument("--turns", type=int, default=3, help="auto route junction instructions (default 3)")
    parser.add_argument("--instructions", metavar="FILE",
                        help="instructions JSON (see uavpatrol.patrol.runner); default: the route's own")
    parser.add_argument("--corner-instructions", action="store_true",
                        help="also a map instruction on each sharp corner the route turns at (one road turning "
                             "45 deg or more), after the others: at such corners the network often shows the "
                             "road straight ahead until the drone is over them (docs/flying-safely.md)")
    parser.add_argument("--out", required=True, type=Path, metavar="DIR", help="output folder (replaced)")
    parser.add_argument("--seed", type=int, help="route and episode seed (default: the world's seed)")
    parser.add_argument("--altitude", type=float, default=60.0, help="flight altitude [m] (default 60)")
    parser.add_argument("--no-gps-noise", action="store_true", help="exact GPS fixes")
    parser.add_argument("--no-video", action="store_true", help="skip video.mp4")
    parser.add_argument("--map-px", type=int, default=1024, help="route.png size [px]; 0 skips it")
    parser.add_argument("--threads", type=int, default=1, help="ONNX Runtime threads (default 1)")
    parser.add_argument("--record-views", type=int, default=0, metavar="N",
                        help="keep every N-th frame's network view, labelled from the route, in OUT/views/ "
                             "(a dataset folder `uavpatrol train` reads: training on the places a policy's own "
                             "flight drifts into); default 0: none")
    add_quiet(parser)
    parser.add_argument("--controller", metavar="FILE",
                        help='JSON object of controller constants to change, e.g. {"turn_hold_s": 6}')
    parser.add_argument("--no-edge-refinement", action="store_true",
                        help="fly the network's directions as they are: one network run a frame, without the "
                             "mirror averaging and the road-edge refinement "
                             "(uavpatrol.policy.network, road_edges)")
    parser.set_defaults(handler=run)

    bench = commands.add_parser(
        "bench", help="UAVPatrolNet, the oracle and the baselines on the same held-out worlds",
        description="Fly every policy on WORLDS held-out worlds (seeds from 1000), 1 km routes with 3 "
                    "instructions, 60 m, GPS noise on; print and save the side-by-side table.")
    bench.add_argument("--worlds", type=int, default=20,
                       help="number of worlds, or with --road-files routes per file (default 20)")
    bench.add_argument("--road-files", nargs="+", default=None, metavar="FILE",
                       help="fly routes over these road files (.osm, .osm.pbf, .geojson, .shp, .gpkg, .graphml) "
                            "instead of procedural worlds: --worlds routes per file from route seed --first-seed, "
                            "1 km each or the longest of 900-500 m the file holds")
    _highways_argument(bench)
    bench.add_argument("--first-seed", type=int, default=1000, help="first world seed (default 1000, held out)")
    bench.add_argument("--tuning", action="store_true",
                       help="fly tuning worlds (seeds below 1000, e.g. --first-seed 900) instead of held-out ones")
    bench.add_argument("--models", nargs="*", default=None, metavar="NAME=RUN_OR_FILE",
                       help="policies to fly, e.g. uavpatrolnet=runs/a dronet=runs/b trailnet=runs/c; "
                            "'oracle' is always added")
    bench.add_argument("--out", type=Path, default=Path("runs/patrol-bench"), help="output folder")
    bench.add_argument("--threads", type=int, default=1, help="ONNX Runtime threads (default 1)")
    bench.add_argument("--edge-refinement", choices=("on", "off", "both", "no-edges"), default="on",
                       help="the networks with mirror averaging and the road-edge refinement (on, default), "
                            "without them (off), or "
                            "both, side by side (each network twice: twice the time); no-edges: "
                            "mirror averaging without the road-edge refinement, to measure what the refinement earns")
    bench.add_argument("--noise-seeds", type=int, default=1, metavar="K",
                       help="fly every route K times, each under its own draw of GPS noise (default 1); "
                            "one draw per route leaves the completion rate to luck")
    bench.add_argument("--jobs", type=int, default=1, metavar="N",
                       help="worlds flown at once, one process each (default 1; 2 on a 2-core machine)")
    bench.add_argument("--first-noise-draw", type=int, default=0, metavar="K",
                       help="the first GPS-noise draw flown (default 0, each world's own seed; tuning runs "
                            "in docs/benchmarks.md fly draws 1-3: --first-noise-draw 1 --noise-seeds 3)")
    bench.add_argument("--controller", type=Path, default=None, metavar="FILE",
                       help="JSON object of controller constants (control/config.py) for every flight, "
                            "to compare a controller with the defaults on the same worlds")
    bench.add_argument("--corner-instructions", action="store_true",
                       help="also give every route a map instruction on each sharp corner it turns at (one road "
                            "turning 45 deg or more), as a user who knows the road would; not the issue's protocol")
    add_quiet(bench)
    bench.set_defaults(handler=run_bench)

    compare = commands.add_parser(
        "compare", help="two patrol bench runs of the same routes, patrol by patrol",
        description="Pair the patrols two `patrol bench` output folders share (same world, same GPS-noise "
                    "draw): how many each completes, which ones only one of them completes, the exact "
                    "McNemar p-value of that split, and where the failed patrols ended.")
    compare.add_argument("a", type=Path, metavar="A", help="`patrol bench` output folder (e.g. the defaults)")
    compare.add_argument("b", type=Path, metavar="B", help="`patrol bench` output folder (e.g. a variant)")
    compare.add_argument("--policy", metavar="NAME",
                         help="row to compare (default: the first row that is not the oracle)")
    compare.add_argument("--policy-b", metavar="NAME", help="row of B, if it differs from A's")
    compare.set_defaults(handler=run_compare)


def _highways_argument(parser) -> None:
    parser.add_argument("--highways", default="default", metavar="CLASSES",
                        help="highway classes of a road file to patrol: 'default' (all but motorways and steps), "
                             "'all', or a comma-separated list such as default,motorway or residential,service")


def _highways(text: str) -> tuple[str, ...]:
    from uavpatrol.errors import UserError
    from uavpatrol.sim.road_import import parse_highways

    try:
        return parse_highways(text)
    except ValueError as exc:
        raise UserError(f"--highways: {exc}") from None


def _env(args):
    from uavpatrol.sim.env import EnvConfig, GpsConfig

    return EnvConfig(altitude_m=args.altitude, gps=GpsConfig(enabled=not args.no_gps_noise), observation_order="bgr")


def run(args: argparse.Namespace) -> int:
    from uavpatrol.cli.controller_file import load_controller_config
    from uavpatrol.control.config import ControllerConfig
    from uavpatrol.errors import UserError
    from uavpatrol.patrol.session import PatrolRequest, patrol_to_folder
    from uavpatrol.policy.road_edges import DEFAULT_EDGE_REFINEMENT
    from uavpatrol.sim.world import load_world

    if args.record_views < 0:
        raise UserError(f"--record-views must be >= 0 (every N-th frame; 0 records none), got {args.record_views}")
    controller = load_controller_config(args.controller) if args.controller else ControllerConfig()
    world = load_world(args.world, highways=_highways(args.highways))
    request = PatrolRequest(
        policy=args.model or str(default_model()), route=args.route, instructions=args.instructions, seed=args.seed,
        route_length_m=args.route_length, turns=args.turns, corners=args.corner_instructions,
        edges=None if args.no_edge_refinement else DEFAULT_EDGE_REFINEMENT, controller=controller, env=_env(args),
        video=not args.no_video, map_px=args.map_px, threads=args.threads, progress=not args.quiet,
        record_views_every=args.record_views)
    report = patrol_to_folder(world, request, args.out,
                              on_warning=lambda text: print(f"warning: {text}", file=sys.stderr))
    print(f"direction score {report['direction_score']:.1%}, translation score {report['translation_score']:.1%}, "
          f"{report['distance_m']:.0f} m, completed {report['completed']}, instructions "
          f"{report['instructions_followed']}/{report['instructions_total']}"
          f"{_corners_text(report)}, off road {report['off_road_s']:.1f} s "
          f"({report['end_reason']})")
    print(f"written to {args.out}")
    return 0


def _corners_text(report: dict) -> str:
    n = len(report.get("corner_instructions", []))
    return f" (+ {n} on sharp corners)" if n else ""


def run_bench(args: argparse.Namespace) -> int:
    from uavpatrol.cli.controller_file import load_controller_config
    from uavpatrol.patrol.bench import parse_models, patrol_bench

    controller = load_controller_config(args.controller) if args.controller else None
    table = patrol_bench(parse_models(args.models), args.worlds, args.first_seed, args.out, threads=args.threads,
                         tuning=args.tuning, edge_refinement=args.edge_refinement,
                         noise_seeds=args.noise_seeds, jobs=args.jobs, controller=controller,
                         first_noise_draw=args.first_noise_draw, corners=args.corner_instructions,
                         road_files=args.road_files, highways=_highways(args.highways), progress=not args.quiet)
    print(table)
    print(f"written to {args.out}")
    failed = json.loads((args.out / "table.json").read_text())["failure_pictures"]
    if failed:
        print(f"pictures of the {len(failed)} failed patrols: {args.out}/runs/*/*-failed.jpg")
    return 0


def run_compare(args: argparse.Namespace) -> int:
    from uavpatrol.errors import UserError
    from uavpatrol.patrol.compare import comparison_text, read_bench

    name_a, reports_a = read_bench(args.a, args.policy)
    name_b, reports_b = read_bench(args.b, args.policy_b or args.policy)
    try:
        print(comparison_text(f"{name_a} ({args.a})", f"{name_b} ({args.b})", reports_a, reports_b))
    except ValueError as exc:
        raise UserError(f"{args.a} and {args.b}: {exc}; fly both benches on the same worlds and draws") from exc
    return 0
