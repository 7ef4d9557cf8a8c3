"""Offline maps for a real flight: a GeoTIFF placed by its georeference, a PNG plus its ground
sample distance, a {z}/{x}/{y} tile folder and an MBTiles file served at /tiles/z/x/y, the
options of ``fly`` that choose them; and the tiles drawn under the track in the browser."""
import math
import sqlite3
import threading
import time
import urllib.error
import urllib.request
from types import SimpleNamespace

import cv2
import numpy as np
import pytest
import tifffile

from uavpatrol.cli.fly import station_map
from uavpatrol.errors import UserError
from uavpatrol.link.geo import GeoOrigin
from uavpatrol.sim.projection import lat_lon_from_xy
from uavpatrol.station.launch import StationConfig, build_station, start_station_thread
from uavpatrol.station.maps import MbTiles, TileFolder, map_from_orthophoto, map_from_tile_source

from station_feed import publish_tick

LON0, LAT0 = 8.0, 47.0  # north-west corner of the GeoTIFF
SCALE_DEG = 1e-5  # per pixel


def write_geotiff(path, width=400, height=300):
    geokeys = (1, 1, 0, 3, 1024, 0, 1, 2, 1025, 0, 1, 1, 2048, 0, 1, 4326)  # geographic, PixelIsArea, WGS84
    tags = [(33550, "d", 3, (SCALE_DEG, SCALE_DEG, 0.0), False),
            (33922, "d", 6, (0.0, 0.0, 0.0, LON0, LAT0, 0.0), False),
            (34735, "H", len(geokeys), geokeys, False)]
    tifffile.imwrite(path, np.full((height, width, 3), 90, np.uint8), photometric="rgb", extratags=tags)
    return path


def pixel_of(view, x_m, y_m):
    a, b, c, d, e, f = view.affine
    return a * x_m + b * y_m + c, d * x_m + e * y_m + f


def test_a_geotiff_is_placed_where_its_georeference_says(tmp_path):
    origin = GeoOrigin(LAT0 - 150 * SCALE_DEG, LON0 + 200 * SCALE_DEG)  # the photo's centre
    view = map_from_orthophoto(write_geotiff(tmp_path / "photo.tif"), origin)
    assert (view.width_px, view.height_px, view.view()["kind"]) == (400, 300, "image")
    for col, row in ((0, 0), (123, 45), (399, 299)):
        lat, lon = LAT0 - (row + 0.5) * SCALE_DEG, LON0 + (col + 0.5) * SCALE_DEG  # the pixel's centre
        u, v = pixel_of(view, *origin.to_enu(lat, lon))  # through the flight's own local frame
        assert (u, v) == (pytest.approx(col, abs=0.02), pytest.approx(row, abs=0.02))


def test_a_png_with_a_ground_sample_distance_is_centred_on_the_origin(tmp_path):
    cv2.imwrite(str(tmp_path / "photo.png"), np.full((100, 200, 3), 90, np.uint8))
    view = map_from_orthophoto(tmp_path / "photo.png", GeoOrigin(47.0, 8.0), gsd_m=0.5)
    assert pixel_of(view, 0.0, 0.0) == (pytest.approx(99.5, abs=1e-3), pytest.approx(49.5, abs=1e-3))
    # 2 px per metre on the ground, north up: 50 m east is the east edge, 25 m north the top edge
    # (ground metres on the WGS84 ellipsoid; the flight's frame is GeoOrigin's sphere, 0.18 % off at 47 deg)
    lat, lon = lat_lon_from_xy(50.0, 25.0, (47.0, 8.0))
    assert pixel_of(view, *GeoOrigin(47.0, 8.0).to_enu(lat, lon)) == (pytest.approx(199.5, abs=0.01),
                                                                      pytest.approx(-0.5, abs=0.01))
    assert pixel_of(view, 50.0, 25.0)[0] == pytest.approx(199.68, abs=0.01)


def tile_png(z, x, y) -> bytes:
    image = np.full((256, 256, 3), (40 * z % 256, x % 256, y % 256), np.uint8)
    return cv2.imencode(".png", image)[1].tobytes()


def test_a_tile_folder_serves_its_tiles_by_zoom_column_and_row(tmp_path):
    (tmp_path / "tiles" / "17" / "68478").mkdir(parents=True)
    (tmp_path / "tiles" / "17" / "68478" / "45779.png").write_bytes(tile_png(17, 68478, 45779))
    (tmp_path / "tiles" / "notes").mkdir()
    tiles = TileFolder(tmp_path / "tiles")
    assert tiles.zooms == [17]
    assert tiles.tile(17, 68478, 45779) == (tile_png(17, 68478, 45779), "image/png")
    assert tiles.tile(17, 68478, 45780) is None and tiles.tile(16, 1, 1) is None
    with pytest.raises(UserError, match="no zoom folders"):
        TileFolder(tmp_path / "tiles" / "notes")


