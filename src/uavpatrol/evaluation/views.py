"""Labelled test views rendered straight from a world's geometry: the real-imagery set and junction sets.

The views are what the network sees in flight: the band of the camera frame cut by
:func:`uavpatrol.data.preprocess.cut_flight_view` (bottom edge on the frame's centre row),
resized to 400x100. Walks of the simulator's navigator give places along the roads (and
into junctions and sharp bends: a share of the walks starts a few metres before one); every
``view_every_s`` a camera is put there at flight geometry: altitude and pitch drawn per
walk (40-100 m, 0-30 deg from nadir by default; the field of view too, if given a range), yaw off the walking
direction (or off the way the walker faced up to ``max_yaw_lag_s`` before) by up to
``max_yaw_error_deg`` and the band's bottom centre off the walker by up to
``max_offset_frac`` of the band's half width on the ground, both drawn per view. The
labels are exact, from the road centre lines: the walker's road at its point nearest to
the ground under the band's bottom centre, oriented along the walk, gives the direction
(its image direction there) and the translation (where its centre line crosses the
band's bottom row), as in :mod:`uavpatrol.geometry.conventions`. A view whose band reaches beyond the
ground's imagery is skipped.

The folder is a dataset folder that ``uavpatrol evaluate`` reads (``labels.csv`` +
``images/``); its extra columns give, for views whose ground point lies 0-20 m before a
junction, the junction's distance and degree and the directions of the branches visible
in the view (:mod:`uavpatrol.evaluation.branches`), for ``uavpatrol branch-recall``.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import math
from dataclasses import dataclass

import cv2
import numpy as np
from tqdm import tqdm

from uavpatrol.data.preprocess import cut_flight_view, resize_view
from uavpatrol.evaluation.branches import BEFORE_JUNCTION_M, junction_ahead, visible_branch_directions
from uavpatrol.fileio import atomic_output_dir, atomic_write_bytes, atomic_write_json, atomic_write_text
from uavpatrol.geometry.camera import CameraIntrinsics, CameraPose, ground_from_image, project_ground_points
from uavpatrol.geometry.conventions import direction_from_displacement, translation_label, wrap_angle_rad
from uavpatrol.geometry.homography import apply_homography
from uavpatrol.geometry.view import ViewRect, flight_view
from uavpatrol.sim.looks import Look, LookConfig
from uavpatrol.sim.navigator import Navigator, NavigatorConfig
from uavpatrol.sim.photometric import Photometric, PhotometricConfig
from uavpatrol.sim.render import render_frame
from uavpatrol.sim.roads import RoadNetwork

VIEW_COLUMNS = ("frame", "image", "direction", "translation", "road_width_frac", "walk", "altitude_m",
                "pitch_deg", "yaw_error_deg", "junction_m", "junction_degree", "branches")
"""labels.csv's columns; ``branches`` holds space-separated normalised directions."""
ROAD_LABEL_STEP_M = 1.0
"""The road's image direction is taken over this length of centre line [m]."""


