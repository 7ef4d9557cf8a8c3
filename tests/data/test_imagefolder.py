"""Labelled recordings -> a Hugging Face imagefolder dataset -> labelled recordings, exactly."""

import json

import cv2
import numpy as np
import pytest

from tests.labeling.synthetic import render
from uavpatrol.cli.main import main
from uavpatrol.data.dataset import load_recording
from uavpatrol.data.imagefolder import (cell_text, cell_value, export_imagefolder, import_imagefolder,
                                        labels_row, metadata_record)
from uavpatrol.errors import UserError


@pytest.mark.parametrize("text, value", [
    ("", None), ("26", 26), ("-3", -3), ("0", 0), ("0.314794", 0.314794), ("-0.361544", -0.361544),
    ("1e-05", 1e-05), ("0.5", 0.5), ("298.5", 298.5),
    # kept as text: no number writes them back exactly with 6 significant digits
    ("0.1234567", "0.1234567"), ("007", "007"), ("1.50", "1.50"), ("nan", "nan"), ("0.5 -0.25", "0.5 -0.25"),
    ("images/000001.png", "images/000001.png"),
])
def test_a_cell_becomes_a_json_value_that_writes_it_back(text, value):
    assert cell_value(text) == value and type(cell_value(text)) is type(value)
    assert cell_text(cell_value(text)) == text


def test_a_row_becomes_a_metadata_object_and_back():
    columns = ["frame", "image", "direction", "translation", "road_width_frac", "pair_frame"]
    row = {"frame": "7", "image": "images/000007.png", "direction": "-0.25", "translation": "",
           "road_width_frac": "", "pair_frame": "12"}
    record = metadata_record("walk-a", columns, row)
    assert record == {"file_name": "walk-a/images/000007.png", "recording": "walk-a", "frame": 7,
                      "direction": -0.25, "translation": None, "road_width_frac": None, "pair_frame": 12}
    assert list(record) == ["file_name", "recording", "frame", "direction", "translation", "road_width_frac",
                            "pair_frame"]
    assert labels_row(json.loads(json.dumps(record)), columns) == ["7", "images/000007.png", "-0.25", "", "", "12"]


@pytest.fixture(scope="module")
def recordings(tmp_path_factory):
    """Two folders labelled by the real labeller (synthetic footage), one with a review's rejected.csv."""
    root = tmp_path_factory.mktemp("labelled")
    folders = []
    for name, heading, seed in (("walk-a", -15.0, 30), ("walk-b", 20.0, 31)):
        footage = render(frames=40, walk_heading_deg=heading, seed=seed)
        video = footage.write(root / f"{name}.mp4")
        box = ",".join(f"{v:.4f}" for v in footage.box(0))
        assert main(["label", str(video), "--box", box, "--out", str(root / name), "--min-motion", "60",
                     "--quiet"]) == 0
        folders.append(root / name)
    (folders[0] / "rejected.csv").write_text("frame\n3\n")
    return folders


def files_of(folder):
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def test_export_then_import_gives_every_recording_back_byte_for_byte(recordings, tmp_path):
    counts = export_imagefolder(recordings, tmp_path / "hf")
    assert counts == {f.name: len((f / "labels.csv").read_text().splitlines()) - 1 for f in recordings}
    assert min(counts.values()) > 10
    assert import_imagefolder(tmp_path / "hf", tmp_path / "back") == counts
    for folder in recordings:
        original, back = files_of(folder), files_of(tmp_path / "back" / folder.name)
        assert back == original
    a, b = load_recording(recordings[0]), load_recording(tmp_path / "back" / recordings[0].name)
    assert np.array_equal(a.views, b.views) and np.array_equal(a.direction, b.direction, equal_nan=True)
    assert np.array_equal(a.translation, b.translation, equal_nan=True) and list(a.frames) == list(b.frames)


def test_the_export_is_an_imagefolder_any_json_lines_reader_reads(recordings, tmp_path):
    export_imagefolder(recordings, tmp_path / "hf")
    lines = (tmp_path / "hf" / "metadata.jsonl").read_text().splitlines()
    records = [json.loads(line) for line in lines]
    labelled = sum(len((f / "labels.csv").read_text().splitlines()) - 1 for f in recordings)
    assert len(records) == labelled and {r["recording"] for r in records} == {"walk-a", "walk-b"}
    for record in records:
        view = cv2.imread(str(tmp_path / "hf" / record["file_name"]))
        assert view.shape == (100, 400, 3)
        assert -1.0 <= record["direction"] <= 1.0 or record["direction"] is None
    assert (tmp_path / "hf" / "README.md").read_text().startswith("---\nlicense: apache-2.0\n")


def test_a_foreign_imagefolder_imports_with_the_default_columns(tmp_path):
    root = tmp_path / "theirs"
    root.mkdir()
    for name in ("a.png", "b.png"):
        cv2.imwrite(str(root / name), np.full((100, 400, 3), 80, np.uint8))
    (root / "metadata.jsonl").write_text('{"file_name": "a.png", "direction": 0.5, "weather": "rain"}\n'
                                         '{"file_name": "b.png", "translation": -0.125}\n')
    assert import_imagefolder(root, tmp_path / "ours") == {"theirs": 2}
    assert (tmp_path / "ours" / "theirs" / "labels.csv").read_text() == (
        "frame,image,direction,translation,road_width_frac,weather\n"
        "0,images/000000.png,0.5,,,rain\n"
        "1,images/000001.png,,-0.125,,\n")
    recording = load_recording(tmp_path / "ours" / "theirs")
    assert recording.direction[0] == 0.5 and np.isnan(recording.direction[1]) and recording.translation[1] == -0.125


def test_wrong_inputs_are_one_line_errors(recordings, tmp_path, capsys):
    with pytest.raises(UserError, match="are given twice"):
        export_imagefolder([recordings[0], recordings[0]], tmp_path / "hf")
    assert main(["dataset", "import", str(tmp_path), "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "has no metadata.jsonl" in err
    (tmp_path / "bad").mkdir()
    (tmp_path / "bad" / "metadata.jsonl").write_text('{"file_name": "a.png", "label": 3}\n')
    with pytest.raises(UserError, match="neither a direction nor a translation"):
        import_imagefolder(tmp_path / "bad", tmp_path / "y")
    assert not (tmp_path / "hf").exists() and not (tmp_path / "y").exists()
