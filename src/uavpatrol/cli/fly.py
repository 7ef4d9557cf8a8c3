"""``uavpatrol fly``: fly a patrol with a policy over any drone link (sim, MAVLink, DJI app)."""

from __future__ import annotations

import argparse
import contextlib
import datetime
import signal

from uavpatrol.errors import UserError


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "fly", help="fly a patrol: policy + controller at 10 Hz over a drone link",
        description="Fly a patrol over a drone link. --link sim (the simulator of `uavpatrol simulate serve`), "
                    "sim:HOST:PORT, mavlink:udp://127.0.0.1:14540 (PX4 / ArduPilot or the simulator), or "
                    "djiapp:HOST:6665 (the authors' DJI Android app protocol). Ctrl-C stops the drone (hold).")
    p.add_argument("--link", default="sim", help="sim | sim:HOST:PORT | mavlink:URL | djiapp:HOST:PORT")
    p.add_argument("--model", default=None,
                   help="RUN folder, .pt or .onnx model, or 'oracle' (simulator truth); default: the shipped model")
    p.add_argument("--world", help="world seed or road file (.osm, .geojson, ...): needed by --model oracle, and the "
                                   "station's map (a real flight's roads from an OSM file)")
    p.add_argument("--map-image", metavar="FILE",
                   help="the station's map for a real flight, offline: a GeoTIFF (placed by its georeference), "
                        "or a north-up PNG / JPEG covering --map-extent or of --map-gsd")
    p.add_argument("--map-extent", metavar="WEST,SOUTH,EAST,NORTH",
                   help="what --map-image covers, in the flight's local metres (east / north of --geo-origin)")
    p.add_argument("--map-gsd", type=float, metavar="M/PX",
                   help="metres per pixel of a north-up --map-image centred on --geo-origin")
    p.add_argument("--map-tiles", metavar="DIR|FILE.mbtiles",
                   help="the station's map from offline tiles: a {z}/{x}/{y}.png folder or an MBTiles file "
                        "(placed with --geo-origin or --world)")
    p.add_argument("--instructions", help="JSON instructions (a list, or a route.json): map instructions, and "
                   "phrases, buttons or instructions with a time_s [s of flight] to give them then")
    p.add_argument("--video", help="camera stream for mavlink/djiapp links (rtsp://, http://...mjpg, udp://, "
                                   "a camera index or a file)")
    p.add_argument("--dji-telemetry-port", type=int, default=6666,
                   help="port the DJI app sends its telemetry to (default 6666)")
    p.add_argument("--geo-origin", metavar="LAT,LON",
                   help="WGS84 point of local (0, 0) [deg] (default: the world's origin with --world, else the "
                        "first GPS fix)")
    p.add_argument("--no-edge-refinement", action="store_true",
                   help="fly the network's directions as they are: one network run a frame, without the "
                        "mirror averaging and the road-edge refinement")
    p.add_argument("--altitude", type=float, default=60.0, help="take-off altitude [m] (default 60)")
    p.add_argument("--takeoff-timeout", type=float, default=None, metavar="S",
                   help="longest take-off [s] before fly gives up (default: 30 s + 1 s per metre of altitude)")
    p.add_argument("--controller", metavar="FILE",
                   help='JSON object of controller constants to change, e.g. {"turn_hold_s": 6}; '
                        "--max-speed, --max-distance, --low-battery and --geofence apply on top")
    p.add_argument("--max-speed", type=float, metavar="M/S",
                   help="forward speed limit [m/s], never exceeded (default 10, the paper's range)")
    p.add_argument("--max-distance", type=float, metavar="M",
                   help="return home beyond this distance [m] from the take-off point (default 3000)")
    p.add_argument("--low-battery", type=float, metavar="PCT",
                   help="return home below this battery level [%%] (default 20)")
    p.add_argument("--geofence", metavar="FILE",
                   help="return home outside this polygon: JSON {\"points_m\": [[x, y], ...]} in local metres, "
                        "or a GeoJSON Polygon in lon/lat (placed with --geo-origin or --world)")
    p.add_argument("--duration", type=float, help="stop after this many seconds (default: until Ctrl-C)")
    p.add_argument("--log", help="flight log (JSON lines; default runs/flights/fly-TIME.jsonl)")
    p.add_argument("--record", metavar="DIR",
                   help="record the camera at full resolution with time stamps and telemetry in DIR (frames/, "
                        "frames.csv; flight.tlog over MAVLink), for `uavpatrol label DIR/frames`")
    p.add_argument("--failsafe", choices=("return", "land"), default="return",
                   help="what a drone silent for --failsafe-after seconds is told to do (default return)")
    p.add_argument("--failsafe-after", type=float, default=10.0, help="seconds of silence before it (default 10)")
    p.add_argument("--station", action=argparse.BooleanOptionalAction, default=True,
                   help="serve the ground station page on the flight's messages while flying (default on; "
                        "--no-station: none)")
    p.add_argument("--station-host", default="127.0.0.1",
                   help="address the ground station binds (default 127.0.0.1; any other needs --station-token)")
    p.add_argument("--station-port", type=int, default=8765, help="ground-station port (default 8765; 0 = any free)")
    p.add_argument("--station-token", default=None,
                   help="token the station's control actions must present (required off loopback); open the "
                        "page as http://HOST:PORT/#token=TOKEN")
    p.set_defaults(handler=run)


