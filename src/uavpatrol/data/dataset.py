"""Labeled recordings on disk -> in-memory arrays.

One folder = one recording: ``DIR/labels.csv`` with columns ``frame``, ``image`` (path
relative to DIR of a 4:1 view, usually 400x100), ``direction`` (empty = no direction
label: a translation-only sample), ``translation`` (empty = no translation label: a
direction-only sample, e.g. from the authors' Patrol Dataset), ``road_width_frac`` (may be empty),
and quality columns that are ignored. Labels follow geometry.conventions.

A folder whose ``meta.json`` says its labelling did not run to the end (``status``
``interrupted`` or ``failed``) is refused unless asked for (``allow_unfinished``); frames
listed in ``DIR/rejected.csv`` (column ``frame``, written by ``uavpatrol review``) are left out.
A folder of simulator footage may carry ``DIR/branches.csv``, the directions of every branch
at a junction ahead (:mod:`uavpatrol.data.branch_targets`), extra targets for the mixture.

Every view is read once, passed through :func:`uavpatrol.data.preprocess.resize_view`
and kept as uint8 (100, 400, 3): ~120 kB a frame, so ten thousand frames take 1.2 GB.
"""

from __future__ import annotations

import csv
import json
import math
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from uavpatrol.data.branch_targets import MAX_BRANCHES, parse_branches, read_branches
from uavpatrol.data.preprocess import resize_view
from uavpatrol.errors import UserError

LABELS_FILE = "labels.csv"
REJECTED_FILE = "rejected.csv"
FINISHED_STATUSES = ("complete", "partial")
"""``meta.json`` statuses of a labelling that read its video to the (possibly damaged) end."""
REQUIRED_COLUMNS = ("frame", "image", "direction", "translation")
HISTOGRAM_BINS = np.linspace(-1.0, 1.0, 21)


@dataclass
class Recording:
    """One labeled folder. Arrays have one row per frame (N)."""

    name: str
    frames: np.ndarray
    """(N,) int frame numbers."""
    views: np.ndarray
    """(N, 100, 400, 3) uint8 BGR."""
    direction: np.ndarray
    """(N,) float32 in [-1, 1]; NaN where the frame has no direction label."""
    translation: np.ndarray
    """(N,) float32 in [-1, 1]; NaN where the frame has no translation label."""
    road_width_frac: np.ndarray
    """(N,) float32 road width / view width; NaN where unknown."""
    branches: np.ndarray | None = None
    """(N, MAX_BRANCHES) float32 branch directions of the junction ahead, NaN-padded; None: no branch targets."""

    def __post_init__(self):
        if self.branches is None:
            self.branches = np.full((len(self.frames), MAX_BRANCHES), np.nan, np.float32)

    def __len__(self) -> int:
        return len(self.frames)


def _parse_label(text: str, row: int, column: str, labels: Path) -> float:
    """A label cell: a number in [-1, 1] (``road_width_frac`` any finite number), or NaN when empty."""
    text = (text or "").strip()
    if text == "":
        return math.nan
    try:
        value = float(text)
    except ValueError:
        raise UserError(f"{labels}, row {row}: {column} {text!r} is not a number; fix or drop the row") from None
    if not math.isfinite(value):
        raise UserError(f"{labels}, row {row}: {column} is {text!r}; leave the cell empty for a frame without "
                        f"a {column} label")
    if column in ("direction", "translation") and not -1.0 <= value <= 1.0:
        raise UserError(f"{labels}, row {row}: {column} {value} lies outside [-1, 1]; fix or drop the row")
    return value


def read_image(path: Path, fix: str = f"restore it or drop its row from {LABELS_FILE}") -> np.ndarray:
    """A BGR uint8 image; UserError naming the file (and ``fix``) if it is missing or unreadable."""
    if not path.is_file():
        raise UserError(f"image {path} does not exist; {fix}")
    image = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if image is None:
        raise UserError(f"image {path} cannot be read as an image; {fix}")
    return image


def labelling_status(folder) -> str | None:
    """``status`` of a labeled folder's ``meta.json``, or None without one (imported data)."""
    meta = Path(folder) / "meta.json"
    if not meta.is_file():
        return None
    try:
        status = json.loads(meta.read_text()).get("status")
    except (OSError, ValueError):
        raise UserError(f"{meta} cannot be read as JSON; restore it or relabel {folder}") from None
    return status if isinstance(status, str) else None


def rejected_frames(folder) -> set[int]:
    """Frames listed in ``folder/rejected.csv`` (none when the file is absent)."""
    path = Path(folder) / REJECTED_FILE
    if not path.is_file():
        return set()
    with open(path, newline="") as f:
        try:
            return {int(row["frame"]) for row in csv.DictReader(f)}
        except (KeyError, ValueError):
            raise UserError(f"{path} is not a list of frames (a 'frame' column of integers); "
                            f"fix it in `uavpatrol review {folder}` or delete it") from None


