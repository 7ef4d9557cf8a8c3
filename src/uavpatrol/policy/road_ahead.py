"""Road-ahead check: when the network loses the road straight ahead, the frame's colours
say whether it goes on. Pure computation on one frame array (OpenCV colour conversion), no I/O.

Why: at a junction passed without an instruction the route goes straight on, yet the
network often sees only the side branch there (perhaps because most of the junction
walks it learned from turn). At a sharp corner of one road its output looks the same: the
road ahead ends, a branch to the side appears. On tuning worlds 900-979 (two fresh draws
of GPS noise, 160 patrols) 14 of the 30 failed patrols left the route at such a junction,
11 far from any junction (at sharp corners, in the five looked at); a controller
that flies on straight for 10 m whenever the road ahead drops out fixed 15 and broke 15
others, at the corners (docs/history.md, 2026-12-13). The frame tells the two apart:
along the strip of ground straight ahead of the drone a junction shows pavement (grey:
asphalt, concrete, paths), a corner the verge, a field or trees.

How: :func:`paved_fraction_ahead` is the fraction of paved pixels (HSV saturation below
``max_saturation``, value above ``min_value``: grey, not a shadow) in a corridor from the
image's top edge down to its centre, ``corridor_width_fraction`` of the width wide about
the image's vertical centre line (image-up is the drone's heading), counted only as far
as the pavement reaches from the drone without a gap: from the first strip of
``gap_length_fraction`` of the corridor's length whose rows are each less than
``gap_max_paved`` paved on, nothing counts. Why the gap: where a road ends in a paved cap
at a corner, a grey roof or car park beyond a strip of grass filled the corridor as a road
going on would (tuning worlds 814, 834, 835; docs/history.md, 2026-12-15).
:func:`check_road_ahead` adds a component straight ahead (direction 0) with weight ``weight`` to a mixture that has
no candidate near straight (relative density above ``candidate_threshold`` nowhere within
``max_direction``) when at least ``min_fraction`` of the corridor is paved; the other
components keep their means and share the remaining ``1 - weight``. A mixture that sees a
road straight ahead is left as it is, and so is the translation.

The patrol controller then picks the straightest candidate as always, so without an
instruction the drone goes on across the junction; an instruction's branch is still the
one closest to the instruction.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import cv2
import numpy as np

from uavpatrol.models.decode import Prediction
from uavpatrol.models.mixture import Mixture, relative_density


@dataclass(frozen=True)
class RoadAheadConfig:
    """Constants of the check; ValueError from ``__post_init__`` for a value out of range."""

    corridor_width_fraction: float = 0.08
    """Width of the corridor ahead, as a fraction of the image width (0.08 = ~6.7 m at 60 m,
    where the 70 deg view is 84 m wide)."""
    max_saturation: int = 45
    """A pixel is paved if its HSV saturation (OpenCV, 0-255) is below this ..."""
    min_value: int = 50
    """... and its value (brightness, 0-255) above this (deep shadow is not pavement)."""
    min_fraction: float = 0.6
    """Fraction of the corridor that must be paved for the road to go on. On tuning
    frames at a junction whose straight branch the network lost: 0.8-0.99; at sharp
    corners: 0.0-0.16 (worlds 979, 903, 927)."""
    gap_length_fraction: float = 0.035
    """A strip this long (fraction of the corridor's length; 0.035 = 4 of 112 rows, ~0.8 m
    at 60 m) ..."""
    gap_max_paved: float = 0.2
    """... whose rows are each paved less than this ends the pavement ahead."""
    max_direction: float = 0.12
    """The network sees a road straight ahead if a candidate lies within this (normalised,
    0.12 = 10.8 deg) of straight ..."""
    candidate_threshold: float = 0.3
    """... i.e. its relative density exceeds this there (the controller's threshold)."""
    weight: float = 0.4
    """Weight of the component added straight ahead (its peak relative density: above the
    controller's 0.3, so it is a candidate)."""

    def __post_init__(self):
        checks = (
            (0.0 < self.corridor_width_fraction <= 1.0,
             f"corridor_width_fraction must lie in (0, 1], got {self.corridor_width_fraction}"),
            (0 <= self.max_saturation <= 255, f"max_saturation must lie in [0, 255], got {self.max_saturation}"),
            (0 <= self.min_value <= 255, f"min_value must lie in [0, 255], got {self.min_value}"),
            (0.0 < self.min_fraction <= 1.0, f"min_fraction must lie in (0, 1], got {self.min_fraction}"),
            (0.0 < self.gap_length_fraction <= 1.0,
             f"gap_length_fraction must lie in (0, 1], got {self.gap_length_fraction}"),
            (0.0 <= self.gap_max_paved <= 1.0, f"gap_max_paved must lie in [0, 1], got {self.gap_max_paved}"),
            (0.0 <= self.max_direction <= 1.0, f"max_direction must lie in [0, 1], got {self.max_direction}"),
            (0.0 < self.candidate_threshold < 1.0,
             f"candidate_threshold must lie in (0, 1), got {self.candidate_threshold}"),
            (0.0 < self.weight < 1.0, f"weight must lie in (0, 1), got {self.weight}"),
        )
        for ok, message in checks:
            if not ok:
                raise ValueError(message)

    def to_dict(self) -> dict:
        return asdict(self)


def paved_fraction_ahead(frame_bgr: np.ndarray, config: RoadAheadConfig) -> float:
    """Fraction in [0, 1] of the corridor from the top edge of a BGR uint8 frame to its
    centre row that is paved without a gap from the centre row on (module docstring);
    ValueError for anything but an (H, W, 3) uint8 image."""
    frame = np.asarray(frame_bgr)
    if frame.ndim != 3 or frame.shape[2] != 3 or frame.dtype != np.uint8 or frame.shape[0] < 2 or frame.shape[1] < 2:
        raise ValueError(f"expected an (H, W, 3) uint8 BGR image, got {frame.dtype} of shape {frame.shape}")
    height, width = frame.shape[:2]
    half = max(1, round(config.corridor_width_fraction * width / 2))
    centre = width // 2
    corridor = frame[: max(1, height // 2), max(0, centre - half):centre + half]
    hsv = cv2.cvtColor(np.ascontiguousarray(corridor), cv2.COLOR_BGR2HSV)
    paved = (hsv[..., 1] < config.max_saturation) & (hsv[..., 2] > config.min_value)
    rows = paved.mean(axis=1)[::-1]   # from the centre row up to the top edge
    return float(rows[:_gap_start(rows, config)].sum() / len(rows))


def _gap_start(rows: np.ndarray, config: RoadAheadConfig) -> int:
    """Index of the first row of the first gap in ``rows`` (paved fraction per row, from the
    drone outwards); ``len(rows)`` when there is none."""
    length = max(1, round(config.gap_length_fraction * len(rows)))
    low = (rows < config.gap_max_paved).astype(int)   # length <= len(rows): gap_length_fraction <= 1
    runs = np.convolve(low, np.ones(length, int), mode="valid")   # runs[i]: low rows in i .. i + length - 1
    full = np.flatnonzero(runs == length)
    return int(full[0]) if len(full) else len(rows)


def sees_road_straight_ahead(mixture: Mixture, config: RoadAheadConfig, points: int = 25) -> bool:
    """Whether the mixture's relative density exceeds ``candidate_threshold`` anywhere within
    ``max_direction`` of straight (sampled at ``points`` directions)."""
    directions = np.linspace(-config.max_direction, config.max_direction, points)
    return bool(relative_density(mixture, directions).max() > config.candidate_threshold)


def check_road_ahead(frame_bgr: np.ndarray, prediction: Prediction, config: RoadAheadConfig | None) -> Prediction:
    """``prediction``, with a component straight ahead added when its mixture has lost the
    road ahead but the frame shows pavement there (``config`` None: unchanged)."""
    if config is None or sees_road_straight_ahead(prediction.mixture, config):
        return prediction
    if paved_fraction_ahead(frame_bgr, config) < config.min_fraction:
        return prediction
    mixture = prediction.mixture
    weights = np.concatenate([(1.0 - config.weight) * mixture.weights, [config.weight]])
    means = np.concatenate([mixture.means, [0.0]])
    return Prediction(Mixture(weights, means, mixture.sigma), prediction.translation)
