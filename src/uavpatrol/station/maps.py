"""The map under the page's drawings: an image placed in the world frame, or online tiles.

A :class:`MapView` is an encoded image (PNG or JPEG, served at ``/map``) and the affine map
from world ENU metres to its pixels, ``u = a x + b y + c``, ``v = d x + e y + f``
(:mod:`uavpatrol.geometry.conventions`: x east, y north; image u right, v down), or, when a
tile URL is configured, the URL template and the geodetic origin of the local frame
(the page places tiles with a local tangent-plane approximation). Sources:

- :func:`map_from_image`: a user's orthophoto or map image with its world extent;
- :func:`map_from_orthophoto`: a GeoTIFF placed by its own georeference, or a PNG / JPEG
  plus its ground sample distance centred on the flight's origin
  (:func:`uavpatrol.sim.orthophoto.load_orthophoto`, the reader of the simulator's ground);
- :func:`map_from_world`: the simulator's own map, or a road file's (:func:`uavpatrol.sim.map_render.render_map`);
- :func:`map_from_tile_source`: offline tiles the station serves itself at ``/tiles/{z}/{x}/{y}``,
  from a ``{z}/{x}/{y}.png`` folder (:class:`TileFolder`) or an MBTiles file (:class:`MbTiles`);
- :func:`map_from_tiles`: ``https://.../{z}/{x}/{y}.png`` tiles (needs network access:
  offline is the default).

:func:`flight_map` picks one from ``fly``'s options.
"""

from __future__ import annotations

import sqlite3
import threading
from dataclasses import dataclass, field
from pathlib import Path
from urllib.parse import urlsplit

import cv2
import numpy as np

from uavpatrol.errors import UserError
from uavpatrol.link.geo import GeoOrigin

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
    tiles: object | None = field(default=None, compare=False, repr=False)
    """Offline tiles the station serves at ``/tiles/{z}/{x}/{y}`` (a :class:`TileFolder` or :class:`MbTiles`)."""

    def view(self) -> dict:
        """The page's description of the map (the image itself is fetched from ``/map``)."""
        if self.tile_url is not None:
            view = {"kind": "tiles", "tile_url": self.tile_url, "origin_lat_deg": self.origin_lat_deg,
                    "origin_lon_deg": self.origin_lon_deg, "name": self.name, "offline": self.tiles is not None}
            if self.tiles is not None:
                view.update(min_zoom=self.tiles.zooms[0], max_zoom=self.tiles.zooms[-1])
            return view
        if self.image is None:
            return {"kind": "none", "name": self.name}
        return {"kind": "image", "url": f"/map?rev={self.revision}", "width_px": self.width_px,
                "height_px": self.height_px, "affine": list(self.affine), "name": self.name}

    @property
    def tile_origin(self) -> str | None:
        """``scheme://host[:port]`` of the tile server, for the page's content policy."""
        if self.tile_url is None or self.tiles is not None:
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


def map_from_orthophoto(path, origin: GeoOrigin, gsd_m: float | None = None, revision: int = 0) -> MapView:
    """A GeoTIFF where its georeference puts it, or a north-up PNG / JPEG of ``gsd_m`` metres
    per pixel centred on ``origin``, in the flight's local metres (east / north of
    ``origin``, as :class:`uavpatrol.link.geo.GeoOrigin` places GPS fixes). UserError for
    an unreadable, unscaled or oversized image."""
    from uavpatrol.sim import projection
    from uavpatrol.sim.orthophoto import load_orthophoto

    home = (origin.lat_deg, origin.lon_deg)
    ortho = load_orthophoto(path, home, gsd_m)
    image = ortho.image
    h, w = image.shape[:2]
    if h * w > MAX_MAP_PIXELS:
        raise UserError(f"{path} has {w}x{h} pixels, more than {MAX_MAP_PIXELS}; downscale it")
    # the reader's metres (WGS84 ellipsoid) -> degrees -> the flight's metres, refitted as one affine
    cols, rows = (g.ravel() for g in np.meshgrid(np.linspace(0, w - 1, 5), np.linspace(0, h - 1, 5)))
    ground = np.column_stack([cols, rows, np.ones_like(cols)]) @ ortho.ground_from_pixel.T
    lat, lon = projection.lat_lon_from_xy(ground[:, 0], ground[:, 1], home)
    local = np.array([origin.to_enu(a, b) for a, b in zip(lat, lon)])
    coef, *_ = np.linalg.lstsq(np.column_stack([local, np.ones(len(local))]), np.column_stack([cols, rows]),
                               rcond=None)
    data, media = encode_map_image(image)
    return MapView(data, media, w, h, tuple(float(v) for v in coef.T.ravel()), revision=revision,
                   name=Path(path).name, origin_lat_deg=origin.lat_deg, origin_lon_deg=origin.lon_deg)


TILE_MEDIA_TYPES = {".png": "image/png", ".jpg": "image/jpeg", ".jpeg": "image/jpeg", ".webp": "image/webp"}
MAX_TILE_ZOOM = 22


