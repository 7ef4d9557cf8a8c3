"""Road-edge refinement of a predicted direction: the network finds the road, the image's
edges give its exact heading. Pure computation on one frame array (OpenCV filters), no I/O.

Why: on straight roads the shipped network's chosen direction is a few degrees off the
road's heading and the error varies slowly, frame to frame (tuning worlds 900-903: mean
3.9 deg, median 3.0 deg), so the drone wanders across the road and no short filter
removes it. The edges of a road (kerbs, verges, lane and centre marks) run along it;
near the image centre their orientation histogram has a sharp peak at the road's
heading (same frames, refined: median 1.1 deg, mean 2.4 deg).

How: :func:`edge_orientation_histogram` bins every pixel's edge orientation (the
gradient's normal, modulo 180 deg), weighted by the gradient magnitude and a Gaussian
window about the image centre (the point the patrol's direction score is measured
at), as normalised directions in ``[-1, 1)`` (:mod:`uavpatrol.geometry.conventions`:
positive = left of image-up). :func:`refine_prediction` moves each mixture component
that points nearly straight ahead (``|mean| <= max_direction``) onto the highest peak
within ``gate_rad`` of it, when that peak stands out (``peak / mean >= min_peak_ratio``);
the component's weight, the other components and the translation stay as the network
gave them, and a model without a translation output (DroNet) gets no edge refinement.
Bends, turns and junction branches (the larger directions) are the network's alone:
pulled towards the road under the drone, a bend that the network sees ahead would be
taken late.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import cv2
import numpy as np

from uavpatrol.geometry.conventions import DIRECTION_FULL_SCALE_RAD
from uavpatrol.models.decode import Prediction
from uavpatrol.models.mixture import Mixture


@dataclass(frozen=True)
class EdgeRefinementConfig:
    """Constants of the refinement. Chosen on tuning worlds 900-939 (see docs/benchmarks.md)."""

    work_width_px: int = 200
    """Frames are area-resized to this width [px] (aspect kept) before the gradients."""
    blur_sigma_px: float = 1.5
    """Gaussian blur [px, at the work width] before the gradients: rendered and compressed
    edges are sharper than a pixel, and without it their orientations spread and skew
    (an anti-aliased road at -8 deg peaked at -5.5 deg; with 1.5 px at -7.5 deg)."""
    window_sigma_fraction: float = 0.25
    """Standard deviation of the Gaussian window about the image centre, as a fraction
    of the (resized) image width."""
    bins: int = 180
    """Histogram bins over 180 deg (1 deg each at 180)."""
    smoothing_bins: float = 2.0
    """Standard deviation [bins] of the circular Gaussian smoothing of the histogram."""
    gate_rad: float = math.radians(10)
    """A component is moved only to a peak within this angle [rad] of its mean."""
    max_direction: float = 0.12
    """Only components with ``|mean|`` at most this (normalised; 0.12 = 10.8 deg) are refined."""
    min_peak_ratio: float = 2.0
    """The peak must be at least this many times the histogram's mean to be trusted."""
    refine_edges: bool = True
    """Move near-straight components onto the frame's road edges (False: mirror averaging
    alone, to measure what the refinement earns)."""
    mirror_average: bool = True
    """Before refining, average the network's answer with its answer on the mirrored frame
    (:func:`uavpatrol.policy.network.flight_prediction`; two network runs a frame)."""

    def __post_init__(self):
        checks = (
            (self.work_width_px >= 16, f"work_width_px must be at least 16, got {self.work_width_px}"),
            (self.blur_sigma_px >= 0.0, f"blur_sigma_px must not be negative, got {self.blur_sigma_px}"),
            (0.0 < self.window_sigma_fraction <= 2.0,
             f"window_sigma_fraction must lie in (0, 2], got {self.window_sigma_fraction}"),
            (self.bins >= 18, f"bins must be at least 18, got {self.bins}"),
            (self.smoothing_bins >= 0.0, f"smoothing_bins must not be negative, got {self.smoothing_bins}"),
            (0.0 < self.gate_rad <= math.pi / 2, f"gate_rad must lie in (0, pi/2], got {self.gate_rad}"),
            (0.0 <= self.max_direction <= 1.0, f"max_direction must lie in [0, 1], got {self.max_direction}"),
            (self.min_peak_ratio >= 1.0, f"min_peak_ratio must be at least 1, got {self.min_peak_ratio}"),
        )
        for ok, message in checks:
            if not ok:
                raise ValueError(message)

    def to_dict(self) -> dict:
        return asdict(self)


DEFAULT_EDGE_REFINEMENT = EdgeRefinementConfig()
"""What patrols and flights use unless told ``--no-edge-refinement``."""


def bin_centres(bins: int) -> np.ndarray:
    """Normalised directions of the histogram's bin centres, ascending over ``[-1, 1)``."""
    return -1.0 + (np.arange(bins) + 0.5) * (2.0 / bins)


