"""What the station knows about the flight: the latest of each runtime message, the flown
track, the chart history, rates and warnings. No sockets, no threads: the hub feeds it the
runtime's messages (:mod:`uavpatrol.messages`) and broadcasts what it returns.

Derived numbers, all computed here from the message stream:

- frame rate [Hz]: frames received in the last :data:`RATE_WINDOW_S` seconds of runtime
  time, divided by the window (or by the time covered when shorter);
- control latency [ms]: ``command.time_s - frame.capture_time_s`` for the command that
  answers that frame (frame arrival on the link -> command sent);
- link health: ``ok`` while ``telemetry.link_age_s`` < :data:`LINK_LATE_S`, ``late`` below
  :data:`LINK_LOST_S`, ``lost`` beyond, ``none`` before any telemetry;
- chosen direction: what the runtime's controller steered for, from the first command
  answering the prediction's frame (``command.chosen_direction``: the candidate an
  instruction picked, else the straightest; None while it chose nothing, e.g. holding).
  The chart's direction series is that choice, one point per frame.
"""

from __future__ import annotations

import collections
import math

import numpy as np

from uavpatrol.models.mixture import Mixture, candidates
from uavpatrol.messages import Command, Fault, FrameInfo, PredictionInfo, Status, Telemetry

RATE_WINDOW_S = 2.0
LINK_LATE_S = 0.3
LINK_LOST_S = 1.0
FLIGHT_THRESHOLD = 0.3
TRACK_SNAPSHOT_POINTS = 20_000
"""A resync sends at most this many track points (longer tracks are decimated by stride):
a 30-minute flight at 10 Hz (18,000 points) comes back whole."""
HISTORY_POINTS = 600
"""Chart history kept for a resync: 60 s at 10 Hz."""
WARNINGS_KEPT = 50


class Track:
    """The flown track: (x_m, y_m) points appended at the telemetry rate, amortised O(1)."""

    def __init__(self, capacity: int = 4096):
        self._xy = np.empty((capacity, 2), float)
        self.size = 0

    def append(self, x_m: float, y_m: float) -> None:
        if self.size == len(self._xy):
            self._xy = np.concatenate([self._xy, np.empty_like(self._xy)])
        self._xy[self.size] = (x_m, y_m)
        self.size += 1

    @property
    def points(self) -> np.ndarray:
        """A (size, 2) view of the track [m]."""
        return self._xy[:self.size]

    def snapshot(self, max_points: int = TRACK_SNAPSHOT_POINTS) -> list[list[float]]:
        """At most ``max_points`` points, first and last always included, rounded to 1 cm."""
        pts = self.points
        if len(pts) > max_points:
            idx = np.unique(np.linspace(0, len(pts) - 1, max_points).round().astype(int))
            pts = pts[idx]
        return np.round(pts, 2).tolist()

    def clear(self) -> None:
        self.size = 0


