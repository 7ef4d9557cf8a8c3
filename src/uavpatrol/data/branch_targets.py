"""Every branch at a crossing, as training targets: the ``branches.csv`` file beside the labels.

The auto-labeler gives each frame one direction, where the walker went. Before a junction
the network should also show every other road leaving it. For a recording of a simulated
world, ``uavpatrol dataset build`` writes ``branches.csv`` beside the labels
(:mod:`uavpatrol.workflow.junction_branches`, from the world's geometry); real footage has
no such file and keeps its single label. This module reads it; the mixture loss uses the
branches as extra targets (:func:`uavpatrol.models.mixture_loss.masked_set_nll`).

Columns: ``frame``, ``junction_m`` [m], ``junction_degree``, ``branches`` (space-separated
normalised directions, in the conventions of :mod:`uavpatrol.geometry.conventions`; empty
when the frame is not before a junction or no branch is in view).
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from uavpatrol.errors import UserError

BRANCHES_FILE = "branches.csv"
BRANCH_COLUMNS = ("frame", "junction_m", "junction_degree", "branches")
MAX_BRANCHES = 5
"""Branch targets kept per frame (a junction of degree 6 has 5 roads besides the arriving one)."""


def parse_branches(text: str) -> np.ndarray:
    """A ``branches`` cell -> (MAX_BRANCHES,) float32, NaN-padded; ValueError for anything but numbers
    in [-1, 1]. Pure."""
    values = [float(v) for v in (text or "").split()][:MAX_BRANCHES]
    if not all(-1.0 <= v <= 1.0 for v in values):
        raise ValueError(f"branch directions must lie in [-1, 1], got {text!r}")
    out = np.full(MAX_BRANCHES, np.nan, np.float32)
    out[:len(values)] = values
    return out


def read_branches(folder, frames) -> np.ndarray:
    """(N, MAX_BRANCHES) float32 branch targets of ``frames`` from ``folder/branches.csv`` (NaN where none;
    all NaN without the file). UserError naming the row for an unreadable cell."""
    out = np.full((len(frames), MAX_BRANCHES), np.nan, np.float32)
    path = Path(folder) / BRANCHES_FILE
    if not path.is_file():
        return out
    by_frame = {}
    with open(path, newline="") as f:
        for i, row in enumerate(csv.DictReader(f), start=2):
            try:
                by_frame[int(row["frame"])] = parse_branches(row.get("branches", ""))
            except (KeyError, TypeError, ValueError):
                raise UserError(f"{path}, row {i}: unreadable frame or branches; delete {path} (the labels stay "
                                "usable, without branch targets) or rebuild it") from None
    for k, frame in enumerate(frames):
        if int(frame) in by_frame:
            out[k] = by_frame[int(frame)]
    return out