def _geo_origin(text, world):
    from uavpatrol.link.geo import GeoOrigin

    if text:
        try:
            lat, lon = (float(v) for v in text.split(","))
            return GeoOrigin(lat, lon)
        except ValueError as exc:
            raise UserError(f"--geo-origin {text!r} is not LAT,LON in degrees ({exc})") from None
    return GeoOrigin(*world.origin_lat_lon) if world is not None else None


def station_map(args, world, origin=None):
    """The station's map from ``--map-tiles``, ``--map-image`` (with ``--map-extent`` or
    ``--map-gsd``, or a GeoTIFF), else the world's roads, else None
    (:func:`uavpatrol.station.maps.flight_map`). UserError for a half-given or unreadable map."""
    from uavpatrol.station.maps import flight_map

    extent = None
    if args.map_extent is not None:
        try:
            extent = tuple(float(v) for v in args.map_extent.split(","))
        except ValueError:
            extent = ()
        if len(extent) != 4:
            raise UserError(f"--map-extent needs 4 comma-separated numbers WEST,SOUTH,EAST,NORTH, got "
                            f"{args.map_extent!r}")
    return flight_map(args.map_image, extent, args.map_gsd, args.map_tiles, origin, world)


def _station_config(args):
    """The station's config, checked before anything flies (UserError for an unsafe bind)."""
    if not args.station:
        return None
    from uavpatrol.station.launch import StationConfig

    return StationConfig(host=args.station_host, port=args.station_port, token=args.station_token)


@contextlib.contextmanager
def sigterm_as_interrupt():
    """SIGTERM ends the flight as Ctrl-C does (the drone is told to hold, the log is closed).

    A job started in the background (``cmd &`` in a script, many service managers) has
    SIGINT ignored, so Ctrl-C cannot reach it; ``kill PID`` then stops it cleanly.
    """
    def interrupt(signum, frame):
        raise KeyboardInterrupt(f"signal {signum}")

    previous = signal.signal(signal.SIGTERM, interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def run(args) -> int:
    from uavpatrol.runtime.bus import MessageBus
    from uavpatrol.control.config import ControllerConfig
    from uavpatrol.cli.controller_file import load_controller_config
    from uavpatrol.policy.loading import load_policy
    from uavpatrol.runtime.flight import FlightPlan, fly, load_geofence, open_link, safety_limits
    from uavpatrol.runtime.operator_inputs import load_instructions
    from uavpatrol.runtime.loop import LoopConfig
    from uavpatrol.runtime.watchdog import WatchdogConfig

    if args.takeoff_timeout is not None and not args.takeoff_timeout > 0:
        raise UserError(f"--takeoff-timeout must be positive, got {args.takeoff_timeout}")
    station_config = _station_config(args)
    world = None
    if args.world is not None:
        from uavpatrol.sim.world import load_world

        world = load_world(int(args.world) if args.world.isdigit() else args.world)
    origin = _geo_origin(args.geo_origin, world)
    map_view = station_map(args, world, origin) if station_config is not None else None
    geofence = load_geofence(args.geofence, origin) if args.geofence else None
    base = load_controller_config(args.controller) if args.controller else ControllerConfig()
    controller = safety_limits(base, args.max_speed, args.max_distance, args.low_battery, geofence)
    from uavpatrol.cli.common import default_model
    from uavpatrol.policy.road_edges import DEFAULT_EDGE_REFINEMENT

    model = args.model or str(default_model())
    policy = load_policy(model, world, edges=None if args.no_edge_refinement else DEFAULT_EDGE_REFINEMENT)
    try:
        watchdog = WatchdogConfig(failsafe_after_s=args.failsafe_after, failsafe_action=args.failsafe)
        loop = LoopConfig(duration_s=args.duration)
    except ValueError as exc:
        raise UserError(str(exc)) from exc
    if station_config is not None:
        from uavpatrol.station.launch import live_preview

        loop = live_preview(loop)
    log = args.log or f"runs/flights/fly-{datetime.datetime.now():%Y%m%d-%H%M%S}.jsonl"
    map_instructions, timed = load_instructions(args.instructions) if args.instructions else ((), ())
    plan = FlightPlan(altitude_m=args.altitude, instructions=tuple(map_instructions), timed=tuple(timed),
                      controller=controller, watchdog=watchdog, loop=loop, log_path=log,
                      takeoff_timeout_s=args.takeoff_timeout, video=args.video, record_dir=args.record)
    link = open_link(args.link, args.video, args.dji_telemetry_port, origin)
    bus = MessageBus()
    station = None
    if station_config is not None:
        from uavpatrol.station.launch import build_station, start_station_thread
        hub = build_station(station_config, map_view=map_view, bus=bus)
        station = start_station_thread(hub, station_config.host, station_config.port)
        print(f"ground station on {station.url}" + ("  (control needs the token)" if station_config.token else ""),
              flush=True)
    print(f"flying {model} over {link.name}; Ctrl-C (or SIGTERM) holds the drone and ends the flight",
          flush=True)
    try:
        with sigterm_as_interrupt():
            stats = fly(link, policy, plan, bus)
    finally:
        if station is not None:
            station.stop()
    if stats.get("recording"):
        rec = stats["recording"]
        print(f"recorded {rec['frames']} frames ({rec['skipped']} skipped while writing) in {args.record}; label "
              f"them with `uavpatrol label {args.record}/frames --out DATASET`")
    if stats.get("interrupted"):
        print(f"interrupted: the drone was told to hold; log {stats['log']}")
    else:
        print(f"{stats.get('ticks')} ticks, final state {stats.get('state')}; log {stats['log']}")
    return 0
