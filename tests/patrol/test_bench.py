import pytest

from uavpatrol.errors import UserError
from uavpatrol.patrol.bench import completed_every_instruction, parse_models, summarise, table_markdown


def report(d, t, completed, followed, off=1.0):
    return {"direction_score": d, "translation_score": t, "completed": completed, "instructions_followed": followed,
            "instructions_total": 3, "off_road_s": off, "distance_m": 1000.0,
            "policy": {"latency_ms": {"p50": 1.0, "p99": 2.0}}}


def test_models_are_named_and_the_oracle_added():
    assert parse_models(["uavpatrolnet=runs/a", "runs/dronet.onnx"]) == {
        "uavpatrolnet": "runs/a", "dronet": "runs/dronet.onnx", "oracle": "oracle"}
    with pytest.raises(UserError, match="given twice"):
        parse_models(["a=x", "a=y"])


def test_summary_and_table():
    s = summarise([report(0.9, 0.8, True, 3), report(0.7, 0.6, True, 2), report(0.8, 0.7, False, 3),
                   {"error": "RuntimeError: boom"}])
    assert s["direction_score"] == pytest.approx(0.8) and s["translation_score"] == pytest.approx(0.7)
    assert s["completed_all_followed"] == 0.25 and s["completed"] == 0.5 and s["failed_runs"] == 1
    assert (s["instructions_followed"], s["instructions_total"]) == (8, 9)
    table = table_markdown({"x": s}, [1000, 1001, 1002, 1003])
    assert s["completed_all_followed_count"] == 1 and s["completed_all_followed_ci95"] == pytest.approx(
        [0.0455861, 0.6993639], abs=1e-7)
    assert "| x | 80.0% | 70.0% | 25% (1/4; 95% CI 5-70%) | 8/9 | 1.0 | 1000 |" in table
    assert "| paper: UAVPatrolNet (real flight) | 86.6% | 80.7% |" in table


def test_wilson_interval_of_a_route_completion_rate():
    from uavpatrol.patrol.bench import wilson_interval

    # 16 of 20: p = 0.8, z = 1.96 -> centre 0.89604 / 1.19208, half-width 1.96 * sqrt(0.010401) / 1.19208
    assert wilson_interval(16, 20) == pytest.approx((0.5839783, 0.9193436), abs=1e-7)
    assert wilson_interval(19, 20) == pytest.approx((0.7638641, 0.9911188), abs=1e-7)  # the issue's 95 %
    assert wilson_interval(0, 20)[0] == 0.0 and wilson_interval(20, 20)[1] == 1.0
    with pytest.raises(ValueError, match="0 <= successes <= trials"):
        wilson_interval(3, 2)


def test_held_out_and_tuning_worlds_are_kept_apart(tmp_path):
    from uavpatrol.patrol.bench import patrol_bench

    with pytest.raises(UserError, match="--tuning"):
        patrol_bench({"oracle": "oracle"}, 2, 900, tmp_path, progress=False)
    with pytest.raises(UserError, match="reach into them"):
        patrol_bench({"oracle": "oracle"}, 2, 999, tmp_path, progress=False, tuning=True)
    s = summarise([report(0.9, 0.8, True, 3)])
    assert "2 tuning worlds (seeds 900-901)" in table_markdown({"x": s}, [900, 901])
    assert "2 held-out worlds (seeds 1000-1001)" in table_markdown({"x": s}, [1000, 1001])
    assert "1 km routes with 3 instructions (and one on every sharp corner of the route), 60 m" in table_markdown(
        {"x": s}, [1000, 1001], corners=True)


