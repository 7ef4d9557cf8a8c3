"""The authors' DJI-app protocol: JSON messages in Java ``writeUTF`` frames. Pure codecs.

Two TCP connections (as in the authors' published Android app and Qt station):

- station -> app, the app listens on port :data:`APP_COMMAND_PORT` (6665): mission messages
  ``{"mission": 0}`` take off; ``{"mission": 1, "altitude", "way_point_num", "0Lat",
  "0Lng", "1Lat", ...}`` fly waypoints (indices from 0); ``{"mission": 2, "yaw", "roll",
  "pitch", "throttle"}`` virtual stick, each in [-1, 1], every 100 ms; ``{"mission": 3}``
  virtual stick off (the aircraft hovers).
- app -> station, the station listens on port :data:`STATION_TELEMETRY_PORT` (6666) and the
  app connects to it: about every 2 s one JSON object with any of the sections
  ``"GPS": {"lat", "lon", "altitude", "pitch", "roll", "yaw", "velocityX", "velocityY",
  "velocityZ", "signalLevel"}``, ``"battery": {"percent", "voltage", "current"}``,
  ``"gimbal": {"pitch", "roll", "yaw"}``, ``"camera": {...}`` (free-form, passed on).

Units and signs are the DJI Mobile SDK's: degrees, yaw = compass heading (0 north,
clockwise), velocities NED [m/s] (x north, y east, z down), voltage [V], current [A].

Virtual stick (the app runs the SDK's VELOCITY roll/pitch mode in the BODY coordinate
system, yaw in ANGULAR_VELOCITY, vertical in VELOCITY, and scales the sticks by
:data:`STICK_HORIZONTAL_MPS`, :data:`STICK_YAW_DPS`, :data:`STICK_THROTTLE_MPS`). In that mode
the SDK's ``pitch`` sets the velocity along the body y axis (to the RIGHT) and ``roll``
the velocity along the body x axis (FORWARD) — the SDK documents FlightControlData.pitch
as "velocity along the y-axis" and roll as "along the x-axis", the swap that surprises
every user (dji-sdk/Mobile-SDK-Android issue 30). Yaw is positive clockwise, throttle
positive up. So, from our conventions:

    roll = forward_mps / 10    pitch = right_mps / 10
    yaw = -degrees(yaw_rate_rps) / 30    throttle = up_mps / 2

each clipped to [-1, 1].
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from uavpatrol.link import fields as f
from uavpatrol.link.framing import FramingError, parse_json_object
from uavpatrol.link.geo import GeoOrigin, yaw_from_compass_deg
from uavpatrol.geometry.conventions import world_to_body_velocity
from uavpatrol.messages import MessageError, Telemetry

APP_COMMAND_PORT = 6665
STATION_TELEMETRY_PORT = 6666
STICK_HORIZONTAL_MPS = 10.0
STICK_YAW_DPS = 30.0
STICK_THROTTLE_MPS = 2.0
MISSION_TAKEOFF, MISSION_WAYPOINTS, MISSION_STICK, MISSION_STICK_OFF = 0, 1, 2, 3
MAX_WAYPOINTS = 99

_GPS_KEYS = {"lat", "lon", "altitude", "pitch", "roll", "yaw", "velocityX", "velocityY", "velocityZ",
             "signalLevel"}
_BATTERY_KEYS = {"percent", "voltage", "current"}
_GIMBAL_KEYS = {"pitch", "roll", "yaw"}


def _clip_stick(value: float) -> float:
    if not math.isfinite(value):
        return 0.0
    return min(1.0, max(-1.0, value))


def virtual_stick(forward_mps: float, right_mps: float, yaw_rate_rps: float, up_mps: float = 0.0) -> dict:
    """The mission-2 message for a body-frame command in our conventions (see module doc).
    Non-finite inputs become 0; every stick is clipped to [-1, 1]."""
    return {
        "mission": MISSION_STICK,
        "yaw": _clip_stick(-math.degrees(yaw_rate_rps) / STICK_YAW_DPS),
        "roll": _clip_stick(forward_mps / STICK_HORIZONTAL_MPS),
        "pitch": _clip_stick(right_mps / STICK_HORIZONTAL_MPS),
        "throttle": _clip_stick(up_mps / STICK_THROTTLE_MPS),
    }


def takeoff() -> dict:
    return {"mission": MISSION_TAKEOFF}


def stick_off() -> dict:
    return {"mission": MISSION_STICK_OFF}


def waypoints(altitude_m: float, points_deg: list[tuple[float, float]]) -> dict:
    """Mission 1: fly to each (lat, lon) [deg] at ``altitude_m`` [m]; FramingError if invalid."""
    if not 1 <= len(points_deg) <= MAX_WAYPOINTS:
        raise FramingError(f"a waypoint mission needs 1..{MAX_WAYPOINTS} points, got {len(points_deg)}")
    msg = {"mission": MISSION_WAYPOINTS, "altitude": float(altitude_m), "way_point_num": len(points_deg)}
    for i, (lat, lon) in enumerate(points_deg):
        msg[f"{i}Lat"], msg[f"{i}Lng"] = float(lat), float(lon)
    _check_station_message(msg)
    return msg


@dataclass(frozen=True)
class StationMessage:
    """A decoded mission message, as the app sees it. ``stick`` = (yaw, roll, pitch,
    throttle) for mission 2; ``altitude_m`` and ``points_deg`` for mission 1."""

    mission: int
    stick: tuple[float, float, float, float] | None = None
    altitude_m: float | None = None
    points_deg: tuple[tuple[float, float], ...] = ()

    def body_command(self) -> tuple[float, float, float, float]:
        """The stick as our ``(forward_mps, right_mps, yaw_rate_rps, up_mps)`` (mission 2 only)."""
        if self.stick is None:
            raise FramingError(f"mission {self.mission} carries no virtual-stick values")
        yaw, roll, pitch, throttle = self.stick
        return (roll * STICK_HORIZONTAL_MPS, pitch * STICK_HORIZONTAL_MPS,
                -math.radians(yaw * STICK_YAW_DPS), throttle * STICK_THROTTLE_MPS)


def _check_station_message(d: dict) -> StationMessage:
    mission = f.integer(d, "mission", 0, 3, "mission.")
    if mission in (MISSION_TAKEOFF, MISSION_STICK_OFF):
        f.only_keys(d, {"mission"}, "mission.")
        return StationMessage(mission)
    if mission == MISSION_STICK:
        f.only_keys(d, {"mission", "yaw", "roll", "pitch", "throttle"}, "virtual stick.")
        return StationMessage(mission, stick=tuple(
            f.number(d, k, -1.0, 1.0, "virtual stick.") for k in ("yaw", "roll", "pitch", "throttle")))
    n = f.integer(d, "way_point_num", 1, MAX_WAYPOINTS, "waypoints.")
    allowed = {"mission", "altitude", "way_point_num"} | {f"{i}{c}" for i in range(n) for c in ("Lat", "Lng")}
    f.only_keys(d, allowed, "waypoints.")
    points = tuple((f.number(d, f"{i}Lat", -90.0, 90.0, "waypoints."), f.number(d, f"{i}Lng", -180.0, 180.0,
                                                                                 "waypoints."))
                   for i in range(n))
    return StationMessage(mission, altitude_m=f.number(d, "altitude", 0.0, 500.0, "waypoints."), points_deg=points)


def decode_station_message(text: str) -> StationMessage:
    """What the app receives on port 6665; FramingError for anything not in the protocol."""
    return _check_station_message(parse_json_object(text))


@dataclass
class AppState:
    """What the station has learnt from the app's telemetry so far (sections arrive separately)."""

    gps: dict | None = None
    battery: dict | None = None
    gimbal: dict | None = None
    camera: dict | None = None


