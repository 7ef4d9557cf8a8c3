"""End to end: `uavpatrol evaluate` on a tiny synthetic test folder with untrained models
saved through the model engineer's checkpoint and ONNX export code."""

import csv
import json

import cv2
import numpy as np
import pytest
import torch

from uavpatrol.cli.main import main
from uavpatrol.evaluation.metrics import direction_candidates, straightest_direction
from uavpatrol.evaluation.overlay import YELLOW, fan_geometry, point_along
from uavpatrol.models.predictor import Predictor
from uavpatrol.models import registry
from uavpatrol.models.onnx_export import export_onnx
from uavpatrol.models.checkpoint import save_checkpoint

N_VIEWS = 10


def write_test_folder(folder, n=N_VIEWS, seed=0):
    rng = np.random.default_rng(seed)
    (folder / "views").mkdir(parents=True)
    rows = []
    for i in range(n):
        view = rng.integers(0, 255, (100, 400, 3), dtype=np.uint8)
        cv2.imwrite(str(folder / "views" / f"{i:03d}.png"), view)
        rows.append({
            "frame": i, "image": f"views/{i:03d}.png",
            "direction": "" if i == 3 else f"{rng.uniform(-0.5, 0.5):.4f}",
            "translation": f"{rng.uniform(-0.5, 0.5):.4f}",
            "road_width_frac": "" if i == 4 else f"{0.1 if i % 2 else 0.2}",  # 4 wide, 5 narrow
            "match_count": 300,
        })
    with open(folder / "labels.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    return folder


def save_run(folder, name, seed):
    torch.manual_seed(seed)
    model = registry.build(name)
    folder.mkdir(parents=True)
    save_checkpoint(folder / "best.pt", {"model_name": name, "model_args": registry.model_args(model),
                                         "model_state": model.state_dict()})
    return folder


@pytest.fixture(scope="module")
def workspace(tmp_path_factory):
    torch.set_num_threads(1)
    root = tmp_path_factory.mktemp("evaluate")
    test = write_test_folder(root / "test")
    runs = [save_run(root / "run_a", "uavpatrolnet", 0), save_run(root / "run_b", "uavpatrolnet", 1),
            save_run(root / "res6", "resnet6", 2), save_run(root / "trail", "trailnet", 3)]
    torch.manual_seed(4)
    runs.append(export_onnx(registry.build("dronet"), root / "dronet.onnx"))
    return root, test, runs


@pytest.mark.slow
def test_evaluate_writes_the_report(workspace, capsys):
    root, test, runs = workspace
    out = root / "report"
    code = main(["evaluate", "--data", str(test), "--models", *map(str, runs), "--out", str(out),
                 "--overlays", "3", "--batch-size", "4", "--no-progress"])
    assert code == 0
    printed = capsys.readouterr().out
    assert "| Metric | Random (10 seeds) | Straight, centred | TrailNet | DroNet | UAVPatrolNet (run_a) |" \
        " UAVPatrolNet (run_b) | ResNet-6 (Fig. 4) |" in printed
    report = json.loads((out / "metrics.json").read_text())
    assert report["counts"] == {"samples": 10, "direction_labels": 9, "translation_labels": 10, "wide": 4, "narrow": 5}
    models = {m["name"]: m for m in report["models"]}
    assert set(models) == {"TrailNet", "DroNet", "UAVPatrolNet (run_a)", "UAVPatrolNet (run_b)", "ResNet-6 (Fig. 4)"}
    assert models["DroNet"]["table"]["rmse_t"] is None and models["ResNet-6 (Fig. 4)"]["table"]["acc_t"] is None
    for name in ("TrailNet", "UAVPatrolNet (run_a)"):
        table = models[name]["table"]
        assert table["n_d"] == 9 and table["n_t"] == 10
        assert 0 <= table["acc_d"] <= 1 and table["rmse_t"] >= 0
    assert models["UAVPatrolNet (run_a)"]["table"] != models["UAVPatrolNet (run_b)"]["table"]
    assert report["fig4"]["missing"] == []
    assert sorted(p.name for p in (out / "plots").iterdir()) == [
        "error_cdf_direction.png", "error_cdf_translation.png", "fig4.png", "metrics.png"]
    overlays = sorted(p.name for p in (out / "overlays").iterdir())  # views 0, 4 (4.5 to even), 9
    assert len(overlays) == 15 and "dronet_00000.png" in overlays and "uavpatrolnet_run_a_00009.png" in overlays
    assert cv2.imread(str(out / "overlays" / "trailnet_00004.png")).shape == (100, 400, 3)
    # the DroNet overlay of view 9 shows the direction it was scored with, in yellow
    predictor = Predictor.load(runs[-1])
    prediction = predictor.predict_views([cv2.imread(str(test / "views" / "009.png"))])[0]
    chosen = straightest_direction(direction_candidates(prediction.mixture))
    origin, _, r_max = fan_geometry(400, 100)
    u, v = point_along(origin, chosen, r_max)
    assert tuple(cv2.imread(str(out / "overlays" / "dronet_00009.png"))[v, u]) == YELLOW
    for png in (out / "plots").iterdir():
        assert cv2.imread(str(png)).shape[1] > 300
    md = (out / "metrics.md").read_text()
    assert "## Road-width split at 15 % of the image width" in md
    assert "| ResNet-6 (Fig. 4) |" in md and "D Acc. @ 15 deg" in md


def test_missing_labels_csv(workspace, capsys):
    root, _, runs = workspace
    (root / "empty").mkdir(exist_ok=True)
    assert main(["evaluate", "--data", str(root / "empty"), "--models", str(runs[0]), "--out", str(root / "r")]) == 2
    err = capsys.readouterr().err
    assert f"{root / 'empty'} has no labels.csv" in err and "auto-labeler" in err


def test_repeated_folder(workspace, capsys):
    root, test, runs = workspace
    assert main(["evaluate", "--data", str(test), str(test) + "/", "--models", str(runs[0]),
                 "--out", str(root / "r")]) == 2
    assert "is given twice" in capsys.readouterr().err


def test_missing_image(workspace, capsys, tmp_path):
    _, _, runs = workspace
    test = write_test_folder(tmp_path / "t", n=3)
    (test / "views" / "001.png").unlink()
    assert main(["evaluate", "--data", str(test), "--models", str(runs[0]), "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err
    assert f"image {test / 'views' / '001.png'} does not exist" in err
    assert not (tmp_path / "r").exists()


def test_unreadable_image_and_model(workspace, capsys, tmp_path):
    _, _, runs = workspace
    test = write_test_folder(tmp_path / "t", n=3)
    (test / "views" / "002.png").write_bytes(b"not a png")
    assert main(["evaluate", "--data", str(test), "--models", str(runs[-1]), "--out", str(tmp_path / "r"),
                 "--no-progress"]) == 2
    assert f"image {test / 'views' / '002.png'} cannot be read" in capsys.readouterr().err
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"garbage")
    assert main(["evaluate", "--data", str(test), "--models", str(bad), "--out", str(tmp_path / "r")]) == 2
    assert str(bad) in capsys.readouterr().err
    assert not (tmp_path / "r").exists()


def test_non_finite_translation_refused_and_empty_one_left_out(workspace, capsys, tmp_path):
    _, _, runs = workspace
    test = write_test_folder(tmp_path / "t", n=3)
    text = (test / "labels.csv").read_text().splitlines()
    header = text[0].split(",")
    row = text[2].split(",")
    row[header.index("translation")] = "nan"
    (test / "labels.csv").write_text("\n".join([text[0], text[1], ",".join(row), text[3]]) + "\n")
    assert main(["evaluate", "--data", str(test), "--models", str(runs[-1]), "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err
    assert str(test / "labels.csv") in err and "row 3: translation is 'nan'" in err
    assert not (tmp_path / "r").exists()
    # An empty cell is a direction-only sample: scored for D, left out of the T columns.
    row[header.index("translation")] = ""
    (test / "labels.csv").write_text("\n".join([text[0], text[1], ",".join(row), text[3]]) + "\n")
    assert main(["evaluate", "--data", str(test), "--models", str(runs[0]), "--out", str(tmp_path / "r")]) == 0
    report = json.loads((tmp_path / "r" / "metrics.json").read_text())
    table = report["models"][0]["table"]
    assert (table["n_d"], table["n_t"]) == (3, 2)
