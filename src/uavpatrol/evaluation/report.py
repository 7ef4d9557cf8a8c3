"""The evaluation report: every model's Table I row, the width split, the Fig. 4 comparison.

:func:`build_report` turns scored models into the JSON-ready dict written as
``REPORT/metrics.json``; :func:`render_markdown` turns that dict into ``metrics.md``.
Both are pure (no file I/O). Schema of the dict (``SCHEMA``):

``schema``, ``test_sets`` (list of folders), ``counts`` (``samples``, ``direction_labels``,
``translation_labels``, ``wide``, ``narrow``), ``protocol`` (thresholds and seeds),
``models``: list, in the paper's column order, of ``{name, model_type, source, table,
width_split, response}`` where ``table`` maps every :data:`metrics.TABLE_KEYS` column (plus
``n_d``, ``n_t``) to a number or None and ``response`` is :func:`metrics.response`'s dict
(``constant`` has the same three); ``random``: :func:`random_baseline.random_baseline`'s
result (mean and sd per column, and every seed's row); ``fig4``: accuracy against tolerance of
UAVPatrolNet and the 6-residual-block network; ``paper``: the published numbers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from uavpatrol.evaluation.metrics import (
    CANDIDATE_THRESHOLD, DIRECTION_TOLERANCE, TABLE_KEYS, TRANSLATION_TOLERANCE, WIDTH_SPLIT_FRAC, Labels,
    TURNING_DIRECTION, ModelOutputs, accuracy_by_tolerance, response, table_row, width_masks, width_split,
)
from uavpatrol.evaluation.random_baseline import RANDOM_SEEDS, random_baseline
from uavpatrol.geometry.conventions import direction_from_angle

SCHEMA = "uavpatrol.evaluation/1"

MODEL_ORDER = ("trailnet", "dronet", "uavpatrolnet", "resnet6")
"""Table I's column order (after Random); other model types follow, by name."""
DISPLAY_NAMES = {
    "random": "Random", "trailnet": "TrailNet", "dronet": "DroNet", "uavpatrolnet": "UAVPatrolNet",
    "resnet6": "ResNet-6 (Fig. 4)",
}

PAPER_TABLE_I = {
    "random": {"rmse_d": (0.41, 0.03), "rmse_t": (0.63, 0.04), "acc_d": (0.295, 0.02), "acc_t": (0.214, 0.01),
               "sd_d": (0.46, 0.01), "sd_t": (0.62, 0.01)},
    "trailnet": {"rmse_d": 0.18, "rmse_t": 0.13, "acc_d": 0.767, "acc_t": 0.890, "sd_d": 0.17, "sd_t": 0.12},
    "dronet": {"rmse_d": 0.19, "rmse_t": None, "acc_d": 0.694, "acc_t": None, "sd_d": 0.26, "sd_t": None},
    "uavpatrolnet": {"rmse_d": 0.15, "rmse_t": 0.11, "acc_d": 0.788, "acc_t": 0.939, "sd_d": 0.15, "sd_t": 0.12},
}
"""Table I of the paper (643 test images); the random column as (mean, sd)."""
PAPER_WIDTH_SPLIT = {"uavpatrolnet": {"wide": {"rmse_d": 0.11, "rmse_t": 0.08},
                                      "narrow": {"rmse_d": 0.17, "rmse_t": 0.12}}}

ROW_TITLES = {
    "rmse_d": "RMSE of D", "rmse_d_oracle": "RMSE of D (oracle candidate)", "rmse_t": "RMSE of T",
    "acc_d": "D Acc.", "acc_t": "T Acc.", "sd_d": "SD of D Err.", "sd_t": "SD of T Err.",
}
FIG4_TOLERANCES_DEG = (2.5, 5.0, 7.5, 10.0, 15.0, 20.0, 30.0, 45.0)
FIG4_TYPES = ("uavpatrolnet", "resnet6")


@dataclass(frozen=True)
class ScoredModel:
    """One evaluated model: ``name`` unique in the report, ``model_type`` from its predictor."""

    name: str
    model_type: str
    source: str
    outputs: ModelOutputs


def display_name(model_type: str) -> str:
    return DISPLAY_NAMES.get(model_type, model_type)


def unique_names(model_types: list[str], sources: list[str]) -> list[str]:
    """Display names; a model type that appears twice gets its source folder's name appended."""
    names = []
    for model_type, source in zip(model_types, sources):
        name = display_name(model_type)
        if model_types.count(model_type) > 1:
            name = f"{name} ({source.rstrip('/').split('/')[-1]})"
        names.append(name)
    if len(set(names)) != len(names):
        names = [f"{n} #{i + 1}" for i, n in enumerate(names)]
    return names


def column_order(models: list[ScoredModel]) -> list[ScoredModel]:
    rank = {t: i for i, t in enumerate(MODEL_ORDER)}
    return sorted(models, key=lambda m: (rank.get(m.model_type, len(MODEL_ORDER)), m.name))