def test_edge_refinement_variants_name_the_rows():
    from uavpatrol.policy.road_edges import DEFAULT_EDGE_REFINEMENT
    from uavpatrol.patrol.bench import file_stem, policy_variants

    models = parse_models(["uavpatrolnet=a.onnx"])
    assert policy_variants(models, "on") == {"uavpatrolnet": ("a.onnx", DEFAULT_EDGE_REFINEMENT),
                                             "oracle": ("oracle", None)}
    assert policy_variants(models, "off") == {"uavpatrolnet": ("a.onnx", None), "oracle": ("oracle", None)}
    both = policy_variants(models, "both")
    assert list(both) == ["uavpatrolnet", "uavpatrolnet (network only)", "oracle"]
    assert both["uavpatrolnet (network only)"] == ("a.onnx", None)
    assert file_stem("uavpatrolnet (network only)") == "uavpatrolnet-network-only"
    # one rule off: every other stays as shipped
    no_edges = policy_variants(models, "no-edges")
    assert list(no_edges) == ["uavpatrolnet (no-edges)", "oracle"]
    edges = no_edges["uavpatrolnet (no-edges)"][1]
    assert not edges.refine_edges and edges.mirror_average
    assert edges.max_direction == DEFAULT_EDGE_REFINEMENT.max_direction
    with pytest.raises(UserError, match="on, off, both"):
        policy_variants(models, "sometimes")


def test_flight_seeds_of_the_gps_noise_draws():
    from uavpatrol.patrol.bench import flight_seed, run_file_name

    assert [flight_seed(905, k) for k in range(3)] == [905, 100908, 200911]
    assert run_file_name("uavpatrolnet (network only)", 0) == "uavpatrolnet-network-only.json"
    assert run_file_name("oracle", 2) == "oracle-noise2.json"
    with pytest.raises(ValueError, match=">= 0"):
        flight_seed(905, -1)


def test_bench_flies_each_route_under_several_noise_draws_in_parallel_processes(tmp_path):
    import json

    from uavpatrol.patrol.bench import patrol_bench

    with pytest.raises(UserError, match="--noise-seeds must be at least 1"):
        patrol_bench({"oracle": "oracle"}, 1, 900, tmp_path, progress=False, tuning=True, noise_seeds=0)
    with pytest.raises(UserError, match="--jobs must be at least 1"):
        patrol_bench({"oracle": "oracle"}, 1, 900, tmp_path, progress=False, tuning=True, jobs=0)
    table = patrol_bench({"oracle": "oracle"}, 1, 900, tmp_path, progress=False, tuning=True, noise_seeds=2, jobs=2)
    assert "1 tuning worlds (seeds 900-900) x 2 draws of GPS noise (2 patrols per policy)" in table
    first = json.loads((tmp_path / "runs" / "procedural-900" / "oracle.json").read_text())
    second = json.loads((tmp_path / "runs" / "procedural-900" / "oracle-noise1.json").read_text())
    assert (first["seed"], first["noise_index"]) == (900, 0) and (second["seed"], second["noise_index"]) == (100903, 1)
    # another draw of GPS noise moves the instruction zones the controller sees, so the flight differs
    assert (first["distance_m"], first["direction_score"]) != (second["distance_m"], second["direction_score"])
    saved = json.loads((tmp_path / "table.json").read_text())
    assert saved["noise_seeds"] == 2 and saved["flight_seeds"] == [[900, 100903]]
    s = saved["summary"]["oracle"]
    assert s["patrols"] == 2 and s["instructions_total"] == 6
    completed = sum(r["completed"] and r["instructions_followed"] == 3 for r in (first, second))
    assert s["completed_all_followed_count"] == completed
    assert s["direction_score"] == pytest.approx((first["direction_score"] + second["direction_score"]) / 2)


