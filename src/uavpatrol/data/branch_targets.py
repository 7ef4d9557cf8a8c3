"""Every branch at a crossing, as training targets: from the world's geometry, for simulator footage.

The auto-labeler gives each frame one direction, where the walker went. Before a junction
the network should also show every other road leaving it. For a recording of a simulated
world, :func:`write_branches` writes ``branches.csv`` beside the labels (``uavpatrol
dataset build`` does this): for each labeled frame whose walker is 0-20 m before a
junction (:data:`uavpatrol.evaluation.branches.BEFORE_JUNCTION_M`), the junction's
distance and degree and the directions of its branches visible in the frame's training
band (the band the labeler cut, from the truth's navigator box), the same definition as
branch recall's (:mod:`uavpatrol.evaluation.branches`). Real footage has no such file
and keeps its single label. The mixture loss uses the branches as extra targets
(:func:`uavpatrol.models.mixture_loss.masked_set_nll`).

Columns: ``frame``, ``junction_m`` [m], ``junction_degree``, ``branches`` (space-separated
normalised directions, in the conventions of :mod:`uavpatrol.geometry.conventions`; empty
when the frame is not before a junction or no branch is in view).
"""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path

import numpy as np

from uavpatrol.errors import UserError
from uavpatrol.evaluation.branches import BEFORE_JUNCTION_M, junction_ahead, visible_branch_directions
from uavpatrol.fileio import atomic_write_text
from uavpatrol.geometry.camera import CameraIntrinsics, CameraPose
from uavpatrol.geometry.view import view_ahead_of_navigator

BRANCHES_FILE = "branches.csv"
BRANCH_COLUMNS = ("frame", "junction_m", "junction_degree", "branches")
MAX_BRANCHES = 5
"""Branch targets kept per frame (a junction of degree 6 has 5 roads besides the arriving one)."""


def frame_branches(roads, intrinsics: CameraIntrinsics, pose: CameraPose, walker_m, walk_heading_rad: float,
                   navigator_row_px: float, box_height_px: float) -> tuple[float, int, np.ndarray] | None:
    """``(junction distance [m], degree, visible branch directions (k,))`` of one frame whose walker at
    ``walker_m`` [m] heads ``walk_heading_rad``, or None when no junction lies 0-20 m ahead. The band is
    the labeler's: above the navigator box (``navigator_row_px`` its centre row, ``box_height_px`` its height). Pure."""
    ahead = junction_ahead(roads, walker_m, walk_heading_rad)
    if ahead.degree < 3 or not BEFORE_JUNCTION_M[0] <= ahead.distance_m <= BEFORE_JUNCTION_M[1]:
        return None
    band = view_ahead_of_navigator(intrinsics.width_px, intrinsics.height_px, navigator_row_px, box_height_px)
    return ahead.distance_m, ahead.degree, visible_branch_directions(roads, ahead, intrinsics, pose, band)


def _fmt(value: float, decimals: int) -> str:
    text = f"{value:.{decimals}f}"
    return text[1:] if text.startswith("-") and not text.strip("-0.") else text


def branch_rows(roads, intrinsics: CameraIntrinsics, pitch_rad: float, truth: dict[str, np.ndarray],
                frames) -> list[dict]:
    """``branches.csv`` rows for ``frames``, from the truth columns (:data:`uavpatrol.sim.observe.TRUTH_COLUMNS`,
    arrays indexed by row, as :func:`uavpatrol.labeling.truth.read_columns` gives). Pure."""
    row_of = {int(f): i for i, f in enumerate(truth["frame"])}
    rows = []
    for frame in frames:
        i = row_of.get(int(frame))
        found = None
        if i is not None:
            pose = CameraPose(float(truth["drone_x_m"][i]), float(truth["drone_y_m"][i]),
                              float(truth["altitude_m"][i]), float(truth["drone_yaw_rad"][i]), pitch_rad)
            found = frame_branches(roads, intrinsics, pose,
                                   (float(truth["navigator_x_m"][i]), float(truth["navigator_y_m"][i])),
                                   float(truth["walk_heading_rad"][i]), float(truth["navigator_y"][i]),
                                   float(truth["box_h"][i]))
        if found is None:
            rows.append({"frame": str(int(frame)), "junction_m": "", "junction_degree": "", "branches": ""})
            continue
        distance, degree, branches = found
        rows.append({"frame": str(int(frame)), "junction_m": _fmt(distance, 3), "junction_degree": str(degree),
                     "branches": " ".join(_fmt(b, 4) for b in branches)})
    return rows


def write_branches(labeled_dir, observation_dir, roads) -> Path:
    """Write ``labeled_dir/branches.csv`` for every frame of its labels.csv, from ``observation_dir``'s
    truth.csv and meta.json and the world's ``roads``; returns the file. UserError if a file is missing."""
    from uavpatrol.labeling.truth import read_columns

    labeled_dir, observation_dir = Path(labeled_dir), Path(observation_dir)
    meta_path, labels_path = observation_dir / "meta.json", labeled_dir / "labels.csv"
    if not meta_path.is_file() or not labels_path.is_file():
        raise UserError(f"{meta_path} or {labels_path} is missing; film and label the recording first")
    meta = json.loads(meta_path.read_text())
    camera = meta["camera"]
    intrinsics = CameraIntrinsics.from_hfov(camera["width_px"], camera["height_px"], camera["hfov_deg"])
    with open(labels_path, newline="") as f:
        frames = [int(row["frame"]) for row in csv.DictReader(f)]
    rows = branch_rows(roads, intrinsics, math.radians(meta["pitch_from_nadir_deg"]),
                       read_columns(observation_dir / "truth.csv"), frames)
    text = io.StringIO()
    writer = csv.DictWriter(text, fieldnames=BRANCH_COLUMNS, lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    path = labeled_dir / BRANCHES_FILE
    atomic_write_text(path, text.getvalue())
    return path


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
