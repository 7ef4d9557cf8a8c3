"""The station's browser protocol: what a page may send, validated field by field.

Every WebSocket text message is one JSON object with a ``type``; the server's messages
also carry ``v`` = :data:`PROTOCOL_VERSION`, and a page that says another version in its
``hello`` is refused (it must be reloaded). Binary messages (server -> page only) are
camera frames: :data:`FRAME_HEADER` (magic ``b"UPF1"``, frame index uint32, sim time
float64 [s], all big-endian) followed by one JPEG image.

:func:`parse_client_message` is the one gate for page input: size, JSON syntax, the
type, every field's type and range, and no unknown fields. It raises
:class:`ProtocolError` with a message fit to show the user.

Versions: 2 adds ``route`` to the ``session`` message of a patrol that flies a planned
route (:func:`uavpatrol.station.simulated.route_view`: ``line``, ``instructions`` each with
the ``status`` the runtime reports, ``length_m``); a version-1 page would not draw it, so it is refused like any other.
"""

from __future__ import annotations

import json
import math
import struct
from dataclasses import dataclass

PROTOCOL_VERSION = 2
MAX_CLIENT_MESSAGE_BYTES = 8192
FRAME_MAGIC = b"UPF1"
FRAME_HEADER = struct.Struct(">4sId")

BUTTONS = ("left", "straight", "right", "stop", "resume", "return_home")
INSTRUCTION_KINDS = ("left", "straight", "right", "heading")
COORDINATE_LIMIT_M = 1.0e6
RADIUS_RANGE_M = (5.0, 2000.0)
ALTITUDE_RANGE_M = (10.0, 200.0)
MAX_PHRASE_CHARS = 200
MAX_NAME_CHARS = 200
MAX_TOKEN_CHARS = 256
MAX_INSTRUCTION_ID = 2**31 - 1
MAX_WORLD_SEED = 10**9

CONTROL_TYPES = frozenset({
    "instruction_place", "instruction_move", "instruction_delete",
    "button", "phrase", "patrol_start", "patrol_stop",
})
"""Message types that steer the drone or change the mission; they need the token."""


class ProtocolError(ValueError):
    """A page message that is not acceptable; ``str(err)`` says which field and why."""


@dataclass(frozen=True)
class _Num:
    lo: float
    hi: float
    integer: bool = False


@dataclass(frozen=True)
class _Str:
    max_chars: int
    choices: tuple[str, ...] | None = None


@dataclass(frozen=True)
class _WorldRef:
    """A world seed (integer) or a world file name (string)."""


_XY = {"x_m": _Num(-COORDINATE_LIMIT_M, COORDINATE_LIMIT_M), "y_m": _Num(-COORDINATE_LIMIT_M, COORDINATE_LIMIT_M)}
_ID = {"id": _Num(1, MAX_INSTRUCTION_ID, integer=True)}

# type -> (required fields, optional fields)
_SCHEMA: dict[str, tuple[dict, dict]] = {
    "hello": ({"v": _Num(0, 1000, integer=True)}, {"token": _Str(MAX_TOKEN_CHARS)}),
    "ping": ({"t_ms": _Num(0, 1e15)}, {}),
    "resync": ({}, {}),
    "instruction_place": (
        {**_XY, "kind": _Str(16, INSTRUCTION_KINDS), "radius_m": _Num(*RADIUS_RANGE_M)},
        {"yaw_deg": _Num(-360.0, 360.0)}),
    "instruction_move": ({**_ID, **_XY}, {}),
    "instruction_delete": (dict(_ID), {}),
    "button": ({"name": _Str(16, BUTTONS)}, {}),
    "phrase": ({"text": _Str(MAX_PHRASE_CHARS)}, {}),
    "patrol_start": ({"world": _WorldRef(), "model": _Str(MAX_NAME_CHARS),
                      "altitude_m": _Num(*ALTITUDE_RANGE_M)}, {}),
    "patrol_stop": ({}, {}),
}