def test_bench_flies_a_given_controller_from_a_given_noise_draw(tmp_path, capsys):
    """A controller's constants reach every flight (a 4 m/s cruise makes the same route
    slower), and ``first_noise_draw`` 1 flies draw 1 (seed + 100003) instead of draw 0."""
    import json

    from uavpatrol.control.config import ControllerConfig
    from uavpatrol.patrol.bench import patrol_bench

    with pytest.raises(UserError, match="--first-noise-draw must be at least 0"):
        patrol_bench({"oracle": "oracle"}, 1, 900, tmp_path, progress=False, tuning=True, first_noise_draw=-1)
    slow = ControllerConfig(cruise_speed_mps=4.0)
    table = patrol_bench({"oracle": "oracle"}, 1, 901, tmp_path / "slow", progress=False, tuning=True,
                         controller=slow, first_noise_draw=1)
    assert "1 tuning worlds (seeds 901-901), GPS-noise draw 1," in table
    saved = json.loads((tmp_path / "slow" / "table.json").read_text())
    assert saved["noise_draws"] == [1] and saved["flight_seeds"] == [[901 + 100003]]
    assert saved["controller"]["cruise_speed_mps"] == 4.0
    report = json.loads((tmp_path / "slow" / "runs" / "procedural-901" / "oracle-noise1.json").read_text())
    assert report["noise_index"] == 1 and report["seed"] == 901 + 100003
    default = patrol_bench({"oracle": "oracle"}, 1, 901, tmp_path / "default", progress=False, tuning=True,
                           first_noise_draw=1)
    assert "GPS-noise draw 1" in default
    fast = json.loads((tmp_path / "default" / "runs" / "procedural-901" / "oracle-noise1.json").read_text())
    assert fast["seed"] == report["seed"]
    # the same route under the same noise: at half the cruise speed the patrol takes longer
    assert report["duration_s"] > fast["duration_s"] * 1.3

    # uavpatrol patrol-compare pairs the two folders' patrols: both completed, nothing differs
    from uavpatrol.cli.main import main

    assert main(["patrol-compare", str(tmp_path / "default"), str(tmp_path / "slow")]) == 0
    text = capsys.readouterr().out
    assert completed_every_instruction(fast) and completed_every_instruction(report)   # the oracle, at either speed
    assert "1 patrols flown in both runs" in text and "exact McNemar p = 1;" in text
    assert "completed by A only: 0, by B only: 0, by neither: 0" in text
    # the same files with the slow patrol marked as left the route: compare names it and where
    report.update(completed=False, end_reason="left the route (over 60 m away)", route_progress_m=412.3)
    (tmp_path / "slow" / "runs" / "procedural-901" / "oracle-noise1.json").write_text(json.dumps(report))
    assert main(["patrol-compare", str(tmp_path / "default"), str(tmp_path / "slow"), "--policy", "oracle"]) == 0
    text = capsys.readouterr().out
    assert "completed by A only: 1, by B only: 0, by neither: 0 (exact McNemar p = 1;" in text
    assert "A only (B's failure):\n  procedural-901 draw 1: left the route (over 60 m away) at 412 m" in text
    assert main(["patrol-compare", str(tmp_path / "default"), str(tmp_path / "slow"), "--policy", "dronet"]) == 2
    assert "has no policy row 'dronet'; its rows: oracle" in capsys.readouterr().err
    assert main(["patrol-compare", str(tmp_path / "default"), str(tmp_path / "nothing")]) == 2
    assert "has no table.json; give a folder written by uavpatrol patrol bench" in capsys.readouterr().err


def test_mcnemar_exact_p_of_a_paired_split():
    from uavpatrol.patrol.compare import mcnemar_exact_p

    assert mcnemar_exact_p(0, 0) == 1.0                       # nothing changed
    assert mcnemar_exact_p(7, 8) == 1.0                       # 7 either way: C(15, <=7) = 2^14, doubled
    assert mcnemar_exact_p(0, 5) == pytest.approx(2 / 32)     # 5 of 5 one way: 2 x 1/32
    assert mcnemar_exact_p(1, 9) == mcnemar_exact_p(9, 1) == pytest.approx(2 * 11 / 1024)   # (1 + 10) / 2^10
    with pytest.raises(ValueError, match=">= 0"):
        mcnemar_exact_p(-1, 2)


def test_patrols_are_paired_by_world_and_draw():
    from uavpatrol.patrol.compare import pair_outcomes

    a = {("w1", 0): True, ("w1", 1): False, ("w2", 0): True, ("w3", 0): False, ("w4", 0): True}
    b = {("w1", 0): True, ("w1", 1): True, ("w2", 0): False, ("w3", 0): False, ("w5", 0): True}
    paired = pair_outcomes(a, b)
    assert paired.only_a == [("w2", 0)] and paired.only_b == [("w1", 1)] and paired.both_failed == [("w3", 0)]
    assert paired.both_completed == 1 and paired.pairs == 4 and paired.p_value == 1.0   # w4, w5: not in both
    with pytest.raises(ValueError, match="share no patrol"):
        pair_outcomes({("w1", 0): True}, {("w1", 1): True})


