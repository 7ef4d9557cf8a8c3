"""The DroneLink interface: what the runtime needs from any drone, simulated or real.

A link connects to one drone (the simulator server, a MAVLink autopilot, the DJI app),
keeps the latest camera frame and telemetry it received (in background threads), and
sends body-frame velocity + yaw-rate commands. All times are ``time.monotonic()``
seconds on this machine, taken when the data ARRIVED: that is what the watchdog's
staleness limits are measured on, whatever clock the drone keeps.

Conventions (:mod:`uavpatrol.geometry.conventions`): ``forward_mps`` along the heading,
``right_mps`` positive to the right, ``yaw_rate_rps`` positive = turn left (CCW),
``up_mps`` positive = climb. Each link converts to its wire's conventions (MAVLink NED,
DJI clockwise yaw) in its pure codec module.

Implementations: :mod:`uavpatrol.link.sim` (our simulator protocol over TCP),
:mod:`uavpatrol.link.mavlink` (PX4 / ArduPilot), :mod:`uavpatrol.link.djiapp` (the
authors' Android app protocol). :func:`open_link` builds one from a ``--link`` string.
"""

from __future__ import annotations

import abc
import collections
import threading
import time
from dataclasses import dataclass

import numpy as np

from uavpatrol.messages import Telemetry


class LinkError(Exception):
    """The link cannot do what was asked (not connected, peer refused, wire closed)."""


@dataclass(frozen=True)
class CameraFrame:
    """One camera image: ``image_bgr`` (H, W, 3) uint8; ``index`` counts frames from 0 on
    this link; ``arrival_time_s`` = monotonic time [s] it arrived; ``capture_time_s`` = when
    it was taken, on the same clock (see :meth:`DroneLink._store_frame`); ``source_time_s``
    the sender's own time stamp [s] when the wire carries one, else None."""

    image_bgr: np.ndarray
    index: int
    capture_time_s: float
    arrival_time_s: float
    source_time_s: float | None = None