@dataclass(frozen=True)
class ViewsConfig:
    """What to render. Altitudes [m], angles [deg; pitch from nadir], times [s], lengths [m]."""

    walks: int
    views_per_walk: int = 10
    view_every_s: float = 1.0
    walk_step_s: float = 1.0 / 30.0
    altitude_m: tuple[float, float] = (40.0, 100.0)
    pitch_deg: tuple[float, float] = (0.0, 30.0)
    max_yaw_error_deg: float = 25.0
    max_offset_frac: float = 0.45
    junction_share: float = 0.5
    """Share of the walks that start ``junction_lead_m`` before a junction."""
    junction_lead_m: tuple[float, float] = (2.0, 25.0)
    bend_share: float = 0.0
    """Share of the walks that start ``bend_lead_m`` before a sharp bend (L-corners; drawn after the junction
    share, so walks into junctions stay as they are)."""
    bend_lead_m: tuple[float, float] = (0.0, 8.0)
    straight_on: float = 0.0
    """Chance that the walker goes straight on at a junction where a road does (``NavigatorConfig.straight_on``)."""
    max_yaw_lag_s: float = 0.0
    """The camera faces the way the walker faced up to this long before the view (drawn per view): a drone's
    yaw lags the road, so at a corner its view shows the new road across while it still faces the old one."""
    width_px: int = 1920
    height_px: int = 1080
    hfov_deg: tuple[float, float] = (70.0, 70.0)
    """Horizontal field of view, drawn per walk (the focal length)."""
    camera_effects: bool = False
    """The simulator's exposure, noise, blur and compression (:mod:`uavpatrol.sim.photometric`), advanced
    from view to view."""
    look: LookConfig | None = None
    """Domain randomisation of each walk's look (:mod:`uavpatrol.sim.looks`); None: none."""
    seed: int = 0

    def __post_init__(self):
        if self.walks < 1 or self.views_per_walk < 1:
            raise ValueError(f"walks and views per walk must be >= 1, got {self.walks}, {self.views_per_walk}")
        if not (0 < self.altitude_m[0] <= self.altitude_m[1] and 0 <= self.pitch_deg[0] <= self.pitch_deg[1] <= 45):
            raise ValueError(f"altitudes {self.altitude_m} m and pitches {self.pitch_deg} deg must be ordered "
                             "ranges, altitudes positive, pitches in [0, 45]")
        shares = (self.junction_share, self.bend_share)
        if not (min(shares) >= 0.0 and sum(shares) <= 1.0 + 1e-9 and 0.0 <= self.max_offset_frac <= 1.0):
            raise ValueError(f"junction_share, bend_share and their sum and max_offset_frac must lie in [0, 1], got "
                             f"{self.junction_share}, {self.bend_share}, {self.max_offset_frac}")
        if not 1.0 < self.hfov_deg[0] <= self.hfov_deg[1] < 170.0:
            raise ValueError(f"hfov_deg must be an ordered range inside (1, 170), got {self.hfov_deg}")
        if not (self.view_every_s > 0 and 0 < self.walk_step_s <= self.view_every_s and self.max_yaw_error_deg >= 0
                and self.max_yaw_lag_s >= 0 and 0.0 <= self.straight_on <= 1.0):
            raise ValueError("view_every_s and walk_step_s must be positive (step <= view interval), "
                             "max_yaw_error_deg and max_yaw_lag_s >= 0, straight_on in [0, 1]")



@dataclass(frozen=True)
class ViewLabels:
    """The labels of one flight view and the ground point they describe."""

    direction: float
    translation: float
    road_width_frac: float
    ground_point_m: np.ndarray
    """Under the band's bottom centre."""


def nearest_on_polyline(points_m: np.ndarray, point_m) -> tuple[np.ndarray, float]:
    """The point of the polyline ``points_m`` (N, 2) [m] nearest to ``point_m`` and the heading there [rad]."""
    a, d = points_m[:-1], np.diff(points_m, axis=0)
    length2 = np.maximum(np.einsum("ij,ij->i", d, d), 1e-12)
    t = np.clip(np.einsum("ij,ij->i", np.asarray(point_m, float) - a, d) / length2, 0.0, 1.0)
    closest = a + t[:, None] * d
    k = int(np.argmin(np.sum((closest - point_m) ** 2, axis=1)))
    return closest[k], math.atan2(d[k, 1], d[k, 0])


def band_ground_point(intrinsics: CameraIntrinsics, pose: CameraPose, view: ViewRect) -> np.ndarray:
    """The ground point (x, y) [m] under the band ``view``'s bottom centre, seen from ``pose``. Pure."""
    bottom_centre = np.array([[(intrinsics.width_px - 1) / 2.0, view.bottom_row]], float)
    return apply_homography(ground_from_image(intrinsics, pose), bottom_centre)[0]


