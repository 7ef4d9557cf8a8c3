"""The map under the page's drawings: an image placed in the world frame, or online tiles.

A :class:`MapView` is an encoded image (PNG or JPEG, served at ``/map``) and the affine map
from world ENU metres to its pixels, ``u = a x + b y + c``, ``v = d x + e y + f``
(:mod:`uavpatrol.geometry.conventions`: x east, y north; image u right, v down), or, when a
tile URL is configured, the URL template and the geodetic origin of the local frame
(the page places tiles with a local tangent-plane approximation). Sources:

- :func:`map_from_image`: a user's orthophoto or map image with its world extent;
- :func:`map_from_world`: the simulator's own map (:func:`uavpatrol.sim.map_render.render_map`);
- :func:`map_from_tiles`: ``https://.../{z}/{x}/{y}.png`` tiles (needs network access:
  offline is the default).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from urllib.parse import urlsplit

import cv2
import numpy as np

from uavpatrol.errors import UserError

MAX_MAP_PIXELS = 64_000_000
"""Largest map image accepted (8000 x 8000)."""


@dataclass(frozen=True)
class MapView:
    """One map: ``image`` bytes of type ``media_type`` with ``affine`` (a, b, c, d, e, f)
    world [m] -> pixel, or a tile template with its origin (``origin_lat_deg``, ``origin_lon_deg``)."""

    image: bytes | None = None
    media_type: str = "image/png"
    width_px: int = 0
    height_px: int = 0
    affine: tuple[float, float, float, float, float, float] | None = None
    tile_url: str | None = None
    origin_lat_deg: float | None = None
    origin_lon_deg: float | None = None
    revision: int = 0
    name: str = ""
    roads: object | None = field(default=None, compare=False, repr=False)
    """The simulator world's road network when this is its map (a
    :class:`uavpatrol.sim.roads.RoadNetwork`): map points are then checked against its junctions."""

    def view(self) -> dict:
        """The page's description of the map (the image itself is fetched from ``/map``)."""
        if self.tile_url is not None:
            return {"kind": "tiles", "tile_url": self.tile_url, "origin_lat_deg": self.origin_lat_deg,
                    "origin_lon_deg": self.origin_lon_deg, "name": self.name}
        if self.image is None:
            return {"kind": "none", "name": self.name}
        return {"kind": "image", "url": f"/map?rev={self.revision}", "width_px": self.width_px,
                "height_px": self.height_px, "affine": list(self.affine), "name": self.name}

    @property
    def tile_origin(self) -> str | None:
        """``scheme://host[:port]`` of the tile server, for the page's content policy."""
        if self.tile_url is None:
            return None
        parts = urlsplit(self.tile_url)
        return f"{parts.scheme}://{parts.netloc}"


def affine_from_extent(width_px: int, height_px: int, west_m: float, south_m: float,
                       east_m: float, north_m: float) -> tuple[float, ...]:
    """World -> pixel affine of a north-up image whose outer pixel edges lie on the extent.

    Pixel centres are at integer coordinates, so the west edge is ``u = -0.5``.
    """
    sx = width_px / (east_m - west_m)
    sy = height_px / (north_m - south_m)
    return (sx, 0.0, -0.5 - west_m * sx, 0.0, -sy, -0.5 + north_m * sy)


def encode_map_image(image_bgr: np.ndarray) -> tuple[bytes, str]:
    """PNG bytes of a small map, JPEG of one over a megapixel (photographic maps: a fifth of the size)."""
    big = image_bgr.shape[0] * image_bgr.shape[1] > 1_000_000
    ok, data = cv2.imencode(".jpg" if big else ".png", image_bgr, [cv2.IMWRITE_JPEG_QUALITY, 85] if big else [])
    if not ok:
        raise UserError("could not encode the map image; try a smaller PNG or JPEG")
    return data.tobytes(), "image/jpeg" if big else "image/png"


def map_from_image(path, extent_m: tuple[float, float, float, float], revision: int = 0) -> MapView:
    """A user's north-up map or orthophoto covering ``extent_m`` = (west, south, east, north)
    metres of the world frame. Raises UserError for an unreadable or oversized image or an
    empty extent."""
    path = Path(path)
    west, south, east, north = (float(v) for v in extent_m)
    if not (east > west and north > south and all(np.isfinite([west, south, east, north]))):
        raise UserError(f"map extent {extent_m} is empty: give WEST,SOUTH,EAST,NORTH in metres with "
                        "east > west and north > south")
    if not path.is_file():
        raise UserError(f"map image {path} does not exist; pass an existing PNG or JPEG to --map-image")
    raw = np.fromfile(str(path), np.uint8)
    image = cv2.imdecode(raw, cv2.IMREAD_COLOR)
    if image is None:
        raise UserError(f"{path} is not an image OpenCV can read; convert it to PNG or JPEG")
    if image.shape[0] * image.shape[1] > MAX_MAP_PIXELS:
        raise UserError(f"{path} has {image.shape[1]}x{image.shape[0]} pixels, more than {MAX_MAP_PIXELS}; "
                        "downscale it")
    data, media = encode_map_image(image)
    h, w = image.shape[:2]
    return MapView(data, media, w, h, affine_from_extent(w, h, west, south, east, north),
                   revision=revision, name=path.name)


def map_from_tiles(tile_url: str, origin_lat_deg: float, origin_lon_deg: float) -> MapView:
    """Online slippy-map tiles; ``tile_url`` holds ``{z}``, ``{x}`` and ``{y}``. Raises UserError
    for a URL that is not http(s) or lacks a placeholder, or an origin off the globe."""
    parts = urlsplit(tile_url)
    if parts.scheme not in ("http", "https") or not parts.netloc or any(
            key not in tile_url for key in ("{z}", "{x}", "{y}")):
        raise UserError(f"tile URL {tile_url!r} must be http(s) and hold {{z}}, {{x}} and {{y}}, "
                        "e.g. https://tile.example.org/{z}/{x}/{y}.png")
    if not (-85.0 <= origin_lat_deg <= 85.0 and -180.0 <= origin_lon_deg <= 180.0):
        raise UserError(f"map origin ({origin_lat_deg}, {origin_lon_deg}) is not a latitude in -85..85 "
                        "and a longitude in -180..180; pass --map-origin LAT,LON")
    return MapView(tile_url=tile_url, origin_lat_deg=origin_lat_deg, origin_lon_deg=origin_lon_deg,
                   name=parts.netloc)


def map_from_world(world, revision: int = 0, max_size_px: int = 2048) -> MapView:
    """The simulator's top-down map of ``world`` (a :class:`uavpatrol.sim.world.World`)."""
    from uavpatrol.sim.map_render import render_map

    image, t = render_map(world, max_size_px=max_size_px)
    data, media = encode_map_image(image)
    # MapTransform: u = (x - x0) / mpp - 0.5, v = (y1 - y) / mpp - 0.5
    s = 1.0 / t.metres_per_px
    affine = (s, 0.0, -t.x0_m * s - 0.5, 0.0, -s, t.y1_m * s - 0.5)
    return MapView(data, media, t.width_px, t.height_px, affine, revision=revision, name=world.name,
                   origin_lat_deg=float(world.origin_lat_lon[0]), origin_lon_deg=float(world.origin_lat_lon[1]),
                   roads=world.roads)
