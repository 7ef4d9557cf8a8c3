"""Periodic colour textures of the ground materials, at every level of the tile pyramid.

Each material is a ``PERIOD_PX`` square BGR uint8 image at the finest ground sample
distance (:data:`BASE_GSD_M`), periodic in both directions (built from FFT-filtered
noise and patterns whose periods divide ``PERIOD_PX``), so a tile anywhere in the
world takes its texture from global pixel coordinates modulo the period. Coarser
levels are exact 2x2 box averages of the finer one. Textures depend on nothing but
the material name: every world shares them; what makes places differ is drawn on top
(:mod:`uavpatrol.sim.tiles`). :data:`SURFACE_LOOKS` are the road surfaces a recording's
look may repaint its roads with (:mod:`uavpatrol.sim.looks`). Pure numpy + cv2 (no I/O).
"""

from __future__ import annotations

import functools
import zlib
from dataclasses import dataclass

import cv2
import numpy as np

BASE_GSD_M = 0.04  # [m/px] ground sample distance of pyramid level 0
TILE_PX = 1024  # tile side [px], every level
PERIOD_PX = 1024  # texture period at level 0 [px] (= 40.96 m)
MAX_LEVEL = 7  # level 7: 5.12 m/px

# Base colour (BGR) and noise of each material: (colour, amplitude of fine grain,
# amplitude of mid-scale blotches, amplitude of large-scale variation).
MATERIALS = {
    "grass": ((62, 128, 84), 22.0, 16.0, 14.0),
    "meadow": ((70, 140, 118), 20.0, 18.0, 16.0),
    "asphalt": ((84, 86, 90), 14.0, 6.0, 5.0),
    "asphalt_old": ((98, 100, 104), 16.0, 9.0, 7.0),
    "concrete": ((168, 172, 174), 10.0, 7.0, 6.0),
    "paving": ((112, 126, 150), 9.0, 6.0, 5.0),
    "sidewalk": ((176, 180, 184), 8.0, 5.0, 5.0),
    "dirt": ((78, 112, 140), 14.0, 16.0, 12.0),
    "gravel": ((142, 150, 158), 30.0, 8.0, 6.0),
    "soil": ((60, 86, 112), 12.0, 14.0, 10.0),
    "crop_green": ((52, 150, 104), 18.0, 14.0, 10.0),
    "crop_yellow": ((90, 180, 200), 16.0, 12.0, 10.0),
    "foliage": ((40, 92, 52), 26.0, 22.0, 8.0),
    "roof_flat": ((128, 132, 134), 14.0, 8.0, 5.0),
    "kerb": ((196, 198, 200), 6.0, 3.0, 2.0),
}


@dataclass(frozen=True)
class SurfaceLook:
    """How a recording's look repaints the road surface (and, for snow, the ground around it).

    A road pixel becomes ``(1 - share) * pixel + share * colour_bgr``: the colour of the
    material with ``1 - share`` of the rendered texture's contrast left; off the road,
    ``ground_share`` of the pixel goes to ``ground_bgr`` the same way (0: untouched).
    """

    colour_bgr: tuple[float, float, float]
    share: float
    ground_bgr: tuple[float, float, float] = (0.0, 0.0, 0.0)
    ground_share: float = 0.0


SURFACE_LOOKS = {
    "asphalt_new": SurfaceLook((44.0, 45.0, 47.0), 0.7),
    "asphalt": SurfaceLook(MATERIALS["asphalt"][0], 0.5),
    "asphalt_old": SurfaceLook(MATERIALS["asphalt_old"][0], 0.6),
    "asphalt_faded": SurfaceLook((130.0, 132.0, 133.0), 0.65),
    "concrete": SurfaceLook(MATERIALS["concrete"][0], 0.7),
    "gravel": SurfaceLook(MATERIALS["gravel"][0], 0.6),
    "dirt": SurfaceLook(MATERIALS["dirt"][0], 0.7),
    "wet": SurfaceLook((36.0, 38.0, 40.0), 0.6),
    "snow": SurfaceLook((178.0, 182.0, 186.0), 0.6, (236.0, 240.0, 242.0), 0.8),
}
"""Road surfaces of the domain randomisation (:mod:`uavpatrol.sim.looks`): asphalt of four ages
(new and black, the tiles' own, old, faded grey), concrete, gravel, dirt, wet asphalt, and a
ploughed road through snow."""


