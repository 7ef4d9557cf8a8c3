"""The fixed-rate runtime loop: frames -> policy -> pilot (watchdog + controller) -> link.

Timing: a tick runs as soon as a new camera frame arrives (at least half a period after the
previous frame's tick), at the moment the latest frame turns stale (300 ms), or, when
neither comes, one period (100 ms) after the previous tick but never sooner than
:data:`FRAME_WAIT_PERIODS` periods after the previous frame's tick; so the command answers
a frame within milliseconds, the hold for a stale frame is sent as soon as it is due, and
a camera at the loop's own rate (10 fps) whose frames come a few milliseconds late gets no
frameless tick in between. Each tick:

1. takes operator messages (the station) and the link's events (refused input, lost link);
2. for a new frame: runs the policy on it (``FrameInfo`` + ``PredictionInfo`` messages);
3. asks the :class:`~uavpatrol.runtime.pilot.Pilot` for the command, sends it to the link
   (or hands the drone to its return / landing), and publishes ``Telemetry``, ``Fault``,
   ``InstructionProgress`` and ``Command`` messages to the bus (the station, the flight log);
   once a second a ``Status`` names the instruction steering the patrol.

The same tick drives the simulator's patrols (:mod:`uavpatrol.patrol.runner`): there the
clock is the simulator's and the patrol calls :meth:`RuntimeLoop.tick` once per simulator
step, so a benchmarked patrol runs exactly the code a flight runs.

The operator stop works even when a tick is stuck: the bus runs the loop's stop handler in
the station's thread, which holds the drone through the link at once; a tick that was in
progress when the stop came sends nothing (its command is logged with ``sent = false``).
"""

from __future__ import annotations

import base64
import collections
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

import cv2
import numpy as np

from uavpatrol.link.base import CameraFrame, DroneLink
from uavpatrol.runtime.bus import MessageBus
from uavpatrol.messages import CONTROL_RATE_HZ, Fault, FaultReport, FrameInfo, Operator, PredictionInfo, Status
from uavpatrol.runtime.pilot import Pilot, TickResult, prediction_message
from uavpatrol.policy.base import Policy

MAX_FAULTS_PER_TICK = 20
FRAME_WAIT_PERIODS = 1.5
"""After a tick on a new frame, the next frame is waited for this many periods before a
tick without one: a 10 fps camera's frames, due one period apart, may come up to half a
period late without a frameless tick in between."""


@dataclass(frozen=True)
class LoopConfig:
    """``rate_hz`` ticks per second; a JPEG preview ``preview_width_px`` wide rides on every
    ``preview_every``-th frame message (0: never); ``duration_s`` ends the loop (None: run
    until :meth:`RuntimeLoop.stop`, or until the patrol is over)."""

    rate_hz: float = CONTROL_RATE_HZ
    preview_every: int = 5
    preview_width_px: int = 320
    duration_s: float | None = None

    def __post_init__(self):
        if not 1.0 <= self.rate_hz <= 50.0:
            raise ValueError(f"loop rate {self.rate_hz} Hz must lie in [1, 50]")
        if self.preview_every < 0 or self.preview_width_px < 16:
            raise ValueError("preview_every must be >= 0 and preview_width_px >= 16")
        if self.duration_s is not None and not self.duration_s > 0:
            raise ValueError(f"duration {self.duration_s} s must be positive")


