"""``uavpatrol predict``: camera frames (or views) -> one JSON object per line."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from uavpatrol.cli.common import default_model
from uavpatrol.errors import UserError

CANDIDATE_THRESHOLD = 0.3
"""Relative density above which a direction is a candidate (the flight script's 0.3)."""


def register(subparsers) -> None:
    p = subparsers.add_parser("predict", help="predict road directions and translation for images")
    p.add_argument("images", nargs="+", metavar="IMAGE", help="camera frames (or views with --views)")
    p.add_argument("--model", default=None, metavar="RUN_OR_FILE",
                   help="a RUN folder, a .pt checkpoint or a .onnx file (default: the shipped model)")
    p.add_argument("--views", action="store_true", help="the images are already 4:1 network views")
    p.add_argument("--threshold", type=float, default=CANDIDATE_THRESHOLD,
                   help="relative density threshold for candidates (default 0.3)")
    p.add_argument("--json", action="store_true", help="JSON lines (the default output; kept for clarity)")
    p.set_defaults(handler=run)


def prediction_record(image: str, prediction, threshold: float) -> dict:
    """The JSON object of one prediction (see ``uavpatrol predict --help``)."""
    from uavpatrol.models.mixture import candidates, straightest

    cands = candidates(prediction.mixture, threshold)
    chosen = straightest(cands)
    return {
        "image": image,
        "mixture": prediction.mixture.to_dict(),
        "candidates": [c.direction for c in cands],
        "direction": None if chosen is None else chosen.direction,
        "translation": prediction.translation,
    }


def run(args: argparse.Namespace) -> int:
    from uavpatrol.control.safety import is_finite_prediction
    from uavpatrol.data.dataset import read_image
    from uavpatrol.models.predictor import Predictor

    predictor = Predictor.load(args.model if args.model else default_model())
    for name in args.images:
        image = read_image(Path(name), fix="give a PNG or JPEG camera frame")
        if args.views:
            (prediction,) = predictor.predict_views([image])
        else:
            (prediction,) = predictor.predict_frames([image])
        if not is_finite_prediction(prediction):
            raise UserError(f"the model answered {name} with non-finite numbers (NaN or infinity), which JSON cannot "
                            "hold; retrain or re-export the model")
        print(json.dumps(prediction_record(name, prediction, args.threshold), allow_nan=False), flush=True)
    return 0
