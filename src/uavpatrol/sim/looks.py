"""Domain randomisation of a recording's look: colour or greyscale, sun shadows across the road, haze, vignetting.

A :class:`Look` is drawn once per recording from :class:`LookConfig`'s ranges and applied
to every rendered frame (before the camera effects of :mod:`uavpatrol.sim.photometric`),
so that footage of one world comes in many appearances while the road geometry, and so
the labels, stay the same: what a network trained on it can rely on is the road.

- **Colour**: a 3x3 colour matrix: greyscale (a panchromatic camera) by chance, otherwise
  a saturation change and a white balance.
- **Shadows**: long, thin shadows of trees, poles and buildings, parallel to one sun
  azimuth, scattered over the ground around the walk's start (world-anchored: they stay
  put as the camera moves), so many fall across the road.
- **Haze**: a blend toward a bright haze colour, stronger toward the top of the frame
  (the far ground in a pitched view).
- **Vignetting**: light falling off toward the corners.

The shadow mask is drawn at a quarter of the frame's resolution and blurred (soft edges),
multiplied there with the smooth vignetting and haze gain and scaled up once; everything
folds into one gain image and one offset, so a 1920x1080 frame costs a few ms.
Pure numpy + cv2 (no I/O).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from uavpatrol.geometry.homography import apply_homography

LUMINANCE_BGR = np.array([0.114, 0.587, 0.299], np.float32)
"""Rec. 601 weights of blue, green and red."""
HAZE_BGR = np.array([214.0, 206.0, 196.0], np.float32)
"""Colour of the haze (a bright, slightly blue grey)."""
SHADOW_MASK_DOWNSCALE = 4
"""The shadow mask is drawn at 1/4 of the frame's width and height."""


@dataclass(frozen=True)
class LookConfig:
    """Ranges a recording's look is drawn from; fractions in [0, 1], lengths [m], angles [deg]."""

    greyscale_chance: float = 0.25
    saturation: tuple[float, float] = (0.5, 1.4)
    white_balance_sigma: float = 0.06
    """Standard deviation of the per-channel gains of the white balance."""
    shadow_chance: float = 0.6
    shadow_darkness: tuple[float, float] = (0.3, 0.65)
    """Fraction of the light a shadow takes away."""
    shadows_per_hectare: tuple[float, float] = (10.0, 60.0)
    shadow_length_m: tuple[float, float] = (4.0, 30.0)
    shadow_width_m: tuple[float, float] = (0.6, 6.0)
    shadow_area_m: float = 500.0
    """Side of the square around the walk's start over which shadows are scattered."""
    haze_chance: float = 0.4
    haze: tuple[float, float] = (0.05, 0.35)
    """Haze share at the top of the frame (half of it at the bottom)."""
    vignetting: tuple[float, float] = (0.0, 0.45)
    """Light lost in the frame's corners."""

    def __post_init__(self):
        chances = (self.greyscale_chance, self.shadow_chance, self.haze_chance)
        ranges = (self.saturation, self.shadow_darkness, self.shadows_per_hectare, self.shadow_length_m,
                  self.shadow_width_m, self.haze, self.vignetting)
        if not all(0.0 <= c <= 1.0 for c in chances):
            raise ValueError(f"look chances must lie in [0, 1], got {chances}")
        if not all(0.0 <= lo <= hi for lo, hi in ranges):
            raise ValueError(f"look ranges must be (low, high) with 0 <= low <= high, got {ranges}")
        if max(self.shadow_darkness[1], self.haze[1], self.vignetting[1]) > 1.0 or self.white_balance_sigma < 0:
            raise ValueError("shadow darkness, haze and vignetting are fractions in [0, 1]; "
                             "white_balance_sigma must be >= 0")
        if not self.shadow_area_m > 0:
            raise ValueError(f"shadow_area_m must be positive, got {self.shadow_area_m}")


def colour_matrix(greyscale: bool, saturation: float, gains_bgr) -> np.ndarray:
    """3x3 BGR -> BGR matrix: a white balance (``gains_bgr``) then grey (``greyscale``) or a saturation
    change (1 = unchanged, 0 = grey). Pure."""
    lum = np.tile(LUMINANCE_BGR, (3, 1))
    mix = lum if greyscale else saturation * np.eye(3, dtype=np.float32) + (1.0 - saturation) * lum
    return (mix @ np.diag(np.asarray(gains_bgr, np.float32))).astype(np.float32)


def shadow_rectangles_m(rng: np.random.Generator, config: LookConfig, centre_m, azimuth_rad: float) -> np.ndarray:
    """Shadows (K, 4, 2) [m]: rectangles along ``azimuth_rad`` scattered over the square around ``centre_m``."""
    area_ha = config.shadow_area_m ** 2 / 10_000.0
    count = int(rng.poisson(rng.uniform(*config.shadows_per_hectare) * area_ha))
    centres = np.asarray(centre_m, float) + rng.uniform(-0.5, 0.5, (count, 2)) * config.shadow_area_m
    length = rng.uniform(*config.shadow_length_m, count)[:, None]
    width = rng.uniform(*config.shadow_width_m, count)[:, None]
    along = np.array([math.cos(azimuth_rad), math.sin(azimuth_rad)])
    across = np.array([-along[1], along[0]])
    corners = np.array([[0.0, -0.5], [1.0, -0.5], [1.0, 0.5], [0.0, 0.5]])  # from the casting object outward
    return (centres[:, None, :] + corners[None, :, 0:1] * length[:, None] * along
            + corners[None, :, 1:2] * width[:, None] * across)


