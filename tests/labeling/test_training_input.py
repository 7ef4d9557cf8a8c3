"""Nothing half-done is trained on: unfinished labelling refused, rejected frames left out,
stale partial folders cleaned, non-finite boxes refused, batch summaries written as they go."""

import json
import os

import pytest

from uavpatrol.cli.main import main
from uavpatrol.data.dataset import load_recordings
from uavpatrol.errors import UserError
from uavpatrol.labeling.batch import parse_box, run_batch
from uavpatrol.labeling.pipeline import LabelConfig, label_video
from uavpatrol.labeling.writer import read_table

from .synthetic import render

CONFIG = LabelConfig(min_motion_px_at_1920=60.0)


@pytest.fixture(scope="module")
def clip(tmp_path_factory):
    folder = tmp_path_factory.mktemp("clip")
    footage = render(frames=40, walk_heading_deg=12.0, seed=41)
    video = footage.write(folder / "walk.mp4")
    (folder / "walk.box").write_text(",".join(f"{v:.4f}" for v in footage.box(0)))
    return footage, video


def _labelled(clip, out):
    footage, video = clip
    label_video(video, footage.box(0), out, CONFIG)
    return out


def test_an_interrupted_labelling_is_refused_unless_allowed(clip, tmp_path):
    out = _labelled(clip, tmp_path / "ds")
    meta = json.loads((out / "meta.json").read_text())
    (out / "meta.json").write_text(json.dumps({**meta, "status": "interrupted"}))
    with pytest.raises(UserError, match="not labelled to the end"):
        load_recordings([out], on_warning=lambda text: None)
    warnings = []
    recordings = load_recordings([out], on_warning=warnings.append, allow_unfinished=True)
    assert len(recordings[0]) == meta["labelled"]
    assert len(warnings) == 1 and "interrupted" in warnings[0]


def test_train_refuses_an_interrupted_folder_and_names_the_option(clip, tmp_path, capsys):
    out = _labelled(clip, tmp_path / "ds")
    meta = json.loads((out / "meta.json").read_text())
    (out / "meta.json").write_text(json.dumps({**meta, "status": "interrupted"}))
    assert main(["train", "--data", str(out), "--out", str(tmp_path / "run"), "--epochs", "1", "--no-progress"]) == 2
    assert "--allow-unfinished" in capsys.readouterr().err


def test_rejected_frames_are_left_out(clip, tmp_path):
    out = _labelled(clip, tmp_path / "ds")
    frames = [int(r["frame"]) for r in read_table(out / "labels.csv")]
    (out / "rejected.csv").write_text("frame\n" + "".join(f"{f}\n" for f in frames[3:8]))
    recording = load_recordings([out])[0]
    assert recording.frames.tolist() == frames[:3] + frames[8:]
    (out / "rejected.csv").write_text("frame\nseven\n")
    with pytest.raises(UserError, match="rejected.csv is not a list of frames"):
        load_recordings([out])


def test_a_killed_run_leaves_a_partial_folder_that_the_next_run_removes(clip, tmp_path):
    dead = tmp_path / "ds.partial-999999999"
    live = tmp_path / f"ds.partial-{os.getppid()}"
    for folder in (dead, live):
        (folder / "images").mkdir(parents=True)
    _labelled(clip, tmp_path / "ds")
    assert not dead.exists() and live.exists()


def test_non_finite_boxes_are_refused(clip, tmp_path, capsys):
    for text in ("nan,10,20,20", "10,inf,20,20"):
        with pytest.raises(UserError, match="four finite numbers"):
            parse_box(text, "--box")
    footage, video = clip
    assert main(["label", str(video), "--box", "nan,10,20,20", "--out", str(tmp_path / "x"), "--quiet"]) == 2
    assert "finite" in capsys.readouterr().err
    with pytest.raises(UserError, match="not a finite number"):
        label_video(video, (float("nan"), 10, 20, 20), tmp_path / "y", CONFIG)
    assert not (tmp_path / "x").exists() and not (tmp_path / "y").exists()


def test_batch_takes_road_widths_by_name_and_writes_its_summary_as_it_goes(clip, tmp_path):
    footage, video = clip
    (video.parent / "walk.widths.csv").write_text("frame,road_width_frac\n" + "".join(f"{k},0.5\n" for k in range(40)))
    seen = []

    def log(line):
        if line.startswith("[1/1]"):
            seen.append(json.loads((tmp_path / "out" / "batch.json").read_text()))
        elif line.endswith("to label"):
            seen.append(json.loads((tmp_path / "out" / "batch.json").read_text()))

    summary = run_batch(video.parent, tmp_path / "out", CONFIG, workers=1, log=log, max_frames=30,
                        road_widths_name="{video}.widths.csv")
    assert [s["pending"] for s in seen] == [1, 0] and summary["done"] == 1
    rows = read_table(tmp_path / "out" / "walk" / "labels.csv")
    assert rows and all(r["road_width_frac"] == "0.5" for r in rows)
    assert max(int(r["frame"]) for r in rows) < 30
