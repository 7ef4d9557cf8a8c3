"""Checkpoint files (``RUN/last.pt``, ``RUN/best.pt``): weights + everything to rebuild,
resume and explain them.

A checkpoint is a plain dict saved with ``torch.save`` and read back with
``weights_only=True`` (tensors, numbers, strings, lists and dicts only)::

    format          "uavpatrol-checkpoint/1"
    model_name      registry name ("uavpatrolnet", ...)
    model_args      explicit build arguments (registry.build(model_name, **model_args))
    model_state     state_dict
    config          the full training config (dict)
    data_stats      counts and label histograms of the training / validation data
    epoch           epochs completed
    optimizer_state optimizer state_dict
    best_val_loss, best_epoch
"""

from __future__ import annotations

import io
from pathlib import Path

import torch
from torch import nn

from uavpatrol.errors import UserError
from uavpatrol.fileio import atomic_write_bytes
from uavpatrol.models import registry

FORMAT = "uavpatrol-checkpoint/1"
BEST = "best.pt"
LAST = "last.pt"


def save_checkpoint(path, checkpoint: dict) -> Path:
    """Write ``checkpoint`` (see module doc) atomically to ``path``."""
    buffer = io.BytesIO()
    torch.save({"format": FORMAT, **checkpoint}, buffer)
    return atomic_write_bytes(path, buffer.getvalue())


def read_checkpoint(path) -> dict:
    """Read and check a checkpoint file; UserError naming the file if it is not one of ours."""
    path = Path(path)
    if not path.is_file():
        raise UserError(f"checkpoint {path} does not exist; train one with `uavpatrol train --out RUN`")
    try:
        ckpt = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:
        raise UserError(f"{path} is not a readable uavpatrol checkpoint ({type(exc).__name__}: {exc}); "
                        "give a RUN folder or .pt written by `uavpatrol train`") from exc
    if not isinstance(ckpt, dict) or ckpt.get("format") != FORMAT:
        raise UserError(f"{path} is not a uavpatrol checkpoint (no {FORMAT!r} format tag); "
                        "give a RUN folder or .pt written by `uavpatrol train`")
    return ckpt


def model_from_checkpoint(ckpt: dict, path, expected_model: str | None = None) -> nn.Module:
    """Rebuild the checkpoint's model with its weights, in eval mode.

    UserError naming ``path`` if ``expected_model`` is given and differs, or the weights do
    not fit the architecture.
    """
    name = ckpt["model_name"]
    if expected_model is not None and name != expected_model:
        raise UserError(f"{path} holds a {name} model, not {expected_model}; "
                        f"use --model {name} or another checkpoint")
    try:
        model = registry.build(name, **ckpt["model_args"])
        model.load_state_dict(ckpt["model_state"])
    except (ValueError, RuntimeError) as exc:
        raise UserError(f"{path}: its weights do not fit model {name} ({exc}); "
                        "the file may come from another uavpatrol version: retrain or re-export it") from exc
    return model.eval()


def resolve_checkpoint_path(path) -> Path:
    """A RUN folder means its best checkpoint; a file is taken as it is."""
    path = Path(path)
    if path.is_dir():
        best = path / BEST
        if not best.is_file():
            raise UserError(f"{path} has no {BEST}; it is not a finished or started training run "
                            f"(train with `uavpatrol train --out {path}`)")
        return best
    return path
