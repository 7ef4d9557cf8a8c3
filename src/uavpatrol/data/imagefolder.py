"""Labelled recordings <-> a Hugging Face ``imagefolder`` dataset that dataset tools can read.

The exported folder ``OUT`` (``datasets.load_dataset("imagefolder", data_dir=OUT)`` reads it;
any JSON-lines reader reads its labels)::

    OUT/metadata.jsonl                 one object per labelled frame: file_name, recording, then
                                       the recording's labels.csv columns (image -> file_name)
    OUT/RECORDING/images/NNNNNN.png    the training views, byte for byte
    OUT/uavpatrol/recordings.json      per recording its labels.csv header, for an exact import
    OUT/uavpatrol/RECORDING/*.csv|json the recording's other files (meta.json, skipped.csv, ...)
    OUT/README.md                      a dataset card: what the columns mean

``direction`` and ``translation`` keep :mod:`uavpatrol.geometry.conventions` (both in [-1, 1];
null where a frame has only the other). A labels.csv cell becomes JSON null (empty), an integer,
a number (written back with 6 significant digits, the labeller's format) or, if neither gives
the cell back exactly, the string itself; so export then import gives every recording's files
back byte for byte. A foreign imagefolder (no ``uavpatrol/``) imports too, if its metadata has
``direction`` and/or ``translation``.
"""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path

from uavpatrol.errors import UserError
from uavpatrol.fileio import atomic_output_dir

METADATA_FILE = "metadata.jsonl"
EXTRAS_DIR = "uavpatrol"
RECORDINGS_FILE = "recordings.json"
LABELS_FILE = "labels.csv"
DEFAULT_COLUMNS = ("frame", "image", "direction", "translation", "road_width_frac")
"""labels.csv header of a recording imported from a foreign imagefolder (and its other keys after)."""
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg")
_INTEGER = re.compile(r"-?[0-9]+")


def cell_value(text: str):
    """A labels.csv cell as a JSON value: None (empty), int, float or, if neither writes the
    cell back exactly (:func:`cell_text`), the text itself."""
    if text == "":
        return None
    if _INTEGER.fullmatch(text) and str(int(text)) == text:
        return int(text)
    try:
        number = float(text)
    except ValueError:
        return text
    if number == number and abs(number) != float("inf") and f"{number:.6g}" == text:
        return number
    return text


def cell_text(value) -> str:
    """The labels.csv cell of a JSON value (the inverse of :func:`cell_value`); floats with 6
    significant digits, as the labeller writes them."""
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(value)


def metadata_record(recording: str, columns: list[str], row: dict) -> dict:
    """One metadata.jsonl object from a labels.csv ``row`` (cells as text) of ``recording``:
    ``file_name`` (RECORDING/IMAGE) and ``recording`` first, then the columns in order."""
    record = {"file_name": f"{recording}/{row['image']}", "recording": recording}
    record.update((c, cell_value(row[c])) for c in columns if c != "image")
    return record


def labels_row(record: dict, columns: list[str]) -> list[str]:
    """The labels.csv cells (in ``columns`` order) of one metadata object; ``image`` is the
    file name below its recording's folder."""
    recording = record.get("recording")
    prefix = f"{recording}/"
    image = record["file_name"][len(prefix):] if recording and record["file_name"].startswith(prefix) else None
    return [image if c == "image" else cell_text(record.get(c)) for c in columns]


def _read_csv_rows(path: Path) -> tuple[list[str], list[dict]]:
    import csv

    with open(path, newline="", encoding="utf-8") as f:
        reader = csv.DictReader(f)
        rows = list(reader)
        return list(reader.fieldnames or []), rows


def _csv_text(columns: list[str], rows: list[list[str]]) -> str:
    import csv
    import io

    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(columns)
    writer.writerows(rows)
    return buffer.getvalue()


