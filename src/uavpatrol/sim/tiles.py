"""Drawing one raster tile of a procedural world from its vector description.

A tile is ``TILE_PX`` square at pyramid level ``L`` (``BASE_GSD_M * 2**L`` metres per
pixel); tile ``(tx, ty)`` covers x in ``[tx S, (tx + 1) S)`` and y in
``[ty S, (ty + 1) S)`` with ``S = TILE_PX * gsd``; row 0 is its north edge. Its pixels
depend only on (world seed, level, tx, ty): periodic material textures are taken at
global pixel coordinates, small details (cracks, stones, tufts) come from random
generators seeded by world-fixed cells, and objects from :mod:`uavpatrol.sim.ground_cover`.
Layers, bottom to top: grass, fields, parking lots, sidewalks, kerbs, carriageways,
markings, cars, shadows, roofs, tree crowns. Pure numpy + cv2 (no I/O).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from uavpatrol.sim import markings as paint
from uavpatrol.sim.ground_cover import (
    CAR_COLOURS, CROPS, ROOF_COLOURS, SUN_SHADOW_PER_M, Buckets, GroundCover, rectangle,
)
from uavpatrol.sim.roads import RoadNetwork
from uavpatrol.sim.surfaces import BASE_GSD_M, MATERIALS, TILE_PX, texture_window

SHIFT = 3  # fixed-point bits of cv2 drawing coordinates
KERB_M = 0.25  # [m] kerb stone width
DETAIL_MAX_LEVEL = 1  # small details (cracks, tufts, stones) are drawn up to 8 cm/px
SURFACE_ORDER = ("dirt", "gravel", "paving", "concrete", "asphalt")  # later surfaces win at junctions
SHADOW_LUT = np.clip(np.arange(256) * 0.52, 0, 255).astype(np.uint8)
LIT_LUT = np.clip(np.arange(256) * 1.35 + 12, 0, 255).astype(np.uint8)


@dataclass(frozen=True)
class TileFrame:
    """Where a tile lies: its north-west corner [m], metres per pixel, global pixel origin."""

    level: int
    tx: int
    ty: int

    @property
    def gsd_m(self) -> float:
        return BASE_GSD_M * (1 << self.level)

    @property
    def size_m(self) -> float:
        return TILE_PX * self.gsd_m

    @property
    def x0_m(self) -> float:
        return self.tx * self.size_m

    @property
    def y1_m(self) -> float:
        return (self.ty + 1) * self.size_m

    @property
    def bounds_m(self) -> tuple[float, float, float, float]:
        return self.x0_m, self.y1_m - self.size_m, self.x0_m + self.size_m, self.y1_m

    def px(self, points_m: np.ndarray) -> np.ndarray:
        """Float pixel coordinates (N, 2) of world points (N, 2) [m]."""
        g = self.gsd_m
        return (np.asarray(points_m, float) - (self.x0_m, self.y1_m)) * (1.0 / g, -1.0 / g) - 0.5

    def fixed(self, points_m: np.ndarray) -> np.ndarray:
        """Fixed-point int32 pixel coordinates for cv2 drawing with ``shift=SHIFT``."""
        return np.round(self.px(points_m) * (1 << SHIFT)).astype(np.int32)

    def thickness(self, width_m: float) -> int:
        return max(1, int(round(width_m / self.gsd_m)))


def _overlaps(box, bounds, margin: float = 0.0) -> bool:
    return not (box[2] < bounds[0] - margin or box[0] > bounds[2] + margin
                or box[3] < bounds[1] - margin or box[1] > bounds[3] + margin)


class TileDrawer:
    """Draws tiles of one procedural world (network + ground cover + seed)."""

    def __init__(self, network: RoadNetwork, cover: GroundCover, seed: int):
        self.network, self.cover, self.seed = network, cover, seed
        self.road_boxes = []
        for road in network.roads:
            reach = road.width_m / 2 + road.sidewalk_m + KERB_M
            lo, hi = road.points_m.min(0) - reach, road.points_m.max(0) + reach
            self.road_boxes.append((lo[0], lo[1], hi[0], hi[1]))
        self.markings = [m for road in network.roads for m in paint.road_markings(network, road)]
        boxes = [(*m.points_m.min(0), *m.points_m.max(0)) for m in self.markings]
        self.marking_index = Buckets(np.array(boxes).reshape(-1, 4))

    def draw(self, level: int, tx: int, ty: int) -> np.ndarray:
        """The tile (TILE_PX, TILE_PX, 3) uint8 BGR at ``level`` and index ``(tx, ty)``."""
        f = TileFrame(level, tx, ty)
        tile = self._texture("grass", f)
        self._paste(tile, self._texture("meadow", f), self._raster_mask(self.cover.raster.meadow_mask, f))
        self._fields(tile, f)
        self._lots(tile, f)
        self._roads(tile, f)
        self._cars(tile, f)
        self._shadows(tile, f)
        self._roofs(tile, f)
        self._trees(tile, f)
        return tile

    # --- helpers --------------------------------------------------------------------
    def _texture(self, name: str, f: TileFrame) -> np.ndarray:
        tex = texture_window(name, f.level, f.tx * TILE_PX, -(f.ty + 1) * TILE_PX, TILE_PX, TILE_PX)
        if f.level <= DETAIL_MAX_LEVEL:
            _DETAILS.get(name, _no_details)(self, tex, f)
        return tex

    @staticmethod
    def _paste(tile: np.ndarray, layer: np.ndarray, mask: np.ndarray) -> None:
        cv2.copyTo(layer, mask, tile)

    def _raster_mask(self, raster: np.ndarray, f: TileFrame) -> np.ndarray:
        """A land-raster mask resampled (bilinear, thresholded) onto the tile's pixels."""
        r = self.cover.raster
        scale = f.gsd_m / r.cell_m
        ox = (f.x0_m - r.x0_m) / r.cell_m + 0.5 * scale - 0.5
        oy = (r.y1_m - f.y1_m) / r.cell_m + 0.5 * scale - 0.5
        m = np.array([[scale, 0.0, ox], [0.0, scale, oy]])
        warped = cv2.warpAffine(raster, m, (TILE_PX, TILE_PX), flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
                                borderMode=cv2.BORDER_REPLICATE)
        return cv2.compare(warped, 127, cv2.CMP_GT)

    def _scatter(self, f: TileFrame, code: int, per_m2: float, cell_m: float = 32.0, reach_m: float = 2.0,
                 columns: int = 4):
        """World-anchored random points near the tile: (x, y) (N, 2) [m] and uniforms (N, columns)."""
        x0, y0, x1, y1 = f.bounds_m
        pts, extra = [], []
        for cx in range(math.floor((x0 - reach_m) / cell_m), math.floor((x1 + reach_m) / cell_m) + 1):
            for cy in range(math.floor((y0 - reach_m) / cell_m), math.floor((y1 + reach_m) / cell_m) + 1):
                rng = np.random.default_rng([self.seed, code, cx & 0xFFFFFFFF, cy & 0xFFFFFFFF])
                n = rng.poisson(per_m2 * cell_m * cell_m)
                u = rng.random((n, columns + 2))
                pts.append(np.column_stack([(cx + u[:, 0]) * cell_m, (cy + u[:, 1]) * cell_m]))
                extra.append(u[:, 2:])
        return np.concatenate(pts), np.concatenate(extra)

    # --- layers ---------------------------------------------------------------------
    def _fields(self, tile: np.ndarray, f: TileFrame) -> None:
        c = self.cover
        ids = c.index["fields"].query(*f.bounds_m)
        if len(ids) == 0:
            return
        allowed = self._raster_mask(c.raster.field_mask, f)
        for k in ids:
            mask = np.zeros((TILE_PX, TILE_PX), np.uint8)
            cv2.fillConvexPoly(mask, f.fixed(c.fields[k]), 255, cv2.LINE_8, SHIFT)
            cv2.bitwise_and(mask, allowed, mask)
            crop = CROPS[c.field_crop[k]]
            layer = self._texture(crop, f)
            self._rows(layer, f, c.fields[k], c.field_row_angle[k], c.field_row_spacing_m[k], MATERIALS[crop][0])
            self._paste(tile, layer, mask)

    def _rows(self, layer, f: TileFrame, poly, angle: float, spacing: float, colour) -> None:
        """Crop rows: dark lines every ``spacing`` metres along ``angle``, anchored to the parcel."""
        if spacing / f.gsd_m < 2.0:
            return
        d = np.array([math.cos(angle), math.sin(angle)])
        n = np.array([-d[1], d[0]])
        rel = poly - poly[0]
        along, across = rel @ d, rel @ n
        dark = tuple(int(v * 0.7) for v in colour)
        width = f.thickness(spacing * 0.35)
        offsets = np.arange(across.min(), across.max(), spacing)
        a = poly[0] + along.min() * d + offsets[:, None] * n
        b = poly[0] + along.max() * d + offsets[:, None] * n
        lines = np.stack([f.fixed(a), f.fixed(b)], axis=1)
        cv2.polylines(layer, list(lines), False, dark, width, cv2.LINE_8, SHIFT)

    def _lots(self, tile: np.ndarray, f: TileFrame) -> None:
        c = self.cover
        ids = c.index["lots"].query(*f.bounds_m)
        if len(ids) == 0:
            return
        mask = np.zeros((TILE_PX, TILE_PX), np.uint8)
        for k in ids:
            cv2.fillConvexPoly(mask, f.fixed(c.lots[k]), 255, cv2.LINE_8, SHIFT)
        self._paste(tile, self._texture("asphalt_old", f), mask)
        for k in ids:
            lot = c.lots[k]
            along, across = lot[1] - lot[0], lot[3] - lot[0]
            length, depth = np.linalg.norm(along), np.linalg.norm(across)
            ua, uc = along / length, across / depth
            stalls = int((length - 1.0) // 2.5)
            lines = []
            for row0, row1 in ((0.3, 5.0), (depth - 5.0, depth - 0.3)):
                for s in range(stalls + 1):
                    p = lot[0] + ua * (0.5 + 2.5 * s)
                    lines.append(np.array([p + uc * row0, p + uc * row1]))
            cv2.polylines(tile, [f.fixed(line) for line in lines], False, paint.WHITE, f.thickness(0.12),
                          cv2.LINE_AA, SHIFT)

    def _roads(self, tile: np.ndarray, f: TileFrame) -> None:
        bounds = f.bounds_m
        roads = [r for r, box in zip(self.network.roads, self.road_boxes) if _overlaps(box, bounds)]
        if not roads:
            return
        layers = [("sidewalk", [r for r in roads if r.sidewalk_m > 0], lambda r: r.width_m + 2 * (r.sidewalk_m + KERB_M)),
                  ("kerb", [r for r in roads if r.kerb], lambda r: r.width_m + 2 * KERB_M)]
        layers += [(s, [r for r in roads if r.surface == s], lambda r: r.width_m) for s in SURFACE_ORDER]
        for material, members, width in layers:
            if not members:
                continue
            mask = np.zeros((TILE_PX, TILE_PX), np.uint8)
            for r in members:
                cv2.polylines(mask, [f.fixed(r.points_m)], False, 255, f.thickness(width(r)), cv2.LINE_8, SHIFT)
            self._paste(tile, self._texture("asphalt" if material == "asphalt" else material, f), mask)
        self._markings(tile, f)

    def _markings(self, tile: np.ndarray, f: TileFrame) -> None:
        ids = self.marking_index.query(*f.bounds_m)
        if len(ids) == 0:
            return
        lines, polys = {}, {}
        for k in ids:
            m = self.markings[k]
            if m.filled:
                polys.setdefault(m.colour, []).append(f.fixed(m.points_m))
            else:
                lines.setdefault((m.width_m, m.colour), []).append(f.fixed(m.points_m))
        for (width, colour), group in lines.items():
            # lines thinner than a pixel are drawn one pixel wide at their average brightness
            cover = min(1.0, width / f.gsd_m)
            base = np.array(MATERIALS["asphalt" if colour == paint.WHITE else "concrete"][0], float)
            shade = tuple(float(v) for v in base + (np.array(colour) - base) * cover)
            cv2.polylines(tile, group, False, shade, f.thickness(width), cv2.LINE_AA, SHIFT)
        for colour, group in polys.items():
            cv2.fillPoly(tile, group, colour, cv2.LINE_AA, SHIFT)

    def _cars(self, tile: np.ndarray, f: TileFrame) -> None:
        c = self.cover
        ids = c.index["cars"].query(*f.bounds_m)
        for k in ids:
            x, y, heading, length, width = c.cars[k]
            colour = CAR_COLOURS[c.car_colour[k]]
            body = rectangle((x, y), heading, length, width)
            cv2.fillConvexPoly(tile, f.fixed(body), colour, cv2.LINE_AA, SHIFT)
            if f.gsd_m > 0.3:
                continue
            d = np.array([math.cos(heading), math.sin(heading)])
            glass = (40, 38, 36)
            for centre, size in (((x, y) + d * 0.55, 0.7), ((x, y) - d * 1.25, 0.45)):
                cv2.fillConvexPoly(tile, f.fixed(rectangle(centre, heading, size, width * 0.8)), glass,
                                   cv2.LINE_AA, SHIFT)
            roof = tuple(min(255, int(v * 1.1) + 10) for v in colour)
            cv2.fillConvexPoly(tile, f.fixed(rectangle((x, y) - d * 0.35, heading, 1.1, width * 0.75)), roof,
                               cv2.LINE_AA, SHIFT)

    def _shadows(self, tile: np.ndarray, f: TileFrame) -> None:
        c = self.cover
        bounds = f.bounds_m
        mask = np.zeros((TILE_PX, TILE_PX), np.uint8)
        for k in c.index["buildings"].query(*bounds):
            poly = c.buildings[k]
            hull = cv2.convexHull(np.vstack([poly, poly + SUN_SHADOW_PER_M * c.building_height_m[k]]).astype(np.float32))
            cv2.fillConvexPoly(mask, f.fixed(hull.reshape(-1, 2).astype(float)), 255, cv2.LINE_8, SHIFT)
        trees = c.trees[c.index["trees"].query(*bounds)]
        if len(trees):
            draw_blobs(mask, f, trees[:, :2] + SUN_SHADOW_PER_M * trees[:, 3:4] * 0.6, 2 * trees[:, 2], 255)
        for k in c.index["cars"].query(*bounds):
            x, y, heading, length, width = c.cars[k]
            shadow = rectangle(np.array([x, y]) + SUN_SHADOW_PER_M * 1.4, heading, length, width)
            cv2.fillConvexPoly(mask, f.fixed(shadow), 255, cv2.LINE_8, SHIFT)
        if mask.any():
            self._paste(tile, cv2.LUT(tile, SHADOW_LUT), mask)

    def _roofs(self, tile: np.ndarray, f: TileFrame) -> None:
        c = self.cover
        ids = c.index["buildings"].query(*f.bounds_m)
        flat = [k for k in ids if c.building_roof[k] == 0]
        if flat:
            mask = np.zeros((TILE_PX, TILE_PX), np.uint8)
            for k in flat:
                cv2.fillConvexPoly(mask, f.fixed(c.buildings[k]), 255, cv2.LINE_8, SHIFT)
            self._paste(tile, self._texture("roof_flat", f), mask)
            for k in flat:
                colour = tuple(int(v) for v in ROOF_COLOURS[c.building_colour[k]])
                cv2.polylines(tile, [f.fixed(c.buildings[k])], True, colour, f.thickness(0.4), cv2.LINE_AA, SHIFT)
        for k in ids:
            if c.building_roof[k] == 1:
                self._gable(tile, f, c.buildings[k], ROOF_COLOURS[c.building_colour[k]])

    def _gable(self, tile: np.ndarray, f: TileFrame, poly: np.ndarray, colour) -> None:
        """Two roof planes split along the ridge (parallel to the first edge), sunlit side brighter."""
        ridge_a, ridge_b = (poly[0] + poly[3]) / 2, (poly[1] + poly[2]) / 2
        halves = (np.array([poly[0], poly[1], ridge_b, ridge_a]), np.array([ridge_a, ridge_b, poly[2], poly[3]]))
        across = poly[3] - poly[0]
        sunlit_first = float(across @ SUN_SHADOW_PER_M) > 0  # the half facing away from the shadow is lit
        for k, half in enumerate(halves):
            gain = 1.18 if (k == 0) == sunlit_first else 0.78
            shade = tuple(min(255, int(v * gain)) for v in colour)
            cv2.fillConvexPoly(tile, f.fixed(half), shade, cv2.LINE_AA, SHIFT)
            if f.gsd_m <= 0.16:
                depth = np.linalg.norm(across) / 2
                rows = np.arange(0.35, depth, 0.35)
                u = (half[3] - half[0]) / depth
                dark = tuple(int(v * 0.8) for v in shade)
                lines = [f.fixed(np.array([half[0] + u * t, half[1] + u * t])) for t in rows]
                cv2.polylines(tile, lines, False, dark, 1, cv2.LINE_AA, SHIFT)
        cv2.line(tile, tuple(int(v) for v in f.fixed(ridge_a[None])[0]), tuple(int(v) for v in f.fixed(ridge_b[None])[0]),
                 tuple(int(v * 0.6) for v in colour), f.thickness(0.25), cv2.LINE_AA, SHIFT)

    def _trees(self, tile: np.ndarray, f: TileFrame) -> None:
        c = self.cover
        trees = c.trees[c.index["trees"].query(*f.bounds_m)]
        if len(trees) == 0:
            return
        mask = np.zeros((TILE_PX, TILE_PX), np.uint8)
        draw_blobs(mask, f, trees[:, :2], 2 * trees[:, 2], 255)
        foliage = self._texture("foliage", f)
        self._paste(tile, foliage, mask)
        # the sunlit side of each crown: a brighter, smaller disc of the same foliage
        lit = np.zeros((TILE_PX, TILE_PX), np.uint8)
        towards_sun = -SUN_SHADOW_PER_M / np.linalg.norm(SUN_SHADOW_PER_M)
        draw_blobs(lit, f, trees[:, :2] + towards_sun * trees[:, 2:3] * 0.3, 1.3 * trees[:, 2], 255)
        self._paste(tile, cv2.LUT(foliage, LIT_LUT), lit)


def _no_details(drawer: TileDrawer, tex: np.ndarray, f: TileFrame) -> None:
    return None


def draw_blobs(img: np.ndarray, f: TileFrame, centres_m: np.ndarray, diameter_m: np.ndarray, colour,
               stretch_m: np.ndarray | None = None, angle: np.ndarray | None = None) -> None:
    """Round blobs (capsules when stretched) in few cv2 calls: one per pixel thickness.

    ``centres_m`` (N, 2), ``diameter_m`` (N,); a capsule is ``stretch_m`` long along ``angle`` [rad].
    """
    if len(centres_m) == 0:
        return
    if stretch_m is None:
        ends = (centres_m, centres_m)
    else:
        half = (stretch_m / 2)[:, None] * np.column_stack([np.cos(angle), np.sin(angle)])
        ends = (centres_m - half, centres_m + half)
    segments = np.stack([f.fixed(ends[0]), f.fixed(ends[1])], axis=1)
    thickness = np.maximum(1, np.round(diameter_m / f.gsd_m)).astype(int)
    for t in np.unique(thickness):
        cv2.polylines(img, list(segments[thickness == t]), False, colour, int(t), cv2.LINE_AA, SHIFT)


def _grass_details(drawer: TileDrawer, tex: np.ndarray, f: TileFrame) -> None:
    """Dark and light tufts, bare spots and a few flowers."""
    pts, u = drawer._scatter(f, 1, 0.12)
    size = 0.15 + 0.35 * u[:, 0]
    kinds = (((40, 95, 55), 0.0, 0.5), ((110, 170, 120), 0.5, 0.8), ((90, 130, 150), 0.8, 0.96))
    for colour, lo, hi in kinds:
        sel = (u[:, 1] >= lo) & (u[:, 1] < hi)
        draw_blobs(tex, f, pts[sel], size[sel] * 0.6, colour, size[sel] * u[sel, 2], u[sel, 3] * math.pi)
    flowers = u[:, 1] >= 0.96
    for colour, pick in (((230, 230, 240), u[:, 2] < 0.5), ((60, 200, 230), u[:, 2] >= 0.5)):
        sel = flowers & pick
        draw_blobs(tex, f, pts[sel], np.full(int(sel.sum()), 0.08), colour)


def _pavement_details(drawer: TileDrawer, tex: np.ndarray, f: TileFrame, code: int, colours) -> None:
    """Cracks (short random walks), repaired patches and stains; ``colours``: (crack, patch, stain) BGR."""
    crack_bgr, patch_bgr, stain_bgr = colours
    pts, u = drawer._scatter(f, code, 0.03, reach_m=3.0, columns=14)
    crack = u[:, 0] < 0.7
    if crack.any():
        heading = u[crack, 1:2] * 2 * math.pi
        steps = (u[crack, 4:14].reshape(-1, 5, 2) - 0.5) * 0.7
        steps += 0.3 * np.stack([np.cos(heading), np.sin(heading)], -1)
        walks = pts[crack][:, None, :] + np.concatenate([np.zeros((crack.sum(), 1, 2)), np.cumsum(steps, axis=1)], axis=1)
        fixed = f.fixed(walks.reshape(-1, 2)).reshape(-1, 6, 2)
        cv2.polylines(tex, list(fixed), False, crack_bgr, f.thickness(0.03), cv2.LINE_AA, SHIFT)
    patch = (u[:, 0] >= 0.7) & (u[:, 0] < 0.85)
    if patch.any():
        polys = [f.fixed(rectangle(p, a * math.pi, 0.6 + 2.0 * b, 0.5 + 1.2 * c))
                 for p, (a, b, c) in zip(pts[patch], u[patch, 1:4])]
        cv2.fillPoly(tex, polys, patch_bgr, cv2.LINE_AA, SHIFT)
    stain = u[:, 0] >= 0.85
    draw_blobs(tex, f, pts[stain], 0.3 + 0.5 * u[stain, 1], stain_bgr, 0.4 * u[stain, 2], u[stain, 3] * math.pi)


def _stone_details(drawer: TileDrawer, tex: np.ndarray, f: TileFrame, code: int, per_m2: float) -> None:
    """Loose stones of three greys."""
    pts, u = drawer._scatter(f, code, per_m2)
    size = 0.06 + 0.14 * u[:, 0]
    for k, grey in enumerate((95, 150, 205)):
        sel = (u[:, 1] * 3).astype(int) == k
        draw_blobs(tex, f, pts[sel], size[sel], (grey, grey + 4, grey + 8), size[sel] * u[sel, 2], u[sel, 3] * math.pi)


_DETAILS = {
    "grass": _grass_details,
    "meadow": _grass_details,
    "asphalt": lambda d, t, f: _pavement_details(d, t, f, 2, ((52, 54, 56), (64, 66, 69), (60, 62, 64))),
    "asphalt_old": lambda d, t, f: _pavement_details(d, t, f, 5, ((60, 62, 64), (78, 80, 83), (70, 72, 74))),
    "concrete": lambda d, t, f: _pavement_details(d, t, f, 6, ((120, 123, 125), (152, 156, 158), (140, 143, 146))),
    "gravel": lambda d, t, f: _stone_details(d, t, f, 3, 0.25),
    "dirt": lambda d, t, f: _stone_details(d, t, f, 4, 0.08),
}