def _check_field(msg_type: str, name: str, spec, value):
    where = f"{msg_type}.{name}"
    if isinstance(spec, _Num):
        # bool is an int in Python but never a number on the wire
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ProtocolError(f"{where} must be a number, got {type(value).__name__}")
        if spec.integer and not (isinstance(value, int) or float(value).is_integer()):
            raise ProtocolError(f"{where} must be a whole number, got {value}")
        if not math.isfinite(value) or not spec.lo <= value <= spec.hi:
            raise ProtocolError(f"{where} = {value} is outside {spec.lo:g}..{spec.hi:g}")
        return int(value) if spec.integer else float(value)
    if isinstance(spec, _Str):
        if not isinstance(value, str):
            raise ProtocolError(f"{where} must be a string, got {type(value).__name__}")
        if len(value) > spec.max_chars:
            raise ProtocolError(f"{where} is {len(value)} characters long, at most {spec.max_chars} allowed")
        if spec.choices is not None and value not in spec.choices:
            raise ProtocolError(f"{where} = {value!r} is not one of {', '.join(spec.choices)}")
        if any(ord(c) < 32 for c in value):
            raise ProtocolError(f"{where} holds control characters")
        return value
    if isinstance(value, bool):
        raise ProtocolError(f"{where} must be a world seed or a world file name, got a boolean")
    if isinstance(value, int):
        if not 0 <= value <= MAX_WORLD_SEED:
            raise ProtocolError(f"{where} seed {value} is outside 0..{MAX_WORLD_SEED}")
        return value
    if isinstance(value, str) and 0 < len(value) <= MAX_NAME_CHARS and all(ord(c) >= 32 for c in value):
        return int(value) if value.isdigit() and int(value) <= MAX_WORLD_SEED else value
    raise ProtocolError(f"{where} must be a world seed (0..{MAX_WORLD_SEED}) or a world file name")


def parse_client_message(raw: str | bytes) -> dict:
    """Validate one page message; returns a new dict with ``type`` and typed fields.

    Raises :class:`ProtocolError` for an oversized message (> MAX_CLIENT_MESSAGE_BYTES),
    bad JSON (nested too deeply included), a non-object, an unknown type, a missing, unknown, mistyped or
    out-of-range field.
    """
    size = len(raw.encode("utf-8") if isinstance(raw, str) else raw)
    if size > MAX_CLIENT_MESSAGE_BYTES:
        raise ProtocolError(f"message of {size} bytes is larger than {MAX_CLIENT_MESSAGE_BYTES} bytes")
    try:
        msg = json.loads(raw)
    except (ValueError, UnicodeDecodeError) as exc:
        raise ProtocolError(f"message is not valid JSON ({exc})") from None
    except RecursionError:
        raise ProtocolError("message is nested too deeply to be a station message") from None
    if not isinstance(msg, dict):
        raise ProtocolError("message must be a JSON object")
    msg_type = msg.get("type")
    if not isinstance(msg_type, str) or msg_type not in _SCHEMA:
        raise ProtocolError(f"unknown message type {msg_type!r}")
    required, optional = _SCHEMA[msg_type]
    unknown = set(msg) - set(required) - set(optional) - {"type"}
    if unknown:
        raise ProtocolError(f"{msg_type} has unknown fields: {', '.join(sorted(map(str, unknown)))}")
    out = {"type": msg_type}
    for name, spec in required.items():
        if name not in msg:
            raise ProtocolError(f"{msg_type} needs the field {name!r}")
        out[name] = _check_field(msg_type, name, spec, msg[name])
    for name, spec in optional.items():
        if name in msg and msg[name] is not None:
            out[name] = _check_field(msg_type, name, spec, msg[name])
    if msg_type == "instruction_place" and (out["kind"] == "heading") != ("yaw_deg" in out):
        raise ProtocolError("instruction_place needs yaw_deg exactly when kind is 'heading'")
    return out


def encode_frame(index: int, sim_time_s: float, jpeg: bytes) -> bytes:
    """One binary camera-frame message: header + JPEG bytes."""
    return FRAME_HEADER.pack(FRAME_MAGIC, index & 0xFFFFFFFF, float(sim_time_s)) + jpeg


def server_message(msg_type: str, **fields) -> str:
    """One server -> page JSON text message, stamped with the protocol version.

    Non-finite floats are sent as null (JSON has no NaN).
    """
    return json.dumps({"type": msg_type, "v": PROTOCOL_VERSION, **_finite(fields)},
                      separators=(",", ":"), allow_nan=False)


def _finite(obj):
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_finite(v) for v in obj]
    return obj