class DroneLink(abc.ABC):
    """One connection to one drone. Thread-safe: the runtime loop, the link's reader
    threads and the operator-stop handler may call it concurrently.

    Subclasses fill ``_frame`` / ``_telemetry`` through :meth:`_store_frame` /
    :meth:`_store_telemetry` and report refused or failed input with :meth:`_report`.
    """

    name: str = "link"
    expected_telemetry_period_s: float = 0.1
    """How often the drone sends telemetry [s]; the watchdog's silence limit is never
    shorter than 2.5 periods (the DJI app reports every 2 s)."""
    max_yaw_rate_rps: float | None = None
    """The fastest yaw rate [rad/s] the link can command (None: the controller's limit);
    ``fly`` tightens the controller to it, so that the log shows what the drone is told."""

    def __init__(self):
        self._lock = threading.Lock()
        self._frame: CameraFrame | None = None
        self._frame_count = 0
        self._frame_event = threading.Condition(self._lock)
        self._telemetry: Telemetry | None = None
        self._events: collections.deque[tuple[str, str]] = collections.deque(maxlen=1000)
        self._min_offset_s: float | None = None

    # --- lifecycle ----------------------------------------------------------------------
    @abc.abstractmethod
    def connect(self, timeout_s: float = 10.0) -> None:
        """Open the connection and start the reader threads; LinkError when the drone does
        not answer within ``timeout_s``."""

    @abc.abstractmethod
    def disconnect(self) -> None:
        """Hold, close the connection and stop the threads. Safe to call twice."""

    def record_wire(self, path) -> bool:
        """Log everything the drone sends to ``path`` from :meth:`connect` on, in the wire's
        own log format; False for a link whose wire has none (only MAVLink's ``.tlog``)."""
        return False

    def arm_and_takeoff(self, altitude_m: float, timeout_s: float = 30.0) -> None:
        """Arm, take off to ``altitude_m`` [m] and enter the mode that accepts velocity
        setpoints. Links whose drone is already flying do nothing."""

    # --- commands -------------------------------------------------------------------------
    @abc.abstractmethod
    def send_velocity(self, forward_mps: float, right_mps: float, yaw_rate_rps: float,
                      up_mps: float = 0.0) -> None:
        """Send one body-frame velocity [m/s] + yaw-rate [rad/s] setpoint. Never raises
        for a lost peer (a lost link is reported by :meth:`take_events`)."""

    def hold(self) -> None:
        """Zero velocity, zero yaw rate: the drone brakes and hovers."""
        self.send_velocity(0.0, 0.0, 0.0, 0.0)

    @abc.abstractmethod
    def return_home(self) -> None:
        """Hand the drone to its own return-to-home."""

    @abc.abstractmethod
    def land(self) -> None:
        """Hand the drone to its own landing."""

    # --- what arrived -------------------------------------------------------------------------
    def latest_frame(self) -> CameraFrame | None:
        with self._lock:
            return self._frame

    def wait_frame(self, after_index: int, deadline_s: float) -> CameraFrame | None:
        """The latest frame once one newer than ``after_index`` has arrived, waiting until the
        monotonic time ``deadline_s`` at most; None when none came."""
        with self._frame_event:
            while self._frame is None or self._frame.index <= after_index:
                remaining = deadline_s - time.monotonic()
                if remaining <= 0 or not self._frame_event.wait(remaining):
                    return None
            return self._frame

    def telemetry(self) -> Telemetry | None:
        """The latest telemetry; its ``time_s`` is the monotonic arrival time [s]."""
        with self._lock:
            return self._telemetry

    def last_heard_s(self) -> float | None:
        """Monotonic time [s] the latest telemetry the link accepted arrived, None if none did.

        Only telemetry counts: a drone whose heartbeats arrive but whose positions are all
        refused (or a camera stream that still plays) is as good as silent, since the
        runtime cannot check the geofence or fly home without a position."""
        with self._lock:
            return None if self._telemetry is None else self._telemetry.time_s

    def take_events(self) -> list[tuple[str, str]]:
        """``(fault_kind, detail)`` pairs since the last call: refused messages
        (``malformed_input``), a lost link (``link_lost``), a reconnection (``reconnected``),
        the autopilot's own warnings (``autopilot_text``)."""
        with self._lock:
            events = list(self._events)
            self._events.clear()
        return events

    # --- for implementations ---------------------------------------------------------------------
    def _store_frame(self, image_bgr: np.ndarray, source_time_s: float | None = None) -> CameraFrame:
        """Keep a newly arrived frame.

        Capture time: with a sender time stamp, the arrival minus the transport delay beyond
        the smallest one seen so far (``arrival - source`` is the clock offset plus the delay;
        its running minimum is the offset plus the best delay), so a frame held up 500 ms on
        the way is 500 ms old when it arrives. Without one, the arrival time.
        """
        now = time.monotonic()
        with self._frame_event:
            capture = now
            if source_time_s is not None:
                offset = now - source_time_s
                if self._min_offset_s is None or offset < self._min_offset_s:
                    self._min_offset_s = offset
                capture = source_time_s + self._min_offset_s
            frame = CameraFrame(image_bgr, self._frame_count, capture, now, source_time_s)
            self._frame_count += 1
            self._frame = frame
            self._frame_event.notify_all()
        return frame

    def _store_telemetry(self, telemetry: Telemetry) -> None:
        with self._lock:
            self._telemetry = telemetry

    def _restart_clock(self) -> None:
        """Forget the sender's clock offset (a reconnected sender may run another clock)."""
        with self._lock:
            self._min_offset_s = None

    def _report(self, kind: str, detail: str) -> None:
        with self._lock:
            self._events.append((kind, detail))

    def __enter__(self):
        self.connect()
        return self

    def __exit__(self, *exc):
        self.disconnect()
        return False