def write_mbtiles(path, tiles):
    db = sqlite3.connect(path)
    db.execute("CREATE TABLE metadata (name TEXT, value TEXT)")
    db.execute("CREATE TABLE tiles (zoom_level INTEGER, tile_column INTEGER, tile_row INTEGER, tile_data BLOB)")
    db.executemany("INSERT INTO metadata VALUES (?, ?)", [("name", "test area"), ("format", "png")])
    for z, x, y in tiles:  # rows from the south (TMS), as MBTiles has them
        db.execute("INSERT INTO tiles VALUES (?, ?, ?, ?)", (z, x, (1 << z) - 1 - y, tile_png(z, x, y)))
    db.commit()
    db.close()
    return path


def test_an_mbtiles_file_serves_tiles_with_rows_from_the_north(tmp_path):
    tiles = MbTiles(write_mbtiles(tmp_path / "area.mbtiles", [(16, 34239, 22889), (17, 68478, 45779)]))
    assert (tiles.zooms, tiles.name, tiles.media_type) == ([16, 17], "test area", "image/png")
    assert tiles.tile(17, 68478, 45779) == (tile_png(17, 68478, 45779), "image/png")
    assert tiles.tile(17, 68478, (1 << 17) - 1 - 45779) is None  # not the TMS row
    (tmp_path / "not.mbtiles").write_bytes(b"plain text, not SQLite" * 10)
    with pytest.raises(UserError, match="not an MBTiles file"):
        MbTiles(tmp_path / "not.mbtiles")


def test_the_station_serves_offline_tiles_and_nothing_else(tmp_path):
    tiles = MbTiles(write_mbtiles(tmp_path / "area.mbtiles", [(17, 68478, 45779)]))
    view = map_from_tile_source(tiles, GeoOrigin(47.0, 8.0))
    assert view.view() == {"kind": "tiles", "tile_url": "/tiles/{z}/{x}/{y}", "origin_lat_deg": 47.0,
                           "origin_lon_deg": 8.0, "name": "test area", "offline": True, "min_zoom": 17,
                           "max_zoom": 17}
    assert view.tile_origin is None  # the page's content policy stays 'self'
    station = start_station_thread(build_station(StationConfig(port=0), map_view=view), port=0)
    try:
        with urllib.request.urlopen(f"{station.url}tiles/17/68478/45779") as reply:
            assert reply.status == 200 and reply.headers["Content-Type"] == "image/png"
            assert reply.read() == tile_png(17, 68478, 45779)
        with pytest.raises(urllib.error.HTTPError) as missing:
            urllib.request.urlopen(f"{station.url}tiles/17/68478/45780")
        assert missing.value.code == 404
    finally:
        station.stop()


def args(**given):
    return SimpleNamespace(**{"map_image": None, "map_extent": None, "map_gsd": None, "map_tiles": None, **given})


@pytest.mark.parametrize("given,origin,message", [
    (dict(map_image="a.tif", map_tiles="tiles"), None, "not both"),
    (dict(map_gsd=0.5), None, "give the image too"),
    (dict(map_image="a.png", map_extent="0,0,10,10", map_gsd=0.5), None, "not both"),
    (dict(map_tiles="tiles"), None, "--geo-origin"),
    (dict(map_image="photo.tif"), None, "--geo-origin"),
    (dict(map_image="photo.png"), GeoOrigin(47.0, 8.0), "carries no georeference"),
    (dict(map_tiles="missing-folder"), GeoOrigin(47.0, 8.0), "does not exist"),
])
def test_map_options_that_do_not_go_together_are_refused(given, origin, message):
    with pytest.raises(UserError, match=message):
        station_map(args(**given), None, origin)


def test_fly_map_options_choose_the_source(tmp_path):
    write_geotiff(tmp_path / "photo.tif")
    origin = GeoOrigin(LAT0 - 150 * SCALE_DEG, LON0 + 200 * SCALE_DEG)
    assert station_map(args(map_image=str(tmp_path / "photo.tif")), None, origin).name == "photo.tif"
    write_mbtiles(tmp_path / "area.mbtiles", [(17, 1, 1)])
    assert station_map(args(map_tiles=str(tmp_path / "area.mbtiles")), None, origin).view()["offline"] is True