def _recording_names(folders: list[Path]) -> list[str]:
    names = [f.name for f in folders]
    for folder, name in zip(folders, names):
        if not (folder / LABELS_FILE).is_file():
            raise UserError(f"{folder} has no {LABELS_FILE}; give folders written by `uavpatrol label`")
        if name in (EXTRAS_DIR, "") or name.startswith("."):
            raise UserError(f"{folder}: a recording may not be named {name!r}; rename the folder")
    duplicates = sorted({n for n in names if names.count(n) > 1})
    if duplicates:
        raise UserError(f"recordings {', '.join(duplicates)} are given twice (same folder name); give each "
                        "recording once, in folders of different names")
    return names


def export_imagefolder(folders, out) -> dict[str, int]:
    """Write the labelled ``folders`` as one imagefolder dataset ``out`` (replaced);
    returns {recording: labelled frames}. UserError for a folder that is no recording,
    a missing image, or two recordings of one name."""
    folders = [Path(f) for f in folders]
    if not folders:
        raise UserError("no dataset folders given; pass one or more folders written by `uavpatrol label`")
    names = _recording_names(folders)
    counts, headers, lines = {}, {}, []
    with atomic_output_dir(out) as tmp:
        for folder, name in zip(folders, names):
            columns, rows = _read_csv_rows(folder / LABELS_FILE)
            if "image" not in columns:
                raise UserError(f"{folder / LABELS_FILE} has no image column; give folders written by "
                                "`uavpatrol label`")
            for row in rows:
                source = folder / row["image"]
                if not source.is_file():
                    raise UserError(f"image {source} of {folder / LABELS_FILE} does not exist; restore it or "
                                    "drop its row")
                target = tmp / name / row["image"]
                target.parent.mkdir(parents=True, exist_ok=True)
                shutil.copyfile(source, target)
                lines.append(json.dumps(metadata_record(name, columns, row), allow_nan=False))
            extras = tmp / EXTRAS_DIR / name
            extras.mkdir(parents=True)
            for extra in sorted(folder.iterdir()):
                if extra.is_file() and extra.suffix in (".csv", ".json") and extra.name != LABELS_FILE:
                    shutil.copyfile(extra, extras / extra.name)
            counts[name], headers[name] = len(rows), columns
        (tmp / METADATA_FILE).write_text("".join(line + "\n" for line in lines), encoding="utf-8")
        (tmp / EXTRAS_DIR / RECORDINGS_FILE).write_text(
            json.dumps([{"name": n, "columns": headers[n]} for n in names], indent=2) + "\n", encoding="utf-8")
        (tmp / "README.md").write_text(dataset_card(counts), encoding="utf-8")
    return counts


def dataset_card(counts: dict[str, int]) -> str:
    """README.md of an exported dataset: what it holds and what each column means."""
    total = sum(counts.values())
    return "\n".join([
        "---", "license: apache-2.0", "task_categories:", "- image-classification", "tags:", "- uavpatrol",
        "- drone", "- imitation-learning", "---", "",
        "# uavpatrol labelled views",
        "",
        f"{total} labelled 400x100 views ahead of a walking navigator, from {len(counts)} recording(s), "
        "auto-labelled by uavpatrol (the IROS 2020 'Learn by Observation' labeller).",
        "Load with `datasets.load_dataset(\"imagefolder\", data_dir=...)`; `uavpatrol dataset import` "
        "gives the recordings back.",
        "",
        "| column | meaning |", "|---|---|",
        "| file_name | the view (PNG or JPEG), RECORDING/images/FRAME |",
        "| recording | the recording (one video) the view comes from |",
        "| frame | frame index in that video |",
        "| direction | the walk's direction in [-1, 1], times 90 deg from image-up, positive to the LEFT; "
        "null if none |",
        "| translation | the road's offset from the view's centre line on its bottom row in [-1, 1], positive "
        "to the RIGHT; null if none |",
        "| road_width_frac | road width as a fraction of the frame width; null if unknown |",
        "| matches, inliers, reprojection_px, tracker_score, pair_frame | the labeller's quality figures |",
        "",
    ])