CONSTANT_NAME = "Straight, centred"
"""The constant answer: one candidate straight ahead (D = 0) and translation 0, on every sample."""


def constant_outputs(n_samples: int) -> ModelOutputs:
    """The constant answer's outputs on ``n_samples`` samples."""
    return ModelOutputs(tuple(np.zeros(1) for _ in range(n_samples)), np.zeros(n_samples))


def build_report(models: list[ScoredModel], labels: Labels, test_sets: list[str], seeds=RANDOM_SEEDS) -> dict:
    """The metrics.json dict (see the module docstring) for ``models`` scored on ``labels``."""
    masks = width_masks(labels)
    random = random_baseline(labels, seeds)
    constant = constant_outputs(len(labels))
    report = {
        "schema": SCHEMA,
        "test_sets": list(test_sets),
        "counts": {
            "samples": len(labels),
            "direction_labels": int(np.isfinite(labels.direction).sum()),
            "translation_labels": int(np.isfinite(labels.translation).sum()),
            "wide": int(masks["wide"].sum()), "narrow": int(masks["narrow"].sum()),
        },
        "protocol": {
            "candidate_threshold": CANDIDATE_THRESHOLD, "direction_tolerance": DIRECTION_TOLERANCE,
            "translation_tolerance": TRANSLATION_TOLERANCE, "width_split_frac": WIDTH_SPLIT_FRAC,
            "direction_choice": "straightest candidate (rmse_d, sd_d); closest to label (rmse_d_oracle)",
            "sd": "population standard deviation of the signed error",
            "random_seeds": list(seeds), "random_sd": "sample standard deviation over seeds (ddof=1)",
        },
        "models": [
            {"name": m.name, "model_type": m.model_type, "source": m.source,
             "table": table_row(m.outputs, labels), "width_split": width_split(m.outputs, labels),
             "response": response(m.outputs, labels)}
            for m in column_order(models)
        ],
        "random": random,
        "constant": {"name": CONSTANT_NAME, "table": table_row(constant, labels),
                     "width_split": width_split(constant, labels), "response": response(constant, labels)},
        "fig4": fig4_comparison(models, labels),
        "paper": {"table_i": PAPER_TABLE_I, "width_split": PAPER_WIDTH_SPLIT, "test_images": 643},
    }
    return json_safe(report)


def json_safe(obj):
    """``obj`` with tuples as lists, numpy scalars as Python numbers and NaN / inf as None."""
    if isinstance(obj, dict):
        return {k: json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_safe(v) for v in obj]
    if isinstance(obj, (float, np.floating)):
        return float(obj) if math.isfinite(obj) else None
    if isinstance(obj, np.integer):
        return int(obj)
    return obj


def fig4_comparison(models: list[ScoredModel], labels: Labels) -> dict:
    """D accuracy at :data:`FIG4_TOLERANCES_DEG` for the UAVPatrolNet and resnet6 models present."""
    tolerances = direction_from_angle(np.radians(FIG4_TOLERANCES_DEG))
    entries = [
        {"name": m.name, "model_type": m.model_type,
         "accuracy": accuracy_by_tolerance(m.outputs, labels, tolerances).tolist()}
        for m in column_order(models) if m.model_type in FIG4_TYPES
    ]
    missing = [t for t in FIG4_TYPES if not any(e["model_type"] == t for e in entries)]
    return {"tolerances_deg": list(FIG4_TOLERANCES_DEG), "models": entries, "missing": missing}


def _number(value, percent: bool) -> str:
    if value is None:
        return "-"
    return f"{100 * value:.1f} %" if percent else f"{value:.3f}"


def _mean_sd(value: dict, percent: bool) -> str:
    if value["mean"] is None:
        return "-"
    scale, digits, unit = (100, 1, " %") if percent else (1, 3, "")
    return f"{scale * value['mean']:.{digits}f} ± {scale * value['sd']:.{digits}f}{unit}"


def _table(header: list[str], rows: list[list[str]]) -> list[str]:
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    return lines + ["| " + " | ".join(r) + " |" for r in rows]


def table_i_lines(report: dict) -> list[str]:
    """Table I of this test set as markdown lines: one row per metric, one column per model."""
    header = (["Metric", f"Random ({len(report['random']['seeds'])} seeds)", report["constant"]["name"]]
              + [m["name"] for m in report["models"]])
    rows = []
    for key in TABLE_KEYS:
        percent = key.startswith("acc")
        rows.append([ROW_TITLES[key], _mean_sd(report["random"]["table"][key], percent),
                     _number(report["constant"]["table"][key], percent)]
                    + [_number(m["table"][key], percent) for m in report["models"]])
    return _table(header, rows)