def flight_view_labels(roads: RoadNetwork, intrinsics: CameraIntrinsics, pose: CameraPose, view: ViewRect,
                       walker_position_m, walk_heading_rad: float, road_id: int | None = None) -> ViewLabels:
    """Labels of the flight band ``view`` from the walker's road (``road_id``, or the one nearest
    to the walker) at its point nearest to the ground under the band's bottom centre, oriented
    within 90 deg of ``walk_heading_rad``. Pure."""
    ground = band_ground_point(intrinsics, pose, view)
    road = roads.road(roads.nearest(walker_position_m).road_id if road_id is None else road_id)
    point, heading = nearest_on_polyline(road.points_m, ground)
    if abs(float(wrap_angle_rad(heading - walk_heading_rad))) > math.pi / 2:
        heading += math.pi
    along = np.array([math.cos(heading), math.sin(heading)])
    across = np.array([along[1], -along[0]]) * road.width_m / 2
    c, c_ahead, left, right = project_ground_points(
        intrinsics, pose, np.stack([point, point + ROAD_LABEL_STEP_M * along, point - across, point + across]))
    d = c_ahead - c
    return ViewLabels(float(direction_from_displacement(d[0], d[1])),
                      float(translation_label(c, c_ahead, view.bottom_row, intrinsics.width_px)),
                      float(np.linalg.norm(right - left) / intrinsics.width_px), ground)


def flight_pose(ground_point_m, yaw_rad: float, altitude_m: float, pitch_rad: float) -> CameraPose:
    """The camera pose whose optical axis meets the ground at ``ground_point_m`` [m]."""
    back = altitude_m * math.tan(pitch_rad)
    x, y = np.asarray(ground_point_m, float) - back * np.array([math.cos(yaw_rad), math.sin(yaw_rad)])
    return CameraPose(float(x), float(y), altitude_m, yaw_rad, pitch_rad)


def _band_covered(world, intrinsics: CameraIntrinsics, pose: CameraPose, rect: ViewRect) -> bool:
    """Whether the ground under the band ``rect`` lies inside the world's imagery (always, for tiled ground)."""
    covers = getattr(world.ground, "covers", None)
    if covers is None:
        return True
    corners = np.array([[rect.x0, rect.y0], [rect.x0 + rect.width, rect.y0],
                        [rect.x0 + rect.width, rect.bottom_row], [rect.x0, rect.bottom_row]], float)
    return covers(apply_homography(ground_from_image(intrinsics, pose), corners))


def _fmt(value: float, decimals: int = 6) -> str:
    text = f"{value:.{decimals}f}"
    return text[1:] if text.startswith("-") and not text.strip("-0.") else text


def walk_views(world, config: ViewsConfig, walk: int) -> list[tuple[np.ndarray, dict]]:
    """``[(view (100, 400, 3) uint8 BGR, labels.csv row without "image")]`` of walk number ``walk``."""
    walk_rng, pose_rng, camera_rng, look_rng = (
        np.random.default_rng(s) for s in np.random.SeedSequence([config.seed, walk]).spawn(4))
    altitude = float(pose_rng.uniform(*config.altitude_m))
    pitch = math.radians(float(pose_rng.uniform(*config.pitch_deg)))
    lead_draw = pose_rng.random()
    into_junction = lead_draw < config.junction_share and bool(world.roads.junctions())
    into_bend = not into_junction and config.junction_share <= lead_draw < config.junction_share + config.bend_share
    lead = config.junction_lead_m if into_junction else config.bend_lead_m if into_bend else None
    navigator = Navigator(world.roads, NavigatorConfig(straight_on=config.straight_on), walk_rng,
                          junction_lead_m=lead, lead_into="bend" if into_bend else "junction")
    lo, hi = config.hfov_deg
    hfov = lo if lo == hi else float(pose_rng.uniform(lo, hi))
    intrinsics = CameraIntrinsics.from_hfov(config.width_px, config.height_px, hfov)
    rect = flight_view(config.width_px, config.height_px)
    effects = (Photometric(PhotometricConfig(), camera_rng, config.width_px, config.height_px)
               if config.camera_effects else None)
    look = None if config.look is None else Look(config.look, look_rng, config.width_px, config.height_px,
                                                  navigator.state.position_m, world.roads)
    half_width_m = altitude / math.cos(pitch) * math.tan(math.radians(hfov) / 2)
    steps = max(1, round(config.view_every_s / config.walk_step_s))
    headings = [navigator.state.heading_rad]  # one per walk step, latest last
    out = []
    for index in range(config.views_per_walk):
        walker = navigator.state
        facing = walker.heading_rad
        if config.max_yaw_lag_s > 0:
            lag_steps = round(float(pose_rng.uniform(0.0, config.max_yaw_lag_s)) / config.walk_step_s)
            facing = headings[max(0, len(headings) - 1 - lag_steps)]
        yaw = float(wrap_angle_rad(facing + math.radians(
            pose_rng.uniform(-config.max_yaw_error_deg, config.max_yaw_error_deg))))
        offset = pose_rng.uniform(-config.max_offset_frac, config.max_offset_frac) * half_width_m
        target = walker.position_m + offset * np.array([math.sin(yaw), -math.cos(yaw)])
        pose = flight_pose(target, yaw, altitude, pitch)
        if _band_covered(world, intrinsics, pose, rect):
            labels = flight_view_labels(world.roads, intrinsics, pose, rect, walker.position_m, walker.heading_rad)
            frame = render_frame(world, intrinsics, pose, None, effects, config.view_every_s, look)
            out.append((resize_view(cut_flight_view(frame)),
                        view_row(world.roads, intrinsics, pose, rect, labels, walker.heading_rad, index, walk)))
        for _ in range(steps):
            navigator.step(config.walk_step_s)
            headings.append(navigator.state.heading_rad)
    return out


