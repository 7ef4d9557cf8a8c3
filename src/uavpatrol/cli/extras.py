"""Which commands need the training extra (``uavpatrol[train]``), and the one line that says so.

A plain ``pip install uavpatrol`` is the runtime: simulate, label, predict, patrol, fly and
station run on ONNX Runtime without PyTorch. Training, ONNX export, the demo (which trains)
and the benchmarks that time PyTorch need torch, onnx and tensorboard.
"""

from __future__ import annotations

import importlib.util

from uavpatrol.errors import UserError

TRAINING_EXTRA = "pip install 'uavpatrol[train]'"
TRAINING_MODULES = ("torch", "onnx", "tensorboard")
"""The import names the training extra provides."""

NEEDS_TRAINING = {
    "train": ("torch", "tensorboard"),
    "export": ("torch", "onnx"),
    "demo": TRAINING_MODULES,
}
"""Top-level command -> the modules of the training extra it imports."""


def installed(module: str) -> bool:
    """Whether ``module`` can be imported, without importing it."""
    try:
        return importlib.util.find_spec(module) is not None
    except (ImportError, ValueError):
        return False


def require_training_extra(command: str, modules=TRAINING_MODULES) -> None:
    """UserError (one line: the command and what to install) if any of ``modules`` is missing."""
    missing = [m for m in modules if not installed(m)]
    if missing:
        raise UserError(f"{command} needs the training extra: {TRAINING_EXTRA} "
                        f"({', '.join(missing)} not installed)")