def test_the_station_command_takes_offline_tiles_around_its_map_origin(tmp_path):
    from uavpatrol.cli.station import chosen_map

    write_mbtiles(tmp_path / "area.mbtiles", [(17, 1, 1)])
    given = dict(map_image=None, map_extent=None, tile_url=None, map_tiles=str(tmp_path / "area.mbtiles"))
    view = chosen_map(SimpleNamespace(**given, map_origin="47.0,8.0"))
    assert (view.view()["offline"], view.origin_lat_deg, view.origin_lon_deg) == (True, 47.0, 8.0)
    with pytest.raises(UserError, match="--map-tiles needs --map-origin"):
        chosen_map(SimpleNamespace(**given, map_origin=None))
    with pytest.raises(UserError, match="not both"):
        chosen_map(SimpleNamespace(**{**given, "tile_url": "https://t.example/{z}/{x}/{y}.png"}, map_origin="47,8"))
    assert chosen_map(SimpleNamespace(**{**given, "map_tiles": None}, map_origin=None)) is None  # the world's map


def render_tiles(world, origin: GeoOrigin, folder, zoom: int, radius_m: float) -> int:
    """World ``world``'s ground as {zoom}/{x}/{y}.png tiles around ``origin``: what a tile
    downloader leaves for an area. Returns the number of tiles."""
    n = 1 << zoom

    def local(tx, ty):
        lon = tx / n * 360.0 - 180.0
        lat = math.degrees(math.atan(math.sinh(math.pi * (1 - 2 * ty / n))))
        return origin.to_enu(lat, lon)

    def tile_of(x_m, y_m):
        lat, lon = origin.to_geodetic(x_m, y_m)
        r = math.radians(lat)
        return (lon + 180.0) / 360.0 * n, (1 - math.log(math.tan(r) + 1 / math.cos(r)) / math.pi) / 2 * n

    (x0, y0), (x1, y1) = tile_of(-radius_m, radius_m), tile_of(radius_m, -radius_m)
    count = 0
    for tx in range(int(x0), int(x1) + 1):
        for ty in range(int(y0), int(y1) + 1):
            corners = np.array([local(tx, ty), local(tx + 1, ty), local(tx, ty + 1)], np.float32)
            pixels = np.array([[-0.5, -0.5], [255.5, -0.5], [-0.5, 255.5]], np.float32)
            tile_from_ground = np.vstack([cv2.getAffineTransform(corners, pixels), [0.0, 0.0, 1.0]])
            image = world.render_view(tile_from_ground, 256, 256)
            (folder / str(zoom) / str(tx)).mkdir(parents=True, exist_ok=True)
            cv2.imwrite(str(folder / str(zoom) / str(tx) / f"{ty}.png"), image)
            count += 1
    return count


@pytest.mark.slow
def test_offline_tiles_are_drawn_under_the_track_in_the_browser(browser, artifacts, tmp_path):
    from uavpatrol.runtime.bus import MessageBus
    from uavpatrol.sim.world import load_world

    world = load_world(0)
    origin = GeoOrigin(*world.origin_lat_lon)
    for zoom in (16, 17):
        render_tiles(world, origin, tmp_path / "tiles", zoom, 400.0)
    bus = MessageBus()
    station = start_station_thread(build_station(StationConfig(port=0), bus=bus,
                                                 map_view=map_from_tile_source(TileFolder(tmp_path / "tiles"),
                                                                               origin)), port=0)
    context = browser.new_context(viewport={"width": 1280, "height": 720}, bypass_csp=True)
    page = context.new_page()
    errors, tiles_loaded = [], []
    page.on("pageerror", lambda exc: errors.append(str(exc)))
    page.on("response", lambda r: tiles_loaded.append(r.status) if "/tiles/" in r.url else None)
    stop = threading.Event()

    def fly():
        for i in range(600):
            if stop.is_set():
                return
            a = i * 0.02
            publish_tick(bus, i, 150 * math.cos(a), 150 * math.sin(a), a + math.pi / 2)
            time.sleep(0.05)

    flying = threading.Thread(target=fly, daemon=True)
    try:
        page.goto(station.url)
        page.wait_for_function("window.station.metrics.connects === 1", timeout=10_000)
        flying.start()
        page.wait_for_function("document.querySelector('#map-note').textContent === 'offline tiles: tiles'",
                               timeout=10_000)
        page.wait_for_function("[...tileCache.values()].filter(img => img.complete && img.naturalWidth).length >= 4",
                               timeout=15_000)
        time.sleep(3.0)  # a longer track for the screenshot
        assert tiles_loaded and set(tiles_loaded) <= {200, 404} and tiles_loaded.count(200) >= 4
        # the map canvas shows the tiles (the world's green and grey ground), not the grid's flat colour
        colours = page.evaluate("""() => {
            const c = document.querySelector('#map-base');
            const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
            const seen = new Set();
            for (let i = 0; i < d.length; i += 4 * 997) seen.add(`${d[i] >> 4},${d[i + 1] >> 4},${d[i + 2] >> 4}`);
            return seen.size; }""")
        assert colours > 20
        page.screenshot(path=str(artifacts / "offline_tiles_1280x720.png"))
    finally:
        stop.set()
        context.close()
        station.stop()
    assert errors == []
