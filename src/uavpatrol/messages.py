"""The one table of every runtime message and its rate. Pure: no I/O.

The runtime loop publishes these messages to its subscribers (the ground station)
and writes them, one JSON object per line, to the flight log that
:mod:`uavpatrol.runtime.replay` feeds back. The station sends the ``operator``
message the other way. Every message is a frozen dataclass with ``to_json`` /
``from_json``; decoding validates every field (type, finiteness, range) and raises
:class:`MessageError` on anything else, so a garbage message can never reach the
controller.

Times: ``time_s`` is seconds on the runtime's clock since the flight started
(monotonic). Conventions of angles, velocities, direction and translation are those
of :mod:`uavpatrol.geometry.conventions` (yaw CCW from east, yaw rate + = left,
body velocity forward / right, direction + = left, translation + = road on the right).

=============  =========  ============  =======================================================
kind           rate [Hz]  direction     content
=============  =========  ============  =======================================================
telemetry      10         out           pose, GPS, attitude, velocities, battery, mode, link
frame          10         out           capture time, size, age; JPEG preview every 5th frame
prediction     10         out           mixture (weights, means, sigma), translation, latency
command        10         out           body velocity + yaw rate sent to the link, its source,
                                        the direction the controller chose, the instruction
status         1          out           loop / controller state, instruction, tick statistics
instruction    event      out           an instruction queued, active, done, missed, replaced
                                        or cancelled: its id and label
fault          event      out           a failsafe or a refused input: kind, severity, detail
operator       event      in            stop / resume / return / land / instruction from station
=============  =========  ============  =======================================================

Versions (:data:`MESSAGES_VERSION`, written in the flight log's header): 1 had no
``instruction`` message and no ``chosen_direction`` / ``instruction_id`` in ``command``;
version 2 added them as optional fields (None when absent), so a version-1 message still
decodes, to the same values it had. Version 3 carries a prediction's weights as the policy
gave them (versions 1 and 2 renormalised them to sum to 1, which split the oracle's
certain roads at a crossing into faint ones); older predictions still decode.
"""

from __future__ import annotations

import json
import math
from dataclasses import MISSING, asdict, dataclass, fields
from typing import ClassVar, NamedTuple

CONTROL_RATE_HZ = 10.0
"""Ticks per second of the runtime, the controller and the simulator's step [Hz] (the paper's
10 Hz; the ``rate_hz`` of the 10 Hz messages below)."""
STALE_INPUT_S = 0.3
"""Age [s] beyond which a camera frame or a prediction is too old to fly on (three periods):
the watchdog and the controller then hold."""
MESSAGES_VERSION = 3
"""Version of this table (see the module docstring); every older version still decodes."""
MAX_MESSAGE_BYTES = 1_000_000
"""Largest encoded message accepted by :func:`decode_message` (a JPEG preview fits)."""

COMMAND_SOURCES = ("policy", "hold", "return", "land", "stop", "idle")
"""Why a command was sent: the controller's output, a watchdog / link hold, the return
or landing failsafe, the operator stop, or nothing flown yet."""

FAULT_KINDS = (
    "stale_frame",        # no fresh camera frame within the watchdog limit
    "stale_prediction",   # the predictor did not answer in time
    "link_silent",        # no telemetry from the drone within the link limit
    "link_lost",          # the link failed (socket closed, peer gone)
    "reconnected",        # the link came back
    "failsafe_return",    # link silent too long / low battery: returning home
    "failsafe_land",      # link silent too long: landing
    "malformed_input",    # a message from the drone or station was refused
    "command_limited",    # a command was clipped to the safety limits
    "operator_stop",      # the operator stopped the drone
    "policy_error",       # the predictor raised
    "autopilot_text",     # the autopilot's own warning or error (MAVLink STATUSTEXT)
)
SEVERITIES = ("info", "warning", "fault")
OPERATOR_ACTIONS = ("stop", "resume", "return", "land", "instruction")
INSTRUCTION_STATUSES = ("queued", "active", "done", "missed", "replaced", "cancelled")
"""What became of an instruction: taken into the controller's queue; steering (its zone
reached, or at once for a turn at the next crossing); carried out; its zone left without
carrying it out; replaced by a newer turn at the next crossing; cleared by the operator."""