def test_the_failure_window_frames_where_the_route_was_left_and_where_the_drone_ended():
    import numpy as np

    from uavpatrol.patrol.report import failure_window

    line = np.array([[0.0, 0.0], [1000.0, 0.0]])
    # got 500 m along an eastward route, ended 150 m north of it: both with 60 m around them
    window = failure_window(line, 500.0, np.array([[400.0, 0.0], [520.0, 150.0]]))
    assert (window.width_px, window.height_px) == (800, 800)
    assert window.metres_per_px == pytest.approx(270.0 / 800)
    assert (window.x0_m, window.y1_m) == pytest.approx((375.0, 210.0))
    # a patrol that ended on the route still gets the smallest window, 240 m across, centred there
    small = failure_window(line, 500.0, np.array([[500.0, 0.0]]))
    assert small.metres_per_px == pytest.approx(0.3)
    assert (small.x0_m, small.y1_m) == pytest.approx((380.0, 120.0))


def test_a_failed_patrol_leaves_a_picture_of_where_it_left_the_route(tmp_path, capsys):
    """A drone that cannot yaw (0.02 rad/s at most) flies off the first bend; the bench keeps a
    map picture of the place beside the report, and the CLI points at it."""
    import json

    import cv2

    from uavpatrol.cli.main import main

    stiff = tmp_path / "stiff.json"
    stiff.write_text(json.dumps({"max_yaw_rate_rps": 0.02}))
    out = tmp_path / "bench"
    assert main(["patrol-bench", "--tuning", "--first-seed", "901", "--worlds", "1", "--models", "oracle",
                 "--controller", str(stiff), "--out", str(out)]) == 0
    report = json.loads((out / "runs" / "procedural-901" / "oracle.json").read_text())
    assert not completed_every_instruction(report) and report["end_reason"].startswith("left the route")
    assert report["failure_picture"] == "oracle-failed.jpg"
    picture = cv2.imread(str(out / "runs" / "procedural-901" / "oracle-failed.jpg"))
    assert picture.shape == (800, 800, 3)
    # the end ring is red: (B, G, R) ~ (0, 0, 230) somewhere in the picture
    red = (picture[:, :, 2] > 180) & (picture[:, :, 1] < 60) & (picture[:, :, 0] < 60)
    assert red.sum() > 200
    printed = capsys.readouterr().out
    assert f"pictures of the 1 failed patrols: {out}/runs/*/*-failed.jpg" in printed
    assert json.loads((out / "table.json").read_text())["failure_pictures"] == ["runs/procedural-901/oracle-failed.jpg"]


def test_road_files_are_worlds_of_their_own_in_the_table(tmp_path):
    s = summarise([report(0.9, 0.8, True, 3)])
    table = table_markdown({"x": s}, [1000, 1001], road_files=["a/nyc.graphml", "b/streets.gpkg"])
    assert table.startswith("Closed-loop patrols on 2 road files (nyc.graphml, streets.gpkg), 2 routes each "
                            "(route seeds 1000-1001), routes of 1 km (or the longest of 900-500 m the file holds) "
                            "with 3 instructions, 60 m, GPS noise on.")


def test_a_file_without_a_500_m_route_says_why(tmp_path):
    import json

    from uavpatrol.patrol.bench import file_route
    from uavpatrol.sim.world import load_world

    # one crossing of two 300 m streets
    lines = [[[8.0, 47.0], [8.002, 47.0], [8.004, 47.0]], [[8.002, 46.9987], [8.002, 47.0], [8.002, 47.0013]]]
    path = tmp_path / "cross.geojson"
    path.write_text(json.dumps({"type": "FeatureCollection", "features": [
        {"type": "Feature", "properties": {}, "geometry": {"type": "LineString", "coordinates": c}} for c in lines]}))
    with pytest.raises(UserError, match=r"world cross: no 500 m route with 3 junction instructions .* in the network "
                                        r"\(4 roads, 593 m, 1 junctions\)"):
        file_route(load_world(str(path)), 1000)
