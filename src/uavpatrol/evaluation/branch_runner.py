"""``uavpatrol branch-recall``'s work: every model over view folders with branch columns, branch recall per degree.

The folders come from ``uavpatrol test-views`` (:mod:`uavpatrol.evaluation.views`): their
``labels.csv`` carries ``junction_degree`` and ``branches`` for the views 0-20 m before a
junction. Each model's mixture is cut into candidates at the controller's threshold
(``ControllerConfig.candidate_threshold``, 0.3) unless another is given.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from uavpatrol.control.config import ControllerConfig
from uavpatrol.data.dataset import LABELS_FILE
from uavpatrol.errors import UserError
from uavpatrol.evaluation.branches import branch_recall
from uavpatrol.evaluation.metrics import Labels, direction_candidates
from uavpatrol.evaluation.report import CONSTANT_NAME, unique_names
from uavpatrol.evaluation.runner import DEFAULT_BATCH_SIZE, load_predictor, predict_all
from uavpatrol.evaluation.testset import TestSet, load_test_set


def read_branch_columns(folder) -> tuple[list[np.ndarray], list[int]]:
    """Per row of ``folder/labels.csv``: the visible branch directions and the junction degree (0: none)."""
    path = Path(folder) / LABELS_FILE
    try:
        with open(path, newline="") as f:
            rows = list(csv.DictReader(f))
    except OSError as exc:
        raise UserError(f"cannot read {path} ({exc.strerror}); give folders written by `uavpatrol test-views`") from exc
    if rows and ("branches" not in rows[0] or "junction_degree" not in rows[0]):
        raise UserError(f"{path} has no branches / junction_degree columns; give folders written by "
                        "`uavpatrol test-views`")
    branches, degrees = [], []
    for i, row in enumerate(rows, start=2):
        try:
            branches.append(np.array([float(v) for v in (row["branches"] or "").split()], float))
            degrees.append(int(row["junction_degree"] or 0))
        except ValueError:
            raise UserError(f"{path}, row {i}: unreadable branches {row['branches']!r} or junction_degree "
                            f"{row['junction_degree']!r}; rebuild the folder with `uavpatrol test-views`") from None
    return branches, degrees


def branch_recall_report(folders, model_paths, threshold: float | None = None, batch_size: int = DEFAULT_BATCH_SIZE,
                         progress: bool = True) -> dict:
    """``{"threshold", "folders", "models": [{"name", "source", "recall": branch_recall(...)}]}``; the first
    model is the constant answer (one candidate, straight ahead), what a network that sees no branch gets."""
    threshold = ControllerConfig().candidate_threshold if threshold is None else float(threshold)
    if not 0.0 < threshold < 1.0:
        raise UserError(f"the candidate threshold must lie in (0, 1), got {threshold}")
    predictors = [load_predictor(p) for p in model_paths]
    branches, degrees = [], []
    for folder in folders:
        b, d = read_branch_columns(folder)
        branches += b
        degrees += d
    keep = [i for i, b in enumerate(branches) if b.size]
    if not keep:
        raise UserError("none of the folders holds a view with a visible branch 0-20 m before a junction; build "
                        "junction views with `uavpatrol test-views --worlds ...`")
    test_set = load_test_set(folders)
    names = unique_names([p.model_name for p in predictors], [str(p) for p in model_paths])
    labels = test_set.labels
    subset = TestSet(test_set.views[keep], Labels(labels.direction[keep], labels.translation[keep],
                                                  labels.road_width_frac[keep]), test_set.folders)
    predictions = predict_all(subset, predictors, batch_size, progress)
    kept_branches, kept_degrees = [branches[i] for i in keep], [degrees[i] for i in keep]
    models = [{"name": CONSTANT_NAME, "source": "constant",
               "recall": branch_recall([np.zeros(1)] * len(keep), kept_branches, kept_degrees)}]
    for name, source, preds in zip(names, model_paths, predictions):
        cands = [direction_candidates(p.mixture, threshold) for p in preds]
        models.append({"name": name, "source": str(source),
                       "recall": branch_recall(cands, kept_branches, kept_degrees)})
    return {"threshold": threshold, "folders": [str(f) for f in folders], "models": models}


def recall_lines(report: dict) -> list[str]:
    """A markdown table: one row per model, recall (found / frames) per junction degree."""
    keys = sorted({k for m in report["models"] for k in m["recall"]}, key=lambda k: (k == "all", k))
    lines = [f"Branch recall at threshold {report['threshold']:g} (frames 0-20 m before a junction, every visible "
             "branch within 15 deg)", "", "| model | " + " | ".join(
                 "all" if k == "all" else f"{k}-way" for k in keys) + " |",
             "|---|" + "---|" * len(keys)]
    for m in report["models"]:
        cells = []
        for k in keys:
            r = m["recall"].get(k)
            cells.append("-" if r is None else f"{100 * r['recall']:.0f} % ({r['found']}/{r['frames']})")
        lines.append(f"| {m['name']} | " + " | ".join(cells) + " |")
    return lines
