"""``uavpatrol test-views`` and ``uavpatrol branch-recall``: test views from world geometry, and branch recall."""

from __future__ import annotations

import argparse
from pathlib import Path

from uavpatrol.cli.common import add_quiet, default_model, frame_size


def register(subparsers) -> None:
    views = subparsers.add_parser(
        "test-views", help="labelled test views from world geometry: real imagery (Longmont) or junction walks",
        description="Walk the navigator over worlds, film it from 40-100 m at 0-30 deg pitch and write one "
                    "dataset folder per world (labels.csv from the exact geometry, images/), which "
                    "`uavpatrol evaluate` and `uavpatrol branch-recall` read. --longmont makes worlds of the "
                    "dgsamples WorldView chips of Longmont (evaluation only: never train on them); --worlds "
                    "makes procedural worlds (seeds >= 1000 are held out for evaluation; views of training "
                    "seeds 0-999 are training data, with --look domain-randomised).",
    )
    source = views.add_mutually_exclusive_group(required=True)
    source.add_argument("--longmont", metavar="DGSAMPLES_DIR",
                        help="the unpacked dgsamples package (folder holding wv2_longmont_1k), or 'installed'")
    source.add_argument("--worlds", metavar="SEEDS", help="procedural world seeds, e.g. 1000-1019")
    views.add_argument("--out", required=True, type=Path, metavar="ROOT", help="one folder per world under ROOT")
    views.add_argument("--walks", type=int, default=15, help="walks per world (default 15)")
    views.add_argument("--views-per-walk", type=int, default=10, help="views per walk (default 10)")
    views.add_argument("--view-every", type=float, default=1.0, metavar="S",
                       help="seconds of walking between a walk's views (default 1)")
    views.add_argument("--size", default="1920x1080", metavar="WxH", help="frame size [px] (default 1920x1080)")
    views.add_argument("--look", action="store_true",
                       help="with --worlds: domain randomisation as `dataset build --look` (road surface, colour or "
                            "grey, shadows, haze, vignetting), altitude 30-120 m, pitch 0-30 deg and field of "
                            "view 55-90 deg drawn per walk")
    views.add_argument("--junction-share", type=float, default=None,
                       help="share of walks started 2-25 m before a junction (default 0.5 for --longmont, "
                            "1 for --worlds)")
    views.add_argument("--bend-share", type=float, default=0.0,
                       help="share of walks started 0-8 m before a sharp bend (L-corner; default 0)")
    views.add_argument("--yaw-lag", type=float, default=0.0, metavar="S",
                       help="the camera faces the way the walker faced up to S seconds before each view, as a "
                            "drone's yaw lags the road at corners (default 0: the walker's heading now)")
    views.add_argument("--straight-on", type=float, default=0.0, metavar="P",
                       help="chance that the walker goes straight on at a junction where a road does (default 0: "
                            "a random branch; as `dataset build --straight-on` at 1)")
    views.add_argument("--seed", type=int, default=0,
                       help="seed of the walks and camera draws; world k of the list uses SEED + k (default 0)")
    add_quiet(views)
    views.set_defaults(handler=run_views)

    recall = subparsers.add_parser(
        "branch-recall", help="share of frames before a junction in which every visible branch has a candidate",
        description="Run every model over folders of `uavpatrol test-views` and report branch recall at 3- "
                    "and 4-way junctions: frames 0-20 m before a junction in which every branch visible in "
                    "the view has a candidate within 15 deg at the controller's threshold.",
    )
    recall.add_argument("--data", nargs="+", required=True, metavar="FOLDER", help="folders of `test-views`")
    recall.add_argument("--models", nargs="+", default=None, metavar="RUN_OR_FILE",
                        help="RUN folders, .pt checkpoints or .onnx exports (default: the shipped model)")
    recall.add_argument("--threshold", type=float, default=None,
                        help="candidate threshold (default: the controller's, 0.3)")
    recall.add_argument("--out", type=Path, default=None, metavar="JSON", help="also write the report here")
    add_quiet(recall)
    recall.set_defaults(handler=run_recall)


def run_views(args: argparse.Namespace) -> int:
    from uavpatrol.errors import UserError
    from uavpatrol.evaluation.real_imagery import longmont_world, prepare_longmont_grounds
    from uavpatrol.evaluation.views import ViewsConfig, write_views
    from uavpatrol.sim.looks import CameraRanges, LookConfig
    from uavpatrol.sim.world import procedural_world
    from uavpatrol.workflow.recordings import parse_seed_ranges

    width, height = frame_size(args.size, "--size")
    if args.view_every <= 0:
        raise UserError(f"--view-every must be positive seconds, got {args.view_every}")
    if args.yaw_lag < 0:
        raise UserError(f"--yaw-lag must be zero or positive seconds, got {args.yaw_lag}")
    if not 0.0 <= args.straight_on <= 1.0:
        raise UserError(f"--straight-on is a chance in [0, 1], got {args.straight_on}")
    camera = {}
    if args.look:
        if args.longmont is not None:
            raise UserError("--look randomises the simulator's ground and the Longmont chips are real imagery: "
                            "leave out --look")
        ranges = CameraRanges()
        camera = dict(altitude_m=ranges.altitude_m, pitch_deg=ranges.pitch_deg, hfov_deg=ranges.hfov_deg,
                      look=LookConfig())
    if args.longmont is not None:
        share = 0.5 if args.junction_share is None else args.junction_share
        grounds = prepare_longmont_grounds(None if args.longmont == "installed" else args.longmont,
                                           args.out / ".grounds")
        worlds = [(name, lambda path=path: longmont_world(path), False) for name, path in grounds.items()]
    else:
        share = 1.0 if args.junction_share is None else args.junction_share
        worlds = [(f"world-{seed}", lambda seed=seed: procedural_world(seed), True)
                  for seed in parse_seed_ranges(args.worlds)]
    if not (0.0 <= args.bend_share and args.bend_share + share <= 1.0 + 1e-9):
        raise UserError(f"--bend-share {args.bend_share} and --junction-share {share} must each lie in [0, 1] and "
                        "add up to at most 1: give a smaller --junction-share")
    total = 0
    for index, (name, make, effects) in enumerate(worlds):
        config = ViewsConfig(walks=args.walks, views_per_walk=args.views_per_walk, view_every_s=args.view_every,
                             junction_share=share, bend_share=args.bend_share, max_yaw_lag_s=args.yaw_lag,
                             straight_on=args.straight_on,
                             width_px=width, height_px=height, camera_effects=effects,
                             seed=args.seed + index, **camera)
        count = write_views(make(), config, args.out / name, progress=not args.quiet)
        print(f"{args.out / name}: {count} views")
        total += count
    print(f"{total} views; evaluate them with `uavpatrol evaluate --data {args.out}/*/ --models ...` "
          f"and `uavpatrol branch-recall --data ... --models ...`")
    return 0


def run_recall(args: argparse.Namespace) -> int:
    from uavpatrol.evaluation.branch_runner import branch_recall_report, recall_lines
    from uavpatrol.fileio import atomic_write_json

    report = branch_recall_report(args.data, args.models or [default_model()], args.threshold,
                                  progress=not args.quiet)
    print("\n".join(recall_lines(report)))
    if args.out is not None:
        atomic_write_json(args.out, report)
        print(f"\nreport written to {args.out}")
    return 0
