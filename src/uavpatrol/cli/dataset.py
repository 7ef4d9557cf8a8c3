"""``uavpatrol dataset build|export|import``: simulated recordings, auto-labeled into training/test
folders; and labelled folders to and from a dataset format others read (:mod:`.dataset_exchange`)."""

from __future__ import annotations

import itertools

from uavpatrol.cli.dataset_exchange import register_exchange
from uavpatrol.errors import UserError


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "dataset", help="build auto-labeled datasets from simulated recordings; export and import them")
    commands = parser.add_subparsers(dest="dataset_command", metavar="WHAT", required=True)
    build = commands.add_parser(
        "build", help="film the navigator in several worlds and auto-label the footage (resumable)",
        description="Each world gives one recording: ROOT/NAME/observation (truth) and ROOT/NAME/labeled "
                    "(the auto-labels, for training). Run the same command again to resume.")
    build.add_argument("--worlds", required=True,
                       help="world seeds, e.g. 10-33 (0-999 train/tune; >= 1000 held out for evaluation)")
    build.add_argument("--out", required=True, help="root folder of the recordings")
    build.add_argument("--frames", type=int, default=900, help="frames per recording (30 fps; default 900)")
    build.add_argument("--seed", type=int, default=0, help="observation seed offset (walk, tracker, effects)")
    build.add_argument("--altitudes", default="60", help="comma-separated altitudes [m], used in turn")
    build.add_argument("--pitches", default="0", help="comma-separated camera pitches [deg], used in turn")
    build.add_argument("--no-photometric", action="store_true", help="no exposure/blur/noise effects")
    build.add_argument("--look", action="store_true",
                       help="domain randomisation: each recording draws its road surface (asphalt of four ages, "
                            "concrete, gravel, dirt, wet, snow), colour or grey, shadows, haze, vignetting, "
                            "altitude 30-120 m, pitch 0-30 deg and field of view 55-90 deg from its seed "
                            "(instead of --altitudes and --pitches)")
    build.add_argument("--keep-video", action="store_true", help="keep the observation videos")
    build.add_argument("--junctions", action="store_true",
                       help="start each walk 10-30 m before a junction, so that every recording crosses one")
    build.add_argument("--bends", action="store_true",
                       help="start each walk 5-20 m before a sharp bend (an L-corner, often where two kinds of "
                            "road meet), so that every recording turns one; use --frames 600")
    build.add_argument("--side-paths", action="store_true",
                       help="start each walk 10-30 m before a junction where a narrow path forks off a wider road "
                            "at a shallow angle (15-60 deg), and walk the path; use --frames 600")
    build.add_argument("--straight-on", action="store_true",
                       help="at junctions the walker goes straight on wherever a road does (footage of crossings "
                            "passed straight, with --junctions)")
    build.add_argument("--loose-tracking", action="store_true",
                       help="film with a loose camera operator: the navigator wanders across the frame and the "
                            "heading drifts up to 40 deg off the walk (the road off-centre, as after a drift)")
    build.add_argument("--min-motion", type=float, default=20.0, metavar="PX",
                       help="the labeler's minimum walker motion of a pair, px at 1920 px width (default 20, "
                            "the paper's; ~91 labels the direction to the walker 4 m on at 60 m)")
    build.add_argument("--workers", type=int, default=2, help="parallel worker processes (default 2)")
    build.add_argument("--held-out", action="store_true",
                       help="required for world seeds >= 1000 (evaluation data only, never for training)")
    build.add_argument("--quiet", action="store_true", help="no progress bar")
    build.set_defaults(handler=run_build)

    register_exchange(commands)


def _floats(text: str, what: str) -> list[float]:
    try:
        return [float(v) for v in text.split(",")]
    except ValueError:
        raise UserError(f"cannot read {what} {text!r}: give comma-separated numbers like 50,60,70") from None


def run_build(args) -> int:
    from uavpatrol.workflow.recordings import RecordingSpec, build_recordings, parse_seed_ranges

    worlds = parse_seed_ranges(args.worlds)
    held_out = [w for w in worlds if w >= 1000]
    if held_out and not args.held_out:
        raise UserError(f"world seeds {held_out[0]}.. are held out for evaluation; add --held-out to build a "
                        "test set from them (never train on it), or use seeds 0-999")
    if held_out and len(held_out) != len(worlds):
        raise UserError("mixing held-out (>= 1000) and training (0-999) world seeds in one build; build them apart")
    if args.look and (args.altitudes, args.pitches) != ("60", "0"):
        raise UserError("--look draws each recording's altitude and pitch; leave out --altitudes and --pitches")
    altitudes = itertools.cycle(_floats(args.altitudes, "altitudes"))
    pitches = itertools.cycle(_floats(args.pitches, "pitches"))
    cameras = [(next(altitudes), next(pitches), 70.0) for _ in worlds]
    if args.look:
        from uavpatrol.sim.looks import CameraRanges

        cameras = [CameraRanges().for_seed(args.seed + i) for i in range(len(worlds))]
    specs = [RecordingSpec(str(w), args.seed + i, args.frames, *cameras[i][:2],
                           not args.no_photometric, args.keep_video, hfov_deg=cameras[i][2], look=args.look,
                           junctions=args.junctions,
                           bends=args.bends, straight_on=args.straight_on, side_paths=args.side_paths,
                           loose_tracking=args.loose_tracking, min_motion_px_at_1920=args.min_motion)
             for i, w in enumerate(worlds)]
    folders = build_recordings(specs, args.out, args.workers, progress=not args.quiet)
    print(f"{len(folders)} labeled recordings under {args.out}:")
    for folder in folders:
        print(f"  {folder}")
    return 0
