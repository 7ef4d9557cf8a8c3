"""The instructions file of a patrol or a flight (``--instructions FILE``). Pure, no I/O.

A JSON list (or ``{"instructions": [...]}``) whose entries are

- a map instruction, given before take-off: ``{"point_m": [x, y], "yaw_deg": 180,
  "radius_m": 50}`` or with ``"turn_deg"`` (+ = left) instead of ``"yaw_deg"``;
- something given during the flight at ``time_s`` [s]: ``{"time_s": 30, "phrase": "turn
  left at the next crossing"}``, ``{"time_s": 12, "button": "stop"}`` (left, straight,
  right, stop, resume, return_home), or an instruction's keys with ``time_s``;
- an instruction with neither a point nor a time (``{"turn_deg": -90}``: right at the
  next junction): given at 0 s, when the patrol starts.

A route file (``uavpatrol-route/1``) is read the same way (its ``instructions``).
"""

from __future__ import annotations

from dataclasses import dataclass

from uavpatrol.control.instructions import Button, Instruction, button_command, instruction_from_dict
from uavpatrol.control.phrases import parse_phrase
from uavpatrol.control.state_machine import PatrolEvent
from uavpatrol.errors import UserError


@dataclass(frozen=True)
class TimedInput:
    """An instruction or event given during the flight, at ``time_s`` [s]."""

    time_s: float
    value: Instruction | PatrolEvent
    text: str


def parse_instruction_entries(entries) -> tuple[list[Instruction], list[TimedInput]]:
    """(map instructions given before take-off, inputs given during the flight, by time).

    ValueError naming the entry for anything not in the format of the module docstring.
    """
    if isinstance(entries, dict):
        entries = entries.get("instructions")
    if not isinstance(entries, list):
        raise ValueError('instructions must be a JSON list, or {"instructions": [...]}')
    before, during = [], []
    for k, entry in enumerate(entries):
        try:
            if not isinstance(entry, dict):
                raise ValueError("an entry must be a JSON object")
            entry = dict(entry)
            if "time_s" not in entry:
                instruction = instruction_from_dict(entry)
                if instruction.on_map:
                    before.append(instruction)
                else:
                    during.append(TimedInput(0.0, instruction, "instruction"))
                continue
            at = float(entry.pop("time_s"))
            if not at >= 0:
                raise ValueError(f"time_s must be >= 0, got {at}")
            if "phrase" in entry:
                text = str(entry.pop("phrase"))
                value = parse_phrase(text)
            elif "button" in entry:
                text = str(entry.pop("button"))
                value = button_command(Button(text))
            else:
                value, text = instruction_from_dict(entry), "instruction"
                entry = {}
            if entry:
                raise ValueError(f"unexpected key(s) {', '.join(sorted(entry))} beside the phrase/button")
            during.append(TimedInput(at, value, text))
        except (ValueError, UserError) as exc:  # a phrase that is not understood is a UserError
            raise ValueError(f"instruction entry {k}: {exc}") from exc
    return before, sorted(during, key=lambda t: t.time_s)
