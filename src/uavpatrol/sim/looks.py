"""Domain randomisation of a recording's look: road surface, colour or greyscale, sun shadows, haze, vignetting.

A :class:`Look` is drawn once per recording from :class:`LookConfig`'s ranges and applied
to every rendered frame (before the camera effects of :mod:`uavpatrol.sim.photometric`),
so that footage of one world comes in many appearances while the road geometry, and so
the labels, stay the same: what a network trained on it can rely on is the road.

- **Road surface**: by chance, every road is repainted as one material of
  :data:`uavpatrol.sim.surfaces.SURFACE_LOOKS` (asphalt of four ages, concrete, gravel,
  dirt, wet asphalt, a ploughed road through snow), so that the network cannot key on the
  tiles' asphalt grey; the road mask is the world's road polygons projected into the frame.
- **Colour**: a 3x3 colour matrix: greyscale (a panchromatic camera) by chance, otherwise
  a saturation change and a white balance.
- **Shadows**: long, thin shadows of trees, poles and buildings, parallel to one sun
  azimuth, scattered over the ground around the walk's start (world-anchored: they stay
  put as the camera moves), so many fall across the road.
- **Haze**: a blend toward a bright haze colour, stronger toward the top of the frame
  (the far ground in a pitched view).
- **Vignetting**: light falling off toward the corners.

The shadow and road masks are drawn at a quarter of the frame's resolution and blurred
(soft edges), combined there with the smooth vignetting and haze gain and scaled up once;
everything folds into one gain image and one offset image (the surface applies before the
colour matrix, so a greyscale look shows grey snow), so a 1920x1080 frame costs a few ms.
Pure numpy + cv2 (no I/O).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from uavpatrol.geometry.homography import apply_homography
from uavpatrol.sim.surfaces import SURFACE_LOOKS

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
    surface_chance: float = 0.7
    """Chance that the roads are repainted as one of ``surfaces`` (needs the world's roads)."""
    surfaces: tuple[str, ...] = tuple(SURFACE_LOOKS)
    """Names in :data:`uavpatrol.sim.surfaces.SURFACE_LOOKS`, drawn with equal chance."""

    def __post_init__(self):
        unknown = [s for s in self.surfaces if s not in SURFACE_LOOKS]
        if unknown or not self.surfaces:
            raise ValueError(f"look surfaces must be some of {', '.join(SURFACE_LOOKS)}, got {self.surfaces}")
        chances = (self.greyscale_chance, self.shadow_chance, self.haze_chance, self.surface_chance)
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


@dataclass(frozen=True)
class CameraRanges:
    """Flight geometry of randomised recordings: altitude [m], camera pitch from nadir [deg] and
    horizontal field of view [deg] (the focal length), each drawn uniformly per recording."""

    altitude_m: tuple[float, float] = (30.0, 120.0)
    pitch_deg: tuple[float, float] = (0.0, 30.0)
    hfov_deg: tuple[float, float] = (55.0, 90.0)

    def draw(self, rng: np.random.Generator) -> tuple[float, float, float]:
        """``(altitude_m, pitch_deg, hfov_deg)``, rounded to whole metres and degrees."""
        return tuple(float(round(rng.uniform(lo, hi))) for lo, hi in (self.altitude_m, self.pitch_deg, self.hfov_deg))

    def for_seed(self, seed: int) -> tuple[float, float, float]:
        """:meth:`draw` from a generator seeded with ``seed`` (a recording's observation seed)."""
        return self.draw(np.random.default_rng(seed))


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


def road_quads_m(roads) -> np.ndarray:
    """Every centre-line segment of ``roads`` (a RoadNetwork) as a quad (K, 4, 2) [m], the road's width
    across and half of it added at both ends (so that consecutive quads overlap at bends)."""
    quads = []
    for road in roads.roads:
        a, b = road.points_m[:-1], road.points_m[1:]
        d = b - a
        length = np.linalg.norm(d, axis=1, keepdims=True)
        keep = length[:, 0] > 1e-9
        if not keep.any():
            continue
        along = d[keep] / length[keep] * (road.width_m / 2.0)
        across = np.column_stack([-along[:, 1], along[:, 0]])
        a0, b0 = a[keep] - along, b[keep] + along
        quads.append(np.stack([a0 - across, b0 - across, b0 + across, a0 + across], axis=1))
    return np.concatenate(quads) if quads else np.zeros((0, 4, 2))


class _Polygons:
    """Ground polygons (K, 4, 2) [m], drawn into a frame's quarter-resolution mask when near its footprint."""

    def __init__(self, polygons_m: np.ndarray, blur_px: float):
        self.polygons_m = polygons_m
        self.centres = polygons_m.mean(axis=1)
        self.reach = float(np.linalg.norm(polygons_m - self.centres[:, None], axis=2).max()) if len(polygons_m) else 0.0
        self.blur_px = blur_px

    def mask(self, image_from_ground: np.ndarray, footprint_m: np.ndarray, size_px) -> np.ndarray | None:
        """uint8 mask (rows, cols) = ``size_px`` reversed, 255 inside; None when no polygon is in view."""
        if not len(self.polygons_m):
            return None
        centre = footprint_m.mean(axis=0)
        radius = float(np.linalg.norm(footprint_m - centre, axis=1).max()) + self.reach
        near = np.linalg.norm(self.centres - centre, axis=1) < radius
        if not near.any():
            return None
        corners = self.polygons_m[near].reshape(-1, 2)
        w = np.column_stack([corners, np.ones(len(corners))]) @ image_from_ground[2]
        w_centre = np.array([*centre, 1.0]) @ image_from_ground[2]
        in_front = np.all((w * w_centre > 1e-9).reshape(-1, 4), axis=1)  # a corner behind the camera: drop it
        if not in_front.any():
            return None
        s = SHADOW_MASK_DOWNSCALE
        mask = np.zeros(size_px[::-1], np.uint8)
        polygons = apply_homography(image_from_ground, corners).reshape(-1, 4, 2)[in_front]
        polygons = np.clip(np.round(((polygons + 0.5) / s - 0.5) * 8), -2**24, 2**24).astype(np.int32)
        cv2.fillPoly(mask, list(polygons), 255, cv2.LINE_AA, 3)
        return cv2.GaussianBlur(mask, (0, 0), self.blur_px)


class Look:
    """One recording's look, drawn from ``config`` with ``rng``; shadows around ``centre_m`` [m]; the road
    surface repainted over ``roads`` (a RoadNetwork; None: never)."""

    def __init__(self, config: LookConfig, rng: np.random.Generator, width_px: int, height_px: int, centre_m,
                 roads=None):
        self.width_px, self.height_px = width_px, height_px
        self.greyscale = bool(rng.random() < config.greyscale_chance)
        gains = 1.0 + rng.normal(0.0, config.white_balance_sigma, 3)
        self.matrix = colour_matrix(self.greyscale, float(rng.uniform(*config.saturation)), gains)
        self.azimuth_rad = float(rng.uniform(-math.pi, math.pi))
        with_shadows = rng.random() < config.shadow_chance
        self.shadow_darkness = float(rng.uniform(*config.shadow_darkness))
        self.shadows_m = (shadow_rectangles_m(rng, config, centre_m, self.azimuth_rad) if with_shadows
                          else np.zeros((0, 4, 2)))
        self._shadows = _Polygons(self.shadows_m, 1.0)
        haze = float(rng.uniform(*config.haze)) if rng.random() < config.haze_chance else 0.0
        rows = np.linspace(1.0, 0.5, height_px, dtype=np.float32)[:, None]  # top of the frame: far ground
        haze_share = haze * rows
        self.vignetting = float(rng.uniform(*config.vignetting))
        surface = config.surfaces[int(rng.integers(len(config.surfaces)))]
        self.surface = surface if rng.random() < config.surface_chance and roads is not None else None
        gain = vignette_gain(width_px, height_px, self.vignetting) * (1.0 - haze_share)
        self._offset = np.clip(haze_share[..., None] * HAZE_BGR, 0, 255).astype(np.uint8)
        self._offset = np.ascontiguousarray(np.broadcast_to(self._offset, (height_px, width_px, 3)))
        self._static_gain = self._gain_image(gain)
        s = SHADOW_MASK_DOWNSCALE
        self._small_size = (-(-width_px // s), -(-height_px // s))
        self._small_gain = cv2.resize(gain, self._small_size, interpolation=cv2.INTER_AREA)
        self._roads = None
        if self.surface is not None:
            paint = SURFACE_LOOKS[self.surface]
            self._roads = _Polygons(road_quads_m(roads), 0.7)
            # through the colour matrix, as the look's colour applies after the surface
            road_paint = self.matrix @ (paint.share * np.asarray(paint.colour_bgr, np.float32))
            ground_paint = self.matrix @ (paint.ground_share * np.asarray(paint.ground_bgr, np.float32))
            self._paint_matrix = np.column_stack([road_paint, ground_paint]).astype(np.float32)
            self._road_share, self._ground_share = paint.share, paint.ground_share
            small_rows = cv2.resize(haze_share, (1, self._small_size[1]), interpolation=cv2.INTER_AREA)
            self._small_haze = np.ascontiguousarray(np.broadcast_to(
                small_rows[..., None] * HAZE_BGR, (self._small_size[1], self._small_size[0], 3))).astype(np.float32)

    def _gain_image(self, gain: np.ndarray) -> np.ndarray:
        """A (H, W, 3) uint8 gain image (255 = 1) from a gain map at full or at the mask's resolution."""
        g = np.clip(gain * 255.0 + 0.5, 0, 255).astype(np.uint8)
        if g.shape != (self.height_px, self.width_px):
            g = cv2.resize(g, (self.width_px, self.height_px), interpolation=cv2.INTER_LINEAR)
        return cv2.merge([g, g, g])

    def shadow_mask(self, image_from_ground: np.ndarray, footprint_m: np.ndarray) -> np.ndarray | None:
        """Light kept, float32 in [1 - darkness, 1], under the shadows seen in the frame, at the mask's
        resolution (a quarter of the frame's, rounded up); None if no shadow is in view."""
        mask = self._shadows.mask(image_from_ground, footprint_m, self._small_size)
        if mask is None:
            return None
        return 1.0 - (self.shadow_darkness / 255.0) * mask.astype(np.float32)

    def road_mask(self, image_from_ground: np.ndarray, footprint_m: np.ndarray) -> np.ndarray | None:
        """Road cover, float32 in [0, 1], at the mask's resolution; None without a surface to paint."""
        if self._roads is None:
            return None
        mask = self._roads.mask(image_from_ground, footprint_m, self._small_size)
        if mask is None:
            return np.zeros(self._small_size[::-1], np.float32)
        return mask.astype(np.float32) * np.float32(1.0 / 255.0)

    def apply(self, frame_bgr: np.ndarray, image_from_ground: np.ndarray, footprint_m: np.ndarray) -> np.ndarray:
        """The frame with this look (a new array): road surface, colour, shadows, vignetting and haze.

        ``image_from_ground`` is the frame's 3x3 ground homography, ``footprint_m`` (4, 2)
        the ground under its corners [m]. Raises ValueError for a frame of another size.
        """
        if frame_bgr.shape != (self.height_px, self.width_px, 3):
            raise ValueError(f"frame shape {frame_bgr.shape} is not ({self.height_px}, {self.width_px}, 3)")
        homography, footprint = np.asarray(image_from_ground, float), np.asarray(footprint_m, float)
        out = cv2.transform(frame_bgr, self.matrix)
        shadow = self.shadow_mask(homography, footprint)
        road = self.road_mask(homography, footprint)
        if road is None:
            gain = self._static_gain if shadow is None else self._gain_image(self._small_gain * shadow)
            out = cv2.multiply(out, gain, scale=1.0 / 255.0)
            return cv2.add(out, self._offset)
        small_gain = self._small_gain if shadow is None else self._small_gain * shadow
        on_road = small_gain * road
        kept = small_gain - self._road_share * on_road - self._ground_share * (small_gain - on_road)
        # the paint, by cv2.transform of (gain on the road, gain off it) with the two colours; haze on top
        paint = cv2.transform(cv2.merge([on_road, small_gain - on_road]), self._paint_matrix)
        paint = cv2.convertScaleAbs(cv2.add(paint, self._small_haze))
        out = cv2.multiply(out, self._gain_image(kept), scale=1.0 / 255.0)
        return cv2.add(out, cv2.resize(paint, (self.width_px, self.height_px), interpolation=cv2.INTER_LINEAR))
