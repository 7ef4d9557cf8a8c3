"""Typed or spoken phrases parsed into instructions and patrol events. Pure.

Understood (case, punctuation, "please" and "now" ignored):

=====================================================  ==========================================
phrase                                                  result
=====================================================  ==========================================
stop, halt, hold (position), pause, wait, brake         event ``stop``
resume, continue, go on, carry on, keep going           event ``resume``
come back (home), come home, go home, return (home),    event ``return_home``
return to base, fly home, rth
start (patrol / patrolling), begin, take off, launch    event ``start``
[turn|go|bear|keep] [slight|sharp] left|right            turn +-90 deg (slight / bear: +-45 deg)
  [at|on the next|first|second|3rd... crossing|junction|intersection|corner|fork|turn|road]
take the second right, take the next road on the left,  turn +-90 deg at the n-th junction
  second left turn
[go|keep|continue] straight [on|ahead]                   turn 0 deg (at the next junction,
  [at|through the next ... crossing]                       or the n-th)
head|fly|go [due] north|north east|east|...              absolute heading (compass)
head|heading|bearing 270 [degrees]                       absolute heading, compass bearing
                                                         (degrees clockwise from north)
=====================================================  ==========================================

Anything else raises :class:`PhraseError` with examples of what works. A compass
bearing ``b`` becomes the world yaw ``pi/2 - b`` (world ENU, CCW from east).
"""

from __future__ import annotations

import math
import re

from uavpatrol.control.instructions import LEFT_RAD, Instruction
from uavpatrol.control.state_machine import PatrolEvent
from uavpatrol.errors import UserError

EXAMPLES = ("'turn left at the next crossing', 'go straight', 'take the second right', "
            "'head north', 'stop', 'resume', 'come back home'")


class PhraseError(UserError):
    """A phrase that is not understood; the message quotes it and gives examples."""


_EVENTS = {
    PatrolEvent.STOP: ("stop", "halt", "hold", "hold position", "pause", "wait", "brake", "stop here", "freeze"),
    PatrolEvent.RESUME: ("resume", "continue", "go on", "carry on", "keep going", "resume patrol",
                         "continue patrol", "continue patrolling", "resume patrolling"),
    PatrolEvent.RETURN_HOME: ("come back home", "come back", "come home", "go home", "go back home", "return",
                              "return home", "return to home", "return to base", "fly home", "fly back home",
                              "head home", "rth"),
    PatrolEvent.START: ("start", "start patrol", "start patrolling", "start the patrol", "begin", "begin patrol",
                        "take off", "takeoff", "launch"),
}
_EVENT_OF = {phrase: event for event, phrases in _EVENTS.items() for phrase in phrases}

_ORDINALS = {"next": 1, "first": 1, "second": 2, "third": 3, "fourth": 4, "fifth": 5,
             "sixth": 6, "seventh": 7, "eighth": 8, "ninth": 9, "tenth": 10}
_ORD = r"(?P<ord>next|first|second|third|fourth|fifth|sixth|seventh|eighth|ninth|tenth|\d+(?:st|nd|rd|th))"
_PLACE = r"(?:crossing|crossroads?|intersection|junction|corner|fork|turn|turning|road|street|exit)"
_AT = rf"(?:\s+(?:at|on|in|through|across)\s+the\s+{_ORD}\s+{_PLACE})?"
_SIDE = r"(?P<side>left|right)"

_TURN = re.compile(rf"(?:(?P<verb>turn|go|take|bear|keep|fly|veer)\s+)?(?:to\s+the\s+)?"
                   rf"(?:(?P<mod>slight|slightly|sharp)\s+)?{_SIDE}{_AT}")
_TAKE = re.compile(rf"(?:take\s+the\s+)?{_ORD}\s+(?:{_PLACE}\s+(?:on|to)\s+the\s+)?{_SIDE}(?:\s+{_PLACE})?")
_STRAIGHT = re.compile(rf"(?:(?:go|keep|continue|fly|carry\s+on)\s+)?straight(?:\s+(?:on|ahead))?{_AT}")
_COMPASS = re.compile(r"(?:head|fly|go|turn|steer)\s+(?:to\s+(?:the\s+)?)?(?:due\s+)?"
                      r"(?P<compass>north\s?east|north\s?west|south\s?east|south\s?west|north|south|east|west)(?:wards?)?")
