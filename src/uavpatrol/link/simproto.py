"""Our simulator protocol: the messages between ``uavpatrol simulate serve`` and the sim link.

Pure codecs over the packets of :mod:`uavpatrol.link.framing` (JSON header + binary
payload) on one TCP connection. Server -> client, in this order on connect and then at
the simulator's rate:

``hello``      ``{"type": "hello", "protocol": 1, "rate_hz", "home_lat_deg", "home_lon_deg"}``
``telemetry``  ``{"type": "telemetry", "sim_time_s", "x_m", "y_m", "altitude_m", "yaw_rad",
               "roll_rad", "pitch_rad", "forward_mps", "right_mps", "up_mps", "lat_deg",
               "lon_deg", "battery_percent", "battery_voltage_v", "mode", "armed"}``
``frame``      ``{"type": "frame", "index", "sim_time_s"}`` + one JPEG image as payload

Client -> server:

``command``    ``{"type": "command", "forward_mps", "right_mps", "yaw_rate_rps", "up_mps"}``
               (body frame, our conventions); the server holds the drone when commands
               stop for :data:`COMMAND_TIMEOUT_S`.
``action``     ``{"type": "action", "action": "hold" | "return" | "land"}``

Every decoder validates every field and raises FramingError; unknown fields are refused.
"""

from __future__ import annotations

from dataclasses import dataclass

from uavpatrol.link import fields as f
from uavpatrol.link.framing import FramingError, encode_packet, parse_packet_header
from uavpatrol.messages import MessageError, Telemetry

PROTOCOL_VERSION = 1
COMMAND_TIMEOUT_S = 0.5
"""The server brakes to a hover when no command arrived for this long [s]."""
MAX_SPEED_MPS = 20.0
MAX_YAW_RATE_RPS = 3.0
MAX_CLIMB_MPS = 5.0
MAX_JPEG_BYTES = 4 * 2**20
ACTIONS = ("hold", "return", "land")
MODES = ("idle", "velocity", "hold", "return", "land", "landed")

_TELEMETRY_KEYS = {
    "type", "sim_time_s", "x_m", "y_m", "altitude_m", "yaw_rad", "roll_rad", "pitch_rad",
    "forward_mps", "right_mps", "up_mps", "lat_deg", "lon_deg", "battery_percent",
    "battery_voltage_v", "mode", "armed",
}


@dataclass(frozen=True)
class Hello:
    rate_hz: float
    home_lat_deg: float
    home_lon_deg: float


@dataclass(frozen=True)
class FramePacket:
    index: int
    sim_time_s: float
    jpeg: bytes


@dataclass(frozen=True)
class VelocityCommand:
    """Body-frame velocity [m/s] + yaw rate [rad/s, + = left], within the protocol's bounds."""

    forward_mps: float
    right_mps: float
    yaw_rate_rps: float
    up_mps: float = 0.0


def encode_hello(rate_hz: float, home_lat_deg: float, home_lon_deg: float) -> bytes:
    return encode_packet({"type": "hello", "protocol": PROTOCOL_VERSION, "rate_hz": rate_hz,
                          "home_lat_deg": home_lat_deg, "home_lon_deg": home_lon_deg})


def encode_telemetry(values: dict) -> bytes:
    """``values`` holds every telemetry field but ``type`` (see the module docstring)."""
    return encode_packet({"type": "telemetry", **values})


def encode_frame(index: int, sim_time_s: float, jpeg: bytes) -> bytes:
    return encode_packet({"type": "frame", "index": index, "sim_time_s": sim_time_s}, jpeg)


def encode_command(command: VelocityCommand) -> bytes:
    return encode_packet({"type": "command", "forward_mps": command.forward_mps,
                          "right_mps": command.right_mps, "yaw_rate_rps": command.yaw_rate_rps,
                          "up_mps": command.up_mps})


