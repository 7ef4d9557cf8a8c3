"""What stands between the roads: fields, trees, buildings, parking lots and cars.

:func:`build_ground_cover` places everything once per world, deterministically from
the world seed and the road network, on a coarse land raster (``raster_m`` per cell)
that knows the distance to the nearest road edge. Objects are plain arrays in world
metres; :class:`Buckets` finds the ones near a tile. Drawing is in
:mod:`uavpatrol.sim.tiles`. Pure numpy + cv2 (no I/O).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import cv2
import numpy as np

from uavpatrol.sim.roads import RoadNetwork

SUN_SHADOW_PER_M = np.array([0.55, 0.35])  # [m of shadow offset per m of height] (x, y): sun in the south-west
CROPS = ("crop_green", "crop_yellow", "soil", "meadow")
ROOF_COLOURS = ((58, 72, 150), (70, 70, 78), (60, 92, 128), (150, 150, 146), (96, 110, 120))  # BGR
CAR_COLOURS = ((30, 30, 30), (230, 230, 232), (160, 160, 165), (40, 40, 170), (150, 70, 30), (40, 110, 40),
               (30, 170, 220), (120, 120, 120))


@dataclass(frozen=True)
class LandRaster:
    """Coarse raster over the ground-cover extent; row 0 is the north edge ``y1_m``."""

    x0_m: float
    y1_m: float
    cell_m: float
    road_distance_m: np.ndarray
    """(H, W) float32 distance [m] from each cell centre to the nearest road edge (sidewalks included)."""
    field_mask: np.ndarray
    """(H, W) uint8 score, > 127 where fields may lie; smooth, so bilinear resampling gives smooth edges."""
    meadow_mask: np.ndarray
    """(H, W) uint8 score, > 127 where the grass is the paler meadow kind; smooth like ``field_mask``."""
    urban: np.ndarray
    """(H, W) float32 in about [-1, 1]: > 0.1 is built-up land."""
    rural: np.ndarray
    """(H, W) float32 in about [-1, 1]: < -0.55 is forest, < -0.35 copses (outside fields)."""

    def sample(self, raster: np.ndarray, xy: np.ndarray) -> np.ndarray:
        """Nearest-cell values of ``raster`` at points (N, 2) [m]; cells outside clamp to the edge."""
        c = np.clip(((xy[:, 0] - self.x0_m) / self.cell_m).astype(int), 0, raster.shape[1] - 1)
        r = np.clip(((self.y1_m - xy[:, 1]) / self.cell_m).astype(int), 0, raster.shape[0] - 1)
        return raster[r, c]


class Buckets:
    """Grid index of axis-aligned boxes: which objects may touch a query rectangle."""

    def __init__(self, boxes: np.ndarray, cell_m: float = 64.0):
        """``boxes`` (N, 4): xmin, ymin, xmax, ymax [m]."""
        self.cell_m = cell_m
        self.cells: dict[tuple[int, int], list[int]] = {}
        for k, (x0, y0, x1, y1) in enumerate(np.asarray(boxes, float).reshape(-1, 4)):
            for cx in range(math.floor(x0 / cell_m), math.floor(x1 / cell_m) + 1):
                for cy in range(math.floor(y0 / cell_m), math.floor(y1 / cell_m) + 1):
                    self.cells.setdefault((cx, cy), []).append(k)

    def query(self, xmin: float, ymin: float, xmax: float, ymax: float) -> np.ndarray:
        """Sorted indices of the boxes in cells overlapping the rectangle."""
        found: set[int] = set()
        c = self.cell_m
        for cx in range(math.floor(xmin / c), math.floor(xmax / c) + 1):
            for cy in range(math.floor(ymin / c), math.floor(ymax / c) + 1):
                found.update(self.cells.get((cx, cy), ()))
        return np.array(sorted(found), int)


@dataclass
class GroundCover:
    """Everything placed on the ground of one world (world metres, headings CCW from east)."""

    raster: LandRaster
    trees: np.ndarray
    """(N, 4): x, y, crown radius [m], height [m]."""
    buildings: np.ndarray
    """(N, 4, 2) footprint corners [m], counter-clockwise."""
    building_height_m: np.ndarray
    building_roof: np.ndarray
    """(N,) int: 0 flat roof, 1 gable roof (ridge along the first edge)."""
    building_colour: np.ndarray
    lots: np.ndarray
    """(N, 4, 2) parking-lot corners [m]; the first edge runs along the stall rows."""
    cars: np.ndarray
    """(N, 5): x, y, heading [rad], length [m], width [m]."""
    car_colour: np.ndarray
    fields: np.ndarray
    """(N, 4, 2) field parcel corners [m]."""
    field_crop: np.ndarray
    """(N,) index into CROPS."""
    field_row_angle: np.ndarray
    field_row_spacing_m: np.ndarray
    index: dict[str, Buckets] = field(default_factory=dict)

    def __post_init__(self):
        shadow = np.abs(SUN_SHADOW_PER_M).max()
        self.index = {
            "trees": Buckets(_circle_boxes(self.trees, shadow)),
            "buildings": Buckets(_poly_boxes(self.buildings, self.building_height_m * shadow)),
            "lots": Buckets(_poly_boxes(self.lots, np.zeros(len(self.lots)))),
            "cars": Buckets(_circle_boxes(np.column_stack([self.cars[:, :2], self.cars[:, 3] / 2, np.ones(len(self.cars))]), 1.0)),
            "fields": Buckets(_poly_boxes(self.fields, np.zeros(len(self.fields)))),
        }

    def counts(self) -> dict[str, int]:
        return {"trees": len(self.trees), "buildings": len(self.buildings), "parking_lots": len(self.lots),
                "cars": len(self.cars), "fields": len(self.fields)}


def _circle_boxes(circles: np.ndarray, shadow: float) -> np.ndarray:
    if len(circles) == 0:
        return np.zeros((0, 4))
    reach = circles[:, 2] + circles[:, 3] * shadow
    return np.column_stack([circles[:, 0] - reach, circles[:, 1] - reach, circles[:, 0] + reach, circles[:, 1] + reach])


def _poly_boxes(polys: np.ndarray, reach: np.ndarray) -> np.ndarray:
    if len(polys) == 0:
        return np.zeros((0, 4))
    lo, hi = polys.min(axis=1), polys.max(axis=1)
    return np.column_stack([lo - reach[:, None], hi + reach[:, None]])


def _smooth_noise(rng: np.random.Generator, shape: tuple[int, int], cells_per_wave: float) -> np.ndarray:
    """Smooth noise in about [-1, 1] over a raster ``shape``, features of ``cells_per_wave`` cells."""
    coarse = (max(2, int(shape[0] / cells_per_wave) + 2), max(2, int(shape[1] / cells_per_wave) + 2))
    grid = rng.uniform(-1.0, 1.0, coarse).astype(np.float32)
    return cv2.resize(grid, (shape[1], shape[0]), interpolation=cv2.INTER_CUBIC)


def rectangle(centre, heading: float, length: float, width: float) -> np.ndarray:
    """Corners (4, 2) of a rectangle, counter-clockwise, first edge along ``heading``."""
    c, s = math.cos(heading), math.sin(heading)
    along, across = np.array([c, s]) * length / 2, np.array([-s, c]) * width / 2
    centre = np.asarray(centre, float)
    return np.array([centre - along - across, centre + along - across, centre + along + across, centre - along + across])


def _land_raster(network: RoadNetwork, extent, rng: np.random.Generator, cell_m: float) -> LandRaster:
    xmin, ymin, xmax, ymax = extent
    w, h = int(math.ceil((xmax - xmin) / cell_m)), int(math.ceil((ymax - ymin) / cell_m))
    roads = np.full((h, w), 255, np.uint8)
    for road in network.roads:
        px = np.column_stack([(road.points_m[:, 0] - xmin) / cell_m - 0.5, (ymax - road.points_m[:, 1]) / cell_m - 0.5])
        thick = max(1, int(round((road.width_m + 2 * road.sidewalk_m + 0.6) / cell_m)))
        cv2.polylines(roads, [np.round(px * 8).astype(np.int32)], False, 0, thick, cv2.LINE_8, shift=3)
    distance = cv2.distanceTransform(roads, cv2.DIST_L2, 5).astype(np.float32) * cell_m
    urban = _smooth_noise(rng, (h, w), 300.0 / cell_m)
    rural = _smooth_noise(rng, (h, w), 200.0 / cell_m)
    field_score = np.minimum(np.minimum((0.05 - urban) * 8.0, (rural + 0.25) * 8.0), (distance - 5.0) / 2.0)
    meadow_score = (_smooth_noise(rng, (h, w), 60.0 / cell_m) - 0.2) * 4.0
    fields, meadow = (np.clip(128.0 + 127.0 * score, 0, 255).astype(np.uint8) for score in (field_score, meadow_score))
    return LandRaster(xmin, ymax, cell_m, distance, fields, meadow, urban, rural)


def build_ground_cover(network: RoadNetwork, seed: int, margin_m: float = 150.0) -> GroundCover:
    """Place fields, trees, buildings, parking lots and cars around ``network``; deterministic per seed."""
    rng = np.random.default_rng(np.random.SeedSequence([seed, 0xC0FE]))
    bx0, by0, bx1, by1 = network.bounds_m
    extent = (bx0 - margin_m, by0 - margin_m, bx1 + margin_m, by1 + margin_m)
    cell_m = max(1.0, max(extent[2] - extent[0], extent[3] - extent[1]) / 4000.0)
    raster = _land_raster(network, extent, rng, cell_m)
    occupied = np.zeros(raster.road_distance_m.shape, np.uint8)
    buildings, heights, roofs, colours, lots, cars, car_colours = _place_built(network, raster, rng, occupied)
    fields, crops, angles, spacing = _place_fields(raster, rng, extent)
    trees = _place_trees(network, raster, rng, occupied, extent)
    return GroundCover(
        raster=raster, trees=trees, buildings=buildings, building_height_m=heights, building_roof=roofs,
        building_colour=colours, lots=lots, cars=cars, car_colour=car_colours, fields=fields, field_crop=crops,
        field_row_angle=angles, field_row_spacing_m=spacing,
    )


def _to_raster_px(raster: LandRaster, pts: np.ndarray) -> np.ndarray:
    return np.round(np.column_stack([(pts[:, 0] - raster.x0_m) / raster.cell_m - 0.5,
                                     (raster.y1_m - pts[:, 1]) / raster.cell_m - 0.5]) * 8).astype(np.int32)


def _free(raster: LandRaster, occupied: np.ndarray, poly: np.ndarray, clearance_m: float) -> bool:
    """Whether a polygon keeps ``clearance_m`` from roads and overlaps nothing placed yet."""
    samples = np.concatenate([poly, (poly + np.roll(poly, -1, axis=0)) / 2, poly.mean(0, keepdims=True)])
    if np.any(raster.sample(raster.road_distance_m, samples) < clearance_m):
        return False
    px = _to_raster_px(raster, poly)
    lo = np.maximum(px.min(0) // 8 - 1, 0)
    hi = np.minimum(px.max(0) // 8 + 2, occupied.shape[::-1])
    if np.any(hi <= lo):
        return False
    window = np.zeros((hi[1] - lo[1], hi[0] - lo[0]), np.uint8)
    cv2.fillConvexPoly(window, px - lo * 8, 255, cv2.LINE_8, shift=3)
    return not np.any(occupied[lo[1]:hi[1], lo[0]:hi[0]][window > 0])


def _occupy(raster: LandRaster, occupied: np.ndarray, poly: np.ndarray, grow_m: float) -> None:
    centre = poly.mean(0)
    grown = centre + (poly - centre) * (1 + grow_m / max(np.linalg.norm(poly - centre, axis=1).min(), 1e-6))
    cv2.fillConvexPoly(occupied, _to_raster_px(raster, grown), 255, cv2.LINE_8, shift=3)


def _place_built(network: RoadNetwork, raster: LandRaster, rng: np.random.Generator, occupied: np.ndarray):
    """Buildings and parking lots in urban areas, facing the nearest road."""
    dist = raster.road_distance_m
    gy, gx = np.gradient(dist)  # gradient points away from the roads (raster rows run south)
    urban = raster.urban
    x0, y1, cell = raster.x0_m, raster.y1_m, raster.cell_m
    h, w = dist.shape
    spacing = 26.0
    xs = np.arange(x0 + spacing / 2, x0 + w * cell, spacing)
    ys = np.arange(y1 - spacing / 2, y1 - h * cell, -spacing)
    cand = np.stack(np.meshgrid(xs, ys), -1).reshape(-1, 2)
    cand += rng.uniform(-6.0, 6.0, cand.shape)
    keep = (raster.sample(urban, cand) > 0.1) & (raster.sample(dist, cand) < 45.0)
    cand = cand[keep]
    buildings, heights, roofs, colours, lots, cars, car_colours = [], [], [], [], [], [], []
    for p in cand:
        u = rng.random(6)
        g = np.array([raster.sample(gx, p[None])[0], -raster.sample(gy, p[None])[0]])
        norm = np.linalg.norm(g)
        if norm < 1e-3:
            continue
        away = g / norm
        facing = math.atan2(away[1], away[0]) + math.pi / 2  # along the road
        d = raster.sample(dist, p[None])[0]
        if u[0] < 0.12:
            length, depth = 18.0 + 14.0 * u[1], 15.0 + 8.0 * u[2]
            centre = p + (2.0 + depth / 2 - d) * away
            poly = rectangle(centre, facing, length, depth)
            if _free(raster, occupied, poly, 1.0):
                _occupy(raster, occupied, poly, 1.0)
                lots.append(poly)
                _park_cars(poly, facing, rng, cars, car_colours)
            continue
        length, depth = 8.0 + 12.0 * u[1], 8.0 + 8.0 * u[2]
        centre = p + (3.0 + 6.0 * u[3] + depth / 2 - d) * away
        poly = rectangle(centre, facing, length, depth)
        if _free(raster, occupied, poly, 2.5):
            _occupy(raster, occupied, poly, 2.0)
            buildings.append(poly)
            gable = u[4] < 0.6 and depth < 13.0
            heights.append(5.0 + 3.0 * u[5] if gable else 4.0 + 14.0 * u[5])
            roofs.append(1 if gable else 0)
            colours.append(int(rng.integers(len(ROOF_COLOURS))))
    return (np.array(buildings).reshape(-1, 4, 2), np.array(heights, float), np.array(roofs, int),
            np.array(colours, int), np.array(lots).reshape(-1, 4, 2), np.array(cars, float).reshape(-1, 5),
            np.array(car_colours, int))


def _park_cars(lot: np.ndarray, heading: float, rng: np.random.Generator, cars: list, colours: list) -> None:
    """Cars in the lot's two stall rows (2.5 m stalls, 5 m deep, cars nose-in)."""
    along = lot[1] - lot[0]
    across = lot[3] - lot[0]
    length, depth = np.linalg.norm(along), np.linalg.norm(across)
    ua, uc = along / length, across / depth
    stalls = int((length - 1.0) // 2.5)
    for row_frac in (2.5, depth - 2.5):
        for k in range(stalls):
            if rng.random() < 0.65:
                centre = lot[0] + ua * (0.5 + 2.5 * k + 1.25) + uc * row_frac
                cars.append((centre[0], centre[1], heading + math.pi / 2, 4.4, 1.8))
                colours.append(int(rng.integers(len(CAR_COLOURS))))


def _place_fields(raster: LandRaster, rng: np.random.Generator, extent):
    """Rectangular parcels on a slightly rotated grid where the land is rural."""
    xmin, ymin, xmax, ymax = extent
    theta = rng.uniform(-0.3, 0.3)
    c, s = math.cos(theta), math.sin(theta)
    span = max(xmax - xmin, ymax - ymin) * 0.75
    centre = np.array([(xmin + xmax) / 2, (ymin + ymax) / 2])
    parcels, crops, angles, spacing = [], [], [], []
    u = -span
    while u < span:
        du = rng.uniform(50.0, 130.0)
        v = -span
        while v < span:
            dv = rng.uniform(40.0, 110.0)
            local = np.array([(u + 1.0, v + 1.0), (u + du - 1.0, v + 1.0), (u + du - 1.0, v + dv - 1.0), (u + 1.0, v + dv - 1.0)])
            poly = centre + local @ np.array([[c, s], [-s, c]])
            inside = raster.sample(raster.field_mask, poly.mean(0, keepdims=True))[0] > 127
            if inside:
                parcels.append(poly)
                crops.append(int(rng.integers(len(CROPS))))
                angles.append(theta + (math.pi / 2 if rng.random() < 0.5 else 0.0))
                spacing.append(rng.uniform(0.6, 1.2))
            v += dv
        u += du
    return (np.array(parcels).reshape(-1, 4, 2), np.array(crops, int), np.array(angles, float), np.array(spacing, float))


def _place_trees(network: RoadNetwork, raster: LandRaster, rng: np.random.Generator, occupied: np.ndarray, extent):
    """Forest, copses, garden trees and avenues along some streets."""
    xmin, ymin, xmax, ymax = extent
    spacing = 5.0
    xs = np.arange(xmin + spacing / 2, xmax, spacing)
    ys = np.arange(ymin + spacing / 2, ymax, spacing)
    cand = np.stack(np.meshgrid(xs, ys), -1).reshape(-1, 2)
    cand += rng.uniform(-2.2, 2.2, cand.shape)
    urban = raster.sample(raster.urban, cand)
    rural = raster.sample(raster.rural, cand)
    in_field = raster.sample(raster.field_mask, cand) > 127
    p = np.where(urban > 0.1, 0.03, np.where(in_field, 0.0, np.where(rural < -0.55, 0.75, 0.02 + 0.5 * (rural < -0.35))))
    chosen = cand[rng.random(len(cand)) < p]
    radius = rng.uniform(1.5, 3.8, len(chosen))
    trees = [np.column_stack([chosen, radius, radius * rng.uniform(2.0, 3.2, len(chosen))])]
    for road in network.roads:
        if road.name not in ("arterial", "residential") or rng.random() > 0.35:
            continue
        step = rng.uniform(9.0, 13.0)
        arcs = np.arange(step / 2, road.length_m, step)
        pts = road.points_m
        cum = np.concatenate([[0.0], np.cumsum(road.segment_lengths_m)])
        px, py = np.interp(arcs, cum, pts[:, 0]), np.interp(arcs, cum, pts[:, 1])
        k = np.clip(np.searchsorted(cum, arcs) - 1, 0, len(pts) - 2)
        d = pts[k + 1] - pts[k]
        n = np.column_stack([-d[:, 1], d[:, 0]]) / np.maximum(np.linalg.norm(d, axis=1), 1e-9)[:, None]
        r = rng.uniform(2.0, 3.0)
        off = road.width_m / 2 + road.sidewalk_m + r + 0.8
        for side in (-1.0, 1.0):
            trees.append(np.column_stack([px + side * off * n[:, 0], py + side * off * n[:, 1],
                                          np.full(len(arcs), r), np.full(len(arcs), 2.6 * r)]))
    trees = np.concatenate(trees)
    clear = raster.sample(raster.road_distance_m, trees[:, :2]) > trees[:, 2] * 0.8 + 0.3
    free = raster.sample(occupied, trees[:, :2]) == 0
    return trees[clear & free]
