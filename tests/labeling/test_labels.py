import math

import numpy as np
import pytest

from uavpatrol.geometry.view import view_ahead_of_navigator
from uavpatrol.labeling.labels import (LabelRules, beyond_stop_distance, box_centre, label_from_centres,
                                       label_from_tangent, moved_enough, smooth_directions, tangent_from_track)


def test_walk_straight_up_is_direction_zero_and_translation_of_its_column():
    direction, translation = label_from_centres((959.5, 800.0), (959.5, 780.0), 1920, 1080, 25)
    assert direction == 0.0
    assert translation == 0.0


def test_walk_up_left_at_30_degrees():
    d = 20.0
    start = (1000.0, 800.0)
    end = (start[0] - d * math.sin(math.radians(30)), start[1] - d * math.cos(math.radians(30)))
    direction, translation = label_from_centres(start, end, 1920, 1080, 25)
    assert direction == pytest.approx(30 / 90, abs=1e-12)
    # the line reaches the view's bottom row 25 - 1 px above the start, i.e. 24 * tan(30 deg) px left
    row = view_ahead_of_navigator(1920, 1080, start[1], 25).bottom_row
    assert row == 774
    column = start[0] - (start[1] - row) * math.tan(math.radians(30))
    assert translation == pytest.approx((column - 959.5) / 960, abs=1e-12)


def test_walk_to_the_right_is_negative_and_backwards_saturates():
    assert label_from_centres((500, 500), (520, 500), 1920, 1080, 25)[0] == -1.0
    assert label_from_centres((500, 500), (490, 520), 1920, 1080, 25)[0] == 1.0


def test_rules_scale_with_width():
    rules = LabelRules.for_width(3840)
    assert rules.min_motion_px == 40.0 and rules.stop_distance_px == 2200.0
    assert moved_enough((0, 0), (0, 40), rules) and not moved_enough((0, 0), (0, 39.99), rules)
    with pytest.raises(ValueError):
        LabelRules(0.0, 10.0)


def test_stop_rule_measures_from_bottom_centre():
    rules = LabelRules.for_width(1920)
    assert not beyond_stop_distance((959.5, 1079.0 - 1100.0), 1920, 1080, rules)
    assert beyond_stop_distance((959.5 - 1100.01, 1079.0), 1920, 1080, rules)


def test_smoothing_averages_only_labelled_frames_of_the_centred_window():
    out = smooth_directions([0, 1, 2, 5, 6], [0.3, 0.6, 0.9, 0.1, 0.2], 3)
    np.testing.assert_allclose(out, [0.45, 0.6, 0.75, 0.15, 0.15])
    np.testing.assert_array_equal(smooth_directions([0, 1], [0.5, -0.5], 1), [0.5, -0.5])


def test_box_centre_is_the_truth_convention():
    assert box_centre((10, 20, 5, 7)) == (12.5, 23.5)


def test_tangent_of_a_circular_turn_is_exact_where_the_chord_leads():
    """A walker on a circle of radius 60 px at 1 px per frame: the quadratic fit over
    frames -10..10 gives the heading at frame 0 to a hundredth of a degree; the chord
    to frame 20 points 9.5 deg into the turn."""
    radius = 60.0
    t = np.arange(-10, 11)
    angle = t / radius
    points = np.stack([radius * np.sin(angle), radius * (1 - np.cos(angle))], axis=1)
    tangent = tangent_from_track(t, points)
    assert math.degrees(math.atan2(tangent[1], tangent[0])) == pytest.approx(0.0, abs=0.01)
    assert np.hypot(*tangent) == pytest.approx(1.0, abs=5e-3)
    chord_end = np.array([radius * math.sin(20 / radius), radius * (1 - math.cos(20 / radius))])
    assert math.degrees(math.atan2(chord_end[1], chord_end[0])) == pytest.approx(9.55, abs=0.01)


def test_tangent_of_two_points_is_their_line_and_one_time_is_refused():
    np.testing.assert_allclose(tangent_from_track([0, 4], [(10, 10), (10, 2)]), [0, -2], atol=1e-12)
    with pytest.raises(ValueError):
        tangent_from_track([3, 3], [(0, 0), (1, 1)])


def test_label_from_tangent_equals_the_line_through_the_same_points():
    assert label_from_tangent((1000, 800), (-1, -2), 1920, 1080, 25) == label_from_centres(
        (1000, 800), (999, 798), 1920, 1080, 25)
