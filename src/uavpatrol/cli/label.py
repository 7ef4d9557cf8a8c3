"""``uavpatrol label run|eval|batch|import-patrol|export-patrol``: the auto-labeler (the paper's
Algorithm 1) and its tools (``uavpatrol label VIDEO`` is ``label run VIDEO``; the older
``label-eval`` ... names still work, see :mod:`uavpatrol.cli.main`)."""

from __future__ import annotations

import sys

from uavpatrol.cli.common import add_quiet
from uavpatrol.errors import UserError

METHODS = ("fast", "sift-full")
"""The labeller's methods: :data:`uavpatrol.labeling.pipeline.METHODS` (importing the
pipeline loads OpenCV, too slow for ``--help``; a test keeps the two equal)."""


def _config(args):
    from uavpatrol.labeling.pipeline import LabelConfig

    return LabelConfig(method=args.method, min_motion_px_at_1920=args.min_motion,
                       smoothing_window=args.smoothing, image_format=args.image_format)


def _add_method_options(parser) -> None:
    parser.add_argument("--method", choices=METHODS, default="fast",
                        help="fast (default: sub-pixel patch tracking + optical-flow homographies) or "
                             "sift-full (the paper's CSRT + full-resolution SIFT)")
    parser.add_argument("--min-motion", type=float, default=20.0, metavar="PX",
                        help="minimum warped motion of a pair at 1920 px width, scaled with the width (default 20)")
    parser.add_argument("--smoothing", type=int, default=None, metavar="N",
                        help="directions averaged over N frames (default: 1 for fast, 3 for sift-full)")
    parser.add_argument("--image-format", choices=("png", "jpg"), default="png", help="crop file format")


def register(subparsers) -> None:
    group = subparsers.add_parser(
        "label", help="auto-label navigator videos into training datasets, and check the labels",
        description="`label run VIDEO` labels one video (`uavpatrol label VIDEO ...` means the same), "
                    "`label batch` many, `label eval` compares labels with simulator truth, "
                    "`label import-patrol` / `export-patrol` convert from and to the authors' Patrol Dataset.")
    commands = group.add_subparsers(dest="label_command", metavar="WHAT", required=True)
    label = commands.add_parser("run", help="auto-label a navigator video into a training dataset")
    label.add_argument("video", help="video file, or a folder of frames (sorted by name)")
    boxes = label.add_mutually_exclusive_group()
    boxes.add_argument("--box", metavar="X,Y,W,H",
                       help="navigator box in the start frame [px] (without any box option: draw it on a local page)")
    boxes.add_argument("--box-file", metavar="FILE", help="file holding X,Y,W,H")
    boxes.add_argument("--box-from-truth", metavar="TRUTH_CSV", help="take the box from a simulator truth.csv")
    label.add_argument("--out", required=True, help="output dataset folder")
    label.add_argument("--road-widths", metavar="CSV", help="CSV with frame, road_width_frac (e.g. truth.csv)")
    label.add_argument("--frames", type=int, default=None, metavar="N",
                       help="label at most N frames (from the start frame on)")
    label.add_argument("--start-frame", type=int, default=0, metavar="K",
                       help="first frame to label, the one the box refers to (default 0); for a video "
                            "whose navigator appears later")
    add_quiet(label)
    label.add_argument("--port", type=int, default=8766, help="port of the box-drawing page (default 8766; 0: any)")
    label.add_argument("--no-browser", action="store_true", help="only print the box-drawing page's address")
    _add_method_options(label)
    label.set_defaults(handler=run_label)

    evaluate = commands.add_parser("eval", help="compare auto-labels with simulator truth")
    evaluate.add_argument("dataset", help="folder written by `uavpatrol label`")
    evaluate.add_argument("--truth", required=True, help="truth.csv of the simulated video")
    evaluate.add_argument("--out", help="metrics JSON (default DATASET/metrics.json)")
    evaluate.add_argument("--plot", help="error plot PNG (default beside the metrics)")
    evaluate.set_defaults(handler=run_eval)

    batch = commands.add_parser("batch", help="label many videos (resumable; local workers or Ray)")
    batch.add_argument("input", help="folder of videos (boxes in VIDEO.box or truth.csv, road widths from truth.csv) "
                       "or a manifest CSV (video, box_x, box_y, box_w, box_h[, road_widths])")
    batch.add_argument("--out", required=True, help="output root: one dataset folder per video")
    batch.add_argument("--workers", type=int, default=2, help="worker processes (default 2)")
    batch.add_argument("--ray", metavar="ADDRESS", nargs="?", const="", default=None,
                       help="run on a Ray cluster (ADDRESS, or empty for a local Ray); needs uavpatrol[cluster]")
    batch.add_argument("--frames", type=int, default=None, metavar="N", help="label at most N frames of each video")
    batch.add_argument("--road-widths", default="truth.csv", metavar="NAME",
                       help="road-width CSV (frame, road_width_frac) beside each video of a folder; {video} stands "
                            "for the video's name without suffix (default truth.csv)")
    _add_method_options(batch)
    batch.set_defaults(handler=run_batch)

    imp = commands.add_parser("import-patrol", help="convert the authors' Patrol Dataset into our layout")
    imp.add_argument("root", help="Patrol Dataset root (collections with images/ and a label file)")
    imp.add_argument("--out", required=True, help="output dataset folder")
    imp.set_defaults(handler=run_import)

    exp = commands.add_parser("export-patrol", help="write our datasets in the Patrol Dataset layout")
    exp.add_argument("datasets", nargs="+", help="dataset folders written by `uavpatrol label`")
    exp.add_argument("--out", required=True, help="output root (gets direction/ and translation/)")
    exp.set_defaults(handler=run_export)