def view_row(roads: RoadNetwork, intrinsics: CameraIntrinsics, pose: CameraPose, view: ViewRect,
             labels: ViewLabels, heading_rad: float, frame: int, walk: int) -> dict:
    """The labels.csv row (without ``image``) of one view whose labels are ``labels``, seen
    from ``pose`` by a walker or route heading ``heading_rad``: the branches of a junction
    0-20 m ahead of the labelled ground point (:mod:`uavpatrol.evaluation.branches`). Pure."""
    ahead = junction_ahead(roads, labels.ground_point_m, heading_rad)
    near = ahead.degree >= 3 and BEFORE_JUNCTION_M[0] <= ahead.distance_m <= BEFORE_JUNCTION_M[1]
    branches = visible_branch_directions(roads, ahead, intrinsics, pose, view) if near else []
    return {
        "frame": str(frame), "direction": _fmt(labels.direction), "translation": _fmt(labels.translation),
        "road_width_frac": _fmt(labels.road_width_frac), "walk": str(walk),
        "altitude_m": _fmt(pose.altitude_m, 2), "pitch_deg": _fmt(math.degrees(pose.pitch_from_nadir_rad), 2),
        "yaw_error_deg": _fmt(math.degrees(float(wrap_angle_rad(pose.yaw_rad - heading_rad))), 2),
        "junction_m": _fmt(ahead.distance_m, 3) if near else "",
        "junction_degree": str(ahead.degree) if near else "",
        "branches": " ".join(_fmt(b, 4) for b in branches),
    }


def write_view_folder(tmp_dir, views, meta: dict) -> int:
    """Write ``views`` (an iterable of ``(view (100, 400, 3) uint8 BGR, labels.csv row without "image")``,
    rows with ``walk`` and ``frame``) as a dataset folder into ``tmp_dir`` (an atomic output
    folder being made), with ``meta`` plus the view count as meta.json; the view count."""
    rows = []
    for view, row in views:
        name = f"images/{int(row['walk']):04d}_{int(row['frame']):03d}.png"
        ok, png = cv2.imencode(".png", view)
        if not ok:
            raise RuntimeError(f"PNG encoding failed for {name}")
        atomic_write_bytes(tmp_dir / name, png.tobytes())
        rows.append({**row, "image": name})
    text = io.StringIO()
    writer = csv.DictWriter(text, fieldnames=VIEW_COLUMNS, lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    atomic_write_text(tmp_dir / "labels.csv", text.getvalue())
    atomic_write_json(tmp_dir / "meta.json", {**meta, "views": len(rows)})
    return len(rows)


def write_views(world, config: ViewsConfig, out_dir, progress: bool = True) -> int:
    """Render ``config.walks`` walks of ``world`` into the dataset folder ``out_dir`` (replaced); the view count."""
    with atomic_output_dir(out_dir) as tmp:
        views = (item for walk in tqdm(range(config.walks), desc=f"views {world.name}", unit="walk",
                                       disable=not progress)
                 for item in walk_views(world, config, walk))
        return write_view_folder(tmp, views, {"world": world.to_meta(), "config": dataclasses.asdict(config)})
