import csv
import math

import cv2
import numpy as np
import pytest

from uavpatrol.cli.main import main
from uavpatrol.geometry.homography import apply_homography
from uavpatrol.sim.observe import TRUTH_COLUMNS, ObservationConfig, footage, truth_row
from uavpatrol.sim.photometric import PhotometricConfig
from uavpatrol.sim.world import load_world
from uavpatrol.video import read_frames

SMALL = ["--width", "320", "--height", "180"]


@pytest.fixture(scope="module")
def world():
    return load_world(7)


def observe(out, *extra):
    return main(["simulate", "observe", "--world", "7", "--seed", "5", "--frames", "24", "--out", str(out),
                 "--quiet", *SMALL, *extra])


def test_same_world_and_seed_give_identical_truth_and_frames(tmp_path, world):
    assert observe(tmp_path / "a") == 0
    assert observe(tmp_path / "b") == 0
    for name in ("truth.csv", "meta.json"):
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes()
    frames_a = [f for _, f in read_frames(tmp_path / "a" / "video.mp4")]
    frames_b = [f for _, f in read_frames(tmp_path / "b" / "video.mp4")]
    assert len(frames_a) == 24 and all(np.array_equal(x, y) for x, y in zip(frames_a, frames_b))
    first = [next(footage(world, ObservationConfig(frames=2, seed=s, width_px=320, height_px=180)))[1]
             for s in (5, 6)]
    assert not np.array_equal(first[0].navigator.position_m, first[1].navigator.position_m)


def test_truth_csv_has_a_row_per_frame_and_no_pair_on_the_last(tmp_path):
    assert observe(tmp_path / "o", "--pitch", "20") == 0
    with open(tmp_path / "o" / "truth.csv") as f:
        rows = list(csv.DictReader(f))
    assert list(rows[0]) == TRUTH_COLUMNS and [int(r["frame"]) for r in rows] == list(range(24))
    assert all(r["direction"] and r["h22"] == "1.000000000000" for r in rows[:-1])
    last = rows[-1]
    assert [last[c] for c in ("direction", "translation", "h00", "h22")] == ["", "", "", ""]
    for r in rows:
        assert -1.0 <= float(r["direction"] or 0) <= 1.0 and -1.0 <= float(r["translation"] or 0) <= 1.0
        centre = float(r["box_x"]) + float(r["box_w"]) / 2
        assert centre == pytest.approx(float(r["navigator_x"]), abs=2e-4)
        assert 0.0 < float(r["road_width_frac"]) < 1.0
    meta = (tmp_path / "o" / "meta.json").read_text()
    assert '"observation_seed": 5' in meta and '"pitch_from_nadir_deg": 20.0' in meta and '"seed": 7' in meta


def shift_px(reference, moving):
    """Residual translation [px] between two grey images, by phase correlation."""
    window = cv2.createHanningWindow(reference.shape[::-1], cv2.CV_64F)
    (dx, dy), _ = cv2.phaseCorrelate(np.float64(reference), np.float64(moving), window)
    return math.hypot(dx, dy)


def test_truth_homography_aligns_the_image_content_of_consecutive_frames(world):
    config = ObservationConfig(frames=31, seed=3, width_px=640, height_px=360,
                               photometric=PhotometricConfig(enabled=False))
    frames, truths = zip(*footage(world, config))
    grey = [cv2.cvtColor(f, cv2.COLOR_BGR2GRAY) for f in frames]
    crop = (slice(20, 200), slice(120, 520))  # textured ground, away from the navigator and the edges
    chained = np.eye(3)
    for i in range(30):
        chained = chained @ truths[i].homography
        warped = cv2.warpPerspective(grey[i + 1], truths[i].homography, (640, 360), flags=cv2.INTER_LINEAR)
        assert shift_px(grey[i][crop], warped[crop]) < 0.5
    moved = np.linalg.norm(apply_homography(chained, (320.0, 110.0)) - (320.0, 110.0))
    assert moved > 8.0  # a second of flight: the content has moved, and the chain still aligns it
    warped = cv2.warpPerspective(grey[30], chained, (640, 360), flags=cv2.INTER_LINEAR)
    assert shift_px(grey[0][crop], warped[crop]) < 0.5
    unaligned = shift_px(grey[0][crop], grey[30][crop])
    assert unaligned > 4.0
    diff = np.abs(warped[crop].astype(int) - grey[0][crop].astype(int))
    assert np.median(diff) <= 2


def error_run(capsys, out, *args):
    code = main(["simulate", "observe", "--out", str(out), "--quiet", *SMALL, *args])
    err = capsys.readouterr().err.strip().splitlines()
    return code, err


@pytest.mark.parametrize("args, message", [
    (["--frames", "0"], "--frames 0"),
    (["--frames", "-3"], "--frames -3"),
    (["--frames", "2", "--world", "no-such-roads.geojson"], "does not exist"),
    (["--frames", "2", "--world", "-4"], "negative"),
    (["--frames", "2", "--pitch", "60"], "--pitch"),
    (["--frames", "2", "--width", "321"], "even"),
    (["--frames", "2", "--route", "1,x"], "--route"),
    (["--frames", "2", "--weave", "-1"], "--weave"),
])
def test_bad_input_gives_one_error_line_and_no_output(tmp_path, capsys, args, message):
    code, err = error_run(capsys, tmp_path / "out", *args)
    assert code == 2 and len(err) == 1 and err[0].startswith("uavpatrol: error: ") and message in err[0]
    assert list(tmp_path.iterdir()) == []


def test_unwritable_output_folder_gives_one_error_line(tmp_path, capsys):
    (tmp_path / "a-file").write_text("not a folder")
    code, err = error_run(capsys, tmp_path / "a-file" / "out", "--frames", "2")
    assert code == 2 and len(err) == 1 and "choose a writable output" in err[0]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a-file"]


def test_map_command_writes_a_png(tmp_path, capsys):
    assert main(["simulate", "map", "--world", "7", "--out", str(tmp_path / "map.png"), "--metres-per-px", "4"]) == 0
    image = cv2.imread(str(tmp_path / "map.png"))
    assert image is not None and min(image.shape[:2]) > 50
    assert "map.png" in capsys.readouterr().out


def test_malformed_road_file_gives_one_error_line_and_no_output(tmp_path, capsys):
    roads = tmp_path / "roads.geojson"
    roads.write_text("{ this is not json")
    code, err = error_run(capsys, tmp_path / "out", "--frames", "2", "--world", str(roads))
    assert code == 2 and len(err) == 1 and err[0].startswith("uavpatrol: error: ") and "roads.geojson" in err[0]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["roads.geojson"]


def test_camera_effects_change_the_pixels_only(world):
    runs = []
    for enabled in (True, False):
        config = ObservationConfig(frames=3, seed=2, width_px=160, height_px=90,
                                   photometric=PhotometricConfig(enabled=enabled))
        runs.append(list(footage(world, config)))
    assert [truth_row(t) for _, t in runs[0]] == [truth_row(t) for _, t in runs[1]]
    assert not np.array_equal(runs[0][0][0], runs[1][0][0])