def _drawn_box(args):
    """The box the user draws on the local page for the start frame."""
    import webbrowser

    from uavpatrol.labeling.first_box import FirstBoxServer
    from uavpatrol.labeling.frames import FrameSource
    from uavpatrol.labeling.pipeline import validate_box

    with FrameSource(args.video) as source:
        frame = next((bgr for k, bgr, _ in source if k == args.start_frame), None)
        if frame is None:
            raise UserError(f"{args.video} has no frame {args.start_frame}; give a smaller --start-frame")
    height, width = frame.shape[:2]
    try:
        server = FirstBoxServer(frame, args.start_frame, lambda box: validate_box(box, width, height, args.start_frame),
                                args.port).start()
    except OSError as exc:
        raise UserError(f"cannot serve the box page on port {args.port}: {exc.strerror}; give another --port "
                        "or give the box with --box X,Y,W,H") from exc
    print(f"draw the navigator's box in frame {args.start_frame} at {server.url} (Ctrl-C to stop)", flush=True)
    if not args.no_browser:
        webbrowser.open(server.url)
    try:
        box = server.wait()
    finally:
        server.stop()
    print(f"box: --box {','.join(f'{v:g}' for v in box)}", flush=True)
    return box


def _box(args, frame: int = 0):
    from uavpatrol.labeling.batch import parse_box
    from uavpatrol.labeling.truth import first_box

    if not (args.box or args.box_file or args.box_from_truth):
        return _drawn_box(args)
    if args.box:
        return parse_box(args.box, "--box")
    if args.box_file:
        try:
            text = open(args.box_file).read()
        except OSError as exc:
            raise UserError(f"cannot read box file {args.box_file}: {exc.strerror}") from exc
        return parse_box(text, args.box_file)
    return first_box(args.box_from_truth, frame)


def run_label(args) -> int:
    from tqdm import tqdm

    from uavpatrol.labeling.pipeline import label_video
    from uavpatrol.labeling.truth import road_widths
    from uavpatrol.video import video_info

    box = _box(args, args.start_frame)
    widths = road_widths(args.road_widths) if args.road_widths else None
    total = None
    try:
        total = video_info(args.video)["frames"] or None
        total = max(0, total - args.start_frame) if total else total
        total = min(total, args.frames) if total and args.frames else total
    except UserError:
        pass
    bar = tqdm(total=total, unit="frame", file=sys.stderr, disable=args.quiet, desc="labelling")
    try:
        summary = label_video(args.video, box, args.out, _config(args), widths, on_frame=lambda _: bar.update(),
                              max_frames=args.frames, start_frame=args.start_frame)
    finally:
        bar.close()
    print(f"{summary.labelled} of {summary.frames} frames labelled, {summary.skipped} skipped "
          f"({summary.frames_per_second:.1f} frames/s) -> {summary.out_dir}")
    for reason, count in sorted(summary.reasons.items(), key=lambda kv: -kv[1]):
        print(f"  skipped {count}: {reason}")
    if summary.message:
        print(f"warning: {summary.message}", file=sys.stderr)
    if summary.labelled == 0:
        print("uavpatrol: error: no frame could be labelled; see skipped.csv for the reasons", file=sys.stderr)
        return 1
    return 0


def run_eval(args) -> int:
    from uavpatrol.labeling.report import write_report

    metrics, out, plot = write_report(args.dataset, args.truth, args.out, args.plot)
    m = metrics
    print(f"coverage {m.coverage:.1%} ({m.labelled}/{m.frames_with_truth}); within 5 deg {m.within_5_deg:.1%}, "
          f"within 10 deg {m.within_10_deg:.1%}; direction error median {m.median_direction_error_deg:.2f} deg, "
          f"p90 {m.p90_direction_error_deg:.2f} deg; translation MAE {m.translation_mae:.4f}, "
          f"RMSE {m.translation_rmse:.4f}")
    print(f"wrote {out} and {plot}")
    return 0


def run_batch(args) -> int:
    from uavpatrol.labeling.batch import run_batch as batch

    summary = batch(args.input, args.out, _config(args), args.workers, args.ray, max_frames=args.frames,
                    road_widths_name=args.road_widths)
    print(f"{summary['done']} labelled, {summary['skipped_finished']} already finished, "
          f"{summary['failed']} failed -> {args.out}/batch.json")
    return 1 if summary["failed"] else 0


def run_import(args) -> int:
    from uavpatrol.labeling.patrol_dataset import import_patrol

    counts = import_patrol(args.root, args.out)
    for name, count in counts.items():
        print(f"  {name}: {count} images")
    print(f"imported {sum(counts.values())} samples -> {args.out}")
    return 0


def run_export(args) -> int:
    from uavpatrol.labeling.patrol_dataset import export_patrol

    counts = export_patrol(args.datasets, args.out)
    print(f"exported {counts['direction']} direction and {counts['translation']} translation samples -> {args.out}")
    return 0