def _periodic_noise(rng: np.random.Generator, size: int, wavelength_px: float) -> np.ndarray:
    """Zero-mean unit-std periodic noise with features of about ``wavelength_px``."""
    white = rng.standard_normal((size, size)).astype(np.float32)
    spectrum = np.fft.rfft2(white)
    fy = np.fft.fftfreq(size)[:, None]
    fx = np.fft.rfftfreq(size)[None, :]
    f = np.sqrt(fx * fx + fy * fy)
    f0 = 1.0 / wavelength_px
    spectrum *= np.exp(-0.5 * (f / f0) ** 2) * (f > 0)
    field = np.fft.irfft2(spectrum, s=(size, size)).astype(np.float32)
    return field / max(float(field.std()), 1e-9)


def _pattern(name: str, size: int) -> np.ndarray:
    """Additive brightness pattern (float32, size x size) of man-made materials: joints, slabs.

    (Concrete roads get their slab joints along the road, from :mod:`uavpatrol.sim.markings`.)
    """
    out = np.zeros((size, size), np.float32)
    yy, xx = np.mgrid[0:size, 0:size]
    if name == "paving":  # 0.64 x 0.32 m stones, running bond, 1 px joints
        row = yy // 8
        shifted = (xx + (row % 2) * 8) % 16
        out[(yy % 8 == 0) | (shifted == 0)] = -38.0
    elif name == "sidewalk":  # 0.64 m square slabs
        out[(yy % 16 == 0) | (xx % 16 == 0)] = -30.0
    elif name == "roof_flat":  # membrane seams every 1.28 m
        out[xx % 32 == 0] = -20.0
    return out


@functools.lru_cache(maxsize=None)
def base_texture(name: str) -> np.ndarray:
    """Level-0 texture (PERIOD_PX, PERIOD_PX, 3) uint8 BGR of a material. KeyError if unknown."""
    colour, grain, blotch, large = MATERIALS[name]
    rng = np.random.default_rng(zlib.crc32(name.encode()))
    size = PERIOD_PX
    fine = rng.standard_normal((size, size)).astype(np.float32)
    fine = cv2.GaussianBlur(np.pad(fine, 4, mode="wrap"), (0, 0), 0.7)[4:-4, 4:-4] * 1.6
    mid = _periodic_noise(rng, size, 12.0)
    big = _periodic_noise(rng, size, 90.0)
    if name == "gravel":  # sparse bright and dark stones
        stones = rng.random((size, size)) < 0.06
        fine[stones] += rng.choice([-3.0, 3.0], size=int(stones.sum()))
    shade = grain * fine + blotch * mid + large * big + _pattern(name, size)
    tint = _periodic_noise(rng, size, 40.0)[..., None] * np.array([2.5, 0.5, -2.0], np.float32)
    img = np.asarray(colour, np.float32)[None, None, :] + shade[..., None] + tint
    return np.clip(img, 0, 255).astype(np.uint8)


@functools.lru_cache(maxsize=None)
def level_texture(name: str, level: int) -> np.ndarray:
    """One period (P, P, 3) of a material's texture at pyramid ``level``; P = PERIOD_PX >> level."""
    tex = base_texture(name)
    for _ in range(min(level, PERIOD_PX.bit_length() - 1)):
        tex = cv2.resize(tex, (tex.shape[1] // 2, tex.shape[0] // 2), interpolation=cv2.INTER_AREA)
    return tex


@functools.lru_cache(maxsize=None)
def _tiled(name: str, level: int) -> np.ndarray:
    """A small-period texture repeated to cover (TILE_PX + P) squared, for cheap windows."""
    tex = level_texture(name, level)
    reps = TILE_PX // tex.shape[0] + 2
    return np.ascontiguousarray(np.tile(tex, (reps, reps, 1)))


def texture_window(name: str, level: int, col0: int, row0: int, width: int, height: int) -> np.ndarray:
    """New array (height, width, 3) of a material's texture from global level pixel (col0, row0).

    Global pixel (col, row) of a level takes texel (col mod P, row mod P), so the texture
    is continuous across tiles. ``width``, ``height`` <= TILE_PX.
    """
    tex = level_texture(name, level)
    period = tex.shape[0]
    r0, c0 = row0 % period, col0 % period
    if period < 256:
        return _tiled(name, level)[r0:r0 + height, c0:c0 + width].copy()
    out = np.empty((height, width, 3), np.uint8)
    row, src_r = 0, r0
    while row < height:
        h = min(period - src_r, height - row)
        col, src_c = 0, c0
        while col < width:
            w = min(period - src_c, width - col)
            out[row:row + h, col:col + w] = tex[src_r:src_r + h, src_c:src_c + w]
            col, src_c = col + w, 0
        row, src_r = row + h, 0
    return out