class FlightState:
    """The station's picture of one flight, built from runtime messages in arrival order."""

    def __init__(self, position_uncertainty_m: float = 5.0):
        if not 0 <= position_uncertainty_m <= 10_000:
            raise ValueError(f"position uncertainty {position_uncertainty_m} m outside 0..10000 m")
        self.position_uncertainty_m = position_uncertainty_m
        self.track = Track()
        self.telemetry: Telemetry | None = None
        self.status: Status | None = None
        self.command: Command | None = None
        self.prediction: dict | None = None
        self.history: collections.deque = collections.deque(maxlen=HISTORY_POINTS)
        self.warnings: collections.deque = collections.deque(maxlen=WARNINGS_KEPT)
        self._frame_times: collections.deque = collections.deque()
        self._capture_time_by_index: dict[int, float] = {}
        self.control_latency_ms: float | None = None
        self._charted_frame = -1
        self.scores: collections.deque = collections.deque(maxlen=HISTORY_POINTS)
        self.scores_seen = 0
        self._score_sums = [0.0, 0.0]

    def add_scores(self, values: list[list[float]]) -> None:
        """Append per-step (direction, translation) scores in [0, 1] (simulated patrols only)."""
        for d, t in values:
            self.scores.append([d, t])
            self._score_sums[0] += d
            self._score_sums[1] += t
        self.scores_seen += len(values)

    def mean_scores(self) -> list[float] | None:
        """Mean (direction, translation) score over the whole patrol, in [0, 1]; None before any."""
        if not self.scores_seen:
            return None
        return [round(s / self.scores_seen, 4) for s in self._score_sums]

    def on_message(self, message) -> dict | None:
        """Fold one runtime message in; returns the page message it gives (a dict with
        ``type``), or None when the page needs nothing new."""
        if isinstance(message, Telemetry):
            self.telemetry = message
            self.track.append(message.x_m, message.y_m)
            return {"type": "telemetry", **self.telemetry_view()}
        if isinstance(message, FrameInfo):
            self._on_frame(message)
            return None
        if isinstance(message, PredictionInfo):
            mixture = Mixture(np.array(message.weights), np.array(message.means), message.sigma)
            self.prediction = {
                "time_s": message.time_s, "frame_index": message.frame_index,
                "weights": list(message.weights), "means": list(message.means), "sigma": message.sigma,
                "translation": message.translation, "direction": None,
                "candidates": [c.direction for c in candidates(mixture, FLIGHT_THRESHOLD)],
                "latency_ms": message.latency_ms,
            }
            return {"type": "prediction", **self.prediction}
        if isinstance(message, Command):
            self.command = message
            # only the first command answering a frame measures the latency; later ones reuse it
            capture = self._capture_time_by_index.pop(message.frame_index, None)
            if capture is not None:
                self.control_latency_ms = max(0.0, (message.time_s - capture) * 1000.0)
            return {"type": "command", **self.command_view(), "chart": self._chart(message)}
        if isinstance(message, Status):
            self.status = message
            return {"type": "status", **self.status_view()}
        if isinstance(message, Fault):
            warning = {"time_s": message.time_s, "fault": message.fault, "severity": message.severity,
                       "detail": message.detail}
            self.warnings.append(warning)
            return {"type": "warning", **warning}
        return None

    def _chart(self, command: Command) -> list[float] | None:
        """The chart point [time_s, chosen direction, translation] of the first command that
        answers the latest prediction's frame, when the controller chose a direction."""
        p = self.prediction
        if p is None or command.frame_index != p["frame_index"] or command.frame_index == self._charted_frame:
            return None
        self._charted_frame = command.frame_index
        p["direction"] = command.chosen_direction
        if command.chosen_direction is None:
            return None
        point = [round(p["time_s"], 2), round(command.chosen_direction, 4), round(p["translation"], 4)]
        self.history.append(point)
        return point

    def _on_frame(self, frame: FrameInfo) -> None:
        self._frame_times.append(frame.time_s)
        while self._frame_times and frame.time_s - self._frame_times[0] > RATE_WINDOW_S:
            self._frame_times.popleft()
        self._capture_time_by_index[frame.index] = frame.capture_time_s
        if len(self._capture_time_by_index) > 64:
            for index in sorted(self._capture_time_by_index)[:-32]:
                del self._capture_time_by_index[index]

    @property
    def frame_rate_hz(self) -> float:
        times = self._frame_times
        if len(times) < 2:
            return 0.0
        return (len(times) - 1) / max(times[-1] - times[0], 1e-6)

    @property
    def link_health(self) -> str:
        if self.telemetry is None:
            return "none"
        age = self.telemetry.link_age_s
        return "ok" if age < LINK_LATE_S else "late" if age < LINK_LOST_S else "lost"

    def telemetry_view(self) -> dict:
        t = self.telemetry
        return {
            "time_s": t.time_s, "x_m": t.x_m, "y_m": t.y_m, "yaw_rad": t.yaw_rad,
            "uncertainty_m": self.position_uncertainty_m, "altitude_m": t.altitude_m,
            "forward_mps": t.forward_mps, "right_mps": t.right_mps, "up_mps": t.up_mps,
            "ground_speed_mps": math.hypot(t.forward_mps, t.right_mps),
            "battery_percent": t.battery_percent, "mode": t.mode, "armed": t.armed,
            "lat_deg": t.lat_deg, "lon_deg": t.lon_deg,
            "link": self.link_health, "link_age_s": t.link_age_s,
            "frame_rate_hz": round(self.frame_rate_hz, 2), "control_latency_ms": self.control_latency_ms,
        }

    def command_view(self) -> dict:
        c = self.command
        return {"time_s": c.time_s, "forward_mps": c.forward_mps, "right_mps": c.right_mps,
                "yaw_rate_rps": c.yaw_rate_rps, "up_mps": c.up_mps, "source": c.source,
                "frame_index": c.frame_index, "chosen_direction": c.chosen_direction,
                "instruction_id": c.instruction_id}

    def status_view(self) -> dict:
        s = self.status
        return {"time_s": s.time_s, "state": s.state, "controller_state": s.controller_state,
                "instruction": s.instruction, "link_name": s.link, "ticks": s.ticks,
                "max_overrun_ms": s.max_overrun_ms, "message": s.message}

    def snapshot(self) -> dict:
        """Everything a page needs after (re)connecting."""
        return {
            "track": self.track.snapshot(),
            "telemetry": self.telemetry_view() if self.telemetry else None,
            "prediction": self.prediction,
            "command": self.command_view() if self.command else None,
            "status": self.status_view() if self.status else None,
            "history": list(self.history),
            "warnings": list(self.warnings),
            "scores": list(self.scores),
            "mean_scores": self.mean_scores(),
        }
