"""Finding a lost navigator again: a search from the navigator's appearance in the first box.

When the tracker loses the navigator (motion blur, glare, a tree, a short exit from the
frame), the labeler does not guess where they went. Each later frame is searched with
*appearance templates*: the first box's patch (the navigator with their board, as the
user drew it) rotated in steps of :attr:`SearchConfig.angle_step_deg` (the walker turns)
and scaled by :attr:`SearchConfig.scales` (the drone climbs or descends), plus the
tracker's last key patch. The search widens with the frames since the loss:

1. for :attr:`SearchConfig.near_frames` frames, a window of
   :attr:`SearchConfig.near_radius_boxes` box sizes around the last position (the drone
   follows the walker, so they reappear near where they were);
2. then, until :attr:`SearchConfig.wide_frames`, a window of
   :attr:`SearchConfig.wide_radius_boxes` box sizes;
3. then the whole frame, every :attr:`SearchConfig.whole_frame_every` frames.

In each, a coarse correlation at half resolution (the unscaled rotations) proposes the
:attr:`SearchConfig.candidates` best peaks, each verified at full resolution with every
template in a small window.

A match counts when its correlation reaches :attr:`SearchConfig.accept_score`. The search
resumes the track only once :attr:`SearchConfig.confirm_frames` consecutive frames matched
at consistent places (each within :attr:`SearchConfig.confirm_radius_boxes` box sizes of
the last): one lucky peak on a road marking never restarts labelling. Frames of the
search are skipped by the labeler, never labelled from a guessed position.

Images are grayscale; centres ``(u, v)`` px with pixel centres at integers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from uavpatrol.labeling.labels import box_centre


@dataclass(frozen=True)
class SearchConfig:
    """How the search widens and when it believes a match; see the module docstring.
    Radii in box sizes (the larger of the box's width and height), counts in frames."""

    angle_step_deg: float = 30.0
    scales: tuple[float, ...] = (0.8, 1.0, 1.25)
    near_frames: int = 8
    near_radius_boxes: float = 4.0
    wide_frames: int = 30
    wide_radius_boxes: float = 12.0
    whole_frame_every: int = 4
    candidates: int = 4
    accept_score: float = 0.7
    confirm_frames: int = 3
    confirm_radius_boxes: float = 1.0

    def __post_init__(self):
        if not 0 < self.angle_step_deg <= 180:
            raise ValueError(f"angle step must lie in (0, 180] deg, got {self.angle_step_deg}")
        if not self.scales or min(self.scales) <= 0:
            raise ValueError(f"template scales must be positive, got {self.scales}")
        if not 0 <= self.near_frames <= self.wide_frames:
            raise ValueError(f"need 0 <= near_frames <= wide_frames, got {self.near_frames}, {self.wide_frames}")
        if min(self.whole_frame_every, self.candidates, self.confirm_frames) < 1:
            raise ValueError("whole_frame_every, candidates and confirm_frames must be >= 1")
        if not -1.0 < self.accept_score < 1.0:
            raise ValueError(f"accept score must lie in (-1, 1), got {self.accept_score}")


@dataclass(frozen=True)
class SearchStep:
    """One frame of the search. ``centre``: where the navigator was confirmed (the track
    resumes there), else ``None``; ``candidate``: this frame's best match, if any;
    ``score``: its correlation; ``reason``: why the frame is skipped."""

    centre: tuple[float, float] | None
    candidate: tuple[float, float] | None
    score: float
    reason: str


def _odd(value: float) -> int:
    return max(3, int(round(value))) | 1


def appearance_templates(gray: np.ndarray, box, angle_step_deg: float, scales) -> list[np.ndarray]:
    """The navigator patch of ``box = (x, y, w, h)`` [px] in ``gray``, rotated about the box
    centre by every multiple of ``angle_step_deg`` in [0, 360) and scaled by each of
    ``scales``: square uint8 patches whose side is the box's larger side, scaled."""
    centre = box_centre(box)
    side = max(box[2], box[3])
    templates = []
    for scale in scales:
        size = _odd(side * scale)
        for angle in np.arange(0.0, 360.0, angle_step_deg):
            rotation = cv2.getRotationMatrix2D(centre, float(angle), float(scale))
            rotation[:, 2] += np.array([(size - 1) / 2.0, (size - 1) / 2.0]) - np.asarray(centre)
            templates.append(cv2.warpAffine(gray, rotation, (size, size), flags=cv2.INTER_LINEAR,
                                            borderMode=cv2.BORDER_REFLECT))
    return templates


def best_match(gray: np.ndarray, centre, radius_px: float, templates) -> tuple[float, tuple[float, float] | None]:
    """The best correlation (TM_CCOEFF_NORMED) of any template centred within
    ``radius_px`` of ``centre``, and that template centre (sub-pixel by a parabola through
    the peak); ``(-1, None)`` when the window holds no full template."""
    height, width = gray.shape[:2]
    best, where = -1.0, None
    for template in templates:
        th, tw = template.shape[:2]
        x0 = int(max(0, math.floor(centre[0] - radius_px - tw / 2)))
        y0 = int(max(0, math.floor(centre[1] - radius_px - th / 2)))
        x1 = int(min(width, math.ceil(centre[0] + radius_px + tw / 2) + 1))
        y1 = int(min(height, math.ceil(centre[1] + radius_px + th / 2) + 1))
        if x1 - x0 < tw or y1 - y0 < th:
            continue
        response = cv2.matchTemplate(gray[y0:y1, x0:x1], template, cv2.TM_CCOEFF_NORMED)
        _, score, _, (px, py) = cv2.minMaxLoc(response)
        if np.isfinite(score) and score > best:
            dx = _parabola(response[py, px - 1:px + 2]) if 0 < px < response.shape[1] - 1 else 0.0
            dy = _parabola(response[py - 1:py + 2, px]) if 0 < py < response.shape[0] - 1 else 0.0
            best, where = float(score), (x0 + px + dx + (tw - 1) / 2.0, y0 + py + dy + (th - 1) / 2.0)
    return best, where


def _parabola(samples) -> float:
    left, mid, right = (float(v) for v in samples)
    denom = left - 2.0 * mid + right
    return 0.0 if abs(denom) < 1e-12 else float(np.clip(0.5 * (left - right) / denom, -0.5, 0.5))


def _peaks(response: np.ndarray, count: int, spacing_px: int) -> list[tuple[int, int]]:
    """The ``count`` highest local maxima of ``response`` at least ``spacing_px`` apart, as (x, y)."""
    response = response.copy()
    peaks = []
    for _ in range(count):
        _, score, _, (x, y) = cv2.minMaxLoc(response)
        if not np.isfinite(score) or score <= -1:
            break
        peaks.append((x, y))
        cv2.rectangle(response, (x - spacing_px, y - spacing_px), (x + spacing_px, y + spacing_px), -2.0, -1)
    return peaks


class NavigatorSearch:
    """The search of the module docstring for one video, from its first frame and box."""

    def __init__(self, first_gray: np.ndarray, box, config: SearchConfig = SearchConfig()):
        self.config = config
        self.box_px = float(max(box[2], box[3]))
        self.templates = appearance_templates(first_gray, box, config.angle_step_deg, config.scales)
        unit = [i for i, s in enumerate(config.scales) if s == 1.0]
        per_scale = len(self.templates) // len(config.scales)
        first = unit[0] * per_scale if unit else 0
        small = [cv2.resize(t, None, fx=0.5, fy=0.5, interpolation=cv2.INTER_AREA)
                 for t in self.templates[first:first + per_scale]]
        self.coarse_templates = [t for t in small if min(t.shape) >= 3]
        self.lost(box_centre(box), None)

    def lost(self, last_centre, key_patch: np.ndarray | None) -> None:
        """Start a search for a navigator last seen at ``last_centre`` (tracker key ``key_patch``)."""
        self.last_centre = (float(last_centre[0]), float(last_centre[1]))
        self.key = [] if key_patch is None else [key_patch]
        self.frames_searched = 0
        self.hits: list[tuple[float, float]] = []

    def step(self, gray: np.ndarray) -> SearchStep:
        """Search the next frame; see :class:`SearchStep`."""
        cfg = self.config
        self.frames_searched += 1
        templates = self.key + self.templates
        if self.hits:
            score, where = best_match(gray, self.hits[-1], cfg.confirm_radius_boxes * self.box_px, templates)
            if where is None or score < cfg.accept_score:
                self.hits = []
        if not self.hits:
            score, where = self._search(gray, templates)
            if where is None or score < cfg.accept_score:
                return SearchStep(None, where, score, "navigator not found again (searching)")
        self.hits.append(where)
        if len(self.hits) < cfg.confirm_frames:
            return SearchStep(None, where, score, f"navigator found again (correlation {score:.2f}), confirming")
        self.hits = []
        return SearchStep(where, where, score, "")

    def _search(self, gray, templates) -> tuple[float, tuple[float, float] | None]:
        cfg, n = self.config, self.frames_searched
        height, width = gray.shape[:2]
        if n <= cfg.wide_frames:
            radius = (cfg.near_radius_boxes if n <= cfg.near_frames else cfg.wide_radius_boxes) * self.box_px
            u, v = self.last_centre
            region = (max(0, int(u - radius)), max(0, int(v - radius)),
                      min(width, int(u + radius) + 1), min(height, int(v + radius) + 1))
        elif (n - cfg.wide_frames - 1) % cfg.whole_frame_every:
            return -1.0, None
        else:
            region = (0, 0, width, height)
        return self._search_region(gray, region, templates)

    def _search_region(self, gray, region, templates) -> tuple[float, tuple[float, float] | None]:
        """Coarse correlation of ``region = (x0, y0, x1, y1)`` at half resolution; its best
        peaks verified at full resolution."""
        x0, y0, x1, y1 = (v - v % 2 for v in region)
        small = cv2.resize(gray[y0:y1, x0:x1], None, fx=0.5, fy=0.5, interpolation=cv2.INTER_AREA)
        response = None
        for template in self.coarse_templates:
            if small.shape[0] < template.shape[0] or small.shape[1] < template.shape[1]:
                return -1.0, None
            r = cv2.matchTemplate(small, template, cv2.TM_CCOEFF_NORMED)
            response = r if response is None else np.maximum(response, r)
        if response is None:
            return -1.0, None
        th, tw = self.coarse_templates[0].shape[:2]
        best, where = -1.0, None
        for x, y in _peaks(np.nan_to_num(response, nan=-1.0), self.config.candidates,
                           max(2, int(self.box_px / 2))):
            centre = (x0 + 2.0 * (x + (tw - 1) / 2.0) + 0.5, y0 + 2.0 * (y + (th - 1) / 2.0) + 0.5)
            score, found = best_match(gray, centre, 3.0, templates)
            if found is not None and score > best:
                best, where = score, found
        return best, where