class FaultReport(NamedTuple):
    """A fault raised inside a tick, before it becomes a :class:`Fault` message."""

    kind: str
    """One of :data:`FAULT_KINDS`."""
    severity: str
    """One of :data:`SEVERITIES`."""
    detail: str


class MessageError(ValueError):
    """A message that does not decode or does not validate; the text names the field."""


def _number(name: str, value, lo: float = -math.inf, hi: float = math.inf) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise MessageError(f"{name} must be a number, got {type(value).__name__}")
    value = float(value)
    if not math.isfinite(value):
        raise MessageError(f"{name} must be finite, got {value}")
    if not lo <= value <= hi:
        raise MessageError(f"{name} = {value} outside [{lo}, {hi}]")
    return value


def _optional_number(name: str, value, lo: float = -math.inf, hi: float = math.inf) -> float | None:
    return None if value is None else _number(name, value, lo, hi)


def _optional_integer(name: str, value, lo: int = 0, hi: int = 2**53) -> int | None:
    return None if value is None else _integer(name, value, lo, hi)


def _integer(name: str, value, lo: int = 0, hi: int = 2**53) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise MessageError(f"{name} must be an integer, got {type(value).__name__}")
    if not lo <= value <= hi:
        raise MessageError(f"{name} = {value} outside [{lo}, {hi}]")
    return value


def _text(name: str, value, choices: tuple[str, ...] | None = None, max_len: int = 2000) -> str:
    if not isinstance(value, str):
        raise MessageError(f"{name} must be a string, got {type(value).__name__}")
    if len(value) > max_len:
        raise MessageError(f"{name} longer than {max_len} characters")
    if choices is not None and value not in choices:
        raise MessageError(f"{name} = {value!r} not one of {', '.join(choices)}")
    return value


def _flag(name: str, value) -> bool:
    if not isinstance(value, bool):
        raise MessageError(f"{name} must be true or false, got {type(value).__name__}")
    return value


def _vector(name: str, value, lo: float, hi: float, max_len: int = 16) -> tuple[float, ...]:
    if not isinstance(value, (list, tuple)) or not 1 <= len(value) <= max_len:
        raise MessageError(f"{name} must be a list of 1..{max_len} numbers")
    return tuple(_number(f"{name}[{i}]", v, lo, hi) for i, v in enumerate(value))


def _floats_as_float(message) -> None:
    """Store integers given for float fields as floats, so a message equals its decoding."""
    for f in fields(message):
        value = getattr(message, f.name)
        if f.type in ("float", "float | None") and isinstance(value, int) and not isinstance(value, bool):
            object.__setattr__(message, f.name, float(value))


class _Message:
    """Shared JSON plumbing: ``kind`` names the message in the table."""

    kind: ClassVar[str]
    rate_hz: ClassVar[float | None]

    def to_dict(self) -> dict:
        d = asdict(self)
        d["kind"] = self.kind
        return d

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), separators=(",", ":"), allow_nan=False)

    @classmethod
    def from_dict(cls, d: dict):
        if not isinstance(d, dict):
            raise MessageError(f"a {cls.kind} message must be a JSON object")
        if d.get("kind", cls.kind) != cls.kind:
            raise MessageError(f"expected a {cls.kind} message, got kind {d.get('kind')!r}")
        names = {f.name for f in fields(cls)}
        unknown = set(d) - names - {"kind"}
        if unknown:
            raise MessageError(f"{cls.kind}: unknown field(s) {', '.join(sorted(map(str, unknown)))}")
        required = {f.name for f in fields(cls) if f.default is MISSING and f.default_factory is MISSING}
        missing = required - set(d)
        if missing:
            raise MessageError(f"{cls.kind}: missing field(s) {', '.join(sorted(missing))}")
        try:
            return cls(**{k: v for k, v in d.items() if k != "kind"})
        except TypeError as exc:
            raise MessageError(f"{cls.kind}: {exc}") from exc

    @classmethod
    def from_json(cls, text: str | bytes):
        return cls.from_dict(_loads(text))


