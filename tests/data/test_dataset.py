import csv
import math

import numpy as np
import pytest

from uavpatrol.data.dataset import data_statistics, load_recording, load_recordings
from uavpatrol.data.synthetic import write_recording
from uavpatrol.errors import UserError


def _rows(folder):
    with open(folder / "labels.csv", newline="") as f:
        return list(csv.DictReader(f))


def _write_rows(folder, rows):
    with open(folder / "labels.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)


def test_recording_is_read_with_labels_and_unlabeled_directions(tmp_path):
    folder = write_recording(tmp_path / "rec", frames=10, seed=3, direction_labeled=0.5)
    rows = _rows(folder)
    rec = load_recording(folder)
    assert rec.views.shape == (10, 100, 400, 3) and rec.views.dtype == np.uint8
    for i, row in enumerate(rows):
        assert rec.translation[i] == np.float32(row["translation"])
        if row["direction"] == "":
            assert math.isnan(rec.direction[i])
        else:
            assert rec.direction[i] == np.float32(row["direction"])
    stats = data_statistics([rec])
    unlabeled = sum(r["direction"] == "" for r in rows)
    assert (stats["frames"], stats["translation_only"], stats["with_direction"]) == (10, unlabeled, 10 - unlabeled)
    assert sum(stats["translation_histogram"]) == 10 and sum(stats["direction_histogram"]) == 10 - unlabeled


def test_missing_image_names_the_file(tmp_path):
    folder = write_recording(tmp_path / "rec", frames=4, seed=0)
    (folder / "views" / "000002.png").unlink()
    with pytest.raises(UserError, match=r"000002\.png does not exist"):
        load_recording(folder)


def test_unreadable_image_names_the_file(tmp_path):
    folder = write_recording(tmp_path / "rec", frames=3, seed=0)
    (folder / "views" / "000001.png").write_bytes(b"not a png")
    with pytest.raises(UserError, match=r"000001\.png cannot be read"):
        load_recording(folder)


@pytest.mark.parametrize("column,value,message", [
    ("translation", "nan", r"row 3: translation is 'nan'; leave the cell empty"),
    ("direction", "nan", r"row 3: direction is 'nan'; leave the cell empty"),
    ("direction", "1.5", r"row 3: direction 1.5 lies outside"),
])
def test_bad_labels_name_file_and_row(tmp_path, column, value, message):
    folder = write_recording(tmp_path / "rec", frames=4, seed=0)
    rows = _rows(folder)
    rows[1][column] = value
    _write_rows(folder, rows)
    with pytest.raises(UserError, match=message) as info:
        load_recording(folder)
    assert "labels.csv" in str(info.value)


def test_folder_without_labels_and_repeated_folders_are_refused(tmp_path):
    with pytest.raises(UserError, match="has no labels.csv"):
        load_recording(tmp_path)
    folder = write_recording(tmp_path / "rec", frames=2, seed=0)
    with pytest.raises(UserError, match="given twice"):
        load_recordings([folder, folder])


def _empty(folder):
    """Keep the header of ``folder``'s labels.csv, drop its rows (a walk the labeler lost at once)."""
    header = (folder / "labels.csv").read_text().splitlines()[0]
    (folder / "labels.csv").write_text(header + "\n")
    return folder


def test_a_folder_without_labeled_frames_is_left_out_and_named(tmp_path):
    good = [write_recording(tmp_path / f"rec{i}", frames=3, seed=i) for i in range(2)]
    empty = _empty(write_recording(tmp_path / "lost", frames=3, seed=5))
    said = []
    recs = load_recordings([good[0], empty, good[1]], on_warning=said.append)
    assert [r.name for r in recs] == [str(good[0]), str(good[1])]
    assert said == [f"{empty} has no labeled frames and is left out; refilm or relabel it to use it"]
    with pytest.raises(UserError, match=r"lost/labels.csv has no rows; label some frames first"):
        load_recordings([good[0], empty])  # nobody to tell: refused, not dropped silently
    with pytest.raises(UserError, match=r"none of the 1 dataset folders holds a labeled frame"):
        load_recordings([empty], on_warning=said.append)


def test_frame_step_keeps_every_nth_row(tmp_path):
    folder = write_recording(tmp_path / "rec", frames=10, seed=0)
    full, every_third = load_recording(folder), load_recording(folder, frame_step=3)
    assert every_third.frames.tolist() == full.frames[::3].tolist()
    assert np.array_equal(every_third.views, full.views[::3])


def test_direction_only_and_translation_only_rows(tmp_path):
    folder = write_recording(tmp_path / "rec", frames=4, seed=0)
    rows = _rows(folder)
    rows[1]["translation"] = ""
    rows[2]["direction"] = ""
    _write_rows(folder, rows)
    rec = load_recording(folder)
    assert np.isnan(rec.translation[1]) and np.isfinite(rec.direction[1])
    assert np.isnan(rec.direction[2]) and np.isfinite(rec.translation[2])
    rows[3]["translation"] = rows[3]["direction"] = ""
    _write_rows(folder, rows)
    with pytest.raises(UserError, match="row 5: neither a direction nor a translation"):
        load_recording(folder)
