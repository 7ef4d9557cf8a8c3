"""The runtime's command watchdog. Pure: times in, a verdict out, no clock and no I/O.

Per tick it answers what the loop may send:

- ``fly``: inputs are fresh; send the controller's command.
- ``hold``: no camera frame (hence no prediction) fresher than ``stale_input_s`` (300 ms),
  or the drone silent for ``link_silent_s`` (1 s; never less than 2.5 of the link's
  telemetry periods): zero velocity.
- ``return`` / ``land``: the drone has been silent for ``failsafe_after_s`` more; hand it
  to its autopilot's return-to-home (or landing) once, then keep holding.

The staleness test is the controller's own (:func:`uavpatrol.control.safety.is_stale`),
applied to the frame's capture time. Every change of verdict yields one fault record
(``stale_frame``, ``link_silent``, ``failsafe_return`` / ``failsafe_land``, and ``info``
records when inputs come back), so the log shows each fault once, when it happened.
"""

from __future__ import annotations

from dataclasses import dataclass

from uavpatrol.control.safety import is_stale
from uavpatrol.messages import STALE_INPUT_S, FaultReport

FAILSAFE_ACTIONS = ("return", "land")


@dataclass(frozen=True)
class WatchdogConfig:
    """Limits [s] of the watchdog; ``failsafe_action`` one of :data:`FAILSAFE_ACTIONS`."""

    stale_input_s: float = STALE_INPUT_S
    link_silent_s: float = 1.0
    failsafe_after_s: float = 10.0
    failsafe_action: str = "return"

    def __post_init__(self):
        if not 0.05 <= self.stale_input_s <= 5.0:
            raise ValueError(f"stale_input_s = {self.stale_input_s} must lie in [0.05, 5] s")
        if not 0.1 <= self.link_silent_s <= 60.0:
            raise ValueError(f"link_silent_s = {self.link_silent_s} must lie in [0.1, 60] s")
        if not 0.0 <= self.failsafe_after_s <= 600.0:
            raise ValueError(f"failsafe_after_s = {self.failsafe_after_s} must lie in [0, 600] s")
        if self.failsafe_action not in FAILSAFE_ACTIONS:
            raise ValueError(f"failsafe_action {self.failsafe_action!r} must be one of {', '.join(FAILSAFE_ACTIONS)}")

    def silence_limit_s(self, telemetry_period_s: float) -> float:
        """The silence [s] that counts as a silent link for a drone reporting every ``telemetry_period_s``."""
        return max(self.link_silent_s, 2.5 * telemetry_period_s)


@dataclass(frozen=True)
class Verdict:
    action: str
    """``fly``, ``hold``, ``return`` or ``land``."""
    faults: tuple[FaultReport, ...] = ()
    """(fault kind, severity, detail) records raised by this tick."""
    failsafe_now: bool = False
    """True on the one tick that must hand the drone to its return / landing."""
    link_silent: bool = False
    """Whether the drone is silent now (a ``hold`` without it is for a stale frame only)."""


class Watchdog:
    """Stateful across ticks; feed :meth:`update` once per tick, in time order."""

    def __init__(self, config: WatchdogConfig, telemetry_period_s: float = 0.1):
        self.config = config
        self.silence_limit_s = config.silence_limit_s(telemetry_period_s)
        self._frame_stale = False
        self._silent_since_s: float | None = None
        self._failsafe_done = False

    def update(self, now_s: float, frame_time_s: float | None, last_heard_s: float | None) -> Verdict:
        """Verdict at ``now_s``, given the latest frame's capture time and when the drone was
        last heard from (both None when never; same clock as ``now_s``, seconds)."""
        cfg = self.config
        faults = []
        stale = is_stale(now_s, frame_time_s, cfg.stale_input_s)
        if stale and not self._frame_stale:
            age = "no frame yet" if frame_time_s is None else f"last frame {now_s - frame_time_s:.3f} s old"
            faults.append(FaultReport("stale_frame", "warning", f"{age} (limit {cfg.stale_input_s:.3f} s): holding"))
        elif not stale and self._frame_stale:
            faults.append(FaultReport("stale_frame", "info", "fresh frames again"))
        self._frame_stale = stale

        silent = last_heard_s is None or now_s - last_heard_s > self.silence_limit_s
        if silent and self._silent_since_s is None:
            self._silent_since_s = now_s if last_heard_s is None else last_heard_s + self.silence_limit_s
            faults.append(FaultReport("link_silent", "fault",
                                      f"drone silent for more than {self.silence_limit_s:.1f} s: holding; "
                                      f"{cfg.failsafe_action} in {cfg.failsafe_after_s:.1f} s unless it answers"))
        elif not silent and self._silent_since_s is not None:
            self._silent_since_s = None
            faults.append(FaultReport("link_silent", "info", "drone heard again"))

        failsafe_now = False
        if self._silent_since_s is not None and now_s - self._silent_since_s >= cfg.failsafe_after_s:
            if not self._failsafe_done:
                self._failsafe_done = True
                failsafe_now = True
                faults.append(FaultReport(f"failsafe_{cfg.failsafe_action}", "fault",
                                          f"drone silent for {now_s - self._silent_since_s + self.silence_limit_s:.1f} s"))
            return Verdict(cfg.failsafe_action, tuple(faults), failsafe_now, silent)
        if self._failsafe_done:
            return Verdict(cfg.failsafe_action, tuple(faults), link_silent=silent)
        return Verdict("hold" if stale or silent else "fly", tuple(faults), link_silent=silent)
