import json

import pytest

from uavpatrol.cli.main import main
from uavpatrol.models.shipped import shipped_model


@pytest.mark.slow
def test_junction_views_of_a_held_out_world_and_their_branch_recall(tmp_path, capsys):
    out = tmp_path / "views"
    assert main(["test-views", "--worlds", "1000", "--walks", "2", "--views-per-walk", "2", "--out", str(out),
                 "--no-progress"]) == 0
    assert "world-1000: " in capsys.readouterr().out
    report = tmp_path / "recall.json"
    assert main(["branch-recall", "--data", str(out / "world-1000"), "--models", str(shipped_model("uavpatrolnet")),
                 "--out", str(report), "--no-progress"]) == 0
    printed = capsys.readouterr().out
    assert "| model |" in printed and "| UAVPatrolNet |" in printed
    recall = json.loads(report.read_text())
    assert recall["threshold"] == 0.3 and [m["name"] for m in recall["models"]] == ["Straight, centred", "UAVPatrolNet"]
    assert recall["models"][1]["recall"]["all"]["frames"] == recall["models"][0]["recall"]["all"]["frames"] >= 1


def test_longmont_views_without_the_chips_say_how_to_install_them(tmp_path, capsys):
    assert main(["test-views", "--longmont", str(tmp_path / "missing"), "--out", str(tmp_path / "v")]) != 0
    assert "pip download dgsamples" in capsys.readouterr().err


def test_randomised_training_views_at_a_chosen_size_and_spacing(tmp_path, capsys):
    out = tmp_path / "train-views"
    assert main(["test-views", "--worlds", "7", "--look", "--walks", "2", "--views-per-walk", "2", "--view-every", "2",
                 "--size", "320x180", "--junction-share", "0", "--out", str(out), "--quiet"]) == 0
    assert "world-7: 4 views" in capsys.readouterr().out
    meta = json.loads((out / "world-7" / "meta.json").read_text())
    assert meta["config"]["look"] is not None and meta["config"]["view_every_s"] == 2.0
    assert meta["config"]["altitude_m"] == [30.0, 120.0] and meta["config"]["hfov_deg"] == [55.0, 90.0]
    assert (meta["config"]["width_px"], meta["config"]["height_px"]) == (320, 180)


@pytest.mark.parametrize("args, message", [
    (["--size", "320"], "--size '320' is not WIDTHxHEIGHT in pixels"),
    (["--view-every", "0"], "--view-every must be positive seconds, got 0.0"),
    (["--yaw-lag", "-1"], "--yaw-lag must be zero or positive seconds, got -1.0"),
    (["--straight-on", "2"], "--straight-on is a chance in [0, 1], got 2.0"),
    (["--junction-share", "0.8", "--bend-share", "0.5"], "add up to at most 1"),
])
def test_bad_view_options_say_what_is_wrong(tmp_path, capsys, args, message):
    assert main(["test-views", "--worlds", "7", "--out", str(tmp_path / "v"), *args]) != 0
    assert message in capsys.readouterr().err
