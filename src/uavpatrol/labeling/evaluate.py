"""How close auto-labels are to the simulator's truth. Pure numpy, no I/O.

Direction errors are in degrees: ``|direction - truth| * 90`` (a direction of 1 is 90 deg).
Coverage is the share of frames that have a truth label and got a label.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from uavpatrol.geometry.conventions import DIRECTION_FULL_SCALE_RAD

DEGREES_PER_DIRECTION = float(np.degrees(DIRECTION_FULL_SCALE_RAD))


@dataclass(frozen=True)
class LabelMetrics:
    """Agreement of labels with truth. Shares in ``[0, 1]``, errors in degrees (direction)
    or direction units (translation, in ``[0, 2]``); NaN where nothing could be compared."""

    frames_with_truth: int
    labelled: int
    compared: int
    coverage: float
    within_5_deg: float
    within_10_deg: float
    median_direction_error_deg: float
    p90_direction_error_deg: float
    max_direction_error_deg: float
    translation_mae: float
    translation_rmse: float

    def to_dict(self) -> dict:
        return asdict(self)


def _finite(values) -> np.ndarray:
    return np.isfinite(np.asarray(values, float))


def direction_errors_deg(label_frames, label_directions, truth_frames, truth_directions) -> np.ndarray:
    """Errors [deg] for every labelled frame that has a direction and a truth direction,
    in the order of ``label_frames``."""
    truth = dict(zip(np.asarray(truth_frames, int).tolist(), np.asarray(truth_directions, float).tolist()))
    errors = [abs(d - truth[f]) * DEGREES_PER_DIRECTION
              for f, d in zip(np.asarray(label_frames, int).tolist(), np.asarray(label_directions, float).tolist())
              if np.isfinite(d) and np.isfinite(truth.get(f, np.nan))]
    return np.asarray(errors, float)


def evaluate(label_frames, label_directions, label_translations,
             truth_frames, truth_directions, truth_translations) -> LabelMetrics:
    """Compare labels ``(N,)`` with truth ``(M,)`` per frame (NaN = no value).

    Raises ValueError when arrays of one side differ in length.
    """
    label_frames = np.asarray(label_frames, int)
    truth_frames = np.asarray(truth_frames, int)
    label_directions, label_translations = np.asarray(label_directions, float), np.asarray(label_translations, float)
    truth_directions, truth_translations = np.asarray(truth_directions, float), np.asarray(truth_translations, float)
    if not (len(label_frames) == len(label_directions) == len(label_translations)):
        raise ValueError("label frames, directions and translations differ in length")
    if not (len(truth_frames) == len(truth_directions) == len(truth_translations)):
        raise ValueError("truth frames, directions and translations differ in length")
    has_truth = set(truth_frames[_finite(truth_directions) | _finite(truth_translations)].tolist())
    labelled = set(label_frames[_finite(label_directions) | _finite(label_translations)].tolist())
    errors = direction_errors_deg(label_frames, label_directions, truth_frames, truth_directions)
    truth_t = dict(zip(truth_frames.tolist(), truth_translations.tolist()))
    t_errors = np.asarray([t - truth_t[f] for f, t in zip(label_frames.tolist(), label_translations.tolist())
                           if np.isfinite(t) and np.isfinite(truth_t.get(f, np.nan))], float)
    nan = float("nan")
    return LabelMetrics(
        frames_with_truth=len(has_truth),
        labelled=len(labelled & has_truth),
        compared=len(errors),
        coverage=len(labelled & has_truth) / len(has_truth) if has_truth else nan,
        within_5_deg=float(np.mean(errors <= 5.0)) if len(errors) else nan,
        within_10_deg=float(np.mean(errors <= 10.0)) if len(errors) else nan,
        median_direction_error_deg=float(np.median(errors)) if len(errors) else nan,
        p90_direction_error_deg=float(np.percentile(errors, 90)) if len(errors) else nan,
        max_direction_error_deg=float(np.max(errors)) if len(errors) else nan,
        translation_mae=float(np.mean(np.abs(t_errors))) if len(t_errors) else nan,
        translation_rmse=float(np.sqrt(np.mean(t_errors ** 2))) if len(t_errors) else nan,
    )


def cumulative_share(errors_deg, bin_deg: float = 1.0, max_deg: float = 30.0):
    """The histogram and cumulative curve of the paper's Fig. 3(b).

    Returns ``(bin_edges (B+1,), counts (B,), cumulative share (B,))``: ``counts[b]`` errors
    fall in ``[edges[b], edges[b+1])`` (the last bin also holds everything beyond
    ``max_deg``) and ``cumulative[b]`` is the share of errors below ``edges[b+1]``
    (the last one 1).
    """
    errors = np.asarray(errors_deg, float)
    edges = np.arange(0.0, max_deg + bin_deg / 2, bin_deg)
    counts, _ = np.histogram(np.minimum(errors, max_deg - 1e-9), bins=edges)
    total = max(len(errors), 1)
    return edges, counts, np.cumsum(counts) / total
