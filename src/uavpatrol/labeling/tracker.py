"""Navigator trackers: where the navigator's centre lies in each new frame.

Two trackers share one small interface (:meth:`start`, :meth:`update`, :meth:`restart`):

* :class:`CsrtTracker`, the paper's choice: OpenCV's CSRT on full-resolution colour
  frames. Its box is integer-valued, so its centre jitters by about half a pixel.
* :class:`PatchTracker`, the default: the navigator patch of the previous frame is found
  in the new frame by normalised cross-correlation inside a small search window around
  the position predicted from the camera motion, refined to sub-pixel precision by a
  parabola through the correlation peak. The navigator is small (20-30 px at 1080p) and
  moves about 1 px per frame, so the window is tiny and the search costs well under a
  millisecond; the correlation is insensitive to exposure (gain and offset) changes.
  The peak is refined by ECC alignment against a key patch (see :class:`PatchTracker`).
  While the key cannot be re-taken (blur, glare), it is turned with the walker.

Centres are ``(u, v)`` pixels in OpenCV's convention (pixel centres at integers).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from uavpatrol.geometry.homography import apply_homography
from uavpatrol.labeling.labels import box_centre


@dataclass(frozen=True)
class TrackResult:
    """One tracker step. ``centre`` is ``None`` when the navigator was lost; ``reason`` says why."""

    centre: tuple[float, float] | None
    score: float
    reason: str = ""


def _inside(centre, half_w: float, half_h: float, width: int, height: int) -> bool:
    u, v = centre
    return half_w <= u <= width - 1 - half_w and half_h <= v <= height - 1 - half_h


def _sharpness(patch: np.ndarray) -> float:
    """Detail of a patch relative to its contrast: Laplacian variance over intensity variance
    (motion blur lowers it; exposure changes do not)."""
    patch = patch.astype(np.float32)
    return float(cv2.Laplacian(patch, cv2.CV_32F).var() / max(float(patch.var()), 1e-6))


def _parabola_offset(left: float, mid: float, right: float) -> float:
    """Sub-pixel offset in ``[-0.5, 0.5]`` of a peak from three samples around it."""
    denom = left - 2.0 * mid + right
    if abs(denom) < 1e-12:
        return 0.0
    return float(np.clip(0.5 * (left - right) / denom, -0.5, 0.5))


@dataclass(frozen=True)
class PatchTrackerConfig:
    """``search_radius_px``: largest miss of the prediction searched [px, full resolution]
    without a camera-motion homography, ``predicted_radius_px`` with one (the navigator
    walks about 1 px per frame, so a good prediction misses by well under a pixel);
    ``max_uncertain_jump_px``: a match below ``keep_score``, or one of a turned key, farther
    than this from the prediction is not believed (blur can make a false peak; a turned,
    blurred key can match a stripe of road marking along its length), the prediction is
    kept, with the correlation of the key as taken there;
    ``min_score``: lowest correlation (in ``(-1, 1)``) accepted as the navigator (motion
    blur can take a sharp patch's correlation down to 0.3; the small search window around
    the prediction keeps such matches safe); ``refresh_score``: below this correlation the
    key patch is re-taken from the current frame, unless the correlation is below
    ``keep_score`` (a blurred or washed-out frame must not become the key);
    ``blur_lengths_px``: motion-blur lengths [px] of the blurred keys tried when the sharp
    key matches below ``refresh_score`` (:func:`blur_bank`; empty: none). A blurred key that
    matches better than the sharp one by ``blur_margin`` marks the frame as blurred: its
    position comes from that match, and the key is not re-taken from it.
    ``turn_step_deg``: while the key (sharp or blurred) matches below ``keep_score``, the key turned by
    this many degrees either way (twice as far, too) is tried each frame and the best kept,
    so that a walker turning or weaving through a blurred stretch, where the key cannot be
    re-taken, still matches its key (12 deg of turn take a sharp key's correlation from 1
    to about 0.6; 0: never turned).
    ``max_uncertain_frames``: after this many frames in a row below ``keep_score`` the
    navigator counts as lost (a weak peak on the ground where they were is not them)."""

    search_radius_px: float = 12.0
    predicted_radius_px: float = 6.0
    max_uncertain_jump_px: float = 2.0
    min_score: float = 0.25
    keep_score: float = 0.75
    refresh_score: float = 0.9
    blur_lengths_px: tuple[float, ...] = (4.0, 8.0, 12.0, 16.0)
    blur_margin: float = 0.02
    turn_step_deg: float = 3.0
    max_uncertain_frames: int = 10

    def __post_init__(self):
        if not self.search_radius_px >= 1:
            raise ValueError(f"search radius must be at least 1 px, got {self.search_radius_px}")
        if not -1.0 < self.min_score <= self.keep_score <= self.refresh_score <= 1.0:
            raise ValueError("need -1 < min_score <= keep_score <= refresh_score <= 1, got "
                             f"{self.min_score}, {self.keep_score}, {self.refresh_score}")
        if not 0.0 <= self.turn_step_deg <= 45.0:
            raise ValueError(f"turn step must lie in [0, 45] deg, got {self.turn_step_deg}")


BLUR_ANGLES_DEG = (0.0, 45.0, 90.0, 135.0)
"""Directions of the blurred keys (a line kernel is symmetric, so 0-180 deg covers all)."""


def blur_bank(lengths_px) -> list[np.ndarray]:
    """Normalised line kernels of each length [px] along each of :data:`BLUR_ANGLES_DEG`.
    A symmetric kernel blurs a patch without moving its centre, so a blurred frame matched
    with the equally blurred key gives the navigator's centre unbiased."""
    kernels = []
    for length in lengths_px:
        size = max(3, int(math.ceil(length)) | 1)
        c = (size - 1) / 2.0
        for angle in BLUR_ANGLES_DEG:
            kernel = np.zeros((size, size), np.float32)
            dx, dy = 0.5 * length * math.cos(math.radians(angle)), 0.5 * length * math.sin(math.radians(angle))
            cv2.line(kernel, (round((c - dx) * 16), round((c - dy) * 16)), (round((c + dx) * 16), round((c + dy) * 16)),
                     1.0, 1, cv2.LINE_AA, 4)
            kernels.append(kernel / kernel.sum())
    return kernels


