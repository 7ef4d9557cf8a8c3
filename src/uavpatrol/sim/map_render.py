"""The world drawn top-down (north up), for the ground station, route plots and reports.

:func:`render_map` returns the picture and the :class:`MapTransform` between its
pixels and world metres; :func:`write_map` saves both (PNG plus a JSON sidecar) so
that other tools can draw routes and positions on it.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from uavpatrol.errors import UserError
from uavpatrol.fileio import atomic_write_bytes, atomic_write_text

MAP_MARGIN_M = 40.0  # [m] ground shown around the roads


@dataclass(frozen=True)
class MapTransform:
    """Pixel (u right, v down; pixel centres at integers) <-> world (x east, y north) [m].

    Pixel (0, 0)'s top-left corner lies at (x0_m, y1_m); ``metres_per_px`` is square.
    """

    metres_per_px: float
    x0_m: float
    y1_m: float
    width_px: int
    height_px: int

    def __post_init__(self):
        if not self.metres_per_px > 0 or self.width_px <= 0 or self.height_px <= 0:
            raise ValueError(f"bad map transform: {self}")

    def px_from_xy(self, x_m, y_m) -> tuple[np.ndarray, np.ndarray]:
        """Pixel (u, v) of world points [m] (scalars or arrays)."""
        u = (np.asarray(x_m, float) - self.x0_m) / self.metres_per_px - 0.5
        v = (self.y1_m - np.asarray(y_m, float)) / self.metres_per_px - 0.5
        return u, v

    def xy_from_px(self, u, v) -> tuple[np.ndarray, np.ndarray]:
        """World (x, y) [m] of pixels (scalars or arrays); the inverse of :meth:`px_from_xy`."""
        x = self.x0_m + (np.asarray(u, float) + 0.5) * self.metres_per_px
        y = self.y1_m - (np.asarray(v, float) + 0.5) * self.metres_per_px
        return x, y

    @property
    def image_from_ground(self) -> np.ndarray:
        """3x3 homography world metres -> map pixels."""
        s = 1.0 / self.metres_per_px
        return np.array([[s, 0.0, -self.x0_m * s - 0.5], [0.0, -s, self.y1_m * s - 0.5], [0.0, 0.0, 1.0]])

    def to_dict(self) -> dict:
        return {"metres_per_px": self.metres_per_px, "x0_m": self.x0_m, "y1_m": self.y1_m,
                "width_px": self.width_px, "height_px": self.height_px}

    @classmethod
    def from_dict(cls, d: dict) -> "MapTransform":
        return cls(float(d["metres_per_px"]), float(d["x0_m"]), float(d["y1_m"]), int(d["width_px"]), int(d["height_px"]))


def map_transform(world, metres_per_px: float | None = None, max_size_px: int = 2048) -> MapTransform:
    """The transform of a map covering the world's roads plus a margin.

    Without ``metres_per_px`` the scale makes the longer side ``max_size_px``; with it, the
    map is that scale and ValueError is raised if it would exceed ``max_size_px``.
    """
    xmin, ymin, xmax, ymax = world.roads.bounds_m
    xmin, ymin, xmax, ymax = xmin - MAP_MARGIN_M, ymin - MAP_MARGIN_M, xmax + MAP_MARGIN_M, ymax + MAP_MARGIN_M
    span = max(xmax - xmin, ymax - ymin)
    scale = metres_per_px if metres_per_px is not None else span / max_size_px
    if not scale > 0:
        raise ValueError(f"map scale must be positive, got {scale}")
    width, height = int(np.ceil((xmax - xmin) / scale)), int(np.ceil((ymax - ymin) / scale))
    if max(width, height) > max_size_px:
        raise ValueError(f"a map at {scale} m/px would be {width}x{height} px, over {max_size_px}; use a coarser scale")
    return MapTransform(float(scale), float(xmin), float(ymax), width, height)


def render_map(world, metres_per_px: float | None = None, max_size_px: int = 2048) -> tuple[np.ndarray, MapTransform]:
    """The world seen from straight above: (H, W, 3) uint8 BGR and its transform."""
    t = map_transform(world, metres_per_px, max_size_px)
    image = world.render_view(t.image_from_ground, t.width_px, t.height_px)
    return image, t


def write_map(world, out_path, metres_per_px: float | None = None, max_size_px: int = 2048) -> Path:
    """Write the map as PNG at ``out_path`` and its transform as ``out_path.with_suffix('.json')``.

    Raises UserError if the path does not end in .png or cannot be written.
    """
    out_path = Path(out_path)
    if out_path.suffix.lower() != ".png":
        raise UserError(f"map output {out_path} must end in .png")
    image, transform = render_map(world, metres_per_px, max_size_px)
    ok, encoded = cv2.imencode(".png", image)
    if not ok:
        raise UserError(f"could not encode the map for {out_path}")
    sidecar = {"transform": transform.to_dict(), "world": world.to_meta()}
    atomic_write_text(out_path.with_suffix(".json"), json.dumps(sidecar, indent=2, sort_keys=True) + "\n")
    atomic_write_bytes(out_path, encoded.tobytes())
    return out_path
