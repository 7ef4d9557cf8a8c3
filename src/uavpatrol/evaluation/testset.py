"""Test folders for evaluation: image paths and labels from each folder's labels.csv.

A dataset folder (written by the auto-labeler) holds ``labels.csv`` with at least the
columns ``image`` (path of a 4:1 view relative to the folder), ``direction`` and
``translation``, and optionally ``road_width_frac`` (the format of
:mod:`uavpatrol.labeling.writer`). An empty cell means the sample has no such label and
becomes NaN (excluded from that label's metrics); NaN or inf written out is refused.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from uavpatrol.errors import UserError
from uavpatrol.evaluation.metrics import Labels

REQUIRED_COLUMNS = ("image", "direction", "translation")
LABEL_VALUE_COLUMNS = ("direction", "translation", "road_width_frac")
"""Numeric columns; an empty cell means "no such label" (NaN) (labeling.writer's format)."""


@dataclass(frozen=True)
class TestSet:
    """Every sample of the test folders, in folder then row order."""

    image_paths: tuple[Path, ...]
    labels: Labels
    folders: tuple[str, ...]

    def __len__(self) -> int:
        return len(self.image_paths)


def _value(text: str | None, csv_path: Path, line: int, column: str) -> float:
    """A finite number, or NaN for an empty cell; UserError for anything else."""
    if text is None or text.strip() == "":
        return math.nan
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not math.isfinite(value):
        raise UserError(f"{csv_path} line {line}: {column} {text!r} is not a finite number; "
                        "fix the row (leave the cell empty for no label) or relabel the recording")
    return value


def read_folder(folder) -> tuple[list[Path], np.ndarray]:
    """Image paths and an (N, 3) array of direction, translation, road_width_frac of one folder.

    Raises UserError when labels.csv is missing or malformed, or an image file is missing.
    """
    folder = Path(folder)
    csv_path = folder / "labels.csv"
    if not csv_path.is_file():
        raise UserError(f"{csv_path} does not exist; pass a dataset folder written by the auto-labeler "
                        "(one holding labels.csv)")
    with open(csv_path, newline="", encoding="utf-8") as f:
        reader = csv.DictReader(f)
        missing = [c for c in REQUIRED_COLUMNS if c not in (reader.fieldnames or [])]
        if missing:
            raise UserError(f"{csv_path} lacks the column(s) {', '.join(missing)}; relabel the recording")
        paths, values = [], []
        for line, row in enumerate(reader, start=2):
            paths.append(folder / row["image"])
            values.append([_value(row.get(c), csv_path, line, c) for c in LABEL_VALUE_COLUMNS])
    if not paths:
        raise UserError(f"{csv_path} holds no samples; pass a labelled dataset folder")
    absent = [p for p in paths if not p.is_file()]
    if absent:
        raise UserError(f"{len(absent)} image(s) listed in {csv_path} are missing, first {absent[0]}; "
                        "restore them or relabel the recording")
    return paths, np.asarray(values, float)


def load_test_set(folders) -> TestSet:
    """All samples of ``folders`` (a list of dataset folders); UserError for a repeated folder."""
    resolved = [Path(f).resolve() for f in folders]
    for i, folder in enumerate(resolved):
        if folder in resolved[:i]:
            raise UserError(f"test folder {folders[i]} is given twice; give each recording once")
    paths, values = [], []
    for folder in folders:
        p, v = read_folder(folder)
        paths += p
        values.append(v)
    values = np.concatenate(values)
    return TestSet(tuple(paths), Labels(values[:, 0], values[:, 1], values[:, 2]), tuple(str(f) for f in folders))


def read_view(path: Path) -> np.ndarray:
    """One BGR view image; UserError naming the file when it cannot be decoded."""
    image = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if image is None:
        raise UserError(f"cannot read image {path}; replace the file or relabel the recording")
    return image