class RuntimeLoop:
    """Runs one flight over ``link``; every message goes to ``bus`` (subscribe before :meth:`run`)."""

    def __init__(self, link: DroneLink, policy: Policy, pilot: Pilot, bus: MessageBus,
                 config: LoopConfig = LoopConfig(), scheduled: Sequence[Operator] = (),
                 clock: Callable[[], float] = time.monotonic):
        """``scheduled``: operator inputs to apply once the flight clock reaches their
        ``time_s`` (an instructions file's timed entries), as if the station had sent them.
        ``clock``: seconds on the clock the link stamps its frames and telemetry with
        (monotonic for a real link; the simulator's time for a stepped patrol)."""
        self.link, self.policy, self.pilot, self.bus, self.config = link, policy, pilot, bus, config
        self._scheduled = collections.deque(sorted(scheduled, key=lambda m: m.time_s))
        self.period_s = 1.0 / config.rate_hz
        self.stale_s = pilot.watchdog.config.stale_input_s
        self._clock = clock
        self._t0 = clock()
        self._end = threading.Event()
        self._stop_requested = threading.Event()
        self._send_lock = threading.Lock()
        self._frame: FrameInfo | None = None
        self._frames_seen = 0
        self._prediction: PredictionInfo | None = None
        self._ticks = 0
        self._max_overrun_s = 0.0
        self._last_status_s = -1.0
        self.last_tick: TickResult | None = None
        """The pilot's answer of the latest tick."""
        self.latencies_s: list[float] = []
        """Frame arrival -> command sent [s], one per tick that answered a new frame."""
        bus.add_stop_handler(self._operator_stop_now)

    def now_s(self) -> float:
        """Flight clock [s]: seconds since :meth:`run` (or :meth:`start`) started."""
        return self._clock() - self._t0

    def _rel(self, monotonic_s: float) -> float:
        return max(0.0, monotonic_s - self._t0)

    def _operator_stop_now(self) -> None:
        self._stop_requested.set()
        self.link.hold()
        with self._send_lock:  # after any command the loop is sending right now
            self.link.hold()

    def stop(self) -> None:
        """End :meth:`run` after the current tick (the drone is left holding)."""
        self._end.set()

    def run(self) -> dict:
        """Fly until the duration is over, :meth:`stop` is called, or the patrol has landed;
        returns tick statistics. Never raises for link or policy faults (they become faults).
        The flight clock starts now."""
        self._t0 = last_tick = last_frame_tick = self._clock()
        last_index = -1
        while not self._end.is_set():
            if self.config.duration_s is not None and self.now_s() >= self.config.duration_s:
                break
            deadline = max(last_tick + self.period_s, last_frame_tick + FRAME_WAIT_PERIODS * self.period_s)
            frame_now = self.link.latest_frame()
            if frame_now is not None and self._frame is not None:
                # tick when the newest frame turns stale (the hold is due then), unless it
                # already has: then the normal period, never a busy loop of holds
                stale_at_s = frame_now.capture_time_s + self.stale_s + 1e-3
                if stale_at_s > last_tick:
                    deadline = min(deadline, stale_at_s)
            earliest = min(last_frame_tick + 0.5 * self.period_s, deadline)
            pause = earliest - self._clock()
            if pause > 0 and self._end.wait(pause):
                break
            frame = self.link.wait_frame(last_index, deadline)
            tick_start = self._clock()
            if tick_start - deadline > 0:
                self._max_overrun_s = max(self._max_overrun_s, tick_start - deadline)
            if frame is not None:
                last_index = frame.index
                last_frame_tick = tick_start
            last_tick = tick_start
            self._tick(frame)
            if self.pilot.state == "landed":
                break
        if self.pilot.state == "landed":
            # The patrol came home (return button, low battery, geofence) or was told to land:
            # put the drone down, rather than leave it hovering while the state says landed.
            with self._send_lock:
                self.link.land()
        else:
            self.link.hold()
        return {"ticks": self._ticks, "max_overrun_ms": self._max_overrun_s * 1e3,
                "latencies_ms": [x * 1e3 for x in self.latencies_s]}

    @property
    def prediction(self) -> PredictionInfo | None:
        """The latest prediction published (for frame ``prediction.frame_index``)."""
        return self._prediction

    def start(self) -> None:
        """Start the flight clock for a patrol that calls :meth:`tick` itself."""
        self._t0 = self._clock()

    def tick(self, frame: CameraFrame | None) -> TickResult:
        """One tick now, on ``frame`` when it is new (what :meth:`run` does each period);
        the patrol's state is then :attr:`pilot`'s."""
        self._tick(frame)
        return self.last_tick

    def _publish_faults(self, now: float, faults) -> None:
        """Publish :class:`~uavpatrol.messages.FaultReport` s (at most ``MAX_FAULTS_PER_TICK``)."""
        faults = [FaultReport(*f) for f in faults]
        for kind, severity, detail in faults[:MAX_FAULTS_PER_TICK]:
            self.bus.publish(Fault(time_s=now, fault=kind, severity=severity, detail=detail[:2000]))
        if len(faults) > MAX_FAULTS_PER_TICK:
            self.bus.publish(Fault(time_s=now, fault=faults[-1].kind, severity="warning",
                                   detail=f"{len(faults) - MAX_FAULTS_PER_TICK} more faults this tick"))

    def _tick(self, frame: CameraFrame | None) -> None:
        mono = self._clock()
        now = self._rel(mono)
        operator = [replace(m, time_s=now) for m in self.bus.take_operator()]
        while self._scheduled and self._scheduled[0].time_s <= now + 1e-9:
            operator.append(replace(self._scheduled.popleft(), time_s=now))
        for message in operator:
            self.bus.publish(message)
        self._publish_faults(now, [FaultReport(kind, "fault" if kind == "link_lost" else "warning", detail)
                                   for kind, detail in self.link.take_events()])
        if frame is not None:
            self._on_frame(frame, mono, now)
        telemetry = self.link.telemetry()
        heard = self.link.last_heard_s()
        telemetry_msg = None
        if telemetry is not None and heard is not None:
            telemetry_msg = replace(telemetry, time_s=now, link_age_s=max(0.0, mono - heard))
            self.bus.publish(telemetry_msg)
        result = self.pilot.tick(now, telemetry_msg, None if self._frame is None else self._frame.capture_time_s,
                                 -1 if self._frame is None else self._frame.index, self._prediction, operator)
        self._publish_faults(now, result.faults)
        for progress in result.instructions:
            self.bus.publish(progress)
        command = result.command
        with self._send_lock:
            if self._stop_requested.is_set() and not any(m.action == "stop" for m in operator):
                # a stop came during this tick: its handler holds the drone; the next tick takes it
                command = replace(command, sent=False)
            else:
                self._stop_requested.clear()
                if result.link_action == "return":
                    self.link.return_home()
                elif result.link_action == "land":
                    self.link.land()
                elif command.source not in ("return", "land") or result.step is not None:
                    self.link.send_velocity(command.forward_mps, command.right_mps, command.yaw_rate_rps,
                                            command.up_mps)
        sent = self._clock()
        if frame is not None:
            self.latencies_s.append(sent - frame.arrival_time_s)
        self.bus.publish(command)
        self.last_tick = replace(result, command=command)
        self._ticks += 1
        if now - self._last_status_s >= 1.0:
            self._last_status_s = now
            self.bus.publish(Status(time_s=now, state=self.pilot.state,
                                    controller_state=self.pilot.controller.state.value,
                                    instruction=self.pilot.instruction, link=self.link.name, ticks=self._ticks,
                                    max_overrun_ms=self._max_overrun_s * 1e3,
                                    message="" if result.step is None else result.step.mode[:2000]))
            self._max_overrun_s = 0.0

    def _on_frame(self, frame: CameraFrame, mono: float, now: float) -> None:
        height, width = frame.image_bgr.shape[:2]
        preview = None
        if self.config.preview_every and self._frames_seen % self.config.preview_every == 0:
            preview = self._preview(frame.image_bgr)
        self._frames_seen += 1
        self._frame = FrameInfo(time_s=now, index=frame.index, capture_time_s=self._rel(frame.capture_time_s),
                                width_px=int(width), height_px=int(height),
                                age_s=max(0.0, mono - frame.capture_time_s), jpeg_base64=preview)
        self.bus.publish(self._frame)
        start = time.perf_counter()
        try:
            prediction = self.policy.predict(frame.image_bgr, self.link.telemetry())
            info = prediction_message(prediction, frame.index, now, (time.perf_counter() - start) * 1e3)
        except Exception as exc:  # noqa: BLE001 - any model failure must become a hold, never a crash
            self._publish_faults(now, [FaultReport("policy_error", "fault",
                                                   f"frame {frame.index}: {type(exc).__name__}: {exc}")])
            return
        self._prediction = info
        self.bus.publish(info)

    def _preview(self, image_bgr: np.ndarray) -> str | None:
        height, width = image_bgr.shape[:2]
        scale = self.config.preview_width_px / width
        small = cv2.resize(image_bgr, (self.config.preview_width_px, max(1, round(height * scale))),
                           interpolation=cv2.INTER_AREA) if scale < 1 else image_bgr
        ok, jpeg = cv2.imencode(".jpg", small, [cv2.IMWRITE_JPEG_QUALITY, 70])
        return base64.b64encode(jpeg.tobytes()).decode("ascii") if ok else None


def operator_stop(bus: MessageBus) -> None:
    """Stop the drone now (what the station's stop button and Ctrl-C do)."""
    bus.submit_operator(Operator(action="stop"))
