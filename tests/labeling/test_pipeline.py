"""Algorithm 1 end to end on synthetic footage through the real encoder and decoder."""

import json
import math

import cv2
import numpy as np
import pytest

from uavpatrol.errors import UserError
from uavpatrol.labeling.crops import crop_rect
from uavpatrol.labeling.pipeline import LabelConfig, label_video
from uavpatrol.labeling.writer import LABEL_COLUMNS, read_table

from .synthetic import render

# 640 px frames: a 60 px minimum motion at 1920 px scales to 20 px here.
CONFIG = LabelConfig(min_motion_px_at_1920=60.0)


@pytest.fixture(scope="module")
def walk(tmp_path_factory):
    footage = render(frames=70, walk_heading_deg=25.0, seed=11)
    folder = tmp_path_factory.mktemp("walk")
    return footage, footage.write(folder / "walk.mp4"), folder


@pytest.fixture(scope="module")
def labelled(walk):
    footage, video, folder = walk
    summary = label_video(video, footage.box(0), folder / "out", CONFIG)
    return footage, summary, folder / "out"


def test_known_walk_gives_its_labels(labelled):
    footage, summary, out = labelled
    rows = read_table(out / "labels.csv")
    assert list(rows[0]) == list(LABEL_COLUMNS)
    assert len(rows) >= 50
    for row in rows:
        i, j = int(row["frame"]), int(row["pair_frame"])
        direction, translation = footage.true_label(i, j)
        assert abs(float(row["direction"]) - direction) * 90 < 1.0
        assert abs(float(row["translation"]) - translation) < 0.01
        # the walk heads 25 deg left in frame 0; the camera turns 0.15 deg/frame to the left
        assert float(row["direction"]) * 90 == pytest.approx(25.0 + 0.15 * i, abs=1.0)
        # the track reaches 10 px behind frame i from frame 9 on: then 10 px ahead complete the label
        reach = 10.0 if i >= math.ceil(10.0 / 1.2) else 20.0
        assert j - i in (math.ceil(reach / 1.2), math.ceil(reach / 1.2) + 1)


def test_every_frame_is_labelled_or_listed_with_a_reason(labelled):
    footage, summary, out = labelled
    labelled_frames = {int(r["frame"]) for r in read_table(out / "labels.csv")}
    skipped = {int(r["frame"]): r["reason"] for r in read_table(out / "skipped.csv")}
    assert labelled_frames.isdisjoint(skipped)
    assert labelled_frames | set(skipped) == set(range(70))
    # only the tail lacks a later frame 10 px away
    assert min(skipped) >= 70 - 9 and all("video ended" in r for r in skipped.values())
    meta = json.loads((out / "meta.json").read_text())
    assert meta["status"] == "complete" and meta["labelled"] == len(labelled_frames) and meta["method"] == "fast"


def test_saved_crop_never_contains_the_navigator(labelled):
    footage, summary, out = labelled
    for row in read_table(out / "labels.csv"):
        frame = int(row["frame"])
        x, y, w, h = footage.box(frame)
        rect = crop_rect(640, 360, footage.centres[frame], h)
        assert rect.bottom_row < y, (rect, y)
        assert rect.y0 >= 0
        image = cv2.imread(str(out / row["image"]))
        assert image.shape == (100, 400, 3)
        expected = cv2.resize(footage.frames[frame][rect.y0:rect.y0 + rect.height], (400, 100),
                              interpolation=cv2.INTER_AREA)
        # the crop is the band of the decoded frame (compression noise only)
        assert np.mean(np.abs(image.astype(float) - expected)) < 6.0


def test_sift_full_agrees_with_the_walk(walk, tmp_path):
    footage, video, _ = walk
    summary = label_video(video, footage.box(0), tmp_path / "sift",
                          LabelConfig(method="sift-full", min_motion_px_at_1920=60.0))
    rows = read_table(tmp_path / "sift" / "labels.csv")
    assert summary.labelled == len(rows) >= 45
    errors = [abs(float(r["direction"]) - footage.true_label(int(r["frame"]), int(r["pair_frame"]))[0]) * 90
              for r in rows]
    assert np.median(errors) < 3.0


