"""``branches.csv`` for a simulated recording, from the world's geometry (see
:mod:`uavpatrol.data.branch_targets` for the file and its use in training).

For each labeled frame whose walker is 0-20 m before a junction
(:data:`uavpatrol.evaluation.branches.BEFORE_JUNCTION_M`): the junction's distance and
degree and the directions of its branches visible in the frame's training band (the band
the labeler cut, from the truth's navigator box), the same definition as branch recall's
(:mod:`uavpatrol.evaluation.branches`).
"""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path

import numpy as np

from uavpatrol.data.branch_targets import BRANCH_COLUMNS, BRANCHES_FILE
from uavpatrol.errors import UserError
from uavpatrol.evaluation.branches import BEFORE_JUNCTION_M, junction_ahead, visible_branch_directions
from uavpatrol.fileio import atomic_write_text
from uavpatrol.geometry.camera import CameraIntrinsics, CameraPose
from uavpatrol.geometry.view import view_ahead_of_navigator
from uavpatrol.labeling.truth import read_columns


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
