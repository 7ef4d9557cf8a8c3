"""The labelled dataset on disk: the format the training code reads.

Layout of an output folder ``DIR``::

    DIR/images/NNNNNN.png   training crops, 400x100, named by source frame index
    DIR/labels.csv          one row per labelled frame (columns: LABEL_COLUMNS)
    DIR/skipped.csv         frame, reason: every frame that got no label
    DIR/meta.json           source, initial box, method, parameters, counts, status

``direction`` and ``translation`` follow :mod:`uavpatrol.geometry.conventions`; either may
be empty (a sample with only one of them); ``road_width_frac`` is empty when unknown.
The folder is assembled as ``DIR.partial-<pid>`` and renamed to ``DIR`` by
:meth:`DatasetWriter.finish`, which is also called after a failure so that the good part
is kept; ``meta.json``'s ``status`` then says what happened. A killed process leaves only
the ``.partial`` folder, never a ``DIR`` that looks complete; the next run into ``DIR``
deletes it (:func:`remove_stale_partials`).
"""

from __future__ import annotations

import csv
import io
import json
import os
import shutil
from pathlib import Path

import cv2

from uavpatrol.errors import UserError
from uavpatrol.fileio import atomic_write_json, atomic_write_text, ensure_writable_parent

LABEL_COLUMNS = ("frame", "image", "direction", "translation", "road_width_frac",
                 "matches", "inliers", "reprojection_px", "tracker_score", "pair_frame")
SKIPPED_COLUMNS = ("frame", "reason")
IMAGE_FORMATS = ("png", "jpg")
FINISHED_STATUSES = ("complete", "partial")
"""``meta.json`` statuses of a folder whose input was read to its (possibly damaged) end."""


def _cell(value) -> str:
    if value is None or value == "":
        return ""
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(value)


def csv_text(columns, rows) -> str:
    """CSV text of ``rows`` (dicts keyed by ``columns``), floats with 6 significant digits."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(columns)
    for row in rows:
        writer.writerow([_cell(row.get(c)) for c in columns])
    return buffer.getvalue()


class DatasetWriter:
    """Builds one dataset folder; see the module docstring."""

    def __init__(self, out_dir, image_format: str = "png"):
        if image_format not in IMAGE_FORMATS:
            raise UserError(f"image format {image_format!r} is not one of {', '.join(IMAGE_FORMATS)}")
        self.out_dir = Path(out_dir)
        if self.out_dir.exists() and not self.out_dir.is_dir():
            raise UserError(f"{self.out_dir} exists and is not a folder; choose another output folder")
        ensure_writable_parent(self.out_dir)
        self.image_format = image_format
        self.tmp_dir = self.out_dir.with_name(f"{self.out_dir.name}.partial-{os.getpid()}")
        remove_stale_partials(self.out_dir)
        if self.tmp_dir.exists():
            shutil.rmtree(self.tmp_dir)
        (self.tmp_dir / "images").mkdir(parents=True)
        self.labels: dict[int, dict] = {}
        self.skipped: dict[int, str] = {}

    def add_label(self, row: dict, image) -> None:
        """Save ``image`` (uint8 array) and keep ``row`` (keys of LABEL_COLUMNS but ``image``)."""
        name = f"images/{row['frame']:06d}.{self.image_format}"
        ok, data = cv2.imencode(f".{self.image_format}", image)
        if not ok:
            raise RuntimeError(f"image encoder failed for frame {row['frame']}")
        (self.tmp_dir / name).write_bytes(data.tobytes())
        self.labels[row["frame"]] = {**row, "image": name}
        self.skipped.pop(row["frame"], None)

    def skip(self, frame: int, reason: str) -> None:
        """List ``frame`` as unlabelled with a reason (first reason given wins)."""
        if frame not in self.labels:
            self.skipped.setdefault(frame, reason)

    def finish(self, meta: dict) -> Path:
        """Write the tables and ``meta.json`` and move the folder into place; returns it."""
        rows = [self.labels[f] for f in sorted(self.labels)]
        skipped = [{"frame": f, "reason": self.skipped[f]} for f in sorted(self.skipped)]
        atomic_write_text(self.tmp_dir / "labels.csv", csv_text(LABEL_COLUMNS, rows))
        atomic_write_text(self.tmp_dir / "skipped.csv", csv_text(SKIPPED_COLUMNS, skipped))
        atomic_write_json(self.tmp_dir / "meta.json", {**meta, "labelled": len(rows), "skipped": len(skipped)})
        if self.out_dir.exists():
            old = self.out_dir.with_name(f"{self.out_dir.name}.old-{os.getpid()}")
            os.replace(self.out_dir, old)
            os.replace(self.tmp_dir, self.out_dir)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.replace(self.tmp_dir, self.out_dir)
        return self.out_dir


def _process_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # alive, another user's
        return True
    return True


def remove_stale_partials(out_dir) -> list[Path]:
    """Delete the ``OUT.partial-PID`` folders of ``out_dir`` left by labelling runs that
    were killed (their process is gone); returns them. A live run's folder is kept."""
    out_dir = Path(out_dir)
    removed = []
    for stale in out_dir.parent.glob(f"{out_dir.name}.partial-*"):
        pid = stale.name.rsplit("-", 1)[-1]
        if stale.is_dir() and not (pid.isdigit() and int(pid) != os.getpid() and _process_alive(int(pid))):
            shutil.rmtree(stale, ignore_errors=True)
            removed.append(stale)
    return removed


def is_finished(out_dir) -> bool:
    """True when ``out_dir`` is a dataset folder whose input was read to its end."""
    meta = Path(out_dir) / "meta.json"
    if not meta.is_file():
        return False
    try:
        return json.loads(meta.read_text()).get("status") in FINISHED_STATUSES
    except (OSError, ValueError):
        return False


def read_table(path) -> list[dict]:
    """Rows of a CSV file as dicts of strings; UserError if it cannot be read."""
    path = Path(path)
    try:
        with path.open(newline="") as f:
            return list(csv.DictReader(f))
    except OSError as exc:
        raise UserError(f"cannot read {path}: {exc.strerror}; give an existing CSV file") from exc