def encode_action(action: str) -> bytes:
    if action not in ACTIONS:
        raise FramingError(f"action {action!r} not one of {', '.join(ACTIONS)}")
    return encode_packet({"type": "action", "action": action})


def decode_server_packet(head: bytes, payload: bytes, arrival_s: float) -> Hello | Telemetry | FramePacket:
    """One server packet. Telemetry comes back as a runtime Telemetry stamped ``arrival_s``
    (monotonic [s]); a frame's JPEG bytes are returned undecoded. FramingError otherwise."""
    d = parse_packet_header(head)
    kind = d.get("type")
    if kind == "hello":
        f.only_keys(d, {"type", "protocol", "rate_hz", "home_lat_deg", "home_lon_deg"}, "hello.")
        if f.integer(d, "protocol", 0, 1000, "hello.") != PROTOCOL_VERSION:
            raise FramingError(f"simulator speaks protocol {d['protocol']}, this link speaks {PROTOCOL_VERSION}")
        return Hello(f.number(d, "rate_hz", 0.1, 1000.0, "hello."),
                     f.number(d, "home_lat_deg", -89.0, 89.0, "hello."),
                     f.number(d, "home_lon_deg", -180.0, 180.0, "hello."))
    if kind == "frame":
        f.only_keys(d, {"type", "index", "sim_time_s"}, "frame.")
        if not 0 < len(payload) <= MAX_JPEG_BYTES or payload[:2] != b"\xff\xd8":
            raise FramingError(f"frame payload of {len(payload)} bytes is not a JPEG image")
        return FramePacket(f.integer(d, "index", 0, 2**53, "frame."),
                           f.number(d, "sim_time_s", 0.0, 1e9, "frame."), payload)
    if kind == "telemetry":
        if payload:
            raise FramingError("telemetry carries no payload")
        f.only_keys(d, _TELEMETRY_KEYS, "telemetry.")
        f.number(d, "sim_time_s", 0.0, 1e9, "telemetry.")
        f.text(d, "mode", MODES, where="telemetry.")
        if not isinstance(d.get("armed"), bool):
            raise FramingError("telemetry.armed must be true or false")
        values = {k: d[k] for k in _TELEMETRY_KEYS - {"type", "sim_time_s", "mode", "armed"} if k in d}
        for key in ("x_m", "y_m", "altitude_m", "yaw_rad", "forward_mps", "right_mps"):
            f.number(d, key, where="telemetry.")
        try:
            return Telemetry(time_s=arrival_s, mode=d["mode"], armed=d["armed"], **values)
        except (MessageError, TypeError) as exc:
            raise FramingError(f"telemetry: {exc}") from exc
    raise FramingError(f"unknown server packet type {kind!r}")


def decode_client_packet(head: bytes, payload: bytes) -> VelocityCommand | str:
    """One client packet: a VelocityCommand, or an action name. FramingError otherwise
    (including a command outside the protocol's speed bounds: it is refused, not clipped)."""
    d = parse_packet_header(head)
    if payload:
        raise FramingError("client packets carry no payload")
    kind = d.get("type")
    if kind == "command":
        f.only_keys(d, {"type", "forward_mps", "right_mps", "yaw_rate_rps", "up_mps"}, "command.")
        return VelocityCommand(
            f.number(d, "forward_mps", -MAX_SPEED_MPS, MAX_SPEED_MPS, "command."),
            f.number(d, "right_mps", -MAX_SPEED_MPS, MAX_SPEED_MPS, "command."),
            f.number(d, "yaw_rate_rps", -MAX_YAW_RATE_RPS, MAX_YAW_RATE_RPS, "command."),
            f.optional_number(d, "up_mps", -MAX_CLIMB_MPS, MAX_CLIMB_MPS, "command.", default=0.0),
        )
    if kind == "action":
        f.only_keys(d, {"type", "action"}, "action.")
        return f.text(d, "action", ACTIONS, where="action.")
    raise FramingError(f"unknown client packet type {kind!r}")
