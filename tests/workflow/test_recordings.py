import json

import pytest

from uavpatrol.cli.main import main
from uavpatrol.errors import UserError
from uavpatrol.workflow.recordings import RecordingSpec, build_recordings, is_finished, parse_seed_ranges, record


def test_seed_ranges():
    assert parse_seed_ranges("10-13,20") == [10, 11, 12, 13, 20]
    with pytest.raises(UserError, match="10-33"):
        parse_seed_ranges("ten")
    with pytest.raises(UserError):
        parse_seed_ranges("5-3")


def test_spec_names_and_validation():
    assert RecordingSpec("7", 3, 900, 60.0, 15.0).name == "w0007-s003-a60-p15"
    assert RecordingSpec("7", 3, junctions=True, loose_tracking=True).name == "w0007-s003-a60-p0-j-l"
    assert RecordingSpec("7", 3, 600, bends=True).name == "w0007-s003-a60-p0-b"
    assert RecordingSpec("7", 3, junctions=True, straight_on=True).name == "w0007-s003-a60-p0-j-s"
    assert RecordingSpec("7", 3, 600, side_paths=True).name == "w0007-s003-a60-p0-f"
    assert RecordingSpec("7", 3, 600, bends=True, min_motion_px_at_1920=91).name == "w0007-s003-a60-p0-b-m91"
    assert RecordingSpec("7", 3, 600, 84.0, 5.0, junctions=True, hfov_deg=62.0, look=True).name == \
        "w0007-s003-a84-p5-j-h62-L"
    with pytest.raises(UserError, match="minimum motion"):
        RecordingSpec("7", 3, min_motion_px_at_1920=0)
    with pytest.raises(UserError, match="only one"):
        RecordingSpec("7", 3, junctions=True, bends=True)
    with pytest.raises(UserError, match="only one"):
        RecordingSpec("7", 3, side_paths=True, bends=True)
    with pytest.raises(UserError, match="30 frames"):
        RecordingSpec("7", 0, frames=10)


@pytest.mark.slow
def test_a_recording_is_filmed_labeled_measured_and_then_skipped(tmp_path):
    spec = RecordingSpec("21", seed=4, frames=60)
    result = record(spec, tmp_path)
    assert result["status"] == "labeled"
    labeled = tmp_path / spec.name / "labeled"
    metrics = json.loads((labeled / "metrics.json").read_text())
    assert metrics["labelled"] >= 25
    assert metrics["within_5_deg"] >= 0.95
    assert (tmp_path / spec.name / "observation" / "truth.csv").is_file()
    assert not (tmp_path / spec.name / "observation" / "video.mp4").exists()
    assert (labeled / "branches.csv").read_text().startswith("frame,junction_m,junction_degree,branches\n")
    assert is_finished(tmp_path, spec)
    assert build_recordings([spec], tmp_path, workers=1, progress=False) == [labeled]
    assert record(spec, tmp_path)["status"] == "already finished"


@pytest.mark.slow
def test_a_larger_minimum_motion_pairs_each_frame_with_a_later_one(tmp_path):
    """The labeler's pair rule through a real recording: at 60 px (at 1920 px width) rather
    than the paper's 20 every labelled frame pairs with a later frame than before."""
    import csv

    def pairs(spec):
        assert record(spec, tmp_path)["status"] == "labeled"
        labeled = tmp_path / spec.name / "labeled"
        meta = json.loads((labeled / "meta.json").read_text())
        rows = list(csv.DictReader((labeled / "labels.csv").open()))
        return meta, {int(r["frame"]): int(r["pair_frame"]) for r in rows}

    paper, paper_pairs = pairs(RecordingSpec("21", seed=4, frames=90))
    far, far_pairs = pairs(RecordingSpec("21", seed=4, frames=90, min_motion_px_at_1920=60))
    assert paper["min_motion_px"] == pytest.approx(20 * paper["frame_width_px"] / 1920)
    assert far["min_motion_px"] == pytest.approx(60 * far["frame_width_px"] / 1920)
    assert len(far_pairs) >= 10
    assert all(pair > paper_pairs[frame] for frame, pair in far_pairs.items())


def test_held_out_worlds_need_the_flag(tmp_path, capsys):
    assert main(["dataset", "build", "--worlds", "1000-1001", "--out", str(tmp_path / "t")]) == 2
    assert "held out" in capsys.readouterr().err
    assert not (tmp_path / "t").exists()


def test_a_look_draws_the_camera_so_altitudes_are_refused(tmp_path, capsys):
    assert main(["dataset", "build", "--worlds", "5", "--look", "--altitudes", "50", "--out", str(tmp_path / "t")]) == 2
    assert "--look draws" in capsys.readouterr().err


def test_a_recording_without_labels_is_named_and_the_way_out_given():
    from uavpatrol.workflow.recordings import empty_recording_warning, recording_outcome

    good = {"name": "w0001-s001-a60-p0", "status": "labeled", "labeled": "root/w0001-s001-a60-p0/labeled",
            "labelled": 580, "within_5_deg": 0.987}
    empty = {"name": "w0342-s342-a70-p0-j-s", "status": "labeled", "labeled": "root/w0342-s342-a70-p0-j-s/labeled",
             "labelled": 0, "within_5_deg": float("nan"), "first_skip": "navigator lost (correlation 0.24 < 0.25) at frame 7"}
    assert recording_outcome(good) == "w0001-s001-a60-p0: 99% within 5 deg"
    assert recording_outcome(empty) == "w0342-s342-a70-p0-j-s: no labeled frames"
    assert empty_recording_warning(good) is None
    assert empty_recording_warning(empty) == (
        "warning: w0342-s342-a70-p0-j-s has no labeled frames (navigator lost (correlation 0.24 < 0.25) at frame 7), "
        "so it adds nothing to training; delete root/w0342-s342-a70-p0-j-s and build again with another --seed "
        "to film it anew")
    assert empty_recording_warning({"name": "x", "status": "already finished", "labeled": "r/x/labeled"}) is None
