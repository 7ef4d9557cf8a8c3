"""Real satellite imagery as the ground of evaluation worlds: the Longmont, Colorado chips of ``dgsamples``.

The PyPI package ``dgsamples`` (1.1.2) ships DigitalGlobe WorldView-2 (2014-06-20) and
WorldView-3 (2014-10-06) chips of one square kilometre of Longmont, Colorado:
panchromatic at 0.50 m and 0.30 m, eight-band multispectral at 2.0 m and 1.2 m, in
UTM zone 13N. Their licence restricts use and dissemination, so uavpatrol ships none of
it: install it where you evaluate (``pip download dgsamples==1.1.2 --no-deps -d
runs/pkgs`` and unzip the wheel, or ``pip install dgsamples`` into a scratch
environment) and pass its folder. Nothing made from the chips may be committed or
trained on: they are evaluation data only.

Each date gives two grounds: the panchromatic chip (grey) and the panchromatic chip
coloured by the multispectral one (Brovey pan-sharpening of red, green, blue). Each is
written as an 8-bit GeoTIFF (EPSG:32613) that :func:`uavpatrol.sim.orthophoto.load_orthophoto`
reads, under the road centre lines traced by eye in ``places/longmont.geojson``.
"""

from __future__ import annotations

import importlib.util
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import tifffile

from uavpatrol.errors import UserError

PLACES_DIR = Path(__file__).with_name("places")
LONGMONT_ROADS = PLACES_DIR / "longmont.geojson"
"""Road and path centre lines traced over the Longmont chips (own work, no imagery)."""
LONGMONT_EPSG = 32613
"""WGS84 / UTM zone 13N: the chips' coordinates (their GeoTIFF keys leave the zone out)."""
WORLDVIEW_RGB_BANDS = (4, 2, 1)
"""Red, green and blue among WorldView-2/3's eight bands (coastal, blue, green, yellow, red, ...), 0-based."""
TONE_PERCENTILES = (1.0, 99.0)
"""Grey levels at these percentiles of a chip map to 0 and 255 (bright roofs clip, as a camera's would)."""
INSTALL_HINT = ("install it where you evaluate, e.g. `pip download dgsamples==1.1.2 --no-deps -d runs/pkgs` "
                "and `cd runs/pkgs && python -m zipfile -e dgsamples-1.1.2-py3-none-any.whl dgsamples-1.1.2`, "
                "then pass --dgsamples runs/pkgs/dgsamples-1.1.2")


@dataclass(frozen=True)
class Chip:
    """One ground made from a dgsamples date: its panchromatic file and, for colour, its multispectral one."""

    name: str
    date: str
    sensor: str
    pan: str
    """Path of the panchromatic GeoTIFF inside the ``dgsamples`` package folder."""
    multispectral: str | None = None
    """Path of the eight-band GeoTIFF that colours it; None for a grey ground."""


_WV2 = "wv2_longmont_1k/053792616010_01_P001_{}/14JUN20181517-{}2AS-053792616010_01_P001.TIF"
_WV3 = "wv3_longmont_1k/055516443010_01_P001_{}/14OCT06175136-{}2AS-055516443010_01_P001.TIF"
LONGMONT_CHIPS = (
    Chip("wv2-2014-06-20-pan", "2014-06-20", "WorldView-2, 0.50 m", _WV2.format("PAN", "P")),
    Chip("wv2-2014-06-20-colour", "2014-06-20", "WorldView-2, 0.50 m pan-sharpened (2.0 m colour)",
         _WV2.format("PAN", "P"), _WV2.format("MUL", "M")),
    Chip("wv3-2014-10-06-pan", "2014-10-06", "WorldView-3, 0.30 m", _WV3.format("PAN", "P")),
    Chip("wv3-2014-10-06-colour", "2014-10-06", "WorldView-3, 0.30 m pan-sharpened (1.2 m colour)",
         _WV3.format("PAN", "P"), _WV3.format("MUL", "M")),
)


def find_dgsamples(folder=None) -> Path:
    """The ``dgsamples`` package folder (the one holding ``wv2_longmont_1k``).

    ``folder`` may be that folder or one above it (an unpacked wheel, a site-packages);
    None looks for an installed ``dgsamples``. UserError saying how to install it otherwise.
    """
    if folder is None:
        spec = importlib.util.find_spec("dgsamples")
        if spec is None or not spec.submodule_search_locations:
            raise UserError(f"the dgsamples package is not installed here; {INSTALL_HINT}")
        candidates = [Path(p) for p in spec.submodule_search_locations]
    else:
        folder = Path(folder)
        if not folder.is_dir():
            raise UserError(f"dgsamples folder {folder} does not exist; {INSTALL_HINT}")
        candidates = [folder, folder / "dgsamples"]
    for candidate in candidates:
        if all((candidate / chip.pan).is_file() for chip in LONGMONT_CHIPS):
            return candidate
    raise UserError(f"{candidates[0]} does not hold the dgsamples Longmont chips "
                    f"(looked for {LONGMONT_CHIPS[0].pan}); {INSTALL_HINT}")