class TileFolder:
    """Slippy-map tiles ``ROOT/{z}/{x}/{y}.png`` (or ``.jpg``, ``.jpeg``, ``.webp``), y from the
    north as in OpenStreetMap's scheme: the layout tile downloaders and ``gdal2tiles --xyz`` write.
    ``zooms``: the zoom levels present, ascending. UserError for a folder without any."""

    def __init__(self, root):
        self.root = Path(root)
        if not self.root.is_dir():
            raise UserError(f"tile folder {self.root} does not exist; give a folder of {{z}}/{{x}}/{{y}}.png tiles")
        self.zooms = sorted(int(p.name) for p in self.root.iterdir()
                            if p.is_dir() and p.name.isdigit() and int(p.name) <= MAX_TILE_ZOOM)
        if not self.zooms:
            raise UserError(f"{self.root} holds no zoom folders (0/, 1/, ... 22/); give a folder of "
                            "{z}/{x}/{y}.png tiles")
        self.name = self.root.name

    def tile(self, z: int, x: int, y: int) -> tuple[bytes, str] | None:
        """The tile's bytes and media type, None when the folder lacks it."""
        for suffix, media in TILE_MEDIA_TYPES.items():
            path = self.root / str(int(z)) / str(int(x)) / f"{int(y)}{suffix}"
            if path.is_file():
                return path.read_bytes(), media
        return None


class MbTiles:
    """An MBTiles file (SQLite: ``tiles(zoom_level, tile_column, tile_row, tile_data)``, rows
    counted from the south as the MBTiles specification has them), opened read-only.
    Thread-safe. UserError for a missing file or one that is not MBTiles."""

    FORMATS = {"png": "image/png", "jpg": "image/jpeg", "jpeg": "image/jpeg", "webp": "image/webp"}

    def __init__(self, path):
        self.path = Path(path)
        if not self.path.is_file():
            raise UserError(f"MBTiles file {self.path} does not exist; give an existing .mbtiles file")
        self._lock = threading.Lock()
        try:
            self._db = sqlite3.connect(f"{self.path.resolve().as_uri()}?mode=ro", uri=True, check_same_thread=False)
            zooms = self._db.execute("SELECT DISTINCT zoom_level FROM tiles ORDER BY zoom_level").fetchall()
            rows = dict(self._db.execute("SELECT name, value FROM metadata").fetchall())
        except sqlite3.Error as exc:
            raise UserError(f"{self.path} is not an MBTiles file ({exc}); give a .mbtiles file with its "
                            "tiles and metadata tables") from exc
        self.zooms = [int(z) for (z,) in zooms if 0 <= int(z) <= MAX_TILE_ZOOM]
        if not self.zooms:
            raise UserError(f"{self.path} holds no tiles; give an MBTiles file with tiles in it")
        self.media_type = self.FORMATS.get(str(rows.get("format", "png")).lower(), "image/png")
        self.name = str(rows.get("name") or self.path.name)

    def tile(self, z: int, x: int, y: int) -> tuple[bytes, str] | None:
        """The tile (``y`` from the north, as the page asks) and its media type, None if absent."""
        z, x, y = int(z), int(x), int(y)
        if not 0 <= z <= MAX_TILE_ZOOM:
            return None
        with self._lock:
            row = self._db.execute("SELECT tile_data FROM tiles WHERE zoom_level = ? AND tile_column = ? AND "
                                   "tile_row = ?", (z, x, (1 << z) - 1 - y)).fetchone()
        return None if row is None else (bytes(row[0]), self.media_type)


def open_tile_source(path) -> TileFolder | MbTiles:
    """A folder of tiles, or an ``.mbtiles`` file."""
    return MbTiles(path) if Path(path).suffix.lower() == ".mbtiles" else TileFolder(path)


def map_from_tile_source(tiles: TileFolder | MbTiles, origin: GeoOrigin) -> MapView:
    """Offline tiles, served by the station itself at ``/tiles/{z}/{x}/{y}``, placed around ``origin``."""
    return MapView(tile_url="/tiles/{z}/{x}/{y}", origin_lat_deg=origin.lat_deg, origin_lon_deg=origin.lon_deg,
                   name=tiles.name, tiles=tiles)


def flight_map(image=None, extent_m=None, gsd_m: float | None = None, tiles=None,
               origin: GeoOrigin | None = None, world=None) -> MapView | None:
    """The station's map for ``fly``: ``tiles`` (a folder or .mbtiles), else ``image`` (over
    ``extent_m`` (west, south, east, north) [m] when given, else a GeoTIFF by its georeference
    or a PNG / JPEG of ``gsd_m`` [m/px] centred on ``origin``), else the ``world``'s roads,
    else None (the page draws a grid). UserError for options that do not go together, or a
    georeferenced map without ``origin``."""
    if sum(x is not None for x in (tiles, image)) > 1:
        raise UserError("give one offline map: --map-tiles or --map-image, not both")
    if (extent_m is not None or gsd_m is not None) and image is None:
        raise UserError("--map-extent and --map-gsd describe --map-image: give the image too")
    if extent_m is not None and gsd_m is not None:
        raise UserError("give --map-image either an extent (--map-extent) or a ground sample distance "
                        "(--map-gsd), not both")
    if image is not None and extent_m is not None:
        return map_from_image(image, extent_m)
    if tiles is not None or image is not None:
        if origin is None:
            raise UserError("a georeferenced map (tiles, a GeoTIFF, an image with --map-gsd) is placed around the "
                            "flight's origin: give --geo-origin LAT,LON (or --world)")
        if tiles is not None:
            return map_from_tile_source(open_tile_source(tiles), origin)
        if gsd_m is None and Path(image).suffix.lower() not in (".tif", ".tiff"):
            raise UserError(f"{image} carries no georeference: give --map-extent WEST,SOUTH,EAST,NORTH or "
                            "--map-gsd METRES_PER_PIXEL (centred on --geo-origin), or a GeoTIFF")
        return map_from_orthophoto(image, origin, gsd_m)
    return map_from_world(world) if world is not None else None
