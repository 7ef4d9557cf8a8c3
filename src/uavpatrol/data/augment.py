"""Training augmentations of one uint8 view and its labels (numpy + OpenCV).

Geometry (conventions of geometry.conventions; W = 400, H = 100 view pixels):

* Horizontal flip: a column c becomes W-1-c, so translation -> -translation exactly,
  and a movement to the left becomes one to the right: direction -> -direction.
* Scale s >= 1 about the bottom-centre pixel ((W-1)/2, H-1) and a horizontal shift of
  ``dx`` px (a crop that moves the view sideways): u' = s (u - cx) + cx + dx,
  v' = s (v - cy) + cy. Angles survive uniform scaling and shifts, so the direction is
  unchanged; the bottom row stays the bottom row, so the translation (measured there)
  becomes s * t + dx / (W / 2), clipped to [-1, 1]. Uncovered borders replicate edge pixels.
* Rotation by ``a`` (counter-clockwise on screen = to the left) about the bottom-centre
  pixel, as if the drone had yawed: the road turns with the picture, so the direction
  becomes d + a / 90 deg. The point where the walk crosses the bottom row, ``t W/2`` px
  from the centre, moves to ``(t cos a, -t sin a) W/2`` from the pivot; following the
  rotated walk (angle ``phi' = (d + a / 90 deg) 90 deg``) back to the bottom row gives
  ``t' = t (cos a + sin a tan phi')``, clipped to [-1, 1]. Views without a direction
  label are not rotated (their new translation would be unknown), nor those whose new
  direction would pass +-:data:`MAX_ROTATED_DIRECTION`. The corners the rotation uncovers
  are filled by reflection. (Walking footage rarely shows the road at an angle, yet the
  drone in flight often does: a model trained without rotation read a path at 30 deg
  as "straight" on validation recordings.)
* Photometric: per-channel gain (colour), contrast about mid-grey, brightness offset.

Branch targets (:mod:`uavpatrol.data.branch_targets`) follow the direction: negated by a
flip, turned by a rotation (a branch turned beyond +-1 leaves the targets: NaN).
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
    max_rotation_deg: float = 12.0
    """Rotation range +- this [deg]; 0 turns rotation off."""

    def __post_init__(self):
        if not 0 <= self.flip_probability <= 1:
            raise ValueError(f"flip_probability must lie in [0, 1], got {self.flip_probability}")
        if self.max_scale < 1:
            raise ValueError(f"max_scale must be >= 1, got {self.max_scale}")
        if not 0 <= self.max_rotation_deg <= 45:
            raise ValueError(f"max_rotation_deg must lie in [0, 45], got {self.max_rotation_deg}")
        for name in ("max_shift_px", "max_brightness", "max_contrast", "max_channel_gain"):
            if getattr(self, name) < 0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)}")
        if self.max_contrast >= 1 or self.max_channel_gain >= 1:
            raise ValueError("max_contrast and max_channel_gain must be < 1")


def flip(view: np.ndarray, direction: float, translation: float) -> tuple[np.ndarray, float, float]:
    """Mirror left-right; both labels change sign (a NaN direction stays NaN)."""
    return np.ascontiguousarray(view[:, ::-1]), -direction, -translation


MAX_ROTATED_DIRECTION = 0.9
"""A rotation that would take the direction beyond +-0.9 (81 deg) is not applied."""


def rotation_matrix(width_px: int, height_px: int, angle_rad: float) -> np.ndarray:
    """2x3 affine map of a rotation by ``angle_rad`` (counter-clockwise on screen) about the
    bottom-centre pixel ((W-1)/2, H-1) of a W x H view."""
    cx, cy = (width_px - 1) / 2.0, height_px - 1.0
    return cv2.getRotationMatrix2D((cx, cy), float(np.degrees(angle_rad)), 1.0)


def rotated_labels(direction: float, translation: float, angle_rad: float) -> tuple[float, float]:
    """Labels of a view rotated by ``angle_rad`` (see the module docstring)."""
    new_direction = direction + angle_rad / (np.pi / 2)
    phi = new_direction * (np.pi / 2)
    new_translation = translation * (np.cos(angle_rad) + np.sin(angle_rad) * np.tan(phi))
    return float(new_direction), float(np.clip(new_translation, -1.0, 1.0))


def rotate(view: np.ndarray, direction: float, translation: float,
           angle_rad: float) -> tuple[np.ndarray, float, float]:
    """Rotate by ``angle_rad`` about the bottom-centre; unchanged when the direction is NaN
    or would leave +-MAX_ROTATED_DIRECTION."""
    if not np.isfinite(direction) or abs(direction + angle_rad / (np.pi / 2)) > MAX_ROTATED_DIRECTION:
        return view, direction, translation
    h, w = view.shape[:2]
    out = cv2.warpAffine(view, rotation_matrix(w, h, angle_rad), (w, h), flags=cv2.INTER_LINEAR,
                         borderMode=cv2.BORDER_REFLECT101)
    return (out, *rotated_labels(direction, translation, angle_rad))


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
    view, direction, translation, _ = augment_with_branches(view, direction, translation, None, rng, config)
    return view, direction, translation


def augment_with_branches(view: np.ndarray, direction: float, translation: float, branches: np.ndarray | None,
                          rng: np.random.Generator,
                          config: AugmentConfig) -> tuple[np.ndarray, float, float, np.ndarray | None]:
    """:func:`augment` (the same draws) that also moves the branch targets ``branches`` (K,) (NaN = none)."""
    if not config.enabled:
        return view, direction, translation, branches
    if rng.random() < config.flip_probability:
        view, direction, translation = flip(view, direction, translation)
        branches = None if branches is None else -branches
    if config.max_rotation_deg > 0:
        angle = np.radians(rng.uniform(-config.max_rotation_deg, config.max_rotation_deg))
        turned = np.isfinite(direction) and abs(direction + angle / (np.pi / 2)) <= MAX_ROTATED_DIRECTION
        view, direction, translation = rotate(view, direction, translation, angle)
        if turned and branches is not None:
            branches = branches + np.float32(angle / (np.pi / 2))
            branches = np.where(np.abs(branches) <= 1.0, branches, np.nan).astype(np.float32)
    scale = rng.uniform(1.0, config.max_scale)
    shift = rng.uniform(-config.max_shift_px, config.max_shift_px)
    if scale != 1.0 or shift != 0.0:
        view, translation = scale_and_shift(view, translation, scale, shift)
    gains = 1.0 + rng.uniform(-config.max_channel_gain, config.max_channel_gain, size=3)
    contrast = 1.0 + rng.uniform(-config.max_contrast, config.max_contrast)
    brightness = rng.uniform(-config.max_brightness, config.max_brightness)
    return photometric(view, gains, contrast, brightness), direction, translation, branches
