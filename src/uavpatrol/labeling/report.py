"""``label eval``: compare a dataset folder with the simulator's truth, write the results.
I/O edge around :mod:`uavpatrol.labeling.evaluate`."""

from __future__ import annotations

from pathlib import Path

from uavpatrol.errors import UserError
from uavpatrol.fileio import atomic_write_json
from uavpatrol.labeling.evaluate import LabelMetrics, direction_errors_deg, evaluate
from uavpatrol.labeling.plot import plot_error_distribution
from uavpatrol.labeling.truth import read_columns


def evaluate_folder(dataset_dir, truth_path) -> tuple[LabelMetrics, list[float]]:
    """Metrics and per-frame direction errors [deg] of ``dataset_dir/labels.csv`` against a truth.csv."""
    labels_path = Path(dataset_dir) / "labels.csv"
    if not labels_path.is_file():
        raise UserError(f"{dataset_dir} has no labels.csv; give a folder written by `uavpatrol label`")
    truth = read_columns(truth_path, ("frame", "direction", "translation"))
    try:
        labels = read_columns(labels_path, ("frame", "direction", "translation"))
    except UserError:
        labels = {"frame": [], "direction": [], "translation": []}
    metrics = evaluate(labels["frame"], labels["direction"], labels["translation"],
                       truth["frame"], truth["direction"], truth["translation"])
    errors = direction_errors_deg(labels["frame"], labels["direction"], truth["frame"], truth["direction"])
    return metrics, errors.tolist()


def write_report(dataset_dir, truth_path, out_path=None, plot_path=None) -> tuple[LabelMetrics, Path, Path]:
    """Write ``metrics.json`` (default ``DIR/metrics.json``) and the Fig. 3(b) plot
    (default beside it, ``label_errors.png``). Returns the metrics and both paths."""
    metrics, errors = evaluate_folder(dataset_dir, truth_path)
    out_path = Path(out_path) if out_path else Path(dataset_dir) / "metrics.json"
    plot_path = Path(plot_path) if plot_path else out_path.with_name("label_errors.png")
    atomic_write_json(out_path, {"dataset": str(dataset_dir), "truth": str(truth_path), **metrics.to_dict()})
    plot_error_distribution(errors, plot_path)
    return metrics, out_path, plot_path
