"""The ground as seen by a camera: a lazily drawn tile pyramid and perspective views of it.

:class:`TiledGround` keeps an LRU cache of raster tiles (any ``draw(level, tx, ty)``
source, e.g. :class:`uavpatrol.sim.tiles.TileDrawer`) and renders a view by warping
a mosaic of the tiles under the camera's footprint, at the pyramid level whose ground
sample distance best matches the view's (``cv2.warpPerspective``, bilinear). The
mosaic is cut on a fixed grid of :data:`MOSAIC_GRID_PX` pixels, so its placement, and
therefore every output byte, is a function of the view alone, whatever was rendered
before; consecutive frames reuse it. Pure numpy + cv2 (no I/O).
"""

from __future__ import annotations

import math
from collections import OrderedDict
from typing import Protocol

import cv2
import numpy as np

from uavpatrol.sim.surfaces import BASE_GSD_M, MAX_LEVEL, TILE_PX

MOSAIC_GRID_PX = 512  # mosaics start and end on multiples of this many level pixels
MAX_MOSAIC_PX = 4096  # a view needing a larger mosaic is drawn from a coarser level
DEFAULT_CACHE_BYTES = 512 * 2**20


class TileSource(Protocol):
    def draw(self, level: int, tx: int, ty: int) -> np.ndarray: ...


class Ground(Protocol):
    """Anything that renders the ground plane for a camera."""

    def render(self, image_from_ground: np.ndarray, width_px: int, height_px: int) -> np.ndarray: ...


def footprint_m(image_from_ground: np.ndarray, width_px: int, height_px: int) -> np.ndarray:
    """Ground points (4, 2) [m] under the image corners. ValueError if a corner sees the sky."""
    ground_from_image = np.linalg.inv(image_from_ground)
    corners = np.array([[-0.5, -0.5, 1], [width_px - 0.5, -0.5, 1], [width_px - 0.5, height_px - 0.5, 1],
                        [-0.5, height_px - 0.5, 1]], float)
    g = corners @ ground_from_image.T
    centre = np.array([(width_px - 1) / 2, (height_px - 1) / 2, 1.0]) @ ground_from_image.T
    w = g[:, 2] / centre[2]  # the ground lies on one side of the horizon: same sign as the centre
    if np.any(w <= 1e-9):
        raise ValueError("the view reaches above the horizon; lower the camera pitch")
    return g[:, :2] / g[:, 2:3]


def view_gsd_m(image_from_ground: np.ndarray, width_px: int, height_px: int) -> float:
    """Ground sample distance [m/px] at the image centre (geometric mean of both directions)."""
    ground_from_image = np.linalg.inv(image_from_ground)
    c = np.array([(width_px - 1) / 2, (height_px - 1) / 2])
    pts = np.array([[c[0], c[1], 1], [c[0] + 1, c[1], 1], [c[0], c[1] + 1, 1]]) @ ground_from_image.T
    pts = pts[:, :2] / pts[:, 2:3]
    return math.sqrt(np.linalg.norm(pts[1] - pts[0]) * np.linalg.norm(pts[2] - pts[0]))


def level_for_gsd(gsd_m: float) -> int:
    """Pyramid level whose pixel size is nearest to ``gsd_m`` (in log scale), within 0..MAX_LEVEL."""
    return int(np.clip(math.floor(math.log2(max(gsd_m, 1e-9) / BASE_GSD_M) + 0.5), 0, MAX_LEVEL))


class TiledGround:
    """Ground rendered from a tile pyramid with an LRU tile cache of ``cache_bytes``."""

    def __init__(self, source: TileSource, cache_bytes: int = DEFAULT_CACHE_BYTES):
        self.source = source
        self.cache_bytes = cache_bytes
        self._tiles: OrderedDict[tuple[int, int, int], np.ndarray] = OrderedDict()
        self._bytes = 0
        self._mosaics: dict[int, tuple[tuple[int, int, int, int], np.ndarray]] = {}
        self.tiles_drawn = 0

    def tile(self, level: int, tx: int, ty: int) -> np.ndarray:
        """The tile at (level, tx, ty), drawn on first use; read-only array."""
        key = (level, tx, ty)
        hit = self._tiles.get(key)
        if hit is not None:
            self._tiles.move_to_end(key)
            return hit
        img = self.source.draw(level, tx, ty)
        img.flags.writeable = False
        self.tiles_drawn += 1
        self._tiles[key] = img
        self._bytes += img.nbytes
        while self._bytes > self.cache_bytes and len(self._tiles) > 1:
            _, old = self._tiles.popitem(last=False)
            self._bytes -= old.nbytes
        return img

    def mosaic(self, level: int, col0: int, row0: int, col1: int, row1: int) -> np.ndarray:
        """Level pixels [row0, row1) x [col0, col1) of the global level grid (row = -y / gsd)."""
        box = (col0, row0, col1, row1)
        cached = self._mosaics.get(level)
        if cached is not None and cached[0] == box:
            return cached[1]
        out = np.empty((row1 - row0, col1 - col0, 3), np.uint8)
        for tx in range(col0 // TILE_PX, (col1 - 1) // TILE_PX + 1):
            for tr in range(row0 // TILE_PX, (row1 - 1) // TILE_PX + 1):
                tile = self.tile(level, tx, -tr - 1)
                c0, r0 = max(col0, tx * TILE_PX), max(row0, tr * TILE_PX)
                c1, r1 = min(col1, (tx + 1) * TILE_PX), min(row1, (tr + 1) * TILE_PX)
                out[r0 - row0:r1 - row0, c0 - col0:c1 - col0] = tile[r0 - tr * TILE_PX:r1 - tr * TILE_PX,
                                                                     c0 - tx * TILE_PX:c1 - tx * TILE_PX]
        self._mosaics[level] = (box, out)
        return out

    def render(self, image_from_ground: np.ndarray, width_px: int, height_px: int) -> np.ndarray:
        """The ground seen through ``image_from_ground`` (3x3, metres -> pixels): (H, W, 3) uint8 BGR.

        Raises ValueError if the view reaches above the horizon.
        """
        h = np.asarray(image_from_ground, float)
        corners = footprint_m(h, width_px, height_px)
        level = level_for_gsd(view_gsd_m(h, width_px, height_px))
        while True:
            gsd = BASE_GSD_M * (1 << level)
            cols, rows = corners[:, 0] / gsd - 0.5, -corners[:, 1] / gsd - 0.5
            g = MOSAIC_GRID_PX
            col0, row0 = math.floor((cols.min() - 2) / g) * g, math.floor((rows.min() - 2) / g) * g
            col1, row1 = math.ceil((cols.max() + 3) / g) * g, math.ceil((rows.max() + 3) / g) * g
            if max(col1 - col0, row1 - row0) <= MAX_MOSAIC_PX or level == MAX_LEVEL:
                break
            level += 1
        mosaic = self.mosaic(level, col0, row0, col1, row1)
        ground_from_mosaic = np.array([[gsd, 0.0, (col0 + 0.5) * gsd], [0.0, -gsd, -(row0 + 0.5) * gsd], [0, 0, 1.0]])
        image_from_mosaic = h @ ground_from_mosaic
        return cv2.warpPerspective(mosaic, image_from_mosaic, (int(width_px), int(height_px)),
                                   flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
