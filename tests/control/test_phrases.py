import math

import pytest

from uavpatrol.control.phrases import PhraseError, compass_bearing_to_yaw_rad, parse_phrase
from uavpatrol.control.state_machine import PatrolEvent as E
from uavpatrol.errors import UserError

L, R = math.pi / 2, -math.pi / 2

# phrase -> (turn_rad, yaw_rad, ordinal) for instructions, or the event
TABLE = [
    ("turn left at the next crossing", (L, None, 1)),
    ("Turn LEFT at the next crossing!", (L, None, 1)),
    ("left", (L, None, 1)),
    ("go right", (R, None, 1)),
    ("turn right at the 2nd intersection", (R, None, 2)),
    ("turn left at the third junction", (L, None, 3)),
    ("bear left", (L / 2, None, 1)),
    ("turn slightly right", (R / 2, None, 1)),
    ("sharp left", (L, None, 1)),
    ("take the second right", (R, None, 2)),
    ("take the next left", (L, None, 1)),
    ("take the first road on the right", (R, None, 1)),
    ("second left turn", (L, None, 2)),
    ("go straight", (0.0, None, 1)),
    ("straight on", (0.0, None, 1)),
    ("keep straight ahead", (0.0, None, 1)),
    ("go straight at the third junction", (0.0, None, 3)),
    ("head north", (None, math.pi / 2, 1)),
    ("fly due west", (None, -math.pi, 1)),
    ("go north-east", (None, math.pi / 4, 1)),
    ("head southwest", (None, -3 * math.pi / 4, 1)),
    ("head 270 degrees", (None, -math.pi, 1)),
    ("bearing 90", (None, 0.0, 1)),
    ("heading 45.5 deg", (None, math.pi / 2 - math.radians(45.5), 1)),
    ("stop", E.STOP),
    ("Please stop now.", E.STOP),
    ("hold position", E.STOP),
    ("pause", E.STOP),
    ("resume", E.RESUME),
    ("carry on", E.RESUME),
    ("continue patrol", E.RESUME),
    ("come back home", E.RETURN_HOME),
    ("come back", E.RETURN_HOME),
    ("return to base", E.RETURN_HOME),
    ("RTH", E.RETURN_HOME),
    ("start patrol", E.START),
    ("take off", E.START),
]


@pytest.mark.parametrize("text,expected", TABLE)
def test_phrase_table(text, expected):
    result = parse_phrase(text)
    if isinstance(expected, E):
        assert result is expected
        return
    turn, yaw, ordinal = expected
    assert result.ordinal == ordinal and result.point_m is None
    if turn is None:
        assert result.turn_rad is None and result.yaw_rad == pytest.approx(yaw)
    else:
        assert result.yaw_rad is None and result.turn_rad == pytest.approx(turn)


@pytest.mark.parametrize("text,message", [
    ("fly to the moon", "cannot understand 'fly to the moon'; say e.g. 'turn left at the next crossing'"),
    ("", "empty phrase"),
    ("  ?! ", "empty phrase"),
    ("turn around", "cannot turn back ('turn around'): the camera sees no road behind the drone"),
    ("make a u-turn", "cannot turn back"),
    ("head 400 degrees", "bearing 400 deg in 'head 400 degrees' is beyond 360"),
    ("take the 0th right", "'0th' is not a junction count"),
    ("turn up", "cannot understand"),
    ("left left", "cannot understand"),
])
def test_refusals(text, message):
    with pytest.raises(PhraseError) as info:
        parse_phrase(text)
    assert str(info.value).startswith(message)
    assert isinstance(info.value, UserError)


def test_compass_bearing():
    assert compass_bearing_to_yaw_rad(0) == pytest.approx(math.pi / 2)
    assert compass_bearing_to_yaw_rad(90) == pytest.approx(0.0)
    assert compass_bearing_to_yaw_rad(180) == pytest.approx(-math.pi / 2)