def read_metadata(root: Path) -> list[dict]:
    """The objects of ``root/metadata.jsonl``; UserError naming the line that is not one."""
    path = root / METADATA_FILE
    if not path.is_file():
        raise UserError(f"{root} has no {METADATA_FILE}; give a folder written by `uavpatrol dataset export` "
                        "or another imagefolder dataset with a metadata.jsonl")
    records = []
    for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
        if not line.strip():
            continue
        try:
            record = json.loads(line)
        except json.JSONDecodeError as exc:
            raise UserError(f"{path}, line {number}: not JSON ({exc.msg}); fix or drop the line") from None
        if not isinstance(record, dict) or not isinstance(record.get("file_name"), str):
            raise UserError(f"{path}, line {number}: not an object with a file_name; fix or drop the line")
        records.append(record)
    return records


def _foreign_layout(root: Path, records: list[dict]) -> tuple[list[dict], list[dict]]:
    """(recordings, records) of an imagefolder that uavpatrol did not write: each record
    gets a recording (its own, else the folder's name) and a file name RECORDING/images/FRAME."""
    if not any("direction" in r or "translation" in r for r in records):
        raise UserError(f"{root / METADATA_FILE} has neither a direction nor a translation field; "
                        "it is not a road-direction dataset")
    extra_keys = []
    for record in records:
        extra_keys += [k for k in record
                       if k not in (*DEFAULT_COLUMNS, "file_name", "recording") and k not in extra_keys]
    columns = [*DEFAULT_COLUMNS, *extra_keys]
    out, names, seen = [], [], set()
    for index, record in enumerate(records):
        name = str(record.get("recording") or root.name)
        frame = record.get("frame", index)
        if not isinstance(frame, int) or isinstance(frame, bool) or frame < 0:
            raise UserError(f"{root / METADATA_FILE}: {record['file_name']} has frame {frame!r}, not a frame index; "
                            "fix it or leave the frame field out")
        if (name, frame) in seen:
            raise UserError(f"{root / METADATA_FILE}: recording {name!r} lists frame {frame} twice; give each once")
        seen.add((name, frame))
        suffix = Path(record["file_name"]).suffix.lower()
        out.append({**record, "recording": name, "frame": frame,
                    "file_name": f"{name}/images/{frame:06d}{suffix}"})
        if name not in names:
            names.append(name)
    return [{"name": n, "columns": columns} for n in names], out


def import_imagefolder(root, out) -> dict[str, int]:
    """Write the recordings of the imagefolder dataset ``root`` as labelled folders
    ``out/RECORDING`` (``out`` replaced); returns {recording: labelled frames}."""
    root = Path(root)
    records = read_metadata(root)
    sources = {id(r): root / r["file_name"] for r in records}
    layout = root / EXTRAS_DIR / RECORDINGS_FILE
    if layout.is_file():
        try:
            recordings = json.loads(layout.read_text(encoding="utf-8"))
        except json.JSONDecodeError as exc:
            raise UserError(f"{layout} is not JSON ({exc.msg}); export the dataset again") from None
    else:
        original = records
        recordings, records = _foreign_layout(root, records)
        sources = {id(new): sources[id(old)] for old, new in zip(original, records)}
    counts = {}
    with atomic_output_dir(out) as tmp:
        for recording in recordings:
            name, columns = recording["name"], recording["columns"]
            mine = [r for r in records if r.get("recording") == name]
            folder = tmp / name
            folder.mkdir()
            rows = []
            for record in mine:
                source = sources[id(record)]
                if source.suffix.lower() not in IMAGE_SUFFIXES:
                    raise UserError(f"{source} is not a PNG or JPEG view; give a dataset of PNG or JPEG images")
                if not source.is_file():
                    raise UserError(f"image {source} listed in {root / METADATA_FILE} does not exist; restore it")
                row = labels_row(record, columns)
                target = folder / row[columns.index("image")]
                target.parent.mkdir(parents=True, exist_ok=True)
                shutil.copyfile(source, target)
                rows.append(row)
            (folder / LABELS_FILE).write_text(_csv_text(columns, rows), encoding="utf-8")
            extras = root / EXTRAS_DIR / name
            if extras.is_dir():
                for extra in sorted(extras.iterdir()):
                    if extra.is_file():
                        shutil.copyfile(extra, folder / extra.name)
            counts[name] = len(rows)
    return counts
