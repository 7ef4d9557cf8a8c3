"""The patrol's states and the events that move between them. Pure, no I/O.

States
    ``idle``        before the patrol: on the ground or hovering at the start, not flying it.
    ``patrolling``  the policy + controller fly the roads.
    ``paused``      an operator stop: the drone holds where it is. It remembers whether it
                    was patrolling or returning, and ``resume`` goes back to that.
    ``returning``   flying straight to home (operator command, low battery, link lost,
                    geofence or distance limit).
    ``landed``      at home after a return; the patrol is over, every event is refused.

Events
    ``start``, ``stop``, ``resume``, ``instruction`` (a new user instruction),
    ``link_lost`` (the drone link declared lost by its watchdog), ``low_battery``,
    ``return_home`` (operator command or a safety limit), ``landed`` (the drone is home).

Design rules: an operator ``stop`` always holds the drone, whatever it was doing
(even on its way home); safety events (link lost, low battery, return home) send a
flying drone home and cannot be overridden by ``start`` or an instruction. Instructions
are accepted (queued) before and during a flight, refused after landing.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum


class PatrolState(str, Enum):
    IDLE = "idle"
    PATROLLING = "patrolling"
    PAUSED = "paused"
    RETURNING = "returning"
    LANDED = "landed"


class PatrolEvent(str, Enum):
    START = "start"
    STOP = "stop"
    RESUME = "resume"
    INSTRUCTION = "instruction"
    LINK_LOST = "link_lost"
    LOW_BATTERY = "low_battery"
    RETURN_HOME = "return_home"
    LANDED = "landed"


S, E = PatrolState, PatrolEvent

# (state, event) -> next state, for every state but PAUSED (whose resume target varies).
# A pair that leaves the state unchanged is still "accepted" when listed in _ACCEPTED.
_NEXT = {
    S.IDLE: {
        E.START: S.PATROLLING, E.STOP: S.IDLE, E.RESUME: S.IDLE, E.INSTRUCTION: S.IDLE,
        E.LINK_LOST: S.IDLE, E.LOW_BATTERY: S.IDLE, E.RETURN_HOME: S.IDLE, E.LANDED: S.IDLE,
    },
    S.PATROLLING: {
        E.START: S.PATROLLING, E.STOP: S.PAUSED, E.RESUME: S.PATROLLING, E.INSTRUCTION: S.PATROLLING,
        E.LINK_LOST: S.RETURNING, E.LOW_BATTERY: S.RETURNING, E.RETURN_HOME: S.RETURNING,
        E.LANDED: S.LANDED,
    },
    S.RETURNING: {
        E.START: S.RETURNING, E.STOP: S.PAUSED, E.RESUME: S.RETURNING, E.INSTRUCTION: S.RETURNING,
        E.LINK_LOST: S.RETURNING, E.LOW_BATTERY: S.RETURNING, E.RETURN_HOME: S.RETURNING,
        E.LANDED: S.LANDED,
    },
    S.LANDED: {event: S.LANDED for event in E},
}

# Pairs that do something (change state, queue an instruction, or confirm a mode).
_ACCEPTED = {
    (S.IDLE, E.START), (S.IDLE, E.INSTRUCTION),
    (S.PATROLLING, E.STOP), (S.PATROLLING, E.INSTRUCTION), (S.PATROLLING, E.LINK_LOST),
    (S.PATROLLING, E.LOW_BATTERY), (S.PATROLLING, E.RETURN_HOME), (S.PATROLLING, E.LANDED),
    (S.PAUSED, E.START), (S.PAUSED, E.STOP), (S.PAUSED, E.RESUME), (S.PAUSED, E.INSTRUCTION),
    (S.PAUSED, E.LINK_LOST), (S.PAUSED, E.LOW_BATTERY), (S.PAUSED, E.RETURN_HOME), (S.PAUSED, E.LANDED),
    (S.RETURNING, E.STOP), (S.RETURNING, E.INSTRUCTION), (S.RETURNING, E.LINK_LOST),
    (S.RETURNING, E.LOW_BATTERY), (S.RETURNING, E.RETURN_HOME), (S.RETURNING, E.LANDED),
}

_WHY_REFUSED = {
    S.IDLE: "the patrol has not started; send start first",
    S.PATROLLING: "the patrol is already flying",
    S.RETURNING: "the drone is returning home; stop holds it, or wait until it has landed",
    S.LANDED: "the patrol is over (landed); start a new patrol",
}


@dataclass(frozen=True)
class Transition:
    """The result of one event: the new state, where ``resume`` leads, and whether it was taken."""

    state: PatrolState
    resume_state: PatrolState
    """The state a ``resume`` from ``paused`` returns to (patrolling or returning)."""
    accepted: bool
    note: str


def transition(state: PatrolState, event: PatrolEvent, resume_state: PatrolState = S.PATROLLING) -> Transition:
    """Next state for ``event`` in ``state``. ``resume_state`` matters only in ``paused``.

    Raises ValueError for an unknown state or event name.
    """
    state, event, resume_state = PatrolState(state), PatrolEvent(event), PatrolState(resume_state)
    accepted = (state, event) in _ACCEPTED
    if state is S.PAUSED:
        if event in (E.START, E.RESUME):
            nxt = resume_state
        elif event in (E.LINK_LOST, E.LOW_BATTERY, E.RETURN_HOME):
            nxt = S.RETURNING
        elif event is E.LANDED:
            nxt = S.LANDED
        else:
            nxt = S.PAUSED
        return Transition(nxt, resume_state, accepted, f"{state.value} --{event.value}--> {nxt.value}")
    nxt = _NEXT[state][event]
    if state is S.PATROLLING and event is E.STOP:
        resume_state = S.PATROLLING
    elif state is S.RETURNING and event is E.STOP:
        resume_state = S.RETURNING
    note = f"{state.value} --{event.value}--> {nxt.value}" if accepted else (
        f"{event.value} ignored: {_WHY_REFUSED[state]}")
    return Transition(nxt, resume_state, accepted, note)


class PatrolStateMachine:
    """The current patrol state, advanced by :meth:`handle`."""

    def __init__(self, state: PatrolState = S.IDLE):
        self.state = PatrolState(state)
        self.resume_state = S.PATROLLING

    def handle(self, event: PatrolEvent) -> Transition:
        result = transition(self.state, event, self.resume_state)
        self.state, self.resume_state = result.state, result.resume_state
        return result

    @property
    def flying(self) -> bool:
        return self.state in (S.PATROLLING, S.PAUSED, S.RETURNING)