_BEARING = re.compile(r"(?:head|heading|bearing|fly\s+heading|steer|turn\s+to\s+heading)\s+(?:to\s+)?"
                      r"(?P<deg>\d+(?:\.\d+)?)(?:\s*(?:degrees|degree|deg))?")
_BACKWARDS = re.compile(r"(?:turn\s+around|turn\s+back|u\s?turn|make\s+a\s+u\s?turn|go\s+back|reverse)")

_COMPASS_BEARING_DEG = {"north": 0, "northeast": 45, "east": 90, "southeast": 135,
                        "south": 180, "southwest": 225, "west": 270, "northwest": 315}


def normalise(text: str) -> str:
    """Lower case, hyphens as spaces, punctuation and politeness words dropped, single spaces."""
    text = re.sub(r"(?<![0-9])\.|\.(?![0-9])", " ", str(text).lower().replace("-", " "))
    words = re.sub(r"[^a-z0-9. ]+", " ", text).split()
    words = [w for w in words if w not in ("please", "now", "drone", "ok", "okay")]
    return " ".join(words)


def _ordinal(match: re.Match) -> int:
    word = match.group("ord")
    if word is None:
        return 1
    value = _ORDINALS.get(word) or int(re.match(r"\d+", word).group())
    if value < 1:
        raise PhraseError(f"'{word}' is not a junction count; count junctions from 1 (e.g. 'the second right')")
    return value


def compass_bearing_to_yaw_rad(bearing_deg: float) -> float:
    """World yaw [rad, CCW from east] of a compass bearing [deg, clockwise from north]."""
    return math.pi / 2 - math.radians(bearing_deg)


def parse_phrase(text: str) -> Instruction | PatrolEvent:
    """The instruction or patrol event a phrase asks for; PhraseError if it is not understood."""
    phrase = normalise(text)
    if not phrase:
        raise PhraseError(f"empty phrase; say e.g. {EXAMPLES}")
    if phrase in _EVENT_OF:
        return _EVENT_OF[phrase]
    if _BACKWARDS.fullmatch(phrase):
        raise PhraseError(f"cannot turn back ({text!r}): the camera sees no road behind the drone; "
                          "say 'come back home', or put a map instruction on the road to take")
    if m := _TURN.fullmatch(phrase):
        side = 1.0 if m.group("side") == "left" else -1.0
        slight = m.group("mod") in ("slight", "slightly") or (m.group("verb") in ("bear", "veer") and not m.group("mod"))
        turn = side * (LEFT_RAD / 2 if slight else LEFT_RAD)
        return Instruction(turn_rad=turn, ordinal=_ordinal(m), label=phrase)
    if m := _TAKE.fullmatch(phrase):
        side = 1.0 if m.group("side") == "left" else -1.0
        return Instruction(turn_rad=side * LEFT_RAD, ordinal=_ordinal(m), label=phrase)
    if m := _STRAIGHT.fullmatch(phrase):
        return Instruction(turn_rad=0.0, ordinal=_ordinal(m), label=phrase)
    if m := _COMPASS.fullmatch(phrase):
        bearing = _COMPASS_BEARING_DEG[m.group("compass").replace(" ", "")]
        return Instruction(yaw_rad=compass_bearing_to_yaw_rad(bearing), label=phrase)
    if m := _BEARING.fullmatch(phrase):
        bearing = float(m.group("deg"))
        if bearing > 360:
            raise PhraseError(f"bearing {bearing:g} deg in {text!r} is beyond 360; give 0-360 deg clockwise from north")
        return Instruction(yaw_rad=compass_bearing_to_yaw_rad(bearing), label=phrase)
    raise PhraseError(f"cannot understand {text!r}; say e.g. {EXAMPLES}")
