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
    with pytest.raises(UserError, match="not both"):
        RecordingSpec("7", 3, junctions=True, bends=True)
    with pytest.raises(UserError, match="30 frames"):
        RecordingSpec("7", 0, frames=10)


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
    assert is_finished(tmp_path, spec)
    assert build_recordings([spec], tmp_path, workers=1, progress=False) == [labeled]
    assert record(spec, tmp_path)["status"] == "already finished"


def test_held_out_worlds_need_the_flag(tmp_path, capsys):
    assert main(["dataset", "build", "--worlds", "1000-1001", "--out", str(tmp_path / "t")]) == 2
    assert "held out" in capsys.readouterr().err
    assert not (tmp_path / "t").exists()
