"""``uavpatrol station``: serve the ground-station page (watch and steer a patrol)."""

from __future__ import annotations

from uavpatrol.errors import UserError


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "station", help="serve the ground-station web page (offline, on 127.0.0.1 by default)",
        description="Serve the ground station: a local web page with the map, the drone, instructions, "
                    "the camera view with the prediction overlay and the status; simulated patrols can be "
                    "started from the page. Binding to an address other than loopback needs --token.")
    p.add_argument("--host", default="127.0.0.1", help="address to bind (default 127.0.0.1)")
    p.add_argument("--port", type=int, default=8765, help="TCP port (default 8765; 0 = any free port)")
    p.add_argument("--token", default=None,
                   help="token that control actions must present (required off loopback); open the page "
                        "as http://HOST:PORT/#token=TOKEN or type it into the page")
    p.add_argument("--world", action="append", default=None, metavar="SEED_OR_FILE",
                   help="world offered for simulated patrols, and shown as the map (repeatable; default 0)")
    p.add_argument("--model", action="append", default=None, metavar="RUN_OR_FILE",
                   help="model offered for simulated patrols besides the simulator-truth 'oracle' (repeatable; "
                        "default: the shipped model)")
    p.add_argument("--map-image", default=None, help="show this orthophoto or map image instead of the world's map")
    p.add_argument("--map-extent", default=None, metavar="WEST,SOUTH,EAST,NORTH",
                   help="world extent of --map-image in metres")
    p.add_argument("--tile-url", default=None,
                   help="online map tiles, e.g. https://tile.example.org/{z}/{x}/{y}.png (needs --map-origin)")
    p.add_argument("--map-tiles", default=None, metavar="DIR|FILE.mbtiles",
                   help="offline map tiles: a {z}/{x}/{y}.png folder or an MBTiles file, served by the station "
                        "itself (needs --map-origin)")
    p.add_argument("--map-origin", default=None, metavar="LAT,LON", help="WGS84 origin of the world frame for tiles")
    p.add_argument("--position-uncertainty-m", type=float, default=5.0,
                   help="radius [m] of the drone's position-uncertainty circle (default 5)")
    p.set_defaults(handler=run)


def _floats(text: str, count: int, option: str) -> tuple[float, ...]:
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        values = ()
    if len(values) != count:
        raise UserError(f"{option} needs {count} comma-separated numbers, got {text!r}")
    return values


def offered_models(given) -> tuple[str, ...]:
    """The models the page offers: the simulator-truth 'oracle', then the --model ones, or
    without any the shipped model (where it is present)."""
    from uavpatrol.models.shipped import DEFAULT_MODEL

    return ("oracle", *(given or ([str(DEFAULT_MODEL)] if DEFAULT_MODEL.is_file() else [])))


def chosen_map(args):
    """The map the options name (``--map-image``, ``--map-tiles``, ``--tile-url``), or None
    for the first world's. UserError for a missing extent or origin."""
    from uavpatrol.link.geo import GeoOrigin
    from uavpatrol.station.maps import map_from_image, map_from_tile_source, map_from_tiles, open_tile_source

    if args.map_image:
        if not args.map_extent:
            raise UserError("--map-image needs --map-extent WEST,SOUTH,EAST,NORTH (metres of the world frame)")
        return map_from_image(args.map_image, _floats(args.map_extent, 4, "--map-extent"))
    if args.map_tiles and args.tile_url:
        raise UserError("give --map-tiles (offline) or --tile-url (online), not both")
    if args.map_tiles or args.tile_url:
        option = "--map-tiles" if args.map_tiles else "--tile-url"
        if not args.map_origin:
            raise UserError(f"{option} needs --map-origin LAT,LON (the WGS84 point at world x = y = 0)")
        lat, lon = _floats(args.map_origin, 2, "--map-origin")
        if args.tile_url:
            return map_from_tiles(args.tile_url, lat, lon)
        try:
            origin = GeoOrigin(lat, lon)
        except ValueError as exc:
            raise UserError(f"--map-origin: {exc}") from None
        return map_from_tile_source(open_tile_source(args.map_tiles), origin)
    return None


def run(args) -> int:
    from uavpatrol.station.launch import StationConfig, build_station, listening_socket, serve_socket

    worlds = tuple(args.world or ["0"])
    config = StationConfig(host=args.host, port=args.port, token=args.token,
                           position_uncertainty_m=args.position_uncertainty_m,
                           worlds=tuple(int(w) if w.isdigit() else w for w in worlds),
                           models=offered_models(args.model))
    sock = listening_socket(config.host, config.port, config.token)  # a busy port fails before the map is drawn
    from uavpatrol.station.simulated import SimulatedPatrols

    patrols = SimulatedPatrols(models=config.models, worlds=config.worlds)
    map_view = chosen_map(args) or patrols.map_of(config.worlds[0])
    hub = build_station(config, map_view=map_view, patrol_starter=patrols.start)
    print(f"ground station on http://{args.host}:{sock.getsockname()[1]}/"
          + ("  (control needs the token)" if args.token else ""), flush=True)
    serve_socket(hub, sock)
    return 0
