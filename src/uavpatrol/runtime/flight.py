"""One flight, as ``uavpatrol fly`` runs it: open the link, take off, fly the loop, land the log.

- :func:`open_link` builds a :class:`~uavpatrol.link.base.DroneLink` from a ``--link`` text:
  ``sim`` (127.0.0.1:5760), ``sim:HOST:PORT``, ``mavlink:URL`` (``udp://127.0.0.1:14540``,
  ``udpout://``, ``tcp://``, ``/dev/ttyACM0:57600``), ``djiapp:HOST[:PORT]`` (6665).
- instructions files are read by :mod:`uavpatrol.runtime.operator_inputs`.
- :func:`fly` ties them together with the pilot, the flight log and the message bus.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass
from pathlib import Path

from uavpatrol.control.config import ControllerConfig
from uavpatrol.control.instruction_file import TimedInput
from uavpatrol.control.instructions import Instruction
from uavpatrol.errors import UserError
from uavpatrol.fileio import read_json
from uavpatrol.link.base import DroneLink, LinkError
from uavpatrol.link.geo import GeoOrigin
from uavpatrol.runtime.bus import MessageBus
from uavpatrol.runtime.flightlog import FlightLogWriter, flight_header
from uavpatrol.runtime.loop import LoopConfig, RuntimeLoop, operator_stop
from uavpatrol.runtime.operator_inputs import timed_operator
from uavpatrol.messages import Operator
from uavpatrol.runtime.pilot import Pilot
from uavpatrol.runtime.watchdog import WatchdogConfig

LINK_FORMS = "sim, sim:HOST:PORT, mavlink:udp://HOST:PORT, djiapp:HOST:PORT"


def _host_port(text: str, default_port: int, spec: str) -> tuple[str, int]:
    host, sep, port = text.rpartition(":")
    if not sep:
        return text, default_port
    if not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise UserError(f"--link {spec!r}: {text!r} is not HOST:PORT; use one of {LINK_FORMS}")
    return host, int(port)


def open_link(spec: str, video_url: str | None = None, dji_telemetry_port: int = 6666,
              geo_origin: GeoOrigin | None = None) -> DroneLink:
    """The link a ``--link`` text names (not yet connected); UserError for anything else."""
    from uavpatrol.link.djiapp import DjiAppLink
    from uavpatrol.link.mavlink import MavlinkLink
    from uavpatrol.link.sim import DEFAULT_PORT, SimLink

    kind, _, rest = spec.partition(":")
    if kind == "sim":
        if video_url:
            raise UserError("--video is for mavlink and djiapp links; the sim link carries its own frames")
        return SimLink(*_host_port(rest, DEFAULT_PORT, spec)) if rest else SimLink()
    if kind == "mavlink" and rest:
        try:
            return MavlinkLink(rest, video_url=video_url, geo_origin=geo_origin)
        except ValueError as exc:
            raise UserError(f"--link {spec!r}: {exc}") from exc
    if kind == "djiapp" and rest:
        host, port = _host_port(rest, 6665, spec)
        return DjiAppLink(host, port, telemetry_port=dji_telemetry_port, video_url=video_url, geo_origin=geo_origin)
    raise UserError(f"--link {spec!r} not understood; use one of {LINK_FORMS}")


def load_geofence(path, origin=None) -> tuple[tuple[float, float], ...]:
    """A geofence polygon in local ENU metres from a JSON file: ``{"points_m": [[x, y], ...]}``
    (metres in the flight's frame) or a GeoJSON Polygon / Feature / FeatureCollection in
    lon/lat degrees (converted with ``origin``, a :class:`uavpatrol.link.geo.GeoOrigin`).
    UserError naming the file for anything else."""
    data = read_json(path, "geofence")
    try:
        if isinstance(data, dict) and "points_m" in data:
            points = [(float(x), float(y)) for x, y in data["points_m"]]
        else:
            geometry = data
            if isinstance(geometry, dict) and geometry.get("type") == "FeatureCollection":
                geometry = geometry["features"][0]
            if isinstance(geometry, dict) and geometry.get("type") == "Feature":
                geometry = geometry["geometry"]
            if not (isinstance(geometry, dict) and geometry.get("type") == "Polygon"):
                raise ValueError("expected {\"points_m\": [[x, y], ...]} or a GeoJSON Polygon")
            if origin is None:
                raise ValueError("a GeoJSON geofence is in lon/lat; give --geo-origin LAT,LON (or --world) to place it")
            points = [origin.to_enu(float(lat), float(lon)) for lon, lat, *_ in geometry["coordinates"][0]]
    except (KeyError, IndexError, TypeError, ValueError) as exc:
        raise UserError(f"geofence {path}: {exc}") from exc
    if len(points) > 1 and points[0] == points[-1]:
        points = points[:-1]  # GeoJSON rings repeat their first vertex
    if len(points) < 3 or not all(math.isfinite(v) for p in points for v in p):
        raise UserError(f"geofence {path}: a polygon needs at least 3 finite vertices, got {len(points)}")
    return tuple(points)


def safety_limits(config: ControllerConfig, max_speed_mps: float | None = None,
                  max_distance_m: float | None = None, low_battery_pct: float | None = None,
                  geofence_m=None) -> ControllerConfig:
    """``config`` with the user's limits (None keeps a value); the cruise speed is capped at
    the speed limit. UserError for a limit outside the controller's ranges."""
    changes = {}
    if max_speed_mps is not None:
        changes.update(max_forward_mps=max_speed_mps, return_speed_mps=min(config.return_speed_mps, max_speed_mps),
                       cruise_speed_mps=min(config.cruise_speed_mps, max_speed_mps))
    if max_distance_m is not None:
        changes["max_distance_from_home_m"] = max_distance_m
    if low_battery_pct is not None:
        changes["low_battery_fraction"] = low_battery_pct / 100.0
    if geofence_m is not None:
        changes["geofence_m"] = tuple(geofence_m)
    try:
        return dataclasses.replace(config, **changes)
    except ValueError as exc:
        raise UserError(f"{exc} (check --max-speed, --max-distance, --low-battery and --geofence)") from exc


def link_limits(config: ControllerConfig, link: DroneLink) -> ControllerConfig:
    """``config`` with its yaw-rate limit tightened to what ``link`` can command (the DJI
    app's full yaw stick is 30 deg/s): the controller then plans with the yaw rate the drone
    will fly, and the log holds the commands it is actually sent."""
    if link.max_yaw_rate_rps is None or link.max_yaw_rate_rps >= config.max_yaw_rate_rps:
        return config
    return dataclasses.replace(config, max_yaw_rate_rps=link.max_yaw_rate_rps)


SLOWEST_CLIMB_MPS = 1.0
"""The slowest take-off climb [m/s] planned for (PX4's MPC_TKO_SPEED defaults to 1.5 m/s)."""
TAKEOFF_MARGIN_S = 30.0
"""Time [s] for arming, mode changes and the climb's start and end, beyond the climb."""


def takeoff_timeout_s(altitude_m: float) -> float:
    """How long [s] a take-off to ``altitude_m`` [m] may take before it counts as failed:
    ``TAKEOFF_MARGIN_S + altitude / SLOWEST_CLIMB_MPS`` (90 s to 60 m). A fixed 30 s
    failed PX4's 1.5 m/s take-off to 60 m (40 s of climb)."""
    return TAKEOFF_MARGIN_S + max(0.0, float(altitude_m)) / SLOWEST_CLIMB_MPS


@dataclass(frozen=True)
class FlightPlan:
    """Everything :func:`fly` needs besides the link and the policy."""

    altitude_m: float = 60.0
    instructions: tuple[Instruction, ...] = ()
    timed: tuple[TimedInput, ...] = ()
    """Inputs given during the flight, each at its ``time_s`` on the flight clock."""
    controller: ControllerConfig = ControllerConfig()
    watchdog: WatchdogConfig = WatchdogConfig()
    loop: LoopConfig = LoopConfig()
    log_path: str | None = None
    connect_timeout_s: float = 15.0
    takeoff_timeout_s: float | None = None
    """Longest take-off [s]; None: :func:`takeoff_timeout_s` of the altitude."""
    video: str | None = None
    """The camera stream (``--video``), named when it delivers no frame before take-off."""
    record_dir: str | None = None
    """Where to record the camera at full resolution with telemetry (and a MAVLink ``.tlog``),
    for later labelling (:mod:`uavpatrol.runtime.recorder`); None: no recording."""


def fly(link: DroneLink, policy, plan: FlightPlan, bus: MessageBus | None = None) -> dict:
    """Check, connect, take off, fly until the duration ends, the patrol lands or Ctrl-C
    (an operator stop: the drone holds), then disconnect. Returns the loop's statistics plus
    the log path. Every message goes to ``bus`` (give the ground station's, to watch the flight).

    Before anything arms (:mod:`uavpatrol.runtime.preflight`): the policy answers a test
    frame with finite numbers, the link connects and reports a position (the home point),
    the flight log opens and the camera delivers a frame; a failure is a UserError and the
    drone stays on the ground. With ``plan.record_dir`` the camera and telemetry are
    recorded from then on (:mod:`uavpatrol.runtime.recorder`; its summary is the
    statistics' ``recording``)."""
    from uavpatrol.runtime import preflight
    from uavpatrol.runtime.recorder import FlightRecorder

    bus = bus or MessageBus()
    preflight.check_policy(policy)
    if plan.record_dir:
        try:
            Path(plan.record_dir).mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise UserError(f"cannot record the flight in {plan.record_dir} ({exc.strerror}); give --record a "
                            "writable folder") from exc
        link.record_wire(Path(plan.record_dir) / "flight.tlog")
    try:
        link.connect(plan.connect_timeout_s)
    except LinkError as exc:
        raise UserError(str(exc)) from exc
    writer = recorder = None
    try:
        first = preflight.wait_telemetry(link, plan.connect_timeout_s)
        home_m = (first.x_m, first.y_m)
        controller = link_limits(plan.controller, link)
        pilot = Pilot(controller, plan.watchdog, link.expected_telemetry_period_s, home_m,
                      list(plan.instructions))
        if plan.log_path:
            try:
                writer = FlightLogWriter(plan.log_path, flight_header(
                    link.name, controller, plan.watchdog, link.expected_telemetry_period_s, home_m,
                    plan.instructions))
            except OSError as exc:
                raise UserError(f"cannot write the flight log {plan.log_path} ({exc.strerror}); nothing was armed: "
                                "give --log a writable file") from exc
            bus.add_callback(writer.write)
        preflight.wait_frame(link, plan.connect_timeout_s, plan.video)
        if plan.record_dir:
            recorder = FlightRecorder(link, plan.record_dir).start()
        try:
            timeout = plan.takeoff_timeout_s if plan.takeoff_timeout_s is not None else takeoff_timeout_s(
                plan.altitude_m)
            link.arm_and_takeoff(plan.altitude_m, timeout_s=timeout)
        except LinkError as exc:
            raise UserError(f"take-off failed: {exc}") from exc
        loop = RuntimeLoop(link, policy, pilot, bus, plan.loop, [timed_operator(t) for t in plan.timed])
        try:
            stats = loop.run()
        except KeyboardInterrupt:
            operator_stop(bus)
            time.sleep(0.2)
            loop.stop()
            # the loop that would have logged the stop is gone: log it here
            bus.publish(Operator(action="stop", time_s=loop.now_s()))
            stats = {"ticks": -1, "interrupted": True}
        stats["log"] = plan.log_path
        stats["state"] = pilot.state
        if recorder is not None:
            stats["recording"], recorder = recorder.stop(), None
        return stats
    finally:
        if recorder is not None:
            recorder.stop()
        link.disconnect()
        if writer is not None:
            writer.close()
