"""``uavpatrol simulate serve`` (formerly ``simulate-serve``): the simulator as its own process,
flown over real protocols."""

from __future__ import annotations

import signal

from uavpatrol.cli.common import frame_size
from uavpatrol.errors import UserError


def register_serve(commands) -> None:
    """The ``serve`` command of the ``simulate`` group (:mod:`uavpatrol.cli.simulate`)."""
    p = commands.add_parser(
        "serve", help="run the simulator as a drone: sim protocol, MAVLink, DJI app, MJPEG video",
        description="Serve one simulated drone until Ctrl-C. Fly it with `uavpatrol fly --link sim`, "
                    "`--link mavlink:udp://127.0.0.1:14540 --video http://127.0.0.1:8554/video.mjpg`, or "
                    "`--link djiapp:127.0.0.1:6665 --video ...`.")
    p.add_argument("--world", default="0", help="world seed (0-999 train/tune, >= 1000 evaluation) or road file")
    p.add_argument("--seed", type=int, default=0, help="episode seed: start road, GPS noise, camera effects")
    p.add_argument("--host", default="127.0.0.1", help="address the TCP / HTTP endpoints bind (default 127.0.0.1)")
    p.add_argument("--port", type=int, default=5760, help="sim-protocol TCP port (default 5760; -1 = off)")
    p.add_argument("--mavlink", default="udpout:127.0.0.1:14540",
                   help="where the MAVLink side sends, pymavlink form (default udpout:127.0.0.1:14540; 'off')")
    p.add_argument("--autopilot", choices=("px4", "ardupilot"), default="px4", help="MAVLink dialect of modes")
    p.add_argument("--dji-port", type=int, default=6665, help="DJI-app mission port (default 6665; -1 = off)")
    p.add_argument("--dji-station-port", type=int, default=6666, help="station port the app sends telemetry to")
    p.add_argument("--dji-telemetry-period", type=float, default=0.1,
                   help="seconds between app telemetry messages (default 0.1; the authors' app: 2)")
    p.add_argument("--video-port", type=int, default=8554, help="MJPEG camera port (default 8554; -1 = off)")
    p.add_argument("--altitude", type=float, default=60.0, help="patrol altitude [m]")
    p.add_argument("--on-ground", action="store_true", help="start landed and disarmed (arm + take off first)")
    p.add_argument("--prearm-wait", type=float, default=0.0, metavar="S",
                   help="refuse to arm for this many seconds after start, with the autopilot's pre-arm "
                        "STATUSTEXT (as one still waiting for a position estimate; default 0)")
    p.add_argument("--setpoint-timeout", type=float, default=None, metavar="S",
                   help="seconds the MAVLink side flies the last velocity setpoint on when they stop "
                        "(default: ArduPilot's GUID_TIMEOUT 3, PX4's COM_OF_LOSS_T 1)")
    p.add_argument("--no-gps-noise", action="store_true", help="report the true position instead of a GPS fix")
    p.add_argument("--camera", default="400x225", metavar="WxH",
                   help="camera frame size [px] (default 400x225; a walker to label wants 640x360 at 30 m)")
    p.add_argument("--walker", action="store_true",
                   help="film a navigator walking the road 4 m behind the point below the drone, at its pace, "
                        "so that a flight recorded with `fly --record` labels with `uavpatrol label`")
    p.add_argument("--walker-truth", metavar="CSV",
                   help="with --walker: write each step's exact walker box and labels here at the end")
    p.add_argument("--duration", type=float, help="stop after this many seconds")
    p.set_defaults(handler=run)


def run(args) -> int:
    from uavpatrol.sim.env import EnvConfig, GpsConfig, PatrolEnv
    from uavpatrol.sim.lead_walker import LeadWalkerConfig
    from uavpatrol.sim.server import ServeConfig, SimServer
    from uavpatrol.sim.world import load_world

    def port(value):
        return None if value < 0 else value

    if args.walker_truth and not args.walker:
        raise UserError("--walker-truth writes the walker's truth: give --walker too")
    width, height = frame_size(args.camera, "--camera")
    try:
        config = ServeConfig(host=args.host, sim_port=port(args.port),
                             mavlink=None if args.mavlink == "off" else args.mavlink, autopilot=args.autopilot,
                             dji_app_port=port(args.dji_port), dji_station_port=args.dji_station_port,
                             dji_telemetry_period_s=args.dji_telemetry_period, video_port=port(args.video_port),
                             start_flying=not args.on_ground, duration_s=args.duration,
                             prearm_wait_s=args.prearm_wait, setpoint_timeout_s=args.setpoint_timeout,
                             walker=LeadWalkerConfig() if args.walker else None)
        env = PatrolEnv(load_world(int(args.world) if args.world.isdigit() else args.world),
                        EnvConfig(width_px=width, height_px=height, altitude_m=args.altitude,
                                  gps=GpsConfig(enabled=not args.no_gps_noise), observation_order="bgr"))
    except ValueError as exc:
        raise UserError(str(exc)) from exc
    server = SimServer(env, config, seed=args.seed)
    try:
        server.open()
    except OSError as exc:
        raise UserError(f"cannot open the simulator's endpoints ({exc}); free the ports or choose others") from exc
    if config.sim_port is not None:
        print(f"sim protocol    tcp://{args.host}:{server.sim_server.port}   (uavpatrol fly --link sim:{args.host}:"
              f"{server.sim_server.port})")
    if config.mavlink:
        print(f"MAVLink ({args.autopilot})  sending to {config.mavlink}")
    if config.dji_app_port is not None:
        print(f"DJI app         missions on {args.host}:{config.dji_app_port}, telemetry to the station's "
              f":{config.dji_station_port}")
    if server.video_server is not None:
        print(f"camera          {server.video_server.url}")
    signal.signal(signal.SIGTERM, lambda *_: server.stop())
    try:
        server.run()
    except KeyboardInterrupt:
        pass
    finally:
        server.close()
    if args.walker_truth:
        print(f"walker truth    {server.write_walker_truth(args.walker_truth)} ({len(server.walker_truth)} steps)")
    scores = server.mean_scores()
    if scores is not None:
        print(f"patrol scores over {len(server.scores)} steps: direction {scores[0]:.1f}, translation {scores[1]:.1f}")
    return 0