_ECC_CRITERIA = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 30, 1e-3)


class PatchTracker:
    """Correlation tracker on grayscale frames (see the module docstring).

    The navigator is compared with a *key* patch rather than with the previous frame, so
    that sub-pixel errors do not add up from frame to frame: the integer correlation peak
    is refined by ECC (enhanced correlation coefficient) alignment, which has no bias
    towards whole pixels. The key patch is re-taken when the correlation drops (the
    navigator turned or the light changed). The key is cut from a *key context*, the key
    frame around the navigator with a margin, so that it can be turned and blurred without
    borders of its own.
    """

    def __init__(self, config: PatchTrackerConfig = PatchTrackerConfig()):
        self.config = config
        self._template = None
        self._centre = None
        self._velocity = np.zeros(2)

    def start(self, gray: np.ndarray, box) -> tuple[float, float]:
        """Take the navigator patch ``box = (x, y, w, h)`` [px] of the first frame; returns its centre."""
        _, _, w, h = box
        self._size = (max(3, int(round(w))) | 1, max(3, int(round(h))) | 1)
        self._centre = box_centre(box)
        self._take_key(gray)
        self._uncertain = 0
        self._velocity = np.zeros(2)
        return self._centre

    def _take_key(self, gray: np.ndarray) -> None:
        """The key (and its context) from ``gray`` at the current centre, unturned."""
        tw, th = self._size
        blur = max(self.config.blur_lengths_px, default=0.0)
        self._margin = int(math.ceil(math.hypot(tw, th) / 2 - min(tw, th) / 2 + blur / 2)) + 1
        self._context = cv2.getRectSubPix(gray, (tw + 2 * self._margin, th + 2 * self._margin), self._centre)
        self._key = self._context[self._margin:self._margin + th, self._margin:self._margin + tw].copy()
        self._template, self._turned_context, self._angle_deg = self._key, self._context, 0.0
        self._sharpness = _sharpness(self._template)
        self._blurred_keys = None

    def _turned(self, angle_deg: float) -> tuple[np.ndarray, np.ndarray]:
        """``(context, key)`` of the key context turned by ``angle_deg`` (counter-clockwise in the image)."""
        if angle_deg == 0.0:
            context = self._context
        else:
            ch, cw = self._context.shape
            rotation = cv2.getRotationMatrix2D(((cw - 1) / 2.0, (ch - 1) / 2.0), angle_deg, 1.0)
            context = cv2.warpAffine(self._context, rotation, (cw, ch), flags=cv2.INTER_LINEAR,
                                     borderMode=cv2.BORDER_REPLICATE)
        tw, th = self._size
        return context, context[self._margin:self._margin + th, self._margin:self._margin + tw]

    def _blurred_key(self, context: np.ndarray, kernel: np.ndarray) -> np.ndarray:
        """The key of a (turned) key context seen through a motion-blur ``kernel``."""
        tw, th = self._size
        m = self._margin
        blurred = cv2.filter2D(context, -1, kernel, borderType=cv2.BORDER_REPLICATE)
        return np.ascontiguousarray(blurred[m:m + th, m:m + tw])

    def _turn_key(self, window, match, kernel):
        """Try the key turned by one and two :attr:`turn_step_deg` either way, blurred by
        ``kernel`` (None: sharp) as the current best ``match = (score, px, py, template)``
        is; keep the best turn. Returns the match then in use."""
        step = self.config.turn_step_deg
        best = None
        for angle in (self._angle_deg + k * step for k in (-2, -1, 1, 2)):
            context, key = self._turned(angle)
            template = np.ascontiguousarray(key) if kernel is None else self._blurred_key(context, kernel)
            response = cv2.matchTemplate(window, template, cv2.TM_CCOEFF_NORMED)
            _, score, _, (tx, ty) = cv2.minMaxLoc(response)
            if np.isfinite(score) and score > max(match[0], -1.0 if best is None else best[0]):
                best = (float(score), tx, ty, template, angle, context, key)
        if best is None:
            return match
        score, px, py, template, self._angle_deg, self._turned_context, key = best
        self._template, self._blurred_keys = np.ascontiguousarray(key), None
        return score, px, py, (self._template if kernel is None else template)

    def update(self, gray: np.ndarray, previous_from_current=None) -> TrackResult:
        """Find the navigator in ``gray``. ``previous_from_current``: the 3x3 homography mapping
        this frame into the previous one (predicts where the camera moved), or ``None``."""
        height, width = gray.shape[:2]
        previous = np.asarray(self._centre) + self._velocity
        if previous_from_current is not None:
            predicted = apply_homography(np.linalg.inv(previous_from_current), previous)
        else:
            predicted = previous
        tw, th = self._size
        radius = int(np.ceil(self.config.search_radius_px if previous_from_current is None
                             else self.config.predicted_radius_px))
        if not _inside(predicted, tw / 2 + 1, th / 2 + 1, width, height):
            return TrackResult(None, 0.0, "navigator left the frame")
        window_size = (tw + 2 * radius, th + 2 * radius)
        origin = np.round(predicted).astype(int)
        window = cv2.getRectSubPix(gray, window_size, (float(origin[0]), float(origin[1])))
        response = cv2.matchTemplate(window, self._template, cv2.TM_CCOEFF_NORMED)
        _, score, _, (px, py) = cv2.minMaxLoc(response)
        template = self._template
        if not score >= self.config.refresh_score:
            kernel = None
            if self.config.blur_lengths_px:
                blurred = self._blurred_match(window)
                if blurred[0] > score + self.config.blur_margin:
                    score, px, py, template, kernel = blurred
            if self.config.turn_step_deg > 0 and score < self.config.keep_score:
                score, px, py, template = self._turn_key(window, (score, px, py, template), kernel)
            if template is not self._template or kernel is not None:
                response = cv2.matchTemplate(window, template, cv2.TM_CCOEFF_NORMED)
        if not np.isfinite(score) or score < self.config.min_score:
            return TrackResult(None, float(score if np.isfinite(score) else 0.0),
                               f"navigator lost (correlation {score:.2f} < {self.config.min_score})")
        tx, ty, score = self._refine(window, response, px, py, score, template)
        centre = (origin[0] + tx - radius, origin[1] + ty - radius)
        jump = float(np.hypot(centre[0] - predicted[0], centre[1] - predicted[1]))
        turned = self._angle_deg != 0.0
        if jump > self.config.max_uncertain_jump_px and (score < self.config.keep_score or turned):
            centre = (float(predicted[0]), float(predicted[1]))
            if turned:  # back to the key as taken, which is what is believed at the prediction
                at_prediction = cv2.getRectSubPix(gray, self._size, centre)
                score = min(score, float(cv2.matchTemplate(at_prediction, self._key, cv2.TM_CCOEFF_NORMED)[0, 0]))
                self._template, self._turned_context, self._angle_deg, self._blurred_keys = (
                    self._key, self._context, 0.0, None)
                template = None
        if not _inside(centre, tw / 2, th / 2, width, height):
            return TrackResult(None, float(score), "navigator left the frame")
        self._uncertain = self._uncertain + 1 if score < self.config.keep_score else 0
        if self._uncertain > self.config.max_uncertain_frames:
            return TrackResult(None, float(score), f"navigator lost (correlation below {self.config.keep_score} "
                                                   f"for {self._uncertain} frames)")
        if previous_from_current is not None:
            moved = apply_homography(previous_from_current, centre) - np.asarray(self._centre)
        else:
            moved = np.asarray(centre) - np.asarray(self._centre)
        self._velocity = moved
        self._centre = (float(centre[0]), float(centre[1]))
        if score < self.config.refresh_score and template is self._template:
            patch = cv2.getRectSubPix(gray, self._size, self._centre)
            sharpness = _sharpness(patch)
            if score >= self.config.keep_score or (sharpness >= self._sharpness
                                                    and jump <= self.config.max_uncertain_jump_px / 2):
                self._take_key(gray)
        return TrackResult(self._centre, float(score))

    def restart(self, gray: np.ndarray, box) -> tuple[float, float]:
        """Resume at ``box`` after the navigator was found again: a new key patch from this frame."""
        return self.start(gray, box)

    @property
    def key_patch(self) -> np.ndarray | None:
        """The key patch the navigator is matched against (uint8, box-sized)."""
        return self._template

    def _blurred_match(self, window):
        """The best match of the (turned) key blurred by each kernel of :func:`blur_bank`:
        ``(score, px, py, template, kernel)``; a motion-blurred frame matches its own blur."""
        if self._blurred_keys is None:
            self._blurred_keys = [(self._blurred_key(self._turned_context, kernel), kernel)
                                  for kernel in blur_bank(self.config.blur_lengths_px)]
        best = (-1.0, 0, 0, None, None)
        for template, kernel in self._blurred_keys:
            response = cv2.matchTemplate(window, template, cv2.TM_CCOEFF_NORMED)
            _, score, _, (px, py) = cv2.minMaxLoc(response)
            if np.isfinite(score) and score > best[0]:
                best = (float(score), px, py, template, kernel)
        return best

    def _refine(self, window, response, px: int, py: int, score: float, template) -> tuple[float, float, float]:
        """Sub-pixel position of ``template``'s top-left corner in ``window`` and its correlation;
        the parabola through the peak where ECC does not converge near it."""
        warp = np.array([[1, 0, px], [0, 1, py]], np.float32)
        try:
            correlation, warp = cv2.findTransformECC(template, window, warp, cv2.MOTION_TRANSLATION,
                                                     _ECC_CRITERIA, None, 1)
            tx, ty = float(warp[0, 2]), float(warp[1, 2])
            if abs(tx - px) <= 1.0 and abs(ty - py) <= 1.0:
                return tx, ty, float(correlation)
        except cv2.error:
            pass
        dx = _parabola_offset(*response[py, px - 1:px + 2]) if 0 < px < response.shape[1] - 1 else 0.0
        dy = _parabola_offset(*response[py - 1:py + 2, px]) if 0 < py < response.shape[0] - 1 else 0.0
        return px + dx, py + dy, score