APP_SECTIONS = {"GPS", "battery", "gimbal", "camera"}


def update_app_state(state: AppState, text: str) -> tuple[AppState, tuple[str, ...]]:
    """Fold one app telemetry message into ``state``: ``(new AppState, the fields it holds
    that this protocol does not know, as "section.field" or "section", sorted)``. Unknown
    fields are ignored (an app version sending one more must not break the link); a known
    field that is missing, mistyped or out of range is a FramingError and then nothing of
    the message is used."""
    d = parse_json_object(text)
    if not d:
        raise FramingError("app telemetry holds no section")
    ignored = sorted(str(k) for k in d if k not in APP_SECTIONS)
    new = AppState(state.gps, state.battery, state.gimbal, state.camera)
    if "GPS" in d:
        g = _section(d, "GPS", _GPS_KEYS)
        new.gps = {
            "lat": f.number(g, "lat", -90.0, 90.0, "GPS."), "lon": f.number(g, "lon", -180.0, 180.0, "GPS."),
            "altitude": f.number(g, "altitude", -500.0, 10000.0, "GPS."),
            "pitch": f.optional_number(g, "pitch", -180.0, 180.0, "GPS.", 0.0),
            "roll": f.optional_number(g, "roll", -180.0, 180.0, "GPS.", 0.0),
            "yaw": f.number(g, "yaw", -360.0, 360.0, "GPS."),
            "velocityX": f.optional_number(g, "velocityX", -100.0, 100.0, "GPS.", 0.0),
            "velocityY": f.optional_number(g, "velocityY", -100.0, 100.0, "GPS.", 0.0),
            "velocityZ": f.optional_number(g, "velocityZ", -100.0, 100.0, "GPS.", 0.0),
            "signalLevel": f.optional_number(g, "signalLevel", -1.0, 10.0, "GPS.", None),
        }
    if "battery" in d:
        b = _section(d, "battery", _BATTERY_KEYS)
        new.battery = {"percent": f.number(b, "percent", 0.0, 100.0, "battery."),
                       "voltage": f.optional_number(b, "voltage", 0.0, 100.0, "battery."),
                       "current": f.optional_number(b, "current", -500.0, 500.0, "battery.")}
    if "gimbal" in d:
        gm = _section(d, "gimbal", _GIMBAL_KEYS)
        new.gimbal = {k: f.optional_number(gm, k, -360.0, 360.0, "gimbal.", 0.0) for k in _GIMBAL_KEYS}
    if "camera" in d:
        if not isinstance(d["camera"], dict):
            raise FramingError("camera must be a JSON object")
        new.camera = d["camera"]
    for name, keys in (("GPS", _GPS_KEYS), ("battery", _BATTERY_KEYS), ("gimbal", _GIMBAL_KEYS)):
        if name in d:
            ignored += [f"{name}.{k}" for k in d[name] if k not in keys]
    return new, tuple(sorted(ignored))


