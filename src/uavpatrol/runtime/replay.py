"""Replay a flight log through a fresh pilot (watchdog + controller) and diff the commands.

The log (:mod:`uavpatrol.runtime.flightlog`) holds, per tick, the operator messages, the
new frame and its prediction, the telemetry and the command. Replaying rebuilds the
:class:`~uavpatrol.runtime.pilot.Pilot` from the header and, at each logged command's
time, feeds it exactly what the live pilot saw; a deterministic pilot gives the same
commands bit for bit, so any difference is a real change of behaviour (a new controller
version, a changed config) and is listed.
"""

from __future__ import annotations

from dataclasses import dataclass

from uavpatrol.control.config import ControllerConfig
from uavpatrol.control.instructions import instruction_from_dict
from uavpatrol.runtime.flightlog import read_flight_log
from uavpatrol.messages import Command, FrameInfo, Operator, PredictionInfo, Telemetry
from uavpatrol.runtime.pilot import Pilot
from uavpatrol.runtime.watchdog import WatchdogConfig

COMMAND_FIELDS = ("forward_mps", "right_mps", "yaw_rate_rps", "up_mps", "source")


@dataclass(frozen=True)
class CommandDiff:
    time_s: float
    logged: Command
    replayed: Command


@dataclass(frozen=True)
class ReplayResult:
    commands: int
    diffs: tuple[CommandDiff, ...]

    @property
    def identical(self) -> bool:
        return not self.diffs


def pilot_from_header(header: dict, controller: ControllerConfig | None = None) -> Pilot:
    """The pilot the log was flown with (or with another ``controller`` config, to compare)."""
    return Pilot(controller or ControllerConfig.from_dict(header["controller"]),
                 WatchdogConfig(**header["watchdog"]), header["telemetry_period_s"], tuple(header["home_m"]),
                 [instruction_from_dict(i) for i in header["instructions"]])


def replay_messages(header: dict, messages, controller: ControllerConfig | None = None) -> ReplayResult:
    """Replay decoded log ``messages``; see the module docstring."""
    pilot = pilot_from_header(header, controller)
    telemetry: Telemetry | None = None
    frame: FrameInfo | None = None
    prediction: PredictionInfo | None = None
    operator: list[Operator] = []
    diffs, count = [], 0
    for message in messages:
        if isinstance(message, Operator):
            operator.append(message)
        elif isinstance(message, FrameInfo):
            frame = message
        elif isinstance(message, PredictionInfo):
            prediction = message
        elif isinstance(message, Telemetry):
            telemetry = message
        elif isinstance(message, Command):
            tick_telemetry = telemetry if telemetry is not None and telemetry.time_s == message.time_s else None
            result = pilot.tick(message.time_s, tick_telemetry, None if frame is None else frame.capture_time_s,
                                -1 if frame is None else frame.index, prediction, operator)
            operator = []
            count += 1
            if any(getattr(result.command, f) != getattr(message, f) for f in COMMAND_FIELDS):
                diffs.append(CommandDiff(message.time_s, message, result.command))
    return ReplayResult(count, tuple(diffs))


def replay_log(path, controller: ControllerConfig | None = None) -> ReplayResult:
    """Replay the flight log at ``path`` (UserError if it is not one)."""
    header, messages = read_flight_log(path)
    return replay_messages(header, messages, controller)
