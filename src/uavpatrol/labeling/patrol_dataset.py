"""Converters between our dataset folders and the authors' published Patrol Dataset layout.

Their layout (DroNet-style): a root holding *collections*, each a folder with ``images/``
and ONE label file, ``direction_n_filted.txt`` (a direction collection) or
``translation.txt`` (a translation collection), one value per line (first
whitespace-separated column), in the order of the sorted image names::

    root/direction/images/*.png      root/direction/direction_n_filted.txt
    root/translation/images/*.png    root/translation/translation.txt

Their direction uses our convention (positive = left, +-1 = +-90 deg). Their translation
is taken to use ours too (positive = the road lies right, +-1 = the image edges).
Importing gives one of our dataset folders (``labels.csv`` with the other label empty);
exporting writes a ``direction`` and a ``translation`` collection.
"""

from __future__ import annotations

import math
import os
import shutil
from pathlib import Path

from uavpatrol.errors import UserError
from uavpatrol.fileio import atomic_output_dir, atomic_write_json, atomic_write_text
from uavpatrol.labeling.frames import image_files
from uavpatrol.labeling.writer import LABEL_COLUMNS, csv_text, read_table

DIRECTION_FILE = "direction_n_filted.txt"
TRANSLATION_FILE = "translation.txt"
LABEL_FILES = {DIRECTION_FILE: "direction", TRANSLATION_FILE: "translation"}


def _read_values(path: Path) -> list[float]:
    values = []
    for number, line in enumerate(path.read_text().splitlines(), start=1):
        fields = line.split()
        if not fields:
            continue
        try:
            value = float(fields[0])
        except ValueError:
            raise UserError(f"{path}, line {number}: {fields[0]!r} is not a number; fix or remove the line") from None
        if not (math.isfinite(value) and -1.0 <= value <= 1.0):
            raise UserError(f"{path}, line {number}: {value} lies outside [-1, 1]; fix or remove the line")
        values.append(value)
    return values


def find_collections(root) -> list[tuple[Path, Path]]:
    """``(collection folder, label file)`` for every collection under ``root`` (itself included)."""
    root = Path(root)
    if not root.is_dir():
        raise UserError(f"{root} is not a folder; give the root of a Patrol Dataset copy")
    found = []
    for folder in sorted([root, *(p for p in root.rglob("*") if p.is_dir())]):
        if (folder / "images").is_dir():
            for name in LABEL_FILES:
                if (folder / name).is_file():
                    found.append((folder, folder / name))
    if not found:
        raise UserError(f"no collection under {root}: none has images/ with {DIRECTION_FILE} or "
                        f"{TRANSLATION_FILE}; give the root of a Patrol Dataset copy")
    return found


def _place(source: Path, target: Path) -> None:
    """Hard-link ``source`` to ``target`` (a copy where links are impossible)."""
    target.parent.mkdir(parents=True, exist_ok=True)
    try:
        os.link(source, target)
    except OSError:
        shutil.copy2(source, target)


def import_patrol(root, out_dir) -> dict:
    """Convert every collection under ``root`` into one dataset folder ``out_dir``.

    Rows are numbered ``frame = 0, 1, ...`` across collections; images are linked (or
    copied) to ``out_dir/images/<collection>/``. Returns counts per collection.
    Raises UserError when a label file's length differs from its image count.
    """
    root = Path(root)
    collections = find_collections(root)
    rows, counts = [], {}
    with atomic_output_dir(out_dir) as tmp:
        for folder, label_file in collections:
            images = image_files(folder / "images")
            values = _read_values(label_file)
            if len(values) != len(images):
                raise UserError(f"{label_file} has {len(values)} values for {len(images)} images in "
                                f"{folder / 'images'}; they must match one to one")
            name = folder.relative_to(root).as_posix().replace("/", "__") if folder != root else root.name
            kind = LABEL_FILES[label_file.name]
            for image, value in zip(images, values):
                relative = f"images/{name}/{image.name}"
                _place(image, tmp / relative)
                rows.append({"frame": len(rows), "image": relative, kind: value})
            counts[f"{name} ({kind})"] = len(images)
        atomic_write_text(tmp / "labels.csv", csv_text(LABEL_COLUMNS, rows))
        atomic_write_text(tmp / "skipped.csv", "frame,reason\n")
        atomic_write_json(tmp / "meta.json", {"source": str(root), "method": "import-patrol", "status": "complete",
                                              "collections": counts, "labelled": len(rows), "skipped": 0})
    return counts


def export_patrol(dataset_dirs, out_root) -> dict:
    """Write our dataset folders as a ``direction`` and a ``translation`` collection.

    Images are named ``NNNNNNN.<ext>`` in row order so their sorted order is the label
    order. Rows without a direction (translation) are left out of that collection.
    Returns the number of samples in each collection.
    """
    direction, translation = [], []
    for folder in map(Path, dataset_dirs):
        labels = folder / "labels.csv"
        if not labels.is_file():
            raise UserError(f"{folder} has no labels.csv; give folders written by `uavpatrol label`")
        for row in read_table(labels):
            image = folder / row["image"]
            if not image.is_file():
                raise UserError(f"image {image} listed in {labels} is missing; restore it or drop its row")
            if row.get("direction", "") != "":
                direction.append((image, float(row["direction"])))
            if row.get("translation", "") != "":
                translation.append((image, float(row["translation"])))
    if not direction and not translation:
        raise UserError("the given dataset folders hold no labels; label some videos first")
    with atomic_output_dir(out_root) as tmp:
        for kind, samples, label_name in (("direction", direction, DIRECTION_FILE),
                                          ("translation", translation, TRANSLATION_FILE)):
            if not samples:
                continue
            for index, (image, _) in enumerate(samples):
                _place(image, tmp / kind / "images" / f"{index:07d}{image.suffix}")
            atomic_write_text(tmp / kind / label_name, "".join(f"{value:.6f}\n" for _, value in samples))
    return {"direction": len(direction), "translation": len(translation)}
