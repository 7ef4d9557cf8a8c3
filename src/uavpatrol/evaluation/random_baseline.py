"""The random baseline of Table I: uniform guesses, scored over several seeds. Pure numpy.

Every sample gets one direction candidate drawn uniformly from [-1, 1] and a translation
drawn uniformly from [-1, 1] (``numpy.random.default_rng(seed)``, directions first, then
translations). Each seed is scored with :func:`metrics.table_row` and
:func:`metrics.width_split`; the report gives the mean and the sample standard deviation
(ddof = 1) over the seeds of every column. The paper's random row (0.41 / 0.63 / 29.5 % /
21.4 %) depends on its label distribution, so ours differs with ours.
"""

from __future__ import annotations

import math

import numpy as np

from uavpatrol.evaluation.metrics import Labels, ModelOutputs, table_row, width_split

RANDOM_SEEDS = tuple(range(10))


def random_outputs(n_samples: int, seed: int) -> ModelOutputs:
    """Uniform guesses for ``n_samples`` samples: one direction and one translation each."""
    rng = np.random.default_rng(seed)
    directions = rng.uniform(-1.0, 1.0, n_samples)
    translations = rng.uniform(-1.0, 1.0, n_samples)
    return ModelOutputs(tuple(directions[:, None]), translations)


def mean_and_sd(values) -> dict:
    """``{"mean", "sd"}`` of a list of numbers (sd with ddof = 1; NaN entries ignored)."""
    v = np.asarray([math.nan if x is None else x for x in values], float)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return {"mean": math.nan, "sd": math.nan}
    return {"mean": float(v.mean()), "sd": float(v.std(ddof=1)) if v.size > 1 else 0.0}


def random_baseline(labels: Labels, seeds=RANDOM_SEEDS) -> dict:
    """Score the random baseline over ``seeds``.

    Returns ``{"seeds": [...], "per_seed": [table_row, ...],
    "table": {column: {"mean", "sd"}}, "width_split": {"wide"|"narrow": {column: {"mean", "sd"}}}}``.
    """
    if len(seeds) == 0:
        raise ValueError("the random baseline needs at least one seed")
    rows, splits = [], []
    for seed in seeds:
        outputs = random_outputs(len(labels), seed)
        rows.append(table_row(outputs, labels))
        splits.append(width_split(outputs, labels))
    table = {key: mean_and_sd([r[key] for r in rows]) for key in rows[0] if not key.startswith("n_")}
    split = {
        part: {key: mean_and_sd([s[part][key] for s in splits]) for key in ("rmse_d", "rmse_t")}
        for part in ("wide", "narrow")
    }
    for part in split:
        split[part].update(n_d=splits[0][part]["n_d"], n_t=splits[0][part]["n_t"])
    return {
        "seeds": list(seeds), "per_seed": rows, "table": table, "width_split": split,
        "n_d": rows[0]["n_d"], "n_t": rows[0]["n_t"],
    }
