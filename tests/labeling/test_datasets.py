"""Patrol Dataset converters, batch labelling (resumable) and the CLI, on real files."""

import json
import os
import subprocess
import sys

import cv2
import numpy as np
import pytest

from uavpatrol.cli.main import main
from uavpatrol.errors import UserError
from uavpatrol.labeling.batch import run_batch
from uavpatrol.labeling.patrol_dataset import export_patrol, import_patrol
from uavpatrol.labeling.pipeline import LabelConfig
from uavpatrol.labeling.writer import read_table

from .synthetic import render

CONFIG = LabelConfig(min_motion_px_at_1920=60.0)


def _collection(folder, name, values):
    (folder / "images").mkdir(parents=True)
    for k in range(len(values)):
        cv2.imwrite(str(folder / "images" / f"{k:03d}.png"), np.full((10, 40, 3), k, np.uint8))
    (folder / name).write_text("".join(f"{v} 0\n" for v in values))


def test_patrol_round_trip(tmp_path):
    root = tmp_path / "patrol"
    _collection(root / "train" / "direction", "direction_n_filted.txt", [0.5, -0.25, 1.0])
    _collection(root / "train" / "translation", "translation.txt", [0.1, -0.2])
    counts = import_patrol(root, tmp_path / "ours")
    assert counts == {"train__direction (direction)": 3, "train__translation (translation)": 2}
    rows = read_table(tmp_path / "ours" / "labels.csv")
    assert [(r["direction"], r["translation"]) for r in rows] == [
        ("0.5", ""), ("-0.25", ""), ("1", ""), ("", "0.1"), ("", "-0.2")]
    assert cv2.imread(str(tmp_path / "ours" / rows[1]["image"]))[0, 0, 0] == 1
    assert export_patrol([tmp_path / "ours"], tmp_path / "back") == {"direction": 3, "translation": 2}
    values = (tmp_path / "back" / "direction" / "direction_n_filted.txt").read_text().split()
    assert [float(v) for v in values] == [0.5, -0.25, 1.0]
    images = sorted((tmp_path / "back" / "translation" / "images").iterdir())
    assert [cv2.imread(str(p))[0, 0, 0] for p in images] == [0, 1]


def test_patrol_import_refuses_mismatched_counts(tmp_path):
    _collection(tmp_path / "p" / "c", "translation.txt", [0.1, 0.2])
    (tmp_path / "p" / "c" / "translation.txt").write_text("0.1\n")
    with pytest.raises(UserError, match="1 values for 2 images"):
        import_patrol(tmp_path / "p", tmp_path / "out")
    assert not (tmp_path / "out").exists()


@pytest.fixture(scope="module")
def videos(tmp_path_factory):
    root = tmp_path_factory.mktemp("videos")
    for name, heading in (("a", 10.0), ("b", -30.0)):
        footage = render(frames=36, walk_heading_deg=heading, seed=20 + len(name) + ord(name))
        footage.write(root / f"{name}.mp4")
        (root / f"{name}.box").write_text(",".join(f"{v:.3f}" for v in footage.box(0)))
    return root


def test_batch_labels_every_video_and_resumes(videos, tmp_path):
    out = tmp_path / "out"
    summary = run_batch(videos, out, CONFIG, workers=2, log=lambda line: None)
    assert summary["done"] == 2 and summary["failed"] == 0
    stamp = (out / "a" / "meta.json").stat().st_mtime_ns
    # a killed run leaves a partial folder for b: the restart redoes b only
    os.rename(out / "b", out / "b.partial-99999")
    again = run_batch(videos, out, CONFIG, workers=2, log=lambda line: None)
    assert again["skipped_finished"] == 1 and again["done"] == 1
    assert (out / "a" / "meta.json").stat().st_mtime_ns == stamp
    assert not (out / "b.partial-99999").exists()
    assert len(read_table(out / "b" / "labels.csv")) > 10
    assert json.loads((out / "batch.json").read_text())["skipped_finished"] == 1


