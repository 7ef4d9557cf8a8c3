"""The decision of one tick: watchdog + controller + operator input -> one command. Pure.

:class:`Pilot` is what the live loop (:mod:`uavpatrol.runtime.loop`) and the replay
(:mod:`uavpatrol.runtime.replay`) share: given the same messages in the same order it
returns the same commands, bit for bit, because it only ever reads the logged message
values (never the link's or the network's raw numbers).

Priority of the sources, highest first: operator ``stop`` (always holds; works in every
state), the watchdog's failsafe (``return`` / ``land`` after a long silence), the
watchdog's ``hold`` (stale frame, silent link), then the controller (patrolling,
returning home on low battery / geofence, idle). Low battery and the geofence are checked
on every tick with telemetry, held or not, and a return they start is flown through a
stale-frame hold (it needs no camera); only a silent link holds it. Every command passes the controller's
:func:`~uavpatrol.control.safety.clip_command` last.

Besides the command, a tick reports what the controller decided: the direction it chose
and the instruction that chose it (on the ``command`` message), what became of each
instruction (``instruction`` messages), and the label of the instruction steering now
(:attr:`Pilot.instruction`, for the ``status`` message).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, replace

import numpy as np

from uavpatrol.control import safety
from uavpatrol.control.command import HOLD
from uavpatrol.control.config import ControllerConfig
from uavpatrol.control.controller import ControlStep, PatrolController
from uavpatrol.control.instructions import Instruction, instruction_from_dict
from uavpatrol.control.state_machine import PatrolEvent, PatrolState
from uavpatrol.models.decode import Prediction
from uavpatrol.models.mixture import Mixture
from uavpatrol.messages import Command, FaultReport, InstructionProgress, Operator, PredictionInfo, Telemetry
from uavpatrol.runtime.watchdog import Watchdog, WatchdogConfig


@dataclass(frozen=True)
class TickResult:
    command: Command
    faults: tuple[FaultReport, ...]
    """The faults raised this tick."""
    link_action: str | None
    """``return`` or ``land`` when the drone must be handed to its autopilot now, else None."""
    step: ControlStep | None
    """The controller's decision (None while the operator stop or the watchdog overrides it)."""
    instructions: tuple[InstructionProgress, ...] = ()
    """What became of instructions this tick (queued by operator messages, or advanced)."""


def prediction_message(prediction: Prediction, frame_index: int, time_s: float, latency_ms: float) -> PredictionInfo:
    """The ``prediction`` message of a policy's answer for frame ``frame_index``: the policy's
    own weights, means and translation clipped into [-1, 1] (a model without a translation
    output sends 0). MessageError for a non-finite number (the loop then holds)."""
    return PredictionInfo(
        time_s=time_s, frame_index=frame_index, weights=tuple(float(w) for w in prediction.mixture.weights),
        means=tuple(float(np.clip(m, -1.0, 1.0)) for m in prediction.mixture.means),
        sigma=float(prediction.mixture.sigma),
        translation=float(np.clip(0.0 if prediction.translation is None else prediction.translation, -1, 1)),
        latency_ms=latency_ms)


def prediction_from_info(info: PredictionInfo) -> Prediction:
    """The controller's input rebuilt from the logged message (so replay sees the same numbers)."""
    return Prediction(Mixture(list(info.weights), list(info.means), info.sigma), info.translation)


