import pytest

from uavpatrol.control.state_machine import PatrolEvent as E
from uavpatrol.control.state_machine import PatrolState as S
from uavpatrol.control.state_machine import PatrolStateMachine, transition

# Every state x event pair: (state, event, expected next state, accepted).
# PAUSED appears twice: paused from patrolling and paused from returning (resume differs).
TABLE = [
    (S.IDLE, E.START, S.PATROLLING, True),
    (S.IDLE, E.STOP, S.IDLE, False),
    (S.IDLE, E.RESUME, S.IDLE, False),
    (S.IDLE, E.INSTRUCTION, S.IDLE, True),
    (S.IDLE, E.LINK_LOST, S.IDLE, False),
    (S.IDLE, E.LOW_BATTERY, S.IDLE, False),
    (S.IDLE, E.RETURN_HOME, S.IDLE, False),
    (S.IDLE, E.LANDED, S.IDLE, False),
    (S.PATROLLING, E.START, S.PATROLLING, False),
    (S.PATROLLING, E.STOP, S.PAUSED, True),
    (S.PATROLLING, E.RESUME, S.PATROLLING, False),
    (S.PATROLLING, E.INSTRUCTION, S.PATROLLING, True),
    (S.PATROLLING, E.LINK_LOST, S.RETURNING, True),
    (S.PATROLLING, E.LOW_BATTERY, S.RETURNING, True),
    (S.PATROLLING, E.RETURN_HOME, S.RETURNING, True),
    (S.PATROLLING, E.LANDED, S.LANDED, True),
    (S.RETURNING, E.START, S.RETURNING, False),
    (S.RETURNING, E.STOP, S.PAUSED, True),
    (S.RETURNING, E.RESUME, S.RETURNING, False),
    (S.RETURNING, E.INSTRUCTION, S.RETURNING, True),
    (S.RETURNING, E.LINK_LOST, S.RETURNING, True),
    (S.RETURNING, E.LOW_BATTERY, S.RETURNING, True),
    (S.RETURNING, E.RETURN_HOME, S.RETURNING, True),
    (S.RETURNING, E.LANDED, S.LANDED, True),
    (S.LANDED, E.START, S.LANDED, False),
    (S.LANDED, E.STOP, S.LANDED, False),
    (S.LANDED, E.RESUME, S.LANDED, False),
    (S.LANDED, E.INSTRUCTION, S.LANDED, False),
    (S.LANDED, E.LINK_LOST, S.LANDED, False),
    (S.LANDED, E.LOW_BATTERY, S.LANDED, False),
    (S.LANDED, E.RETURN_HOME, S.LANDED, False),
    (S.LANDED, E.LANDED, S.LANDED, False),
]

# (resume target, event, expected next state); every pause event is accepted.
PAUSED_TABLE = [
    (S.PATROLLING, E.START, S.PATROLLING),
    (S.PATROLLING, E.STOP, S.PAUSED),
    (S.PATROLLING, E.RESUME, S.PATROLLING),
    (S.PATROLLING, E.INSTRUCTION, S.PAUSED),
    (S.PATROLLING, E.LINK_LOST, S.RETURNING),
    (S.PATROLLING, E.LOW_BATTERY, S.RETURNING),
    (S.PATROLLING, E.RETURN_HOME, S.RETURNING),
    (S.PATROLLING, E.LANDED, S.LANDED),
    (S.RETURNING, E.START, S.RETURNING),
    (S.RETURNING, E.STOP, S.PAUSED),
    (S.RETURNING, E.RESUME, S.RETURNING),
    (S.RETURNING, E.INSTRUCTION, S.PAUSED),
    (S.RETURNING, E.LINK_LOST, S.RETURNING),
    (S.RETURNING, E.LOW_BATTERY, S.RETURNING),
    (S.RETURNING, E.RETURN_HOME, S.RETURNING),
    (S.RETURNING, E.LANDED, S.LANDED),
]


def test_tables_cover_every_pair():
    assert {(s, e) for s, e, _, _ in TABLE} == {(s, e) for s in S if s is not S.PAUSED for e in E}
    assert {(r, e) for r, e, _ in PAUSED_TABLE} == {(r, e) for r in (S.PATROLLING, S.RETURNING) for e in E}


@pytest.mark.parametrize("state,event,expected,accepted", TABLE)
def test_transition(state, event, expected, accepted):
    result = transition(state, event)
    assert result.state is expected
    assert result.accepted is accepted


@pytest.mark.parametrize("resume_to,event,expected", PAUSED_TABLE)
def test_paused_transition(resume_to, event, expected):
    result = transition(S.PAUSED, event, resume_to)
    assert result.state is expected
    assert result.accepted is True
    assert result.resume_state is resume_to


@pytest.mark.parametrize("flying", [S.PATROLLING, S.RETURNING])
def test_stop_always_holds_and_resume_goes_back(flying):
    machine = PatrolStateMachine(S.IDLE)
    machine.handle(E.START)
    if flying is S.RETURNING:
        machine.handle(E.LOW_BATTERY)
    assert machine.state is flying
    assert machine.handle(E.STOP).state is S.PAUSED
    assert machine.handle(E.RESUME).state is flying


def test_refusal_says_why_and_names_are_checked():
    note = transition(S.LANDED, E.START).note
    assert note == "start ignored: the patrol is over (landed); start a new patrol"
    assert transition("idle", "start").state is S.PATROLLING
    with pytest.raises(ValueError):
        transition(S.IDLE, "fly")
