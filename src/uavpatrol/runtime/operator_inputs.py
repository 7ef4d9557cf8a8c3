"""An instructions file -> what a flight is told: map instructions before take-off, and the
operator messages sent at their times during the flight.

The file format is :mod:`uavpatrol.control.instruction_file`'s (map instructions, and inputs
given at a time: phrases, buttons, instructions); a route file (``uavpatrol-route/1``) gives
its instructions. ``uavpatrol fly`` and the simulator patrols read files through
:func:`load_instructions` and send the timed inputs as :func:`timed_operator` messages, so a
patrol is told exactly what a flight is.
"""

from __future__ import annotations

import json

from uavpatrol.control.instruction_file import TimedInput, parse_instruction_entries
from uavpatrol.control.instructions import Instruction
from uavpatrol.control.state_machine import PatrolEvent
from uavpatrol.errors import UserError
from uavpatrol.fileio import read_json
from uavpatrol.messages import Operator


def load_instructions(path) -> tuple[list[Instruction], list[TimedInput]]:
    """(map instructions, inputs given during the flight by time) from an instructions file
    (:mod:`uavpatrol.control.instruction_file`) or a route file; UserError naming the file
    and the entry when one is invalid."""
    data = read_json(path, "instructions")
    try:
        map_instructions, timed = parse_instruction_entries(data)
        for entry in timed:
            timed_operator(entry)
    except ValueError as exc:
        raise UserError(f"{path}: {exc}") from exc
    return map_instructions, timed


_OPERATOR_OF_EVENT = {PatrolEvent.STOP: "stop", PatrolEvent.RESUME: "resume", PatrolEvent.RETURN_HOME: "return"}


def timed_operator(entry: TimedInput) -> Operator:
    """The operator message a timed entry sends at its ``time_s`` [s of flight clock]: an
    instruction, or stop / resume / return; ValueError for an input a flight cannot take."""
    if isinstance(entry.value, Instruction):
        return Operator(action="instruction", instruction=json.dumps(entry.value.to_dict()), time_s=entry.time_s)
    action = _OPERATOR_OF_EVENT.get(entry.value)
    if action is None:
        raise ValueError(f"{entry.text!r} at {entry.time_s:g} s: a flight takes stop, resume, return home, "
                         "turns and map instructions (it starts the patrol itself on take-off)")
    return Operator(action=action, time_s=entry.time_s)