def tone_map(values: np.ndarray, percentiles=TONE_PERCENTILES) -> np.ndarray:
    """uint8 of ``values`` (any shape) stretched so that the two percentiles map to 0 and 255."""
    values = np.asarray(values, np.float64)
    low, high = np.percentile(values, percentiles)
    scale = 255.0 / max(high - low, 1e-9)
    return np.clip(np.round((values - low) * scale), 0, 255).astype(np.uint8)


def pansharpen(pan: np.ndarray, rgb: np.ndarray) -> np.ndarray:
    """Brovey pan-sharpening: ``rgb`` (H, W, 3), already on ``pan``'s (H, W) grid, scaled to ``pan``'s
    brightness pixel by pixel: ``rgb * pan / mean(rgb)``. Float64 (H, W, 3); zero where ``rgb`` is black."""
    pan = np.asarray(pan, np.float64)
    rgb = np.asarray(rgb, np.float64)
    intensity = rgb.mean(axis=2)
    ratio = np.divide(pan, intensity, out=np.zeros_like(pan), where=intensity > 0)
    return rgb * ratio[..., None]


def _read_geotiff(path: Path):
    """(image, pixel scale (sx, sy), tiepoint (6,)) of a dgsamples chip; planar bands moved last."""
    try:
        with tifffile.TiffFile(path) as tif:
            page = tif.pages[0]
            scale = tuple(float(v) for v in page.tags["ModelPixelScaleTag"].value[:2])
            tie = tuple(float(v) for v in page.tags["ModelTiepointTag"].value[:6])
            image = page.asarray()
    except (OSError, KeyError, tifffile.TiffFileError) as exc:
        raise UserError(f"cannot read the chip {path} ({exc}); reinstall dgsamples ({INSTALL_HINT})") from exc
    if image.ndim == 3 and image.shape[0] < image.shape[2]:
        image = np.moveaxis(image, 0, -1)
    return image, scale, tie


def chip_ground_image(root: Path, chip: Chip):
    """(uint8 image (H, W) grey or (H, W, 3) RGB, pixel scale [m], tiepoint) of ``chip`` on its panchromatic grid."""
    pan, scale, tie = _read_geotiff(root / chip.pan)
    if chip.multispectral is None:
        return tone_map(pan), scale, tie
    ms, _, _ = _read_geotiff(root / chip.multispectral)
    rgb = ms[..., list(WORLDVIEW_RGB_BANDS)].astype(np.float32)
    # both grids share their outer corner, so a resize puts them on one another
    rgb_on_pan = cv2.resize(rgb, (pan.shape[1], pan.shape[0]), interpolation=cv2.INTER_LINEAR)
    sharp = pansharpen(pan, rgb_on_pan)
    return np.dstack([tone_map(sharp[..., k]) for k in range(3)]), scale, tie


def write_ground_geotiff(path: Path, image: np.ndarray, scale, tiepoint, epsg: int = LONGMONT_EPSG) -> Path:
    """An 8-bit GeoTIFF (grey or RGB) in projected CRS ``epsg``, pixel-is-area, that the orthophoto loader reads."""
    geokeys = (1, 1, 0, 3, 1024, 0, 1, 1, 1025, 0, 1, 1, 3072, 0, 1, int(epsg))
    extratags = [(33550, "d", 3, (float(scale[0]), float(scale[1]), 0.0), True),
                 (33922, "d", 6, tuple(float(v) for v in tiepoint), True),
                 (34735, "H", len(geokeys), geokeys, True)]
    path.parent.mkdir(parents=True, exist_ok=True)
    partial = path.with_name(path.name + ".partial-write")
    tifffile.imwrite(partial, image, photometric="rgb" if image.ndim == 3 else "minisblack", extratags=extratags)
    partial.replace(path)
    return path


def prepare_longmont_grounds(dgsamples_folder, out_dir) -> dict[str, Path]:
    """Write every Longmont ground as ``out_dir/<chip name>.tif`` (kept if already there); name -> path."""
    root = find_dgsamples(dgsamples_folder)
    out_dir = Path(out_dir)
    grounds = {}
    for chip in LONGMONT_CHIPS:
        path = out_dir / f"{chip.name}.tif"
        if not path.is_file():
            image, scale, tie = chip_ground_image(root, chip)
            write_ground_geotiff(path, image, scale, tie)
        grounds[chip.name] = path
    return grounds


def longmont_world(ground_tif):
    """The world of the traced Longmont roads over one prepared ground GeoTIFF."""
    from uavpatrol.sim.world import load_world

    return load_world(str(LONGMONT_ROADS), orthophoto=str(ground_tif))
