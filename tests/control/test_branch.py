import math

import pytest

from uavpatrol.control.branch import STRAIGHT_LINE_M, branch_line, branch_pose

NORTH = math.pi / 2


@pytest.mark.parametrize("position,yaw,point,line_yaw,right_m", [
    ((0.0, 0.0), NORTH, (3.0, -10.0), NORTH, 3.0),        # a line north, 3 m east of a drone facing north
    ((0.0, 0.0), NORTH, (-2.0, 40.0), -NORTH, -2.0),      # a line 2 m west, run south: left whichever way it runs
    ((0.0, 0.0), 0.0, (-5.0, -2.0), 0.0, 2.0),            # facing east, the line y = -2 lies 2 m to the right
    ((0.0, 0.0), NORTH, (-10.0, 10.0), 0.0, 0.0),         # crossing the line ahead: beside it by 0 along the right axis
    ((10.0, 5.0), math.radians(30), (0.0, 0.0), 0.0, 5.0 * math.cos(math.radians(30))),  # yawed 30 deg off it
    ((0.0, 0.0), NORTH, (3.0, 10.0), NORTH, 3.0),         # 10 m before the line's point: its start runs on back
])
def test_a_straight_branch_lies_where_its_point_and_heading_say(position, yaw, point, line_yaw, right_m):
    pose = branch_pose(branch_line(point, line_yaw), position, yaw)
    assert pose.right_m == pytest.approx(right_m, abs=1e-9)
    assert pose.heading_rad == pytest.approx(line_yaw)
    assert not pose.beyond_end


def test_a_straight_branch_without_a_path_is_the_heading_s_line():
    assert branch_line((1.0, 2.0), 0.0) == ((1.0, 2.0), (1.0 + STRAIGHT_LINE_M, 2.0))
    assert branch_line((1.0, 2.0), 0.0, [[1, 2], [4, 6]]) == ((1.0, 2.0), (4.0, 6.0))


# A branch east for 20 m, then north-east for 30 m, then north for 20 m.
BEND = ((0.0, 0.0), (20.0, 0.0), (20.0 + 15 * math.sqrt(2), 15 * math.sqrt(2)),
        (20.0 + 15 * math.sqrt(2), 15 * math.sqrt(2) + 20.0))


def test_the_held_heading_turns_with_the_branch():
    # 2 m along: the 15 m chord still on the first leg, east
    pose = branch_pose(BEND, (2.0, 1.0), 0.0)
    assert pose.heading_rad == pytest.approx(0.0)
    assert pose.along_m == pytest.approx(2.0)
    assert pose.right_m == pytest.approx(1.0)  # the line 1 m south, to the right of a drone facing east
    # 15 m along: the chord from (15, 0) to 10 m up the diagonal, (20 + 5 sqrt2, 5 sqrt2)
    pose = branch_pose(BEND, (15.0, 0.0), 0.0)
    assert pose.heading_rad == pytest.approx(math.atan2(5 * math.sqrt(2), 5 + 5 * math.sqrt(2)))  # 22.5 deg
    # on the diagonal (30 m along): north-east
    on_diagonal = (20.0 + 5 * math.sqrt(2), 5 * math.sqrt(2))
    pose = branch_pose(BEND, on_diagonal, math.pi / 4)
    assert pose.heading_rad == pytest.approx(math.pi / 4)
    assert pose.along_m == pytest.approx(30.0) and pose.right_m == pytest.approx(0.0, abs=1e-9)
    # 40 m along: the chord from 10 m up the diagonal to 5 m up the last leg, 59 deg
    pose = branch_pose(BEND, (20.0 + 10 * math.sqrt(2), 10 * math.sqrt(2)), math.pi / 4)
    assert pose.heading_rad == pytest.approx(math.atan2(5 * math.sqrt(2) + 5, 5 * math.sqrt(2)))


def test_near_and_past_the_far_end():
    end = BEND[-1]
    # 5 m before the end: the chord over the line's last 15 m, north
    pose = branch_pose(BEND, (end[0], end[1] - 5.0), NORTH)
    assert pose.heading_rad == pytest.approx(NORTH)
    assert pose.along_m == pytest.approx(65.0) and not pose.beyond_end
    pose = branch_pose(BEND, (end[0] + 1.0, end[1] + 3.0), NORTH)
    assert pose.along_m == pytest.approx(73.0) and pose.beyond_end
    assert pose.right_m == pytest.approx(-1.0)


def test_a_line_must_have_length():
    with pytest.raises(ValueError, match="at least two points"):
        branch_pose(((0.0, 0.0),), (0.0, 0.0), 0.0)
    with pytest.raises(ValueError, match="positive length"):
        branch_pose(((1.0, 1.0), (1.0, 1.0)), (0.0, 0.0), 0.0)
