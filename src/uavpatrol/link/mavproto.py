"""MAVLink conventions for PX4 and ArduPilot: setpoints, modes, telemetry. Pure.

Only numbers in, numbers out; the sockets are :mod:`uavpatrol.link.mavlink` (vehicle side:
the runtime) and :mod:`uavpatrol.link.mav_vehicle` (autopilot side: the simulator).

Body-frame velocity + yaw rate = ``SET_POSITION_TARGET_LOCAL_NED`` in ``MAV_FRAME_BODY_NED``
(8) with :data:`VELOCITY_YAW_RATE_MASK` (ignore position, acceleration and yaw; use vx,
vy, vz and yaw_rate). NED body axes: x forward, y RIGHT, z DOWN; yaw rate positive
CLOCKWISE seen from above. So from our conventions: ``vx = forward``, ``vy = right``,
``vz = -up``, ``yaw_rate = -yaw_rate_rps``.

Modes: PX4 packs its mode into ``custom_mode`` as main mode << 16 | sub mode << 24
(OFFBOARD = main 6; AUTO = 4 with sub LOITER 3, RTL 5, LAND 6, TAKEOFF 2); ArduCopter uses
plain numbers (GUIDED 4, LOITER 5, RTL 6, LAND 9, BRAKE 17). The heartbeat's ``autopilot``
field tells which (MAV_AUTOPILOT_PX4 = 12, MAV_AUTOPILOT_ARDUPILOTMEGA = 3).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

MAV_FRAME_LOCAL_NED = 1
MAV_FRAME_BODY_NED = 8
MAV_FRAME_BODY_OFFSET_NED = 9
MAV_AUTOPILOT_ARDUPILOTMEGA = 3
MAV_AUTOPILOT_PX4 = 12
MAV_MODE_FLAG_SAFETY_ARMED = 128
MAV_MODE_FLAG_CUSTOM_MODE_ENABLED = 1

IGNORE_POSITION = 1 | 2 | 4
IGNORE_VELOCITY = 8 | 16 | 32
IGNORE_ACCELERATION = 64 | 128 | 256
IGNORE_YAW = 1024
IGNORE_YAW_RATE = 2048
VELOCITY_YAW_RATE_MASK = IGNORE_POSITION | IGNORE_ACCELERATION | IGNORE_YAW
"""1479 (0x05C7): only vx, vy, vz and yaw_rate are used."""

AUTOPILOTS = ("px4", "ardupilot")
PX4_MAIN_AUTO, PX4_MAIN_OFFBOARD, PX4_MAIN_POSCTL = 4, 6, 3
PX4_AUTO_TAKEOFF, PX4_AUTO_LOITER, PX4_AUTO_RTL, PX4_AUTO_LAND = 2, 3, 5, 6
ARDUPILOT_MODES = {"STABILIZE": 0, "GUIDED": 4, "LOITER": 5, "RTL": 6, "LAND": 9, "BRAKE": 17}
FLIGHT_MODES = ("velocity", "hold", "return", "land", "takeoff", "other")
"""Our names of what the autopilot does: velocity = PX4 OFFBOARD / ArduPilot GUIDED."""


@dataclass(frozen=True)
class BodySetpoint:
    """The fields of one SET_POSITION_TARGET_LOCAL_NED (MAVLink units: m/s, rad/s)."""

    coordinate_frame: int
    type_mask: int
    vx: float
    vy: float
    vz: float
    yaw_rate: float


def setpoint_from_body(forward_mps: float, right_mps: float, yaw_rate_rps: float,
                       up_mps: float = 0.0) -> BodySetpoint:
    """Our body command -> a BODY_NED velocity + yaw-rate setpoint. Non-finite values become 0."""
    def finite(v):
        return float(v) if math.isfinite(v) else 0.0

    return BodySetpoint(MAV_FRAME_BODY_NED, VELOCITY_YAW_RATE_MASK, finite(forward_mps), finite(right_mps),
                        -finite(up_mps), -finite(yaw_rate_rps))


def body_from_setpoint(frame: int, type_mask: int, vx: float, vy: float, vz: float, yaw_rate: float,
                       yaw_rad: float) -> tuple[float, float, float, float]:
    """A received setpoint -> our ``(forward_mps, right_mps, yaw_rate_rps, up_mps)``.

    ``yaw_rad`` is the vehicle's current yaw (ours, CCW from east), used for LOCAL_NED.
    Ignored velocity / yaw-rate fields count as 0. ValueError for a frame other than
    BODY_NED, BODY_OFFSET_NED or LOCAL_NED, or non-finite values.
    """
    values = [vx, vy, vz, yaw_rate]
    if not all(math.isfinite(v) for v in values):
        raise ValueError("setpoint holds a non-finite value")
    if type_mask & IGNORE_VELOCITY == IGNORE_VELOCITY:
        vx = vy = vz = 0.0
    if type_mask & IGNORE_YAW_RATE:
        yaw_rate = 0.0
    if frame in (MAV_FRAME_BODY_NED, MAV_FRAME_BODY_OFFSET_NED):
        forward, right = vx, vy
    elif frame == MAV_FRAME_LOCAL_NED:
        north, east = vx, vy
        c, s = math.cos(yaw_rad), math.sin(yaw_rad)
        forward, right = east * c + north * s, east * s - north * c
    else:
        raise ValueError(f"coordinate frame {frame} not supported; use MAV_FRAME_BODY_NED ({MAV_FRAME_BODY_NED})")
    return forward, right, -yaw_rate, -vz


def yaw_from_ned(yaw_ned_rad: float) -> float:
    """Our yaw (CCW from east, [-pi, pi)) from a NED yaw (clockwise from north) [rad]."""
    return (math.pi / 2 - yaw_ned_rad + math.pi) % (2 * math.pi) - math.pi


def ned_from_yaw(yaw_rad: float) -> float:
    """NED yaw in [-pi, pi) from ours [rad]."""
    return (math.pi / 2 - yaw_rad + math.pi) % (2 * math.pi) - math.pi


def custom_mode_for(autopilot: str, flight_mode: str) -> tuple[int, int, int]:
    """``(custom_mode, px4_main, px4_sub)`` to request ``flight_mode`` from ``autopilot``.

    For ArduPilot the custom mode is the mode number and main/sub are 0. ValueError for a
    mode the autopilot lacks.
    """
    if autopilot == "px4":
        main, sub = {
            "velocity": (PX4_MAIN_OFFBOARD, 0), "hold": (PX4_MAIN_AUTO, PX4_AUTO_LOITER),
            "return": (PX4_MAIN_AUTO, PX4_AUTO_RTL), "land": (PX4_MAIN_AUTO, PX4_AUTO_LAND),
            "takeoff": (PX4_MAIN_AUTO, PX4_AUTO_TAKEOFF),
        }.get(flight_mode, (None, None))
        if main is None:
            raise ValueError(f"PX4 has no mode for {flight_mode!r}")
        return (main << 16) | (sub << 24), main, sub
    if autopilot == "ardupilot":
        number = {"velocity": "GUIDED", "hold": "BRAKE", "return": "RTL", "land": "LAND",
                  "takeoff": "GUIDED"}.get(flight_mode)
        if number is None:
            raise ValueError(f"ArduPilot has no mode for {flight_mode!r}")
        return ARDUPILOT_MODES[number], 0, 0
    raise ValueError(f"unknown autopilot {autopilot!r}; one of {', '.join(AUTOPILOTS)}")


def flight_mode_of(autopilot: str, custom_mode: int) -> str:
    """Our name (:data:`FLIGHT_MODES`) of a heartbeat's custom_mode."""
    if autopilot == "px4":
        main, sub = (custom_mode >> 16) & 0xFF, (custom_mode >> 24) & 0xFF
        if main == PX4_MAIN_OFFBOARD:
            return "velocity"
        if main == PX4_MAIN_AUTO:
            return {PX4_AUTO_LOITER: "hold", PX4_AUTO_RTL: "return", PX4_AUTO_LAND: "land",
                    PX4_AUTO_TAKEOFF: "takeoff"}.get(sub, "other")
        return "hold" if main == PX4_MAIN_POSCTL else "other"
    names = {v: k for k, v in ARDUPILOT_MODES.items()}
    return {"GUIDED": "velocity", "BRAKE": "hold", "LOITER": "hold", "RTL": "return", "LAND": "land"}.get(
        names.get(custom_mode, ""), "other")


