import json
import math

import numpy as np
import pytest

from uavpatrol.evaluation.metrics import TABLE_KEYS, Labels, ModelOutputs
from uavpatrol.evaluation.report import ScoredModel, build_report, render_markdown, unique_names


def scored_models():
    labels = Labels(
        direction=np.array([0.0, 0.5, -0.2, math.nan]),
        translation=np.array([0.1, -0.3, 0.0, 0.5]),
        road_width_frac=np.array([0.2, 0.1, math.nan, 0.3]),
    )
    patrol = ScoredModel("UAVPatrolNet", "uavpatrolnet", "runs/a",
                         ModelOutputs(([0.1], [0.05, 0.55], [-0.5], [0.0]), np.array([0.25, -0.3, 0.1, 0.2])))
    dronet = ScoredModel("DroNet", "dronet", "runs/d", ModelOutputs(([0.0], [0.5], [-0.2], [0.0]), None))
    return [patrol, dronet], labels


def test_report_schema_and_order():
    models, labels = scored_models()
    report = build_report(models, labels, ["data/test"])
    assert set(report) == {"schema", "test_sets", "counts", "protocol", "models", "random", "constant", "fig4",
                           "paper"}
    assert report["counts"] == {"samples": 4, "direction_labels": 3, "translation_labels": 4, "wide": 2, "narrow": 1}
    assert [m["name"] for m in report["models"]] == ["DroNet", "UAVPatrolNet"]  # the paper's column order
    dronet, patrol = report["models"]
    assert set(TABLE_KEYS) <= set(patrol["table"])
    assert patrol["table"]["rmse_t"] == pytest.approx(0.175)
    assert dronet["table"]["acc_d"] == 1.0 and dronet["table"]["rmse_d"] == 0.0
    assert dronet["table"]["rmse_t"] is None and dronet["width_split"]["wide"]["rmse_t"] is None
    assert set(report["random"]["table"]) == set(TABLE_KEYS)
    assert len(report["random"]["per_seed"]) == 10
    assert report["fig4"]["missing"] == ["resnet6"]
    assert [e["name"] for e in report["fig4"]["models"]] == ["UAVPatrolNet"]
    # tolerance 15 deg = 1/6: oracle errors 0.1, 0.05, 0.3 -> 2 of 3
    assert report["fig4"]["models"][0]["accuracy"][report["fig4"]["tolerances_deg"].index(15.0)] == pytest.approx(2 / 3)
    json.dumps(report, allow_nan=False)  # NaN-free, plain JSON


def test_constant_answer_is_scored_like_a_model():
    models, labels = scored_models()
    constant = build_report(models, labels, ["data/test"])["constant"]
    assert constant["name"] == "Straight, centred"
    # D errors 0, 0.5, 0.2 -> 1 of 3 within 1/6; T errors 0.1, 0.3, 0, 0.5 -> 2 of 4 under 0.2
    assert constant["table"]["acc_d"] == pytest.approx(1 / 3)
    assert constant["table"]["acc_t"] == pytest.approx(0.5)
    assert constant["table"]["rmse_t"] == pytest.approx(math.sqrt(0.35 / 4))
    assert constant["width_split"]["wide"]["n_t"] == 2


def test_markdown_tables():
    models, labels = scored_models()
    text = render_markdown(build_report(models, labels, ["data/test"]))
    lines = text.splitlines()
    header = next(line for line in lines if line.startswith("| Metric | Random (10 seeds)"))
    assert header == "| Metric | Random (10 seeds) | Straight, centred | DroNet | UAVPatrolNet |"
    rmse_t = next(line for line in lines if line.startswith("| RMSE of T |") and "±" in line)
    assert rmse_t.endswith(f"| {math.sqrt(0.35 / 4):.3f} | - | 0.175 |")
    acc_d = next(line for line in lines if line.startswith("| D Acc. |") and "±" in line)
    assert acc_d.endswith("| 33.3 % | 100.0 % | 66.7 % |")
    assert "| Metric | Random | TrailNet | DroNet | UAVPatrolNet |" in lines
    assert "| D Acc. | 29.5 ± 2.0 % | 76.7 % | 69.4 % | 78.8 % |" in lines
    wide = next(line for line in lines if line.startswith("| UAVPatrolNet | 0.100 |"))
    assert wide == f"| UAVPatrolNet | 0.100 | {math.sqrt((0.15**2 + 0.3**2) / 2):.3f} | 0.450 | 0.000 |"
    assert "| UAVPatrolNet (paper) | 0.110 | 0.080 | 0.170 | 0.120 |" in lines
    assert "Missing for the comparison: resnet6" in text
    # DroNet answers every label exactly (slope 1, no translation); UAVPatrolNet as test_metrics' hand-made case
    assert "| Model | slope D | corr D | slope T | corr T | D Acc. turning (n=2) |" in lines
    assert "| Straight, centred | 0.000 | - | 0.000 | - | 0.0 % |" in lines
    assert "| DroNet | 1.000 | 1.000 | - | - | 100.0 % |" in lines
    assert f"| UAVPatrolNet | {0.16 / 0.26:.3f} |" in text


def test_unique_names_use_folder():
    assert unique_names(["uavpatrolnet", "uavpatrolnet", "dronet"], ["runs/a", "runs/b/", "x/d.onnx"]) == [
        "UAVPatrolNet (a)", "UAVPatrolNet (b)", "DroNet",
    ]
