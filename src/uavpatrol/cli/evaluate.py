"""``uavpatrol evaluate``: the paper's Table I for every model on labelled test folders."""

from __future__ import annotations

import argparse
from pathlib import Path

from uavpatrol.cli.common import add_quiet, default_model

BATCH_SIZE = 64
"""Views per inference batch by default: the runner's DEFAULT_BATCH_SIZE (importing the runner
loads matplotlib and OpenCV, too slow for ``--help``; a test keeps the two equal)."""


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "evaluate", help="Table I, width split, Fig. 4 and Fig. 6 overlays for trained models",
        description="Run every model over the test folders, add the random baseline (10 seeds) and write "
                    "REPORT/metrics.json, metrics.md, plots/ and overlays/.",
    )
    parser.add_argument("--data", nargs="+", required=True, metavar="TEST", help="labelled dataset folders")
    parser.add_argument("--models", nargs="+", default=None, metavar="RUN_OR_FILE",
                        help="RUN folders of `uavpatrol train`, .pt checkpoints or .onnx exports "
                             "(default: the shipped model)")
    parser.add_argument("--out", required=True, type=Path, metavar="REPORT", help="report folder (replaced)")
    parser.add_argument("--overlays", type=int, default=4, metavar="N", help="overlay images per model (default 4)")
    parser.add_argument("--batch-size", type=int, default=BATCH_SIZE,
                        help=f"views per inference batch (default {BATCH_SIZE})")
    parser.add_argument("--device", default="cpu", help="torch device for .pt models, e.g. cuda (default cpu)")
    add_quiet(parser)
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    from uavpatrol.evaluation.report import table_i_lines, width_split_lines
    from uavpatrol.evaluation.runner import evaluate

    report = evaluate(args.data, args.models or [default_model()], args.out, overlays_per_model=args.overlays,
                      batch_size=args.batch_size, progress=not args.quiet, device=args.device)
    print("\n".join(table_i_lines(report)))
    print()
    print("\n".join(width_split_lines(report)))
    print(f"\nreport written to {args.out}")
    return 0
