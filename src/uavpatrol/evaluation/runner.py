"""``uavpatrol evaluate``'s work: run every model over the test folders and write the report.

Output folder (assembled under a temporary name, renamed when complete):
``metrics.json`` (:mod:`report` schema), ``metrics.md``, ``plots/error_cdf_direction.png``,
``plots/error_cdf_translation.png``, ``plots/metrics.png``, ``plots/fig4.png`` and
``overlays/<model>_<index>.png``: ``overlays_per_model`` test views, evenly spread over
the test set, with the Fig. 6 overlay drawn at the evaluation threshold (0.6), the
direction scored by RMSE D (straightest candidate, or the heaviest mean) in yellow and the
labels in white.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
from tqdm import tqdm

from uavpatrol.errors import UserError
from uavpatrol.evaluation import plots
from uavpatrol.evaluation.metrics import (
    CANDIDATE_THRESHOLD, DIRECTION_TOLERANCE, TRANSLATION_TOLERANCE, ModelOutputs, direction_candidates,
    direction_errors, straightest_direction, translation_errors,
)
from uavpatrol.evaluation.overlay import draw_prediction
from uavpatrol.evaluation.random_baseline import random_outputs
from uavpatrol.evaluation.report import ScoredModel, build_report, render_markdown, unique_names
from uavpatrol.evaluation.testset import TestSet, load_test_set
from uavpatrol.fileio import atomic_output_dir, atomic_write_bytes, atomic_write_json, atomic_write_text

DEFAULT_BATCH_SIZE = 64


@dataclass(frozen=True)
class Evaluated:
    """A model's predictions on the whole test set, in test-set order."""

    name: str
    model_type: str
    source: str
    predictions: list


def load_predictor(path, device: str = "cpu"):
    """The Predictor of a RUN folder, .pt (on torch ``device``) or .onnx; UserError if unloadable."""
    from uavpatrol.models.predictor import Predictor

    path = Path(path)
    if not path.exists():
        raise UserError(f"model {path} does not exist; pass a RUN folder from `uavpatrol train`, "
                        "its .pt checkpoint or an .onnx file from `uavpatrol export`")
    try:
        return Predictor.load(path, device=device)
    except UserError:
        raise
    except Exception as exc:
        raise UserError(f"cannot load model {path} ({type(exc).__name__}: {exc}); pass a RUN folder from "
                        "`uavpatrol train`, its .pt checkpoint or an .onnx file from `uavpatrol export`") from exc


def predict_all(test_set: TestSet, predictors: list, batch_size: int, progress: bool) -> list[list]:
    """Every predictor's predictions on every test view, in batches of ``batch_size``."""
    results = [[] for _ in predictors]
    with tqdm(total=len(test_set), desc="evaluate", unit="view", disable=not progress) as bar:
        for start in range(0, len(test_set), batch_size):
            views = list(test_set.views[start:start + batch_size])
            for predictor, result in zip(predictors, results):
                result.extend(predictor.predict_views(views))
            bar.update(len(views))
    return results


def to_outputs(predictions: list) -> ModelOutputs:
    """Candidates at the evaluation threshold and translations of a list of Predictions."""
    cands = tuple(direction_candidates(p.mixture) for p in predictions)
    has_t = bool(predictions) and predictions[0].translation is not None
    translation = np.array([p.translation for p in predictions], float) if has_t else None
    return ModelOutputs(cands, translation)


def overlay_indices(n_samples: int, count: int) -> list[int]:
    """``count`` sample indices spread evenly over ``n_samples`` (all when count >= n)."""
    if count <= 0 or n_samples == 0:
        return []
    return sorted(set(np.linspace(0, n_samples - 1, min(count, n_samples)).round().astype(int).tolist()))


def file_stem(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9]+", "_", name).strip("_").lower() or "model"


def write_overlays(folder: Path, test_set: TestSet, evaluated: list[Evaluated], count: int) -> None:
    labels = test_set.labels
    for index in overlay_indices(len(test_set), count):
        view = test_set.views[index]
        for model in evaluated:
            p = model.predictions[index]
            chosen = straightest_direction(direction_candidates(p.mixture))
            image = draw_prediction(
                view, p.mixture, p.translation, chosen_direction=chosen, threshold=CANDIDATE_THRESHOLD,
                label_direction=labels.direction[index], label_translation=labels.translation[index],
            )
            ok, png = cv2.imencode(".png", image)
            if not ok:
                raise RuntimeError(f"PNG encoding failed for overlay {index} of {model.name}")
            atomic_write_bytes(folder / f"{file_stem(model.name)}_{index:05d}.png", png.tobytes())


def write_plots(folder: Path, report: dict, scored: list[ScoredModel], test_set: TestSet) -> None:
    labels = test_set.labels
    random = random_outputs(len(labels), report["random"]["seeds"][0])
    d_errors = {"Random (seed 0)": direction_errors(random, labels)[0]}
    t_errors = {"Random (seed 0)": translation_errors(random, labels)}
    for m in scored:
        d_errors[m.name] = direction_errors(m.outputs, labels)[0]
        t = translation_errors(m.outputs, labels)
        if t is not None:
            t_errors[m.name] = t
    plots.error_cdf(folder / "error_cdf_direction.png", d_errors, DIRECTION_TOLERANCE,
                    "|D error| (straightest candidate), normalised", "Direction error CDF")
    plots.error_cdf(folder / "error_cdf_translation.png", t_errors, TRANSLATION_TOLERANCE,
                    "|T error|, normalised", "Translation error CDF")
    plots.metric_bars(folder / "metrics.png", report)
    plots.fig4_comparison(folder / "fig4.png", report["fig4"])


def evaluate(test_dirs, model_paths, out_dir, overlays_per_model: int = 4,
             batch_size: int = DEFAULT_BATCH_SIZE, progress: bool = True, device: str = "cpu") -> dict:
    """Evaluate ``model_paths`` on ``test_dirs``, write the report folder ``out_dir``; return metrics.json's dict."""
    if batch_size < 1:
        raise UserError(f"batch size must be at least 1, got {batch_size}")
    predictors = [load_predictor(p, device) for p in model_paths]  # first: a bad path fails before a long read
    test_set = load_test_set(test_dirs)
    names = unique_names([p.model_name for p in predictors], [str(p) for p in model_paths])
    all_predictions = predict_all(test_set, predictors, batch_size, progress)
    evaluated = [Evaluated(n, p.model_name, str(src), preds)
                 for n, p, src, preds in zip(names, predictors, model_paths, all_predictions)]
    scored = [ScoredModel(e.name, e.model_type, e.source, to_outputs(e.predictions)) for e in evaluated]
    report = build_report(scored, test_set.labels, list(test_set.folders))
    with atomic_output_dir(out_dir) as tmp:
        atomic_write_json(tmp / "metrics.json", report)
        atomic_write_text(tmp / "metrics.md", render_markdown(report))
        write_plots(tmp / "plots", report, scored, test_set)
        write_overlays(tmp / "overlays", test_set, evaluated, overlays_per_model)
    return report
