"""A georeferenced aerial image used as the ground under an imported road network.

Two ways to give the scale and place:

- a GeoTIFF with ``ModelPixelScaleTag`` + ``ModelTiepointTag`` in WGS84 lon/lat
  (EPSG:4326), Web Mercator (EPSG:3857) or WGS84 UTM (EPSG:326zz / 327zz); it is
  placed where its coordinates say, relative to the road data's origin;
- a PNG or JPEG plus ``gsd_m`` (metres per pixel): north up, centred on the road
  data's origin (the centre of the roads' bounding box).

Views are warped (bilinear) from a pyramid of the image; outside it the ground is grey.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import tifffile

from uavpatrol.errors import UserError
from uavpatrol.sim import projection
from uavpatrol.sim.ground import view_gsd_m

OUTSIDE_BGR = (128, 128, 128)
GEOKEY_MODEL_TYPE, GEOKEY_RASTER_TYPE, GEOKEY_GEOGRAPHIC, GEOKEY_PROJECTED = 1024, 1025, 2048, 3072


@dataclass
class OrthophotoGround:
    """An image and the affine map from its pixels to world metres (3x3, pixel centres at integers)."""

    path: Path
    image: np.ndarray
    ground_from_pixel: np.ndarray

    def __post_init__(self):
        self.gsd_m = math.sqrt(abs(np.linalg.det(self.ground_from_pixel[:2, :2])))
        self._levels = [self.image]
        while min(self._levels[-1].shape[:2]) > 64:
            prev = self._levels[-1]
            self._levels.append(cv2.resize(prev, (prev.shape[1] // 2, prev.shape[0] // 2), interpolation=cv2.INTER_AREA))

    def describe(self) -> dict:
        h, w = self.image.shape[:2]
        corners = np.array([[-0.5, -0.5, 1], [w - 0.5, h - 0.5, 1]]) @ self.ground_from_pixel.T
        return {"path": str(self.path), "size_px": [w, h], "gsd_m": round(self.gsd_m, 5),
                "corners_m": np.round(corners[:, :2], 3).tolist()}

    def covers(self, points_m) -> bool:
        """Whether every ground point ``(N, 2)`` [m] lies on the image (inside its outer pixel edges)."""
        pts = np.column_stack([np.asarray(points_m, float).reshape(-1, 2), np.ones(len(points_m))])
        px = pts @ np.linalg.inv(self.ground_from_pixel).T
        h, w = self.image.shape[:2]
        return bool(np.all((px[:, 0] >= -0.5) & (px[:, 0] <= w - 0.5) & (px[:, 1] >= -0.5) & (px[:, 1] <= h - 0.5)))

    def render(self, image_from_ground: np.ndarray, width_px: int, height_px: int) -> np.ndarray:
        """The orthophoto seen through ``image_from_ground`` (3x3): (H, W, 3) uint8 BGR."""
        gsd = view_gsd_m(image_from_ground, width_px, height_px)
        level = int(np.clip(math.floor(math.log2(max(gsd / self.gsd_m, 1e-9)) + 0.5), 0, len(self._levels) - 1))
        src = self._levels[level]
        sx = self.image.shape[1] / src.shape[1]
        sy = self.image.shape[0] / src.shape[0]
        full_from_level = np.array([[sx, 0.0, (sx - 1) / 2], [0.0, sy, (sy - 1) / 2], [0.0, 0.0, 1.0]])
        m = np.asarray(image_from_ground, float) @ self.ground_from_pixel @ full_from_level
        return cv2.warpPerspective(src, m, (int(width_px), int(height_px)), flags=cv2.INTER_LINEAR,
                                   borderMode=cv2.BORDER_CONSTANT, borderValue=OUTSIDE_BGR)


def _to_bgr(image: np.ndarray, path: Path) -> np.ndarray:
    """uint8 BGR from a grey, RGB or RGBA array of any integer or float type (RGB order)."""
    img = np.asarray(image)
    if img.ndim == 3 and img.shape[0] in (3, 4) and img.shape[2] not in (3, 4):
        img = np.moveaxis(img, 0, -1)  # planar samples
    if img.ndim == 2:
        img = np.repeat(img[..., None], 3, axis=2)
    if img.ndim != 3 or img.shape[2] < 3:
        raise UserError(f"orthophoto {path} has image shape {image.shape}; give a grey, RGB or RGBA image")
    img = img[..., :3]
    if img.dtype != np.uint8:
        img = img.astype(np.float64)
        hi = float(np.percentile(img, 99.5)) or 1.0
        img = np.clip(img / hi * 255.0, 0, 255).astype(np.uint8)
    return np.ascontiguousarray(img[..., ::-1])


def _geokeys(page) -> dict[int, int]:
    tag = page.tags.get("GeoKeyDirectoryTag")
    if tag is None:
        return {}
    v = [int(x) for x in tag.value]
    keys = {}
    for k in range(4, 4 + 4 * v[3], 4):
        key, location, _, value = v[k:k + 4]
        if location == 0:
            keys[key] = value
    return keys


def _lat_lon_from_model(x: np.ndarray, y: np.ndarray, keys: dict[int, int], path: Path):
    """WGS84 (lat, lon) degrees of GeoTIFF model coordinates in the CRS its geokeys name."""
    model = keys.get(GEOKEY_MODEL_TYPE, 2 if GEOKEY_GEOGRAPHIC in keys and GEOKEY_PROJECTED not in keys else 1)
    epsg = keys.get(GEOKEY_PROJECTED) if model == 1 else keys.get(GEOKEY_GEOGRAPHIC, 4326)
    if model == 2 and epsg in (4326, 32767, None):
        return y, x
    if epsg == 3857:
        lon = np.degrees(x / projection.EARTH_RADIUS_M)
        lat = np.degrees(2 * np.arctan(np.exp(y / projection.EARTH_RADIUS_M)) - math.pi / 2)
        return lat, lon
    if epsg is not None and (32601 <= epsg <= 32660 or 32701 <= epsg <= 32760):
        return utm_to_lat_lon(x, y, epsg % 100, north=epsg < 32700)
    raise UserError(f"orthophoto {path} uses coordinate system EPSG:{epsg}, which is not supported; "
                    "reproject it to EPSG:4326, 3857 or WGS84 UTM (e.g. gdalwarp -t_srs EPSG:4326)")


def utm_to_lat_lon(easting, northing, zone: int, north: bool = True):
    """WGS84 (lat, lon) degrees of UTM coordinates [m] (series inverse, mm-accurate in the zone)."""
    a, f, k0 = 6378137.0, 1 / 298.257223563, 0.9996
    n = f / (2 - f)
    big_a = a / (1 + n) * (1 + n * n / 4 + n ** 4 / 64)
    beta = (n / 2 - 2 * n * n / 3 + 37 * n ** 3 / 96, n * n / 48 + n ** 3 / 15, 17 * n ** 3 / 480)
    delta = (2 * n - 2 * n * n / 3 - 2 * n ** 3, 7 * n * n / 3 - 8 * n ** 3 / 5, 56 * n ** 3 / 15)
    xi = (np.asarray(northing, float) - (0.0 if north else 10000000.0)) / (k0 * big_a)
    eta = (np.asarray(easting, float) - 500000.0) / (k0 * big_a)
    xi_p, eta_p = xi.copy(), eta.copy()
    for j, b in enumerate(beta, start=1):
        xi_p -= b * np.sin(2 * j * xi) * np.cosh(2 * j * eta)
        eta_p -= b * np.cos(2 * j * xi) * np.sinh(2 * j * eta)
    chi = np.arcsin(np.sin(xi_p) / np.cosh(eta_p))
    lat = chi + sum(d * np.sin(2 * j * chi) for j, d in enumerate(delta, start=1))
    lon0 = math.radians(zone * 6 - 183)
    lon = lon0 + np.arctan2(np.sinh(eta_p), np.cos(xi_p))
    return np.degrees(lat), np.degrees(lon)


def _geotiff(path: Path, origin: tuple[float, float]) -> OrthophotoGround:
    try:
        with tifffile.TiffFile(path) as tif:
            page = tif.pages[0]
            scale = page.tags.get("ModelPixelScaleTag")
            tie = page.tags.get("ModelTiepointTag")
            if scale is None or tie is None:
                raise UserError(f"orthophoto {path} has no scale (ModelPixelScaleTag/ModelTiepointTag); "
                                "georeference it (e.g. gdal_translate -a_ullr ... -a_srs EPSG:4326) or give "
                                "a PNG with --gsd METRES_PER_PIXEL")
            keys = _geokeys(page)
            sx, sy = float(scale.value[0]), float(scale.value[1])
            i0, j0, _, x0, y0, _ = (float(v) for v in tie.value[:6])
            image = page.asarray()
    except (OSError, tifffile.TiffFileError, ValueError) as exc:
        raise UserError(f"cannot read orthophoto {path} ({exc}); give a readable GeoTIFF, PNG or JPEG") from exc
    if not (sx > 0 and sy > 0):
        raise UserError(f"orthophoto {path} has a non-positive pixel scale ({sx}, {sy}); fix its georeference")
    bgr = _to_bgr(image, path)
    h, w = bgr.shape[:2]
    # raster coordinates of a pixel centre: (c + 0.5, r + 0.5) for PixelIsArea (1, the default), (c, r) for PixelIsPoint
    corner = 0.5 if keys.get(GEOKEY_RASTER_TYPE, 1) == 1 else 0.0
    cols, rows = np.meshgrid(np.linspace(0, w - 1, 5), np.linspace(0, h - 1, 5))
    cols, rows = cols.ravel(), rows.ravel()
    mx = x0 + (cols + corner - i0) * sx
    my = y0 - (rows + corner - j0) * sy
    lat, lon = _lat_lon_from_model(mx, my, keys, path)
    wx, wy = projection.xy_from_lat_lon(lat, lon, origin)
    a = np.column_stack([cols, rows, np.ones_like(cols)])
    coef, *_ = np.linalg.lstsq(a, np.column_stack([wx, wy]), rcond=None)
    ground_from_pixel = np.vstack([coef.T, [0.0, 0.0, 1.0]])
    return OrthophotoGround(path, bgr, ground_from_pixel)


def load_orthophoto(path, origin: tuple[float, float], gsd_m: float | None = None) -> OrthophotoGround:
    """An orthophoto ground from a GeoTIFF (scale from its tags) or a PNG/JPEG plus ``gsd_m``.

    Raises UserError for a missing or unreadable file, an image without a scale, a
    non-positive ``gsd_m`` or an unsupported coordinate system.
    """
    path = Path(path)
    if not path.is_file():
        raise UserError(f"orthophoto {path} does not exist; give a GeoTIFF, or a PNG/JPEG with --gsd")
    if gsd_m is not None and not gsd_m > 0:
        raise UserError(f"orthophoto ground sample distance must be positive, got {gsd_m} m/px")
    if path.suffix.lower() in (".tif", ".tiff") and gsd_m is None:
        return _geotiff(path, origin)
    if gsd_m is None:
        raise UserError(f"orthophoto {path} has no scale; give its ground sample distance with --gsd "
                        "METRES_PER_PIXEL, or use a GeoTIFF")
    image = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if image is None:
        try:
            image = _to_bgr(tifffile.imread(path), path)
        except (OSError, tifffile.TiffFileError, ValueError) as exc:
            raise UserError(f"cannot read orthophoto {path}; give a readable PNG, JPEG or GeoTIFF") from exc
    h, w = image.shape[:2]
    ground_from_pixel = np.array([[gsd_m, 0.0, -(w - 1) / 2 * gsd_m], [0.0, -gsd_m, (h - 1) / 2 * gsd_m], [0, 0, 1.0]])
    return OrthophotoGround(path, image, ground_from_pixel)