def paper_table_lines() -> list[str]:
    header = ["Metric"] + [display_name(t) for t in PAPER_TABLE_I]
    rows = []
    for key in TABLE_KEYS:
        if key == "rmse_d_oracle":
            continue
        percent = key.startswith("acc")
        cells = []
        for paper in PAPER_TABLE_I.values():
            value = paper[key]
            cells.append(_mean_sd({"mean": value[0], "sd": value[1]}, percent) if isinstance(value, (tuple, list))
                         else _number(value, percent))
        rows.append([ROW_TITLES[key]] + cells)
    return _table(header, rows)


def width_split_lines(report: dict) -> list[str]:
    counts = report["counts"]
    header = ["Model", f"RMSE D wide (n={counts['wide']})", "RMSE T wide",
              f"RMSE D narrow (n={counts['narrow']})", "RMSE T narrow"]
    split = report["random"]["width_split"]
    rows = [["Random"] + [_mean_sd(split[p][k], False) for p in ("wide", "narrow") for k in ("rmse_d", "rmse_t")]]
    for m in [report["constant"], *report["models"]]:
        rows.append([m["name"]] + [_number(m["width_split"][p][k], False)
                                   for p in ("wide", "narrow") for k in ("rmse_d", "rmse_t")])
    for model_type, paper in PAPER_WIDTH_SPLIT.items():
        rows.append([f"{display_name(model_type)} (paper)"]
                    + [_number(paper[p][k], False) for p in ("wide", "narrow") for k in ("rmse_d", "rmse_t")])
    return _table(header, rows)


def response_lines(report: dict) -> list[str]:
    header = ["Model", "slope D", "corr D", "slope T", "corr T",
              f"D Acc. turning (n={report['constant']['response']['n_turning']})"]
    rows = [[m["name"], *(_number(m["response"][k], False) for k in ("slope_d", "corr_d", "slope_t", "corr_t")),
             _number(m["response"]["acc_d_turning"], True)] for m in [report["constant"], *report["models"]]]
    return _table(header, rows)


def fig4_lines(report: dict) -> list[str]:
    fig4 = report["fig4"]
    if not fig4["models"]:
        return [f"Not evaluated: pass a {' and a '.join(fig4['missing'])} run to --models."]
    header = ["Model"] + [f"D Acc. @ {t:g} deg" for t in fig4["tolerances_deg"]]
    lines = _table(header, [[e["name"]] + [_number(a, True) for a in e["accuracy"]] for e in fig4["models"]])
    if fig4["missing"]:
        lines += ["", f"Missing for the comparison: {', '.join(fig4['missing'])} (pass such a run to --models)."]
    return lines


def render_markdown(report: dict) -> str:
    """metrics.md: Table I of this test set, the paper's Table I, the width split, Fig. 4, notes."""
    c, p = report["counts"], report["protocol"]
    lines = [
        "# Evaluation report", "",
        f"Test sets: {', '.join(report['test_sets'])}.",
        f"{c['samples']} samples, {c['direction_labels']} with a direction label, "
        f"{c['translation_labels']} with a translation label; {c['wide']} on wide and {c['narrow']} on narrow roads.",
        "",
        f"Protocol: candidates are the runs of the mixture's relative density above {p['candidate_threshold']} "
        "(the heaviest component's mean when none is); D is correct when any candidate lies within "
        f"pi/12 ({p['direction_tolerance']:.4f}) of the label, T when |error| < {p['translation_tolerance']}. "
        "RMSE and SD of D use the candidate closest to straight (the controller's default choice); "
        "the oracle row uses the candidate closest to the label. SD is the population standard deviation "
        "of the signed error. Models without a translation output show '-'.",
        "", "## Table I on this test set", "", *table_i_lines(report), "",
        "## Table I as published (the paper's 643 test images, for reference)", "", *paper_table_lines(), "",
        f"## Road-width split at {100 * p['width_split_frac']:.0f} % of the image width", "",
        *width_split_lines(report), "",
        "## How far the outputs follow the labels", "",
        "Least-squares slope and correlation of the straightest candidate on the direction label and of the "
        "predicted on the labelled translation (1: follows the label, 0: answers the same whatever the view; "
        f"the constant answer has slope 0), and D accuracy on the views turning by {TURNING_DIRECTION:g} or "
        "more (18 deg).", "", *response_lines(report), "",
        "## Fig. 4: UAVPatrolNet against the 6-residual-block single-head network", "", *fig4_lines(report), "",
        "## Notes", "",
        f"- Random: one direction and one translation drawn uniformly from [-1, 1] per sample, seeds "
        f"{p['random_seeds'][0]}..{p['random_seeds'][-1]}; mean ± sample SD over the seeds. Its numbers depend "
        "on the label distribution of the test set, so they differ from the paper's.",
        f"- {CONSTANT_NAME}: the constant answer, one candidate straight ahead and translation 0 on every "
        "sample; a model that does not beat it has learned nothing about the roads of this test set.",
        "- The paper's random SD of D (0.46) exceeds its RMSE (0.41), impossible for the SD of a signed "
        "error, so the paper's SD definition differs from ours.",
        "",
    ]
    return "\n".join(lines)