def _loads(text: str | bytes) -> dict:
    if isinstance(text, (bytes, bytearray)):
        if len(text) > MAX_MESSAGE_BYTES:
            raise MessageError(f"message of {len(text)} bytes exceeds {MAX_MESSAGE_BYTES}")
        try:
            text = bytes(text).decode("utf-8")
        except UnicodeDecodeError as exc:
            raise MessageError(f"message is not UTF-8: {exc}") from exc
    if not isinstance(text, str):
        raise MessageError("message must be text")
    if len(text) > MAX_MESSAGE_BYTES:
        raise MessageError(f"message of {len(text)} characters exceeds {MAX_MESSAGE_BYTES}")
    try:
        obj = json.loads(text, parse_constant=_refuse_constant)
    except (json.JSONDecodeError, RecursionError) as exc:
        raise MessageError(f"message is not JSON: {exc}") from exc
    if not isinstance(obj, dict):
        raise MessageError("message must be a JSON object")
    return obj


def _refuse_constant(name: str):
    raise MessageError(f"{name} is not a valid JSON number")


@dataclass(frozen=True)
class Telemetry(_Message):
    """The drone's state as the link reports it.

    ``x_m, y_m`` local ENU position [m] from the home point (the take-off point or
    the simulator origin); ``altitude_m`` above home; ``lat_deg, lon_deg`` WGS84 (None
    without GPS); attitude [rad] (``yaw_rad`` CCW from east); body velocities [m/s]
    (``up_mps`` positive up); battery percent in [0, 100] and voltage [V];
    ``link_age_s`` = seconds since the link last heard from the drone.
    """

    kind: ClassVar[str] = "telemetry"
    rate_hz: ClassVar[float | None] = CONTROL_RATE_HZ

    time_s: float
    x_m: float
    y_m: float
    altitude_m: float
    yaw_rad: float
    forward_mps: float
    right_mps: float
    up_mps: float = 0.0
    roll_rad: float = 0.0
    pitch_rad: float = 0.0
    lat_deg: float | None = None
    lon_deg: float | None = None
    battery_percent: float = 100.0
    battery_voltage_v: float | None = None
    mode: str = ""
    armed: bool = False
    link_age_s: float = 0.0

    def __post_init__(self):
        _floats_as_float(self)
        _number("time_s", self.time_s, 0.0)
        for name in ("x_m", "y_m"):
            _number(name, getattr(self, name), -1e7, 1e7)
        _number("altitude_m", self.altitude_m, -1000.0, 10000.0)
        for name in ("yaw_rad", "roll_rad", "pitch_rad"):
            _number(name, getattr(self, name), -2 * math.pi, 2 * math.pi)
        for name in ("forward_mps", "right_mps", "up_mps"):
            _number(name, getattr(self, name), -200.0, 200.0)
        _optional_number("lat_deg", self.lat_deg, -90.0, 90.0)
        _optional_number("lon_deg", self.lon_deg, -180.0, 180.0)
        _number("battery_percent", self.battery_percent, 0.0, 100.0)
        _optional_number("battery_voltage_v", self.battery_voltage_v, 0.0, 100.0)
        _text("mode", self.mode, max_len=64)
        _flag("armed", self.armed)
        _number("link_age_s", self.link_age_s, 0.0)

    @classmethod
    def at_position(cls, time_s: float, position_m, yaw_rad: float, battery_fraction: float = 1.0) -> "Telemetry":
        """A report of only what the controller reads: time [s], position (x, y) [m], heading
        [rad] and battery in [0, 1] (at rest, on the ground)."""
        x_m, y_m = position_m
        return cls(time_s=time_s, x_m=x_m, y_m=y_m, altitude_m=0.0, yaw_rad=yaw_rad, forward_mps=0.0,
                   right_mps=0.0, battery_percent=100.0 * battery_fraction)

    @property
    def position_m(self) -> tuple[float, float]:
        """``(x_m, y_m)``: where the drone reports itself [m, local ENU]; GPS, so approximate."""
        return (self.x_m, self.y_m)

    @property
    def battery_fraction(self) -> float:
        """Battery charge in [0, 1]."""
        return self.battery_percent / 100.0