class CsrtTracker:
    """OpenCV CSRT on full-resolution BGR frames (the paper's tracker)."""

    def __init__(self, min_score: float = 0.0):
        self.min_score = min_score
        self._tracker = None

    def start(self, bgr: np.ndarray, box) -> tuple[float, float]:
        x, y, w, h = (int(round(v)) for v in box)
        self._size = (w, h)
        self._tracker = cv2.TrackerCSRT.create()
        self._tracker.init(bgr, (x, y, w, h))
        return box_centre((x, y, w, h))

    def restart(self, bgr: np.ndarray, box) -> tuple[float, float]:
        """Resume at ``box`` after the navigator was found again: a new CSRT model."""
        return self.start(bgr, box)

    key_patch = None

    def update(self, bgr: np.ndarray, previous_from_current=None) -> TrackResult:
        """Track in ``bgr``; CSRT predicts on its own, so the homography is not used."""
        ok, box = self._tracker.update(bgr)
        # OpenCV's CSRT reports -1 when it keeps no score: then there is none to check.
        score = float(self._tracker.getTrackingScore())
        score = score if score >= 0 else float("nan")
        height, width = bgr.shape[:2]
        if not ok:
            return TrackResult(None, score, "navigator lost (CSRT failed)")
        x, y, w, h = box
        if x < 0 or y < 0 or x + w > width or y + h > height:
            return TrackResult(None, score, "navigator left the frame")
        if score < self.min_score:
            return TrackResult(None, score, f"navigator lost (CSRT score {score:.2f} < {self.min_score})")
        return TrackResult(box_centre(box), score)
