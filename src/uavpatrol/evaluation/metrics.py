"""The paper's Table I metrics on predicted and labelled directions and translations. Pure numpy.

Protocol (paper section IV.B and the authors' evaluation script), with the choices the
paper leaves open made explicit:

Candidates
    A mixture prediction becomes its candidate directions with
    :func:`uavpatrol.models.mixture.candidates` at the evaluation threshold
    ``CANDIDATE_THRESHOLD = 0.6`` of relative density (the authors' evaluation script).
    When no grid run exceeds the threshold the mean of the highest-weight component is
    the single candidate, so every prediction has at least one direction.
D accuracy
    Correct when ANY candidate lies strictly within ``DIRECTION_TOLERANCE = 1/6``
    (pi/12 = 15 deg in normalised direction) of the label.
D error, RMSE and SD
    The paper takes the RMSE of "the predicted direction". The direction the drone would
    fly is the controller's default choice, the candidate closest to straight, so the
    error ``chosen - label`` gives ``rmse_d`` and ``sd_d``. Because at a crossing the
    straightest candidate may be a correct road the navigator did not take, the report
    also gives ``rmse_d_oracle`` with the candidate closest to the label.
T accuracy
    Correct when ``|predicted - label| < TRANSLATION_TOLERANCE = 0.2``.
SD
    The population standard deviation (ddof = 0) of the signed error. Note that it can
    never exceed the RMSE; the paper's random row (RMSE 0.41, SD 0.46) therefore used
    another definition that the paper does not state.
Missing labels
    A sample without a direction label (NaN) counts for no D metric; likewise for T.
Response
    Accuracy can hide a network that answers nearly the same on every view: where most
    labels are near straight and centred, the constant answer scores well. ``response``
    gives the least-squares slope of the straightest candidate on the direction label and
    of the predicted on the labelled translation (1: the output follows the label; 0: it
    does not move with it), their correlations, and the D accuracy on the views whose label
    turns by at least ``TURNING_DIRECTION`` (0.2 = 18 deg).
Road-width split
    ``road_width_frac > WIDTH_SPLIT_FRAC`` (0.15 of the image width) is "wide", ``<=`` is
    "narrow"; samples with no width (NaN) are in neither subset.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from uavpatrol.geometry.conventions import direction_from_angle
from uavpatrol.models.mixture import Mixture, candidates

CANDIDATE_THRESHOLD = 0.6
"""Relative density above which a grid run is a candidate in evaluation (authors' script)."""
DIRECTION_TOLERANCE = float(direction_from_angle(math.pi / 12))
"""pi/12 in normalised direction units (= 1/6)."""
TRANSLATION_TOLERANCE = 0.2
"""Normalised translation tolerance of T accuracy."""
WIDTH_SPLIT_FRAC = 0.15
"""Road width over image width separating wide (>) from narrow (<=) roads."""
TURNING_DIRECTION = 0.2
"""A direction label at least this far from straight (normalised, 18 deg) is a turning view."""

TABLE_KEYS = ("rmse_d", "rmse_d_oracle", "rmse_t", "acc_d", "acc_t", "sd_d", "sd_t")
"""Every Table I column in the order the report prints them; accuracies are fractions in [0, 1]."""


def direction_candidates(mixture: Mixture, threshold: float = CANDIDATE_THRESHOLD) -> np.ndarray:
    """Candidate directions (shape (k,), k >= 1, grid order) of one mixture prediction.

    The midpoints of the grid runs above ``threshold``; the highest-weight component's
    mean when there is none.
    """
    found = [c.direction for c in candidates(mixture, threshold)]
    if not found:
        found = [float(mixture.means[int(np.argmax(mixture.weights))])]
    return np.asarray(found, float)


def straightest_direction(cands: np.ndarray) -> float:
    """The candidate closest to straight ahead (0), the controller's default choice."""
    cands = np.asarray(cands, float)
    return float(cands[np.argmin(np.abs(cands))])


def closest_direction(cands: np.ndarray, label: float) -> float:
    """The candidate closest to ``label`` (the oracle choice)."""
    cands = np.asarray(cands, float)
    return float(cands[np.argmin(np.abs(cands - label))])


@dataclass(frozen=True)
class Labels:
    """Labels of N test samples; NaN marks a missing value.

    ``direction`` and ``translation`` are normalised (geometry.conventions), shape (N,);
    ``road_width_frac`` is the road width over the image width, shape (N,).
    """

    direction: np.ndarray
    translation: np.ndarray
    road_width_frac: np.ndarray

    def __post_init__(self):
        arrays = [np.asarray(a, float) for a in (self.direction, self.translation, self.road_width_frac)]
        if any(a.ndim != 1 or a.shape != arrays[0].shape for a in arrays):
            raise ValueError(f"label arrays must be vectors of one length, got {[a.shape for a in arrays]}")
        for name, a in zip(("direction", "translation", "road_width_frac"), arrays):
            object.__setattr__(self, name, a)

    def __len__(self) -> int:
        return len(self.direction)


@dataclass(frozen=True)
class ModelOutputs:
    """One model's answers on N samples.

    ``candidates``: N arrays of candidate directions (each of length >= 1);
    ``translation``: shape (N,), or None for a model without a translation output.
    """

    candidates: tuple
    translation: np.ndarray | None

    def __post_init__(self):
        cands = tuple(np.atleast_1d(np.asarray(c, float)) for c in self.candidates)
        if any(c.ndim != 1 or len(c) == 0 for c in cands):
            raise ValueError("every sample needs at least one candidate direction")
        object.__setattr__(self, "candidates", cands)
        if self.translation is not None:
            t = np.asarray(self.translation, float)
            if t.shape != (len(cands),):
                raise ValueError(f"translation has shape {t.shape}, expected ({len(cands)},)")
            object.__setattr__(self, "translation", t)

    def __len__(self) -> int:
        return len(self.candidates)

    @property
    def chosen_direction(self) -> np.ndarray:
        """The straightest candidate of every sample, shape (N,)."""
        return np.array([straightest_direction(c) for c in self.candidates])


def rmse(errors) -> float:
    """Root mean square of ``errors``; NaN for an empty array."""
    e = np.asarray(errors, float)
    return float(np.sqrt(np.mean(e**2))) if e.size else math.nan


def error_sd(errors) -> float:
    """Population standard deviation (ddof = 0) of the signed ``errors``; NaN if empty."""
    e = np.asarray(errors, float)
    return float(np.std(e)) if e.size else math.nan


def direction_errors(outputs: ModelOutputs, labels: Labels) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Signed errors on the samples that carry a direction label.

    Returns ``(chosen_error, oracle_error, hit)``: ``straightest - label``,
    ``closest - label`` and whether any candidate is within :data:`DIRECTION_TOLERANCE`,
    each of shape (M,), M = number of direction labels.
    """
    _check_lengths(outputs, labels)
    idx = np.flatnonzero(np.isfinite(labels.direction))
    chosen = np.array([straightest_direction(outputs.candidates[i]) for i in idx])
    oracle = np.array([closest_direction(outputs.candidates[i], labels.direction[i]) for i in idx])
    gold = labels.direction[idx]
    return chosen - gold, oracle - gold, np.abs(oracle - gold) < DIRECTION_TOLERANCE


def translation_errors(outputs: ModelOutputs, labels: Labels) -> np.ndarray | None:
    """Signed errors ``predicted - label`` on samples with a translation label; None without T."""
    _check_lengths(outputs, labels)
    if outputs.translation is None:
        return None
    idx = np.flatnonzero(np.isfinite(labels.translation))
    return outputs.translation[idx] - labels.translation[idx]


def table_row(outputs: ModelOutputs, labels: Labels) -> dict:
    """Every Table I column (:data:`TABLE_KEYS`) plus the sample counts ``n_d`` and ``n_t``.

    T columns are None for a model without translation; accuracies are fractions.
    """
    chosen, oracle, hit = direction_errors(outputs, labels)
    t_err = translation_errors(outputs, labels)
    row = {
        "rmse_d": rmse(chosen), "rmse_d_oracle": rmse(oracle), "sd_d": error_sd(chosen),
        "acc_d": float(hit.mean()) if hit.size else math.nan, "n_d": int(hit.size),
        "rmse_t": None, "acc_t": None, "sd_t": None, "n_t": 0,
    }
    if t_err is not None:
        row.update(
            rmse_t=rmse(t_err), sd_t=error_sd(t_err), n_t=int(t_err.size),
            acc_t=float(np.mean(np.abs(t_err) < TRANSLATION_TOLERANCE)) if t_err.size else math.nan,
        )
    return row


def fit_slope(labelled: np.ndarray, predicted: np.ndarray) -> tuple[float, float]:
    """(least-squares slope of ``predicted`` on ``labelled``, their correlation); NaN for
    fewer than two samples or labels that do not vary, correlation NaN for a constant prediction."""
    x, y = np.asarray(labelled, float), np.asarray(predicted, float)
    if x.size < 2 or np.ptp(x) == 0:
        return math.nan, math.nan
    dx, dy = x - x.mean(), y - y.mean()
    sxx, sxy, syy = float(np.dot(dx, dx)), float(np.dot(dx, dy)), float(np.dot(dy, dy))
    return sxy / sxx, sxy / math.sqrt(sxx * syy) if syy > 0 else math.nan


def response(outputs: ModelOutputs, labels: Labels) -> dict:
    """How far the outputs follow the labels (module docstring, Response): ``slope_d``,
    ``corr_d`` (straightest candidate on the direction label), ``slope_t``, ``corr_t`` (None
    without translation), ``acc_d_turning`` and ``n_turning``."""
    chosen, _, hit = direction_errors(outputs, labels)
    gold = labels.direction[np.isfinite(labels.direction)]
    slope_d, corr_d = fit_slope(gold, gold + chosen)
    turning = np.abs(gold) >= TURNING_DIRECTION
    row = {"slope_d": slope_d, "corr_d": corr_d, "slope_t": None, "corr_t": None,
           "acc_d_turning": float(hit[turning].mean()) if turning.any() else math.nan,
           "n_turning": int(turning.sum())}
    t_err = translation_errors(outputs, labels)
    if t_err is not None:
        t_gold = labels.translation[np.isfinite(labels.translation)]
        row["slope_t"], row["corr_t"] = fit_slope(t_gold, t_gold + t_err)
    return row


def width_masks(labels: Labels) -> dict[str, np.ndarray]:
    """Boolean masks (N,) of the ``wide`` and ``narrow`` road subsets."""
    width = labels.road_width_frac
    known = np.isfinite(width)
    return {"wide": known & (width > WIDTH_SPLIT_FRAC), "narrow": known & (width <= WIDTH_SPLIT_FRAC)}


def subset(outputs: ModelOutputs, labels: Labels, mask: np.ndarray) -> tuple[ModelOutputs, Labels]:
    """The samples selected by the boolean ``mask`` (N,)."""
    idx = np.flatnonzero(mask)
    t = None if outputs.translation is None else outputs.translation[idx]
    return (
        ModelOutputs(tuple(outputs.candidates[i] for i in idx), t),
        Labels(labels.direction[idx], labels.translation[idx], labels.road_width_frac[idx]),
    )


def width_split(outputs: ModelOutputs, labels: Labels) -> dict[str, dict]:
    """RMSE of D (straightest candidate) and T on wide and narrow roads, with counts.

    ``{"wide": {"rmse_d", "rmse_t", "n_d", "n_t"}, "narrow": {...}}``; ``rmse_t`` is
    None for a model without translation.
    """
    result = {}
    for name, mask in width_masks(labels).items():
        row = table_row(*subset(outputs, labels, mask))
        result[name] = {key: row[key] for key in ("rmse_d", "rmse_t", "n_d", "n_t")}
    return result


def accuracy_by_tolerance(outputs: ModelOutputs, labels: Labels, tolerances) -> np.ndarray:
    """D accuracy (any candidate within each tolerance, normalised units), shape like ``tolerances``."""
    _, oracle, _ = direction_errors(outputs, labels)
    tol = np.asarray(tolerances, float)
    if oracle.size == 0:
        return np.full(tol.shape, math.nan)
    return np.mean(np.abs(oracle)[:, None] < tol.reshape(-1), axis=0).reshape(tol.shape)


def _check_lengths(outputs: ModelOutputs, labels: Labels) -> None:
    if len(outputs) != len(labels):
        raise ValueError(f"{len(outputs)} predictions for {len(labels)} labelled samples")
