"""``uavpatrol export``: a training run or checkpoint -> ONNX file (+ .json model card)."""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from uavpatrol.errors import UserError


def register(subparsers) -> None:
    p = subparsers.add_parser("export", help="export a trained model to ONNX (needs the training extra)",
                              description="Write MODEL.onnx (for ONNX Runtime: predict, patrol, fly, station) "
                                          "and MODEL.json (its model card) from a RUN folder or .pt checkpoint, "
                                          "checking that ONNX Runtime answers as PyTorch does.")
    p.add_argument("--model", required=True, metavar="RUN_OR_PT", help="a RUN folder (its best.pt) or a .pt checkpoint")
    p.add_argument("--out", required=True, metavar="MODEL.onnx",
                   help="the .onnx file to write, in an existing folder (MODEL.json goes beside it)")
    p.set_defaults(handler=run)


def checked_out_path(out: Path) -> Path:
    """``out`` if it names a .onnx file in an existing, writable folder; UserError saying what to change."""
    if out.suffix != ".onnx":
        raise UserError(f"--out {out} must end in .onnx")
    folder = out.resolve().parent
    if not folder.is_dir():
        raise UserError(f"--out {out}: folder {folder} does not exist; create it or give an --out in an "
                        "existing folder")
    if not os.access(folder, os.W_OK):
        raise UserError(f"--out {out}: folder {folder} is not writable; give an --out in a writable folder")
    return out


def run(args: argparse.Namespace) -> int:
    out = checked_out_path(Path(args.out))  # before importing torch: a wrong --out answers at once
    from uavpatrol.models.onnx_export import export_checkpoint

    onnx_path, card_path, max_diff = export_checkpoint(Path(args.model), out)
    print(f"wrote {onnx_path} and {card_path} (ONNX Runtime vs PyTorch: max |diff| {max_diff:.2e})")
    return 0