@dataclass(frozen=True)
class FrameInfo(_Message):
    """One camera frame the loop used: ``capture_time_s`` on the runtime clock (when the
    link received it), ``age_s`` at the moment the loop used it, ``jpeg_base64`` an
    optional downscaled preview for the station (every 5th frame)."""

    kind: ClassVar[str] = "frame"
    rate_hz: ClassVar[float | None] = CONTROL_RATE_HZ

    time_s: float
    index: int
    capture_time_s: float
    width_px: int
    height_px: int
    age_s: float
    jpeg_base64: str | None = None

    def __post_init__(self):
        _floats_as_float(self)
        _number("time_s", self.time_s, 0.0)
        _integer("index", self.index)
        _number("capture_time_s", self.capture_time_s, 0.0)
        _integer("width_px", self.width_px, 1, 16384)
        _integer("height_px", self.height_px, 1, 16384)
        _number("age_s", self.age_s, 0.0)
        if self.jpeg_base64 is not None:
            _text("jpeg_base64", self.jpeg_base64, max_len=MAX_MESSAGE_BYTES // 2)


@dataclass(frozen=True)
class PredictionInfo(_Message):
    """The predictor's output for frame ``frame_index``: the direction mixture
    (``weights`` each in [0, 1] with a positive sum, ``means`` in [-1, 1], ``sigma`` > 0),
    the translation in [-1, 1], and how long the prediction took [ms].

    The weights are the policy's own, not renormalised: a network's sum to 1 (softmax), the
    oracle's are 1 per road it sees (each road certain), and the controller's candidate
    threshold reads them as they are."""

    kind: ClassVar[str] = "prediction"
    rate_hz: ClassVar[float | None] = CONTROL_RATE_HZ

    time_s: float
    frame_index: int
    weights: tuple[float, ...]
    means: tuple[float, ...]
    sigma: float
    translation: float
    latency_ms: float

    def __post_init__(self):
        _floats_as_float(self)
        _number("time_s", self.time_s, 0.0)
        _integer("frame_index", self.frame_index)
        w = _vector("weights", self.weights, 0.0, 1.0)
        m = _vector("means", self.means, -1.0, 1.0)
        if len(w) != len(m):
            raise MessageError(f"weights ({len(w)}) and means ({len(m)}) differ in length")
        if not sum(w) > 0.0:
            raise MessageError(f"weights sum to {sum(w)}; at least one must be positive")
        object.__setattr__(self, "weights", w)
        object.__setattr__(self, "means", m)
        _number("sigma", self.sigma, 1e-6, 10.0)
        _number("translation", self.translation, -1.0, 1.0)
        _number("latency_ms", self.latency_ms, 0.0)


@dataclass(frozen=True)
class Command(_Message):
    """The body-frame command the loop sent: ``forward_mps``, ``right_mps`` [m/s],
    ``yaw_rate_rps`` [rad/s, + = left], ``up_mps`` [m/s, + = up]; ``source`` one of
    :data:`COMMAND_SOURCES`; ``frame_index`` the frame it answers (-1: none); ``sent`` false
    when an operator stop overtook it (the decision is logged, the drone held instead).

    Since version 2: ``chosen_direction`` in [-1, 1] (+ = left) is the candidate the
    controller steered for (None: no candidate, or the controller did not decide: a hold,
    the stop, a return); ``instruction_id`` the runtime id of the instruction that chose
    it (None: the straightest candidate, no instruction).
    """

    kind: ClassVar[str] = "command"
    rate_hz: ClassVar[float | None] = CONTROL_RATE_HZ

    time_s: float
    forward_mps: float
    right_mps: float
    yaw_rate_rps: float
    source: str
    frame_index: int = -1
    up_mps: float = 0.0
    sent: bool = True
    chosen_direction: float | None = None
    instruction_id: int | None = None

    def __post_init__(self):
        _floats_as_float(self)
        _number("time_s", self.time_s, 0.0)
        _number("forward_mps", self.forward_mps, -50.0, 50.0)
        _number("right_mps", self.right_mps, -50.0, 50.0)
        _number("yaw_rate_rps", self.yaw_rate_rps, -10.0, 10.0)
        _number("up_mps", self.up_mps, -20.0, 20.0)
        _text("source", self.source, COMMAND_SOURCES)
        _integer("frame_index", self.frame_index, -1)
        _flag("sent", self.sent)
        _optional_number("chosen_direction", self.chosen_direction, -1.0, 1.0)
        _optional_integer("instruction_id", self.instruction_id, 1)


@dataclass(frozen=True)
class Status(_Message):
    """Once a second: the loop's ``state`` (e.g. ``flying``, ``holding``, ``returning``,
    ``landing``, ``stopped``), the controller's state, the label of the instruction
    steering the patrol (None when none), the tick count and the worst tick overrun [ms]
    of the last second."""

    kind: ClassVar[str] = "status"
    rate_hz: ClassVar[float | None] = 1.0

    time_s: float
    state: str
    controller_state: str = ""
    instruction: str | None = None
    link: str = ""
    ticks: int = 0
    max_overrun_ms: float = 0.0
    message: str = ""

    def __post_init__(self):
        _floats_as_float(self)
        _number("time_s", self.time_s, 0.0)
        _text("state", self.state, max_len=64)
        _text("controller_state", self.controller_state, max_len=64)
        if self.instruction is not None:
            _text("instruction", self.instruction, max_len=200)
        _text("link", self.link, max_len=200)
        _integer("ticks", self.ticks)
        _number("max_overrun_ms", self.max_overrun_ms, 0.0)
        _text("message", self.message)


@dataclass(frozen=True)
class InstructionProgress(_Message):
    """What became of one instruction, when it happens (since version 2): ``status`` one
    of :data:`INSTRUCTION_STATUSES`; ``instruction_id`` the runtime's id (1, 2, ... in the
    order the instructions were queued, never reused in a flight); ``label`` the
    instruction's label (the station's ``#ID KIND``) or, without one, its description."""

    kind: ClassVar[str] = "instruction"
    rate_hz: ClassVar[float | None] = None

    time_s: float
    instruction_id: int
    status: str
    label: str = ""

    def __post_init__(self):
        _floats_as_float(self)
        _number("time_s", self.time_s, 0.0)
        _integer("instruction_id", self.instruction_id, 1)
        _text("status", self.status, INSTRUCTION_STATUSES)
        _text("label", self.label, max_len=200)


@dataclass(frozen=True)
class Fault(_Message):
    """A failsafe or a refused input, logged when it happens: ``fault`` one of
    :data:`FAULT_KINDS`, ``severity`` one of :data:`SEVERITIES`."""

    kind: ClassVar[str] = "fault"
    rate_hz: ClassVar[float | None] = None

    time_s: float
    fault: str
    severity: str
    detail: str = ""

    def __post_init__(self):
        _floats_as_float(self)
        _number("time_s", self.time_s, 0.0)
        _text("fault", self.fault, FAULT_KINDS)
        _text("severity", self.severity, SEVERITIES)
        _text("detail", self.detail)


@dataclass(frozen=True)
class Operator(_Message):
    """From the station: ``action`` one of :data:`OPERATOR_ACTIONS`; for
    ``instruction``, ``instruction`` is the JSON of one instruction
    (:func:`uavpatrol.control.instructions.instruction_from_dict`), or None to clear them all. ``stop`` is honoured in any state."""

    kind: ClassVar[str] = "operator"
    rate_hz: ClassVar[float | None] = None

    action: str
    instruction: str | None = None
    time_s: float = 0.0

    def __post_init__(self):
        _floats_as_float(self)
        _text("action", self.action, OPERATOR_ACTIONS)
        if self.instruction is not None:
            _text("instruction", self.instruction, max_len=4000)
        _number("time_s", self.time_s, 0.0)


MESSAGE_TYPES: dict[str, type[_Message]] = {
    cls.kind: cls for cls in (Telemetry, FrameInfo, PredictionInfo, Command, Status, InstructionProgress, Fault,
                              Operator)
}
"""kind -> message class; each class carries its ``rate_hz`` (None = on event)."""

Message = Telemetry | FrameInfo | PredictionInfo | Command | Status | InstructionProgress | Fault | Operator


def decode_message(text: str | bytes) -> Message:
    """Decode one JSON message of any kind in :data:`MESSAGE_TYPES`.

    Raises MessageError for oversized, non-UTF-8, non-JSON input, an unknown kind, and
    any field that is missing, unknown, of the wrong type, not finite or out of range.
    """
    d = _loads(text)
    kind = d.get("kind")
    if not isinstance(kind, str) or kind not in MESSAGE_TYPES:
        raise MessageError(f"unknown message kind {kind!r}; expected one of {', '.join(MESSAGE_TYPES)}")
    return MESSAGE_TYPES[kind].from_dict(d)