def test_batch_manifest_gives_road_widths_and_frames_caps_each_video(videos, tmp_path, capsys):
    (tmp_path / "widths.csv").write_text("frame,road_width_frac\n" + "".join(f"{k},0.{k:02d}\n" for k in range(36)))
    box_a = (videos / "a.box").read_text().split(",")
    box_b = (videos / "b.box").read_text().split(",")
    manifest = tmp_path / "manifest.csv"
    manifest.write_text("video,box_x,box_y,box_w,box_h,road_widths\n"
                        f"{videos / 'a.mp4'},{','.join(box_a)},widths.csv\n"
                        f"{videos / 'b.mp4'},{','.join(box_b)},\n")
    out = tmp_path / "out"
    assert main(["label-batch", str(manifest), "--out", str(out), "--frames", "30", "--workers", "1",
                 "--min-motion", "60"]) == 0
    assert "2 labelled" in capsys.readouterr().out
    rows_a, rows_b = read_table(out / "a" / "labels.csv"), read_table(out / "b" / "labels.csv")
    assert (len(rows_a), len(rows_b)) == (21, 21)  # of 30 frames; the last ones lack a later frame far enough
    assert max(int(r["frame"]) for r in rows_a + rows_b) <= 29
    assert all(float(r["road_width_frac"]) == int(r["frame"]) / 100 for r in rows_a)
    assert all(r["road_width_frac"] == "" for r in rows_b)
    with pytest.raises(UserError, match="--frames must be at least 1"):
        run_batch(manifest, tmp_path / "none", CONFIG, max_frames=0, log=lambda line: None)


def test_batch_survives_a_kill(videos, tmp_path):
    out = tmp_path / "out"
    command = [sys.executable, "-m", "uavpatrol.cli.main", "label-batch", str(videos), "--out", str(out),
               "--workers", "1", "--min-motion", "60"]
    process = subprocess.Popen(command, stderr=subprocess.PIPE, text=True)
    for line in process.stderr:
        if line.startswith("[1/2]"):
            process.kill()
            break
    process.wait()
    finished = {p.name for p in out.iterdir() if (p / "meta.json").is_file()}
    assert len(finished) == 1
    result = subprocess.run(command, capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    assert "1 already finished" in result.stderr
    assert {p.name for p in out.iterdir() if p.is_dir()} == {"a", "b"}


def test_ray_is_optional_with_a_clear_message(videos, tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)
    with pytest.raises(UserError, match=r"uavpatrol\[cluster\]"):
        run_batch(videos, tmp_path / "out", CONFIG, ray_address="", log=lambda line: None)


def test_cli_label_and_eval(tmp_path, capsys):
    footage = render(frames=50, walk_heading_deg=-15.0, seed=30)
    video = footage.write(tmp_path / "v.mp4")
    box = ",".join(f"{v:.4f}" for v in footage.box(0))
    assert main(["label", str(video), "--box", box, "--out", str(tmp_path / "ds"), "--min-motion", "60",
                 "--quiet"]) == 0
    # a truth.csv in the simulator's format, from the exact pair labels i -> i+1
    lines = ["frame,direction,translation"]
    for i in range(49):
        d, t = footage.true_label(i, i + 1)
        lines.append(f"{i},{d},{t}")
    lines.append("49,,")
    (tmp_path / "truth.csv").write_text("\n".join(lines) + "\n")
    assert main(["label-eval", str(tmp_path / "ds"), "--truth", str(tmp_path / "truth.csv")]) == 0
    metrics = json.loads((tmp_path / "ds" / "metrics.json").read_text())
    assert metrics["within_5_deg"] == 1.0
    assert metrics["coverage"] == pytest.approx(len(read_table(tmp_path / "ds" / "labels.csv")) / 49)
    assert (tmp_path / "ds" / "label_errors.png").stat().st_size > 1000
    assert main(["label", str(video), "--box", "630,350,20,20", "--out", str(tmp_path / "x")]) == 2
    assert "outside the 640x360 frame" in capsys.readouterr().err