def load_recording(folder, frame_step: int = 1, allow_unfinished: bool = False) -> Recording:
    """Read one labeled folder, every ``frame_step``-th row (consecutive frames of a
    recording are near-duplicates), without its rejected frames; UserError naming the
    file for any problem in it, and for an unfinished labelling unless ``allow_unfinished``."""
    if frame_step < 1:
        raise UserError(f"frame step must be at least 1, got {frame_step}")
    folder = Path(folder)
    labels = folder / LABELS_FILE
    if not labels.is_file():
        raise UserError(f"{folder} has no {LABELS_FILE}; give folders written by the auto-labeler")
    status = labelling_status(folder)
    if status is not None and status not in FINISHED_STATUSES and not allow_unfinished:
        raise UserError(f"{folder} was not labelled to the end (status {status!r} in its meta.json); label the "
                        f"video again, or give `uavpatrol train --allow-unfinished` to train on its labels anyway")
    with open(labels, newline="") as f:
        reader = csv.DictReader(f)
        missing = [c for c in REQUIRED_COLUMNS if c not in (reader.fieldnames or [])]
        if missing:
            raise UserError(f"{labels} lacks column(s) {', '.join(missing)}; expected at least "
                            f"{', '.join(REQUIRED_COLUMNS)}")
        rejected = rejected_frames(folder)
        rows = [row for row in reader if not (row["frame"].strip().isdigit() and int(row["frame"]) in rejected)]
        rows = rows[::frame_step]
    if not rows:
        raise EmptyRecording(f"{labels} has no rows; label some frames first", folder)
    frames, views, direction, translation, width = [], [], [], [], []
    for i, row in enumerate(rows, start=2):
        try:
            frames.append(int(row["frame"]))
        except ValueError:
            raise UserError(f"{labels}, row {i}: frame {row['frame']!r} is not an integer; fix or drop the row") from None
        direction.append(_parse_label(row["direction"], i, "direction", labels))
        translation.append(_parse_label(row["translation"], i, "translation", labels))
        if math.isnan(direction[-1]) and math.isnan(translation[-1]):
            raise UserError(f"{labels}, row {i}: neither a direction nor a translation label; drop the row")
        width.append(_parse_label(row.get("road_width_frac", ""), i, "road_width_frac", labels))
        views.append(resize_view(read_image(folder / row["image"])))
    return Recording(
        name=str(folder), frames=np.asarray(frames), views=np.stack(views),
        direction=np.asarray(direction, np.float32), translation=np.asarray(translation, np.float32),
        road_width_frac=np.asarray(width, np.float32), branches=_branches(folder, rows, frames, labels),
    )


def _branches(folder: Path, rows: list[dict], frames: list[int], labels: Path) -> np.ndarray:
    """Branch targets: the ``branches`` column of labels.csv (folders of ``uavpatrol test-views``), else
    ``branches.csv`` beside it (``uavpatrol dataset build``), else none."""
    if "branches" not in rows[0]:
        return read_branches(folder, frames)
    try:
        return np.stack([parse_branches(row["branches"]) for row in rows])
    except ValueError:
        raise UserError(f"{labels}: a branches cell is not space-separated directions in [-1, 1]; fix it or "
                        "rebuild the folder") from None


class EmptyRecording(UserError):
    """A labeled folder whose labels.csv has a header but no rows (the labeler lost the walker at once)."""

    def __init__(self, message: str, folder: Path):
        super().__init__(message)
        self.folder = folder


def load_recordings(folders, frame_step: int = 1, on_warning=None, allow_unfinished: bool = False) -> list[Recording]:
    """Read several folders; UserError for a repeated folder or none at all.

    A folder without labeled frames adds nothing, so it is left out and named through
    ``on_warning(text)`` rather than refusing the whole set (UserError if every folder is
    empty, or if ``on_warning`` is None: then nobody would learn that it was left out).
    An unfinished labelling is refused, or with ``allow_unfinished`` read and named
    through ``on_warning``.
    """
    folders = [Path(f) for f in folders]
    if not folders:
        raise UserError("no dataset folders given; pass one or more labeled folders with --data")
    seen = set()
    for f in folders:
        key = f.resolve()
        if key in seen:
            raise UserError(f"dataset folder {f} is given twice; give each recording once")
        seen.add(key)
    recordings, empty = [], []
    for f in folders:
        status = labelling_status(f) if allow_unfinished else None
        if status is not None and status not in FINISHED_STATUSES and on_warning is not None:
            on_warning(f"{f} was not labelled to the end (status {status!r}); its labels are used as asked")
        try:
            recordings.append(load_recording(f, frame_step, allow_unfinished))
        except EmptyRecording as error:
            if on_warning is None:
                raise
            empty.append(error)
    if empty and not recordings:
        raise UserError(f"none of the {len(folders)} dataset folders holds a labeled frame; label some videos "
                        f"first (or refilm them: `uavpatrol dataset build` names the walks that got no labels)")
    for error in empty:
        on_warning(f"{error.folder} has no labeled frames and is left out; refilm or relabel it to use it")
    return recordings


def histogram(values: np.ndarray) -> list[int]:
    """Counts of finite ``values`` in 20 bins of width 0.1 over [-1, 1]."""
    finite = values[np.isfinite(values)]
    return np.histogram(finite, bins=HISTOGRAM_BINS)[0].astype(int).tolist()


def data_statistics(recordings: list[Recording]) -> dict:
    """Counts and label histograms (JSON-able) of a list of recordings."""
    if not recordings:
        return {"recordings": [], "frames": 0, "with_direction": 0, "translation_only": 0}
    direction = np.concatenate([r.direction for r in recordings])
    translation = np.concatenate([r.translation for r in recordings])
    has_direction = np.isfinite(direction)
    return {
        "recordings": [{"name": r.name, "frames": len(r)} for r in recordings],
        "frames": int(len(direction)),
        "with_direction": int(has_direction.sum()),
        "translation_only": int((~has_direction).sum()),
        "histogram_bins": HISTOGRAM_BINS.round(6).tolist(),
        "direction_histogram": histogram(direction),
        "translation_histogram": histogram(translation),
    }
