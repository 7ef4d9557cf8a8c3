"""Training augmentations of one uint8 view and its labels (numpy + OpenCV).

Geometry (conventions of geometry.conventions; W = 400, H = 100 view pixels):

* Horizontal flip: a column c becomes W-1-c, so translation -> -translation exactly,
  and a movement to the left becomes one to the right: direction -> -direction.
* Scale s >= 1 about the bottom-centre pixel ((W-1)/2, H-1) and a horizontal shift of
  ``dx`` px (a crop that moves the view sideways): u' = s (u - cx) + cx + dx,
  v' = s (v - cy) + cy. Angles survive uniform scaling and shifts, so the direction is
  unchanged; the bottom row stays the bottom row, so the translation (measured there)
  becomes s * t + dx / (W / 2), clipped to [-1, 1]. Uncovered borders replicate edge pixels.
* Photometric: per-channel gain (colour), contrast about mid-grey, brightness offset.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np


@dataclass(frozen=True)
class AugmentConfig:
    """Ranges of the random augmentations; ``enabled`` false turns them all off."""

    enabled: bool = True
    flip_probability: float = 0.5
    max_scale: float = 1.15
    max_shift_px: float = 20.0
    max_brightness: float = 25.0
    """Offset range, pixel values (0-255)."""
    max_contrast: float = 0.2
    """Contrast factor range 1 +- this."""
    max_channel_gain: float = 0.08
    """Per-channel gain range 1 +- this."""

    def __post_init__(self):
        if not 0 <= self.flip_probability <= 1:
            raise ValueError(f"flip_probability must lie in [0, 1], got {self.flip_probability}")
        if self.max_scale < 1:
            raise ValueError(f"max_scale must be >= 1, got {self.max_scale}")
        for name in ("max_shift_px", "max_brightness", "max_contrast", "max_channel_gain"):
            if getattr(self, name) < 0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)}")
        if self.max_contrast >= 1 or self.max_channel_gain >= 1:
            raise ValueError("max_contrast and max_channel_gain must be < 1")


def flip(view: np.ndarray, direction: float, translation: float) -> tuple[np.ndarray, float, float]:
    """Mirror left-right; both labels change sign (a NaN direction stays NaN)."""
    return np.ascontiguousarray(view[:, ::-1]), -direction, -translation


def scale_and_shift(view: np.ndarray, translation: float, scale: float, shift_px: float) -> tuple[np.ndarray, float]:
    """Zoom by ``scale`` about the bottom-centre and shift right by ``shift_px``; new translation."""
    h, w = view.shape[:2]
    cx, cy = (w - 1) / 2.0, h - 1.0
    matrix = np.array([[scale, 0.0, cx - scale * cx + shift_px], [0.0, scale, cy - scale * cy]])
    out = cv2.warpAffine(view, matrix, (w, h), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    return out, float(np.clip(scale * translation + shift_px / (w / 2.0), -1.0, 1.0))


def photometric(view: np.ndarray, gains: np.ndarray, contrast: float, brightness: float) -> np.ndarray:
    """out = clip(((view * gains) - 128) * contrast + 128 + brightness), uint8."""
    scaled = view.astype(np.float32) * (gains.astype(np.float32) * contrast)
    scaled += np.float32(128.0 * (1.0 - contrast) + brightness)
    return np.clip(scaled, 0, 255, out=scaled).astype(np.uint8)


def augment(view: np.ndarray, direction: float, translation: float, rng: np.random.Generator,
            config: AugmentConfig) -> tuple[np.ndarray, float, float]:
    """One random augmentation of a (100, 400, 3) uint8 view and its labels."""
    if not config.enabled:
        return view, direction, translation
    if rng.random() < config.flip_probability:
        view, direction, translation = flip(view, direction, translation)
    scale = rng.uniform(1.0, config.max_scale)
    shift = rng.uniform(-config.max_shift_px, config.max_shift_px)
    if scale != 1.0 or shift != 0.0:
        view, translation = scale_and_shift(view, translation, scale, shift)
    gains = 1.0 + rng.uniform(-config.max_channel_gain, config.max_channel_gain, size=3)
    contrast = 1.0 + rng.uniform(-config.max_contrast, config.max_contrast)
    brightness = rng.uniform(-config.max_brightness, config.max_brightness)
    return photometric(view, gains, contrast, brightness), direction, translation