def _section(d: dict, name: str, keys: set[str]) -> dict:
    section = d[name]
    if not isinstance(section, dict):
        raise FramingError(f"{name} must be a JSON object")
    return section


def telemetry_from_app(state: AppState, home: GeoOrigin, arrival_s: float, mode: str = "") -> Telemetry | None:
    """The runtime Telemetry of the app's state (None before the first GPS section).
    Position from GPS relative to ``home``; the NED velocity rotated into the body frame."""
    g = state.gps
    if g is None:
        return None
    x_m, y_m = home.to_enu(g["lat"], g["lon"])
    yaw = yaw_from_compass_deg(g["yaw"])
    forward, right = world_to_body_velocity(g["velocityY"], g["velocityX"], yaw)
    battery = state.battery or {}
    try:
        return Telemetry(
            time_s=arrival_s, x_m=x_m, y_m=y_m, altitude_m=g["altitude"], yaw_rad=yaw,
            forward_mps=forward, right_mps=right, up_mps=-g["velocityZ"],
            roll_rad=math.radians(g["roll"]), pitch_rad=math.radians(g["pitch"]),
            lat_deg=g["lat"], lon_deg=g["lon"], battery_percent=battery.get("percent", 100.0),
            battery_voltage_v=battery.get("voltage"), mode=mode, armed=True,
        )
    except MessageError as exc:
        raise FramingError(f"app telemetry: {exc}") from exc


def app_telemetry(lat_deg: float, lon_deg: float, altitude_m: float, yaw_rad: float,
                  north_mps: float, east_mps: float, down_mps: float, battery_percent: float,
                  voltage_v: float, roll_deg: float = 0.0, pitch_deg: float = 0.0) -> dict:
    """One app -> station message (what an app, or our simulator playing the app, sends)."""
    return {
        "GPS": {"lat": lat_deg, "lon": lon_deg, "altitude": altitude_m, "pitch": pitch_deg, "roll": roll_deg,
                "yaw": (90.0 - math.degrees(yaw_rad) + 180.0) % 360.0 - 180.0,
                "velocityX": north_mps, "velocityY": east_mps, "velocityZ": down_mps, "signalLevel": 5},
        "battery": {"percent": battery_percent, "voltage": voltage_v, "current": 10.0},
        "gimbal": {"pitch": -90.0, "roll": 0.0, "yaw": 0.0},
    }
