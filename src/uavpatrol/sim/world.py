"""A world to fly over: a road network, the ground it lies on, and where it is on Earth.

:func:`load_world` builds one from a seed (procedural) or from a road file
(OpenStreetMap ``.osm`` / ``.osm.pbf``, GeoJSON, shapefile, GeoPackage, OSMnx GraphML)
of the patrollable highway classes, optionally with a georeferenced
orthophoto as the ground. World coordinates are ENU metres
(:mod:`uavpatrol.geometry.conventions`); ``origin_lat_lon`` is the WGS84 position of
world (0, 0).
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from uavpatrol.errors import UserError
from uavpatrol.sim import projection
from uavpatrol.sim.generator import generate_road_network, junction_kind
from uavpatrol.sim.geojson import read_geojson
from uavpatrol.sim.geopackage import read_geopackage
from uavpatrol.sim.graphml import read_graphml
from uavpatrol.sim.ground import Ground, TiledGround
from uavpatrol.sim.ground_cover import build_ground_cover
from uavpatrol.sim.orthophoto import load_orthophoto
from uavpatrol.sim.osm import read_osm_pbf, read_osm_xml
from uavpatrol.sim.road_import import DEFAULT_HIGHWAYS
from uavpatrol.sim.roads import RoadNetwork
from uavpatrol.sim.shapefile_roads import read_shapefile
from uavpatrol.sim.tiles import TileDrawer

DEFAULT_ORIGIN_LAT_LON = (47.397742, 8.545594)  # PX4 SITL's default home, so simulated GPS agrees with it
ROAD_FILES_TEXT = ".osm, .osm.pbf, .geojson, .shp, .gpkg or .graphml"


@dataclass
class World:
    """Roads, ground and georeference of one world."""

    name: str
    seed: int | None
    """Procedural seed; None for worlds imported from files."""
    roads: RoadNetwork
    ground: Ground
    origin_lat_lon: tuple[float, float]
    source: str = "procedural"
    """'procedural', or the kind of road file it was imported from."""
    details: dict = field(default_factory=dict)
    """Extra json-able facts for :meth:`to_meta` (ground-cover counts, orthophoto...)."""
    spec: str = ""
    """What :func:`load_world` was given: the seed or the road file path."""

    def render_view(self, image_from_ground: np.ndarray, width_px: int, height_px: int) -> np.ndarray:
        """The ground seen through a camera: (height_px, width_px, 3) uint8 BGR.

        ``image_from_ground`` is the 3x3 homography of :func:`uavpatrol.geometry.camera.image_from_ground`.
        """
        return self.ground.render(image_from_ground, width_px, height_px)

    def lat_lon_from_xy(self, x_m, y_m):
        """WGS84 (lat, lon) in degrees of world points [m] (scalars or arrays)."""
        lat, lon = projection.lat_lon_from_xy(x_m, y_m, self.origin_lat_lon)
        return (float(lat), float(lon)) if np.ndim(lat) == 0 else (lat, lon)

    def xy_from_lat_lon(self, lat_deg, lon_deg):
        """World (x, y) [m] of WGS84 points in degrees (scalars or arrays)."""
        x, y = projection.xy_from_lat_lon(lat_deg, lon_deg, self.origin_lat_lon)
        return (float(x), float(y)) if np.ndim(x) == 0 else (x, y)

    def junction_counts(self) -> dict[str, int]:
        counts = {"T": 0, "Y": 0, "X": 0, "dead_end": 0, "bend": 0}
        for node in self.roads.nodes:
            counts[junction_kind(self.roads, node)] += 1
        return counts

    def to_meta(self) -> dict:
        """Json-able description: where the world came from, its size and what it contains."""
        xmin, ymin, xmax, ymax = self.roads.bounds_m
        return {
            "spec": self.spec,
            "name": self.name,
            "seed": self.seed,
            "source": self.source,
            "origin_lat_lon": [float(v) for v in self.origin_lat_lon],
            "bounds_m": [round(v, 3) for v in (xmin, ymin, xmax, ymax)],
            "size_m": [round(xmax - xmin, 3), round(ymax - ymin, 3)],
            "roads": len(self.roads.roads),
            "nodes": len(self.roads.nodes),
            "junctions": len(self.roads.junctions()),
            "junction_kinds": self.junction_counts(),
            "road_length_m": round(self.roads.total_length_m, 3),
            **self.details,
        }


def procedural_world(seed: int) -> World:
    """The built-in world of ``seed`` (>= 0; seeds >= 1000 are held out for evaluation)."""
    if seed < 0:
        raise UserError(f"world seed {seed} is negative; use a seed >= 0 (0-999 train/tune, >= 1000 evaluation)")
    network = generate_road_network(seed)
    cover = build_ground_cover(network, seed)
    ground = TiledGround(TileDrawer(network, cover, seed))
    return World(f"procedural-{seed}", seed, network, ground, DEFAULT_ORIGIN_LAT_LON,
                 details={"ground_cover": cover.counts()}, spec=str(seed))


def _read_roads(path: Path, highways: tuple[str, ...]):
    """(network, origin_lat_lon, kind) from a road file; UserError for anything wrong with it."""
    name = path.name.lower()
    if not path.exists():
        raise UserError(f"road file {path} does not exist; give a world seed (e.g. 0) or the path of an "
                        f"{ROAD_FILES_TEXT} file")
    if not path.is_file():
        raise UserError(f"{path} is not a file; give a world seed or the path of an {ROAD_FILES_TEXT} file")
    if name.endswith(".osm.pbf") or name.endswith(".pbf"):
        return (*read_osm_pbf(path, highways), "osm-pbf")
    readers = {".osm": (read_osm_xml, "osm-xml"), ".geojson": (read_geojson, "geojson"),
               ".json": (read_geojson, "geojson"), ".shp": (read_shapefile, "shapefile"),
               ".gpkg": (read_geopackage, "geopackage"), ".graphml": (read_graphml, "graphml")}
    reader = readers.get(path.suffix.lower())
    if reader is None:
        raise UserError(f"{path}: unknown road file type; use {ROAD_FILES_TEXT}")
    return (*reader[0](path, highways), reader[1])


def imported_world(path, orthophoto: str | None = None, gsd_m: float | None = None,
                   highways: tuple[str, ...] = DEFAULT_HIGHWAYS) -> World:
    """A world from a road file (its roads of the ``highways`` classes), with procedural ground
    cover or an orthophoto as the ground."""
    path = Path(path)
    network, origin, kind = _read_roads(path, tuple(highways))
    details: dict = {"road_file": str(path)}
    if tuple(highways) != DEFAULT_HIGHWAYS:
        details["highways"] = list(highways)
    if orthophoto is not None:
        ground = load_orthophoto(Path(orthophoto), origin, gsd_m)
        details["orthophoto"] = ground.describe()
    else:
        if gsd_m is not None:
            raise UserError("--gsd applies to an orthophoto; give --orthophoto with it or leave --gsd out")
        cover_seed = zlib.crc32(path.name.encode())
        cover = build_ground_cover(network, cover_seed)
        ground = TiledGround(TileDrawer(network, cover, cover_seed))
        details["ground_cover"] = cover.counts()
    return World(path.stem.removesuffix(".osm"), None, network, ground, origin, source=kind, details=details,
                 spec=str(path))


def load_world(spec: str | int, orthophoto: str | None = None, gsd_m: float | None = None,
               highways: tuple[str, ...] = DEFAULT_HIGHWAYS) -> World:
    """A world from a seed (int or digit string) or a road file path (its roads of the
    patrollable ``highways`` classes, :func:`uavpatrol.sim.road_import.parse_highways`),
    optionally with an orthophoto.

    Raises UserError for a negative seed, a missing, unreadable or malformed file, a file
    without roads, an unknown file type, an orthophoto without a scale, or an orthophoto
    with a procedural world.
    """
    if isinstance(spec, (int, np.integer)) or (isinstance(spec, str) and spec.strip().lstrip("-").isdigit()):
        seed = int(spec)
        if orthophoto is not None:
            raise UserError(f"an orthophoto needs roads that match it: give a road file ({ROAD_FILES_TEXT}) "
                            "as the world, not a seed")
        return procedural_world(seed)
    return imported_world(Path(str(spec)), orthophoto, gsd_m, highways)