def vignette_gain(width_px: int, height_px: int, strength: float) -> np.ndarray:
    """Gain (H, W) float32: 1 at the centre, ``1 - strength`` in the corners (quadratic in the radius)."""
    y, x = np.ogrid[0:height_px, 0:width_px]
    r2 = ((x - (width_px - 1) / 2) ** 2 + (y - (height_px - 1) / 2) ** 2) / (((width_px - 1) / 2) ** 2
                                                                              + ((height_px - 1) / 2) ** 2)
    return (1.0 - strength * r2).astype(np.float32)


class Look:
    """One recording's look, drawn from ``config`` with ``rng``; shadows around ``centre_m`` [m]."""

    def __init__(self, config: LookConfig, rng: np.random.Generator, width_px: int, height_px: int, centre_m):
        self.width_px, self.height_px = width_px, height_px
        self.greyscale = bool(rng.random() < config.greyscale_chance)
        gains = 1.0 + rng.normal(0.0, config.white_balance_sigma, 3)
        self.matrix = colour_matrix(self.greyscale, float(rng.uniform(*config.saturation)), gains)
        self.azimuth_rad = float(rng.uniform(-math.pi, math.pi))
        with_shadows = rng.random() < config.shadow_chance
        self.shadow_darkness = float(rng.uniform(*config.shadow_darkness))
        self.shadows_m = (shadow_rectangles_m(rng, config, centre_m, self.azimuth_rad) if with_shadows
                          else np.zeros((0, 4, 2)))
        self._shadow_centres = self.shadows_m.mean(axis=1)
        self._shadow_reach = float(np.linalg.norm(self.shadows_m[0, 0] - self.shadows_m[0, 2])) \
            if len(self.shadows_m) else 0.0
        haze = float(rng.uniform(*config.haze)) if rng.random() < config.haze_chance else 0.0
        rows = np.linspace(1.0, 0.5, height_px, dtype=np.float32)[:, None]  # top of the frame: far ground
        haze_share = haze * rows
        self.vignetting = float(rng.uniform(*config.vignetting))
        gain = vignette_gain(width_px, height_px, self.vignetting) * (1.0 - haze_share)
        self._offset = np.clip(haze_share[..., None] * HAZE_BGR, 0, 255).astype(np.uint8)
        self._offset = np.ascontiguousarray(np.broadcast_to(self._offset, (height_px, width_px, 3)))
        self._static_gain = self._gain_image(gain)
        s = SHADOW_MASK_DOWNSCALE
        self._small_size = (-(-width_px // s), -(-height_px // s))
        self._small_gain = cv2.resize(gain, self._small_size, interpolation=cv2.INTER_AREA)

    def _gain_image(self, gain: np.ndarray) -> np.ndarray:
        """A (H, W, 3) uint8 gain image (255 = 1) from a gain map at full or at the mask's resolution."""
        g = np.clip(gain * 255.0 + 0.5, 0, 255).astype(np.uint8)
        if g.shape != (self.height_px, self.width_px):
            g = cv2.resize(g, (self.width_px, self.height_px), interpolation=cv2.INTER_LINEAR)
        return cv2.merge([g, g, g])

    def shadow_mask(self, image_from_ground: np.ndarray, footprint_m: np.ndarray) -> np.ndarray | None:
        """Light kept, float32 in [1 - darkness, 1], under the shadows seen in the frame, at the mask's
        resolution (a quarter of the frame's, rounded up); None if no shadow is in view."""
        if not len(self.shadows_m):
            return None
        centre = footprint_m.mean(axis=0)
        radius = float(np.linalg.norm(footprint_m - centre, axis=1).max()) + self._shadow_reach
        near = np.linalg.norm(self._shadow_centres - centre, axis=1) < radius
        if not near.any():
            return None
        corners = self.shadows_m[near].reshape(-1, 2)
        w = np.column_stack([corners, np.ones(len(corners))]) @ image_from_ground[2]
        w_centre = np.array([*centre, 1.0]) @ image_from_ground[2]
        in_front = np.all((w * w_centre > 1e-9).reshape(-1, 4), axis=1)  # a corner behind the camera: drop it
        if not in_front.any():
            return None
        s = SHADOW_MASK_DOWNSCALE
        mask = np.zeros(self._small_size[::-1], np.uint8)
        polygons = apply_homography(image_from_ground, corners).reshape(-1, 4, 2)[in_front]
        polygons = np.clip(np.round(((polygons + 0.5) / s - 0.5) * 8), -2**24, 2**24).astype(np.int32)
        cv2.fillPoly(mask, list(polygons), 255, cv2.LINE_AA, 3)
        mask = cv2.GaussianBlur(mask, (0, 0), 1.0)
        return 1.0 - (self.shadow_darkness / 255.0) * mask.astype(np.float32)

    def apply(self, frame_bgr: np.ndarray, image_from_ground: np.ndarray, footprint_m: np.ndarray) -> np.ndarray:
        """The frame with this look (a new array): colour, shadows, vignetting and haze.

        ``image_from_ground`` is the frame's 3x3 ground homography, ``footprint_m`` (4, 2)
        the ground under its corners [m]. Raises ValueError for a frame of another size.
        """
        if frame_bgr.shape != (self.height_px, self.width_px, 3):
            raise ValueError(f"frame shape {frame_bgr.shape} is not ({self.height_px}, {self.width_px}, 3)")
        out = cv2.transform(frame_bgr, self.matrix)
        shadow = self.shadow_mask(np.asarray(image_from_ground, float), np.asarray(footprint_m, float))
        gain = self._static_gain if shadow is None else self._gain_image(self._small_gain * shadow)
        out = cv2.multiply(out, gain, scale=1.0 / 255.0)
        return cv2.add(out, self._offset)