STATE_FIELD_RANGES = {
    "x_m": (-1e7, 1e7), "y_m": (-1e7, 1e7), "altitude_m": (-1000.0, 10000.0),
    "yaw_rad": (-2 * math.pi, 2 * math.pi), "roll_rad": (-2 * math.pi, 2 * math.pi),
    "pitch_rad": (-2 * math.pi, 2 * math.pi), "lat_deg": (-90.0, 90.0), "lon_deg": (-180.0, 180.0),
    "amsl_minus_relative_m": (-1000.0, 10000.0), "battery_percent": (0.0, 100.0),
    "battery_voltage_v": (0.0, 100.0),
}
"""Accepted range of each decoded telemetry field (the runtime's Telemetry ranges) [SI units]."""
VELOCITY_RANGE_MPS = 200.0
"""Largest accepted speed along each NED axis [m/s]."""


def checked_state(updates: dict) -> dict:
    """``updates`` (decoded fields of one message) unchanged when every value is finite and
    in its range (:data:`STATE_FIELD_RANGES`; ``v_ned`` within +-:data:`VELOCITY_RANGE_MPS`);
    ValueError naming the first bad field otherwise, so that one bad message is refused
    whole and never stored beside good ones."""
    for key, value in updates.items():
        if key == "v_ned":
            if len(value) != 3 or not all(math.isfinite(v) and abs(v) <= VELOCITY_RANGE_MPS for v in value):
                raise ValueError(f"velocity {value} not three finite values within +-{VELOCITY_RANGE_MPS:g} m/s")
        elif key in STATE_FIELD_RANGES:
            lo, hi = STATE_FIELD_RANGES[key]
            if not (math.isfinite(value) and lo <= value <= hi):
                raise ValueError(f"{key} = {value} outside [{lo:g}, {hi:g}]")
    return updates


MAV_SEVERITY_WARNING = 4
"""STATUSTEXT severities 0 (emergency) to 4 (warning) are problems; 5-7 notices and chatter."""
PREARM_TEXT = {"ardupilot": "PreArm: Need Position Estimate", "px4": "Preflight Fail: no valid global position"}
"""What each autopilot says when it refuses to arm without a position estimate."""


def statustext_of(text) -> str:
    """A STATUSTEXT's text as printable str (bytes decoded, NULs and control characters dropped)."""
    if isinstance(text, bytes):
        text = text.decode("utf-8", "replace")
    return "".join(c for c in str(text) if c.isprintable()).strip()


def autopilot_of(heartbeat_autopilot: int) -> str | None:
    """'px4', 'ardupilot', or None for a heartbeat from another kind of system (a GCS)."""
    return {MAV_AUTOPILOT_PX4: "px4", MAV_AUTOPILOT_ARDUPILOTMEGA: "ardupilot"}.get(heartbeat_autopilot)
