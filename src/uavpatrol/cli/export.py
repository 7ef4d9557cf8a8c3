"""``uavpatrol export``: a training run or checkpoint -> ONNX file (+ .json model card)."""

from __future__ import annotations

import argparse
from pathlib import Path


def register(subparsers) -> None:
    p = subparsers.add_parser("export", help="export a trained model to ONNX")
    p.add_argument("--model", required=True, metavar="RUN_OR_PT", help="a RUN folder (its best.pt) or a .pt checkpoint")
    p.add_argument("--out", required=True, metavar="MODEL.onnx")
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    from uavpatrol.models.onnx_export import export_checkpoint

    onnx_path, card_path, max_diff = export_checkpoint(Path(args.model), Path(args.out))
    print(f"wrote {onnx_path} and {card_path} (ONNX Runtime vs PyTorch: max |diff| {max_diff:.2e})")
    return 0
