"""`uavpatrol patrol` end to end on a small GeoJSON world: files, numbers, errors."""

import csv
import json
import math

import pytest

from uavpatrol.cli.main import main
from uavpatrol.data.dataset import load_recording
from uavpatrol.video import video_info

CENTRE = (8.5456, 47.3977)  # lon, lat
DLAT = 300.0 / 111_320.0
DLON = 300.0 / (111_320.0 * math.cos(math.radians(CENTRE[1])))


@pytest.fixture(scope="module")
def world_file(tmp_path_factory):
    """A cross: four 300 m arms meeting at one X-junction."""
    lon, lat = CENTRE
    arms = [(lon - DLON, lat), (lon + DLON, lat), (lon, lat + DLAT), (lon, lat - DLAT)]
    features = [{"type": "Feature", "properties": {"highway": "residential", "width": 8},
                 "geometry": {"type": "LineString", "coordinates": [list(end), [lon, lat]]}} for end in arms]
    path = tmp_path_factory.mktemp("world") / "cross.geojson"
    path.write_text(json.dumps({"type": "FeatureCollection", "features": features}))
    return path


def test_patrol_writes_every_output(world_file, tmp_path, capsys):
    out = tmp_path / "patrol"
    code = main(["patrol", "--world", str(world_file), "--model", "oracle", "--route-length", "300", "--turns", "1",
                 "--seed", "5", "--map-px", "256", "--out", str(out), "--no-progress"])
    assert code == 0
    report = json.loads((out / "report.json").read_text())
    assert report["completed"] is True
    assert (report["instructions_followed"], report["instructions_total"]) == (1, 1)
    assert report["direction_score"] > 0.95 and report["translation_score"] > 0.95
    for key in ("distance_m", "off_road_s", "controller", "world", "model", "env"):
        assert key in report
    assert report["env"] == {"altitude_m": 60.0, "hfov_deg": 70.0, "gps_noise": True, "frame_px": [400, 225]}
    with open(out / "track.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == report["frames"]
    assert video_info(out / "video.mp4")["frames"] == report["frames"]
    assert (out / "route.png").stat().st_size > 10_000
    route = json.loads((out / "route.json").read_text())
    assert route["format"] == "uavpatrol-route/1" and len(route["instructions"]) == 1
    printed = capsys.readouterr().out
    assert "completed True, instructions 1/1" in printed
    # the written route flies again, without video, to the same end
    again = tmp_path / "again"
    assert main(["patrol", "--world", str(world_file), "--model", "oracle", "--route", str(out / "route.json"),
                 "--seed", "5", "--map-px", "0", "--no-video", "--out", str(again), "--no-progress"]) == 0
    assert json.loads((again / "report.json").read_text())["frames"] == report["frames"]
    assert sorted(p.name for p in again.iterdir()) == ["flight.jsonl", "report.json", "route.json", "track.csv"]
    # the patrol flew the flight's loop: its log replays command for command
    assert main(["replay", str(again / "flight.jsonl")]) == 0
    assert "identical" in capsys.readouterr().out


def test_a_map_point_beside_the_junction_is_warned_about(world_file, tmp_path, capsys):
    routed = tmp_path / "routed"
    assert main(["patrol", "--world", str(world_file), "--model", "oracle", "--route-length", "300", "--turns", "1",
                 "--seed", "5", "--map-px", "0", "--no-video", "--out", str(routed), "--no-progress"]) == 0
    assert json.loads((routed / "report.json").read_text())["warnings"] == []  # the route's own point: the junction
    (entry,) = json.loads((routed / "route.json").read_text())["instructions"]
    x, y = entry["point_m"]
    entry["point_m"] = [x + 12.0, y + 16.0]
    instructions = tmp_path / "instructions.json"
    instructions.write_text(json.dumps([entry]))
    capsys.readouterr()
    out = tmp_path / "beside"
    assert main(["patrol", "--world", str(world_file), "--model", "oracle", "--route", str(routed / "route.json"),
                 "--instructions", str(instructions), "--seed", "5", "--map-px", "0", "--no-video",
                 "--out", str(out), "--no-progress"]) == 0
    (warning,) = json.loads((out / "report.json").read_text())["warnings"]
    assert "map instruction 1" in warning and "lies 20 m from the nearest junction" in warning
    assert f"warning: {warning}" in capsys.readouterr().err


def test_the_shipped_network_flies_with_and_without_the_edge_refinement(world_file, tmp_path):
    from uavpatrol.models.shipped import DEFAULT_MODEL
    from uavpatrol.policy.road_edges import DEFAULT_EDGE_REFINEMENT

    reports = {}
    for flag in ([], ["--no-edge-refinement"]):
        out = tmp_path / ("raw" if flag else "refined")
        assert main(["patrol", "--world", str(world_file), "--model", str(DEFAULT_MODEL), "--route-length", "300",
                     "--turns", "1", "--seed", "5", "--map-px", "0", "--no-video", "--out", str(out),
                     "--no-progress", *flag]) == 0
        reports["raw" if flag else "refined"] = json.loads((out / "report.json").read_text())
    assert reports["refined"]["model"]["edge_refinement"] == DEFAULT_EDGE_REFINEMENT.to_dict()
    assert reports["raw"]["model"]["edge_refinement"] is None
    # Same world, route and seed: only the refinement differs, and it changes the flight.
    assert reports["refined"]["frames"] > 100 and reports["raw"]["frames"] > 100
    assert reports["refined"]["direction_score"] != reports["raw"]["direction_score"]


def test_a_patrol_records_the_views_it_flew_through_labelled_from_the_route(world_file, tmp_path):
    out = tmp_path / "recorded"
    assert main(["patrol", "--world", str(world_file), "--model", "oracle", "--route-length", "300", "--turns", "1",
                 "--seed", "5", "--map-px", "0", "--no-video", "--record-views", "4", "--out", str(out),
                 "--no-progress"]) == 0
    report = json.loads((out / "report.json").read_text())
    recording = load_recording(out / "views")
    # the oracle never leaves the route: every 4th frame is kept, as the network saw it
    assert report["views"] == len(recording) == math.ceil(report["frames"] / 4)
    assert recording.frames.tolist() == list(range(0, report["frames"], 4))
    assert recording.views.shape[1:] == (100, 400, 3)
    with open(out / "views" / "labels.csv") as f:
        rows = list(csv.DictReader(f))
    along = [r for r in rows if not r["junction_m"] and abs(float(r["yaw_error_deg"])) < 3]
    assert len(along) > 20
    # flying along an arm: the road straight ahead, under the drone (GPS noise keeps it within a metre or two)
    assert max(abs(float(r["direction"])) for r in along) < 0.08
    assert max(abs(float(r["translation"])) for r in along) < 0.15
    # before the X-junction every visible branch is a target: the two side arms at about +-90 deg
    before = [r for r in rows if r["junction_degree"] == "4" and float(r["junction_m"]) > 10]
    assert before
    for r in before:
        branches = [float(b) for b in r["branches"].split()]
        assert min(branches) < -0.85 and max(branches) > 0.85
    # the instructed turn: the labelled road swings from straight ahead to the side the route turns to
    turn = max(rows, key=lambda r: abs(float(r["direction"])))
    assert abs(float(turn["direction"])) > 0.5
    assert float(turn["yaw_error_deg"]) * float(turn["direction"]) < 0  # the route lies the way the drone must yaw


@pytest.mark.parametrize("extra,message", [
    (["--model", "no/such/model.onnx"], "model no/such/model.onnx does not exist"),
    (["--model", "oracle", "--route", "missing.json"], "route file missing.json does not exist"),
    (["--model", "oracle", "--route-length", "5000"], "no 5000 m route with 3 junction instructions"),
    (["--model", "oracle", "--record-views", "-1"], "--record-views must be >= 0"),
])
def test_patrol_errors_are_one_line(world_file, tmp_path, capsys, extra, message):
    out = tmp_path / "bad"
    assert main(["patrol", "--world", str(world_file), "--out", str(out), "--no-progress", *extra]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1
    assert not out.exists()


def test_a_controller_file_changes_the_flown_controller(world_file, tmp_path):
    slower = tmp_path / "slower.json"
    slower.write_text(json.dumps({"cruise_speed_mps": 5.0, "turn_hold_s": 6}))
    reports = {}
    for name, extra in (("default", []), ("slower", ["--controller", str(slower)])):
        out = tmp_path / name
        assert main(["patrol", "--world", str(world_file), "--model", "oracle", "--route-length", "300", "--turns",
                     "1", "--seed", "5", "--map-px", "0", "--no-video", "--out", str(out), "--no-progress",
                     *extra]) == 0
        reports[name] = json.loads((out / "report.json").read_text())
    assert reports["default"]["controller"]["cruise_speed_mps"] == 8.0
    assert reports["slower"]["controller"]["cruise_speed_mps"] == 5.0
    assert reports["slower"]["controller"]["turn_hold_s"] == 6
    assert reports["slower"]["completed"] and reports["slower"]["frames"] > 1.3 * reports["default"]["frames"]


@pytest.mark.parametrize("content,message", [
    ('{"cruise_speed": 5}', "unknown key(s) cruise_speed; known:"),
    ("[5]", "expected a JSON object of controller keys"),
    ('{"cruise_speed_mps": 12}', "cruise_speed_mps = 12 must be in (0, max_forward_mps]"),
    ("{oops", "cannot read controller file"),
])
def test_a_bad_controller_file_is_one_line(world_file, tmp_path, capsys, content, message):
    bad = tmp_path / "controller.json"
    bad.write_text(content)
    out = tmp_path / "bad"
    assert main(["patrol", "--world", str(world_file), "--model", "oracle", "--controller", str(bad),
                 "--out", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert message in err and str(bad) in err and err.count("\n") == 1
    assert not out.exists()


def test_patrol_bench_refuses_a_bad_controller_file_before_it_flies(tmp_path, capsys):
    bad = tmp_path / "controller.json"
    bad.write_text('{"cruise_speed_mps": 20}')
    out = tmp_path / "bench"
    assert main(["patrol-bench", "--tuning", "--first-seed", "900", "--worlds", "1", "--controller", str(bad),
                 "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert f"controller file {bad}: " in err and "cruise_speed_mps" in err and err.count("\n") == 1
    assert not out.exists()


def test_corner_instructions_are_added_on_the_sharp_corner_the_route_turns_at(tmp_path, capsys):
    """An L: two 250 m roads meeting at 90 deg, a node of two roads (no junction)."""
    lon, lat = CENTRE
    dlat, dlon = DLAT * 250.0 / 300.0, DLON * 250.0 / 300.0
    features = [{"type": "Feature", "properties": {"highway": "residential", "width": 8},
                 "geometry": {"type": "LineString", "coordinates": line}}
                for line in ([[lon - dlon, lat], [lon, lat]], [[lon, lat], [lon, lat + dlat]])]
    world = tmp_path / "l.geojson"
    world.write_text(json.dumps({"type": "FeatureCollection", "features": features}))
    reports = {}
    for name, extra in (("plain", []), ("corners", ["--corner-instructions"])):
        out = tmp_path / name
        assert main(["patrol", "--world", str(world), "--model", "oracle", "--route-length", "300", "--turns", "0",
                     "--seed", "5", "--map-px", "0", "--no-video", "--out", str(out), "--no-progress",
                     *extra]) == 0
        reports[name] = json.loads((out / "report.json").read_text())
    assert reports["plain"]["corner_instructions"] == [] and reports["plain"]["instruction_outcomes"] == {}
    (corner,) = reports["corners"]["corner_instructions"]
    assert corner["label"] == "corner 1" and corner["yaw_deg"] == pytest.approx(-180.0)
    # the route runs north to south, then turns west at the corner: carried out, no warning
    assert reports["corners"]["instruction_outcomes"] == {"done": 1} and reports["corners"]["warnings"] == []
    assert reports["corners"]["completed"] and (reports["corners"]["instructions_total"] == 0)
    assert "instructions 0/0 (+ 1 on sharp corners)" in capsys.readouterr().out