def edge_orientation_histogram(frame_bgr: np.ndarray, config: EdgeRefinementConfig) -> np.ndarray:
    """Smoothed (bins,) histogram of edge orientations of a BGR (or grey) uint8 frame.

    Bin ``i`` covers the normalised directions around ``bin_centres(bins)[i]``; an edge
    and its reverse fall in the same bin (orientations modulo 180 deg). ValueError for an
    empty or non-image array.
    """
    frame = np.asarray(frame_bgr)
    if frame.ndim not in (2, 3) or frame.shape[0] < 2 or frame.shape[1] < 2:
        raise ValueError(f"expected an (H, W[, 3]) image, got an array of shape {frame.shape}")
    grey = cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY) if frame.ndim == 3 else frame
    grey = grey.astype(np.float32)
    scale = config.work_width_px / grey.shape[1]
    if scale < 1.0:
        size = (config.work_width_px, max(2, round(grey.shape[0] * scale)))
        grey = cv2.resize(grey, size, interpolation=cv2.INTER_AREA)
    if config.blur_sigma_px > 0:
        grey = cv2.GaussianBlur(grey, (0, 0), config.blur_sigma_px)
    # Scharr rather than 3x3 Sobel: Sobel's orientations lean towards the pixel axes (a
    # road at 20 deg read as ~18 deg at this size), Scharr's within 0.5 deg.
    gx = cv2.Scharr(grey, cv2.CV_32F, 1, 0)
    gy = cv2.Scharr(grey, cv2.CV_32F, 0, 1)
    height, width = grey.shape
    sigma = config.window_sigma_fraction * width
    rows = np.exp(-0.5 * ((np.arange(height) - (height - 1) / 2.0) / sigma) ** 2)
    cols = np.exp(-0.5 * ((np.arange(width) - (width - 1) / 2.0) / sigma) ** 2)
    weight = np.hypot(gx, gy) * rows[:, None] * cols[None, :]
    # The edge runs along (-gy, gx); its angle from image-up, counter-clockwise (left)
    # positive, is atan2(-dx, -dy) = atan2(gy, -gx); folded modulo pi into [-pi/2, pi/2).
    angle = np.arctan2(gy, -gx)
    angle = (angle + math.pi / 2) % math.pi - math.pi / 2
    index = np.floor((angle / DIRECTION_FULL_SCALE_RAD + 1.0) / 2.0 * config.bins).astype(np.int64)
    index = np.clip(index, 0, config.bins - 1)
    hist = np.bincount(index.ravel(), weights=weight.ravel(), minlength=config.bins)
    return _circular_smooth(hist, config.smoothing_bins)


def _circular_smooth(hist: np.ndarray, sigma_bins: float) -> np.ndarray:
    if sigma_bins <= 0:
        return hist.astype(np.float64)
    half = max(1, int(math.ceil(3 * sigma_bins)))
    kernel = np.exp(-0.5 * (np.arange(-half, half + 1) / sigma_bins) ** 2)
    kernel /= kernel.sum()
    padded = np.concatenate([hist[-half:], hist, hist[:half]])
    return np.convolve(padded, kernel, mode="same")[half:-half]


def refine_direction(hist: np.ndarray, direction: float, config: EdgeRefinementConfig) -> float | None:
    """The edge peak's direction for a component at ``direction``, or None to keep it.

    None when ``|direction| > max_direction``, no bin lies within the gate, or the best
    peak inside the gate is below ``min_peak_ratio`` x the histogram's mean. The peak is
    located to a fraction of a bin (parabola through the best bin and its neighbours) and
    given on the same side of +-1 as ``direction`` (orientations wrap at 180 deg).
    """
    if abs(direction) > config.max_direction:
        return None
    bins = len(hist)
    mean = float(np.mean(hist))
    if not mean > 0:
        return None
    centres = bin_centres(bins)
    gate = config.gate_rad / DIRECTION_FULL_SCALE_RAD
    offset = (centres - direction + 1.0) % 2.0 - 1.0
    inside = np.flatnonzero(np.abs(offset) <= gate)
    if inside.size == 0:
        return None
    best = int(inside[np.argmax(hist[inside])])
    if hist[best] < config.min_peak_ratio * mean:
        return None
    before, peak, after = hist[(best - 1) % bins], hist[best], hist[(best + 1) % bins]
    curvature = before - 2.0 * peak + after
    shift = 0.5 * (before - after) / curvature if curvature < 0 else 0.0
    return float(direction + offset[best] + shift * (2.0 / bins))


def refine_prediction(frame_bgr: np.ndarray, prediction: Prediction,
                      config: EdgeRefinementConfig | None) -> Prediction:
    """``prediction`` with its near-straight components moved onto the frame's road edges
    (``config`` None: the network's own, unchanged).

    A prediction without a translation (DroNet) keeps its directions: the edge refinement aligns
    the heading with the road but takes out the network's slight pull towards the road's
    centre, and without a sideways command nothing else brings the drone back (DroNet on
    tuning worlds 900-939: 18 of 40 routes completed without, 15 with the refinement).
    """
    if config is None:
        return prediction
    return _refine_on_edges(frame_bgr, prediction, config) if config.refine_edges else prediction


def _refine_on_edges(frame_bgr: np.ndarray, prediction: Prediction, config: EdgeRefinementConfig) -> Prediction:
    means = np.asarray(prediction.mixture.means, np.float64)
    if prediction.translation is None or not np.any(np.abs(means) <= config.max_direction):
        return prediction
    hist = edge_orientation_histogram(frame_bgr, config)
    refined = means.copy()
    for i, mean in enumerate(means):
        peak = refine_direction(hist, float(mean), config)
        if peak is not None:
            refined[i] = float(np.clip(peak, -1.0, 1.0))
    if np.array_equal(refined, means):
        return prediction
    mixture = prediction.mixture
    return Prediction(Mixture(mixture.weights, refined, mixture.sigma), prediction.translation)