class Pilot:
    """Watchdog, controller and operator state of one flight."""

    def __init__(self, controller_config: ControllerConfig, watchdog_config: WatchdogConfig,
                 telemetry_period_s: float = 0.1, home_m=(0.0, 0.0), instructions: list[Instruction] = ()):
        self.controller = PatrolController(controller_config, home_m)
        self.watchdog = Watchdog(watchdog_config, telemetry_period_s)
        self.stopped = False
        self.started = False
        self.instruction: str | None = None
        """Label of the instruction steering at the controller's last decision (None: none)."""
        for instruction in instructions:
            self.controller.handle(instruction)

    @property
    def state(self) -> str:
        """``stopped`` (operator), or the controller's patrol state."""
        return "stopped" if self.stopped else self.controller.state.value

    def operator(self, message: Operator) -> tuple[FaultReport, ...]:
        """Apply one operator message; returns the fault records it gives. A bad instruction
        is refused (``malformed_input``) and changes nothing."""
        action = message.action
        if action == "stop":
            self.stopped = True
            self.controller.handle(PatrolEvent.STOP, "operator")
            return (FaultReport("operator_stop", "warning", "operator stop: holding"),)
        if action == "resume":
            self.stopped = False
            self.controller.handle(PatrolEvent.RESUME, "operator")
            return (FaultReport("operator_stop", "info", "operator resumed"),)
        if action == "return":
            self.controller.handle(PatrolEvent.RETURN_HOME, "operator")
            return ()
        if action == "land":
            return (FaultReport("failsafe_land", "info", "operator asked to land"),)
        if message.instruction is None:
            self.controller.clear_instructions()
            return ()
        try:
            entry = json.loads(message.instruction)
            if not isinstance(entry, dict):
                raise ValueError("an instruction must be a JSON object")
            self.controller.handle(instruction_from_dict(entry))
        except (ValueError, TypeError) as exc:
            return (FaultReport("malformed_input", "warning", f"instruction refused: {exc}"),)
        return ()

    def tick(self, now_s: float, telemetry: Telemetry | None, frame_time_s: float | None, frame_index: int,
             prediction: PredictionInfo | None, operator: list[Operator] = ()) -> TickResult:
        """The command at ``now_s`` [s, flight clock]. ``telemetry.time_s`` must be ``now_s``
        and its ``link_age_s`` the drone's silence; ``frame_time_s`` the latest frame's capture
        time; ``prediction`` the latest prediction (for frame ``prediction.frame_index``)."""
        faults: list[FaultReport] = []
        link_action = None
        for message in operator:
            faults += self.operator(message)
            if message.action == "land":
                link_action = "land"
        if telemetry is not None and telemetry.time_s != now_s:
            telemetry = replace(telemetry, time_s=now_s)  # the controller's clock is the tick's
        last_heard = None if telemetry is None else now_s - telemetry.link_age_s
        verdict = self.watchdog.update(now_s, frame_time_s, last_heard)
        faults += verdict.faults
        if verdict.failsafe_now:
            link_action = verdict.action
            self.controller.handle(PatrolEvent.LINK_LOST, "link silent")
        if telemetry is not None and not self.started and not self.stopped:
            self.started = True
            self.controller.handle(PatrolEvent.START, "runtime")

        if telemetry is not None and not self.stopped:
            # low battery and the geofence are checked while held too; the return they start
            # needs no camera, so only a silent link holds it
            self.controller.check_limits(telemetry)
        returning = self.controller.state is PatrolState.RETURNING
        step = None
        held = ("stop" if self.stopped else verdict.action if verdict.action in ("return", "land")
                else "hold" if telemetry is None or (verdict.action == "hold" and (verdict.link_silent or not returning))
                else None)
        if held is not None:
            command, source = HOLD, held
            # held (or flown home) without the controller: its next command ramps up from
            # rest, not from what it asked for before the hold
            self.controller.held()
        else:
            prediction_time = None
            model_input = None
            if prediction is not None and prediction.frame_index == frame_index:
                model_input, prediction_time = prediction_from_info(prediction), frame_time_s
            step = self.controller.step(telemetry, model_input, prediction_time)
            command = step.command
            state = step.state
            if state is PatrolState.PATROLLING:
                source = "policy" if step.mode == "patrol" else "hold"
            elif state is PatrolState.RETURNING:
                source = "return"
            elif state is PatrolState.PAUSED:
                source = "stop"
            else:
                source = "idle"
        command = safety.clip_command(command, self.controller.config)
        chosen = None if step is None or step.chosen is None else float(step.chosen.direction)
        if step is not None:
            self.instruction = None if step.instruction_id is None else self._label(step.instruction_id)
        message = Command(time_s=now_s, forward_mps=command.forward_mps, right_mps=command.right_mps,
                          yaw_rate_rps=command.yaw_rate_rps, source=source,
                          frame_index=-1 if prediction is None else prediction.frame_index,
                          chosen_direction=chosen, instruction_id=None if step is None else step.instruction_id)
        progress = tuple(InstructionProgress(time_s=now_s, instruction_id=ident, status=_STATUS[what],
                                             label=self._label(ident))
                         for what, ident in self.controller.take_instruction_events())
        return TickResult(message, tuple(faults), link_action, step, progress)

    def _label(self, instruction_id: int) -> str:
        return self.controller.instructions.instruction(instruction_id).describe()[:200]


_STATUS = {"queued": "queued", "activated": "active", "done": "done", "missed": "missed", "replaced": "replaced",
           "cancelled": "cancelled"}
"""Controller event -> :data:`uavpatrol.messages.INSTRUCTION_STATUSES`."""
