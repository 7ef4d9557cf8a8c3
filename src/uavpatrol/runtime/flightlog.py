"""The replayable flight log: JSON lines, one runtime message per line after a header.

Line 1 is the header ``{"log": "uavpatrol-flight", "version": 3, "link", "controller",
"watchdog", "telemetry_period_s", "home_m", "instructions"}``: what
:mod:`uavpatrol.runtime.replay` needs to rebuild the same :class:`~uavpatrol.runtime.pilot.Pilot`.
Every following line is one message of :mod:`uavpatrol.messages` in the order the
loop published it (per tick: operator, frame, prediction, telemetry, fault, instruction,
command). The log's version is the messages' (:data:`~uavpatrol.messages.MESSAGES_VERSION`);
logs of every older version read, since old messages still decode.
Camera previews are kept at most once per :data:`LOG_PREVIEW_PERIOD_S` (a flight with a
station attached has one on every frame, for the page's 10 fps view; the log keeps the 2 per
second of the loop's default, to look at: replay never reads them).
"""

from __future__ import annotations

import json
import threading
from dataclasses import asdict, replace
from pathlib import Path

from uavpatrol.control.config import ControllerConfig
from uavpatrol.errors import UserError
from uavpatrol.fileio import ensure_writable_parent
from uavpatrol.messages import MESSAGES_VERSION, FrameInfo, Message, MessageError, decode_message
from uavpatrol.runtime.watchdog import WatchdogConfig

LOG_FORMAT = "uavpatrol-flight"
LOG_VERSION = MESSAGES_VERSION
READABLE_VERSIONS = tuple(range(1, LOG_VERSION + 1))
FLUSH_EVERY = 20
"""Lines between flushes: a crash loses at most about one second of a 10 Hz flight."""
LOG_PREVIEW_PERIOD_S = 0.45
"""Seconds [flight clock] from one logged preview to the next, at least: every 5th frame at
10 Hz (the loop's default ``preview_every``) passes, with room for the frames' jitter."""


def flight_header(link_name: str, controller: ControllerConfig, watchdog: WatchdogConfig,
                  telemetry_period_s: float, home_m, instructions) -> dict:
    """The flight-log header :mod:`uavpatrol.runtime.replay` rebuilds the pilot from."""
    return {"link": link_name, "controller": controller.to_dict(), "watchdog": asdict(watchdog),
            "telemetry_period_s": telemetry_period_s, "home_m": [float(home_m[0]), float(home_m[1])],
            "instructions": [i.to_dict() for i in instructions]}


class FlightLogWriter:
    """Appends messages to ``path``; use as a bus callback (:meth:`write`). Thread-safe."""

    def __init__(self, path, header: dict):
        self.path = Path(path)
        ensure_writable_parent(self.path)
        self._file = self.path.open("w", encoding="utf-8")
        self._lock = threading.Lock()
        self._pending = 0
        self._last_preview_s = -float("inf")
        self._file.write(json.dumps({"log": LOG_FORMAT, "version": LOG_VERSION, **header}, allow_nan=False) + "\n")
        self._file.flush()

    def write(self, message: Message) -> None:
        with self._lock:
            if self._file.closed:
                return
            if isinstance(message, FrameInfo) and message.jpeg_base64 is not None:
                if message.time_s - self._last_preview_s < LOG_PREVIEW_PERIOD_S:
                    message = replace(message, jpeg_base64=None)
                else:
                    self._last_preview_s = message.time_s
            self._file.write(message.to_json() + "\n")
            self._pending += 1
            if self._pending >= FLUSH_EVERY:
                self._file.flush()
                self._pending = 0

    def close(self) -> None:
        with self._lock:
            if not self._file.closed:
                self._file.close()


def read_flight_log(path) -> tuple[dict, list[Message]]:
    """``(header, messages)`` of a flight log; UserError naming the file and line when it
    is not one (a torn last line, as left by a crash, is skipped)."""
    path = Path(path)
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except (OSError, UnicodeDecodeError) as exc:
        raise UserError(f"cannot read flight log {path}: {exc}") from exc
    if not lines:
        raise UserError(f"flight log {path} is empty; give the log a `uavpatrol fly --log` run wrote")
    try:
        header = json.loads(lines[0])
    except json.JSONDecodeError as exc:
        raise UserError(f"{path}:1 is not a flight-log header ({exc})") from exc
    version = header.get("version") if isinstance(header, dict) else None
    if version not in READABLE_VERSIONS or type(version) is not int or header.get("log") != LOG_FORMAT:
        raise UserError(f"{path} is not a uavpatrol flight log of version "
                        f"{', '.join(map(str, READABLE_VERSIONS))}; give one a `uavpatrol fly --log` run wrote")
    messages = []
    for number, line in enumerate(lines[1:], start=2):
        try:
            messages.append(decode_message(line))
        except MessageError as exc:
            if number == len(lines):
                break
            raise UserError(f"{path}:{number}: {exc}") from exc
    return header, messages