def test_truncated_video_keeps_the_good_part(tmp_path):
    footage = render(frames=60, seed=11)
    # MPEG-TS can be read up to where it was cut (an MP4 cut in half loses its index)
    data = footage.write(tmp_path / "walk.ts").read_bytes()
    broken = tmp_path / "broken.ts"
    broken.write_bytes(data[: len(data) // 2])
    summary = label_video(broken, footage.box(0), tmp_path / "out", CONFIG)
    assert 10 < summary.frames < 60
    assert summary.labelled == summary.frames - len(read_table(tmp_path / "out" / "skipped.csv")) > 0
    cut_mp4 = tmp_path / "cut.mp4"
    cut_mp4.write_bytes(footage.write(tmp_path / "walk.mp4").read_bytes()[:5000])
    with pytest.raises(UserError, match="cannot read video"):
        label_video(cut_mp4, footage.box(0), tmp_path / "out2", CONFIG)
    assert not (tmp_path / "out2").exists()


def test_unreadable_video_and_box_outside_the_frame_are_refused(walk, tmp_path):
    footage, video, _ = walk
    junk = tmp_path / "junk.mp4"
    junk.write_bytes(b"not a video at all" * 100)
    with pytest.raises(UserError, match="cannot read video"):
        label_video(junk, footage.box(0), tmp_path / "a", CONFIG)
    with pytest.raises(UserError, match="outside the 640x360 frame"):
        label_video(video, (630, 350, 20, 20), tmp_path / "b", CONFIG)
    assert not (tmp_path / "b").exists()


def test_black_stretch_is_listed_and_labelling_resumes_after_it(tmp_path):
    footage = render(frames=80, seed=12, black_frames=(30, 33))
    video = footage.write(tmp_path / "black.mp4")
    summary = label_video(video, footage.box(0), tmp_path / "out", CONFIG)
    rows = read_table(tmp_path / "out" / "labels.csv")
    skipped = {int(r["frame"]): r["reason"] for r in read_table(tmp_path / "out" / "skipped.csv")}
    assert summary.labelled == len(rows) > 0
    assert set(range(30, 34)) <= set(skipped)
    assert any("no homography" in r or "navigator lost" in r for r in skipped.values())
    # no label spans the black frames; labels resume right after them
    assert all(int(r["pair_frame"]) < 30 or int(r["frame"]) > 33 for r in rows)
    assert min(int(r["frame"]) for r in rows if int(r["frame"]) > 33) <= 36
    for r in rows:
        direction = footage.true_label(int(r["frame"]), int(r["pair_frame"]))[0]
        assert abs(float(r["direction"]) - direction) * 90 < 1.0


def test_folder_of_frames_and_navigator_leaving(tmp_path):
    footage = render(frames=40, walk_heading_deg=-90, speed_px=4.0, navigator_start=(520, 270), seed=13)
    frames = tmp_path / "frames"
    frames.mkdir()
    for k, frame in enumerate(footage.frames):
        cv2.imwrite(str(frames / f"f{k:04d}.png"), frame)
    summary = label_video(frames, footage.box(0), tmp_path / "out", CONFIG)
    skipped = [r["reason"] for r in read_table(tmp_path / "out" / "skipped.csv")]
    assert summary.labelled > 0 and summary.frames == 40
    assert any("navigator left the frame" in r for r in skipped)
    rows = read_table(tmp_path / "out" / "labels.csv")
    for r in rows:
        direction = footage.true_label(int(r["frame"]), int(r["pair_frame"]))[0]
        assert float(r["direction"]) == pytest.approx(direction, abs=0.01)
        assert direction < -0.9


def test_start_frame_labels_from_the_box_given_there_with_the_source_frame_numbers(walk, tmp_path):
    footage, video, _ = walk
    summary = label_video(video, footage.box(20), tmp_path / "out", CONFIG, start_frame=20, max_frames=40)
    rows = read_table(tmp_path / "out" / "labels.csv")
    skipped = {int(r["frame"]) for r in read_table(tmp_path / "out" / "skipped.csv")}
    labelled = {int(r["frame"]) for r in rows}
    assert min(labelled) == 20 and labelled | skipped == set(range(20, 60))
    assert summary.frames == 40 and json.loads((tmp_path / "out" / "meta.json").read_text())["start_frame"] == 20
    for r in rows:
        direction, _ = footage.true_label(int(r["frame"]), int(r["pair_frame"]))
        assert abs(float(r["direction"]) - direction) * 90 < 1.0


def test_a_start_frame_beyond_the_video_is_refused_before_anything_is_written(walk, tmp_path):
    footage, video, _ = walk
    with pytest.raises(UserError, match="start frame 70 lies beyond the end of .*walk.mp4 \\(70 frames\\)"):
        label_video(video, footage.box(0), tmp_path / "out", CONFIG, start_frame=70)
    assert not list(tmp_path.iterdir())
