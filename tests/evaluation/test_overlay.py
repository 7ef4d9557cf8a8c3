import numpy as np
import pytest

from uavpatrol.evaluation.overlay import (
    CYAN, GREEN, PURPLE, WHITE, YELLOW, draw_prediction, draw_prediction_on_frame, fan_geometry, point_along,
)
from uavpatrol.models.mixture import Mixture, candidates

# means on grid points 20 and 64 of the 100-point grid x_k = -1 + 2k/99
T_JUNCTION = Mixture(np.array([0.5, 0.5, 0.0]), np.array([-59 / 99, 29 / 99, 0.0]), sigma=0.05)


def colour(image, uv):
    return tuple(int(c) for c in image[uv[1], uv[0]])


def test_candidate_tips_and_density_dots():
    image = np.zeros((225, 400, 3), np.uint8)
    out = draw_prediction(image, T_JUNCTION, translation=None, threshold=0.3)
    assert image.max() == 0  # the input is untouched
    origin, r_min, r_max = fan_geometry(400, 225)
    assert origin == (199.5, 224.0) and r_max == 195.5
    right, left = candidates(T_JUNCTION, 0.3)
    assert right.direction < 0 < left.direction
    assert colour(out, point_along(origin, left.direction, r_max)) == YELLOW  # straightest is chosen
    assert colour(out, point_along(origin, right.direction, r_max)) == GREEN
    # far from both roads the density is ~0: a purple dot at r_min; at a peak a green dot at
    # radius r_min + 0.5 (r_max - r_min), the peak's relative density being 0.5
    assert colour(out, point_along(origin, 0.9, r_min)) == PURPLE
    peak_dot = point_along(origin, -59 / 99, r_min + (r_max - r_min) * 0.5)
    assert colour(out, peak_dot) == GREEN
    assert not (out == np.array(CYAN, np.uint8)).all(axis=2).any()


def test_explicit_choice_and_upward_candidate():
    out = draw_prediction(np.zeros((225, 400, 3), np.uint8), T_JUNCTION, None, chosen_direction=-59 / 99, threshold=0.3)
    origin, _, r_max = fan_geometry(400, 225)
    assert colour(out, point_along(origin, -59 / 99, r_max)) == YELLOW
    straight = Mixture(np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.5, -0.5]), sigma=0.05)
    out = draw_prediction(np.zeros((100, 400, 3), np.uint8), straight, None)
    # a straight-ahead candidate on the 400x100 view: a vertical yellow line on the centre
    # columns, up to r_max = 99 - 4 = 95 px above the bottom row (the 2 px pen adds at most 1 px)
    assert colour(out, (200, 99 - 95)) == YELLOW
    column = out[:, 198:203]
    yellow_rows = np.flatnonzero((column == np.array(YELLOW, np.uint8)).all(axis=2).any(axis=1))
    assert yellow_rows.min() >= 99 - 95 - 1 and yellow_rows.max() == 99


def test_translation_marker_column():
    out = draw_prediction(np.zeros((225, 400, 3), np.uint8), T_JUNCTION, translation=-0.5)
    # column_from_translation(-0.5, 400) = 199.5 - 100 = 99.5 -> 100 (round half to even)
    row = out[224 - 8]
    cyan_cols = np.flatnonzero((row == np.array(CYAN, np.uint8)).all(axis=1))
    assert 100 in cyan_cols and cyan_cols.min() >= 99 and cyan_cols.max() <= 101
    # the bar runs along the bottom from the tick to the centre
    bottom = out[223]
    bar = np.flatnonzero((bottom == np.array(CYAN, np.uint8)).all(axis=1))
    assert bar.min() <= 100 and bar.max() >= 199


def test_label_marks_in_white():
    out = draw_prediction(
        np.zeros((225, 400, 3), np.uint8), T_JUNCTION, 0.0, label_direction=0.8, label_translation=0.5,
    )
    origin, _, r_max = fan_geometry(400, 225)
    assert colour(out, point_along(origin, 0.8, 0.3 * r_max)) == WHITE
    # label translation 0.5 -> column 299.5 -> 300, tick above the cyan one
    assert colour(out, (300, 224 - 12 - 2 - 4)) == WHITE


def test_bad_image_refused():
    with pytest.raises(ValueError, match="uint8"):
        draw_prediction(np.zeros((100, 400), np.uint8), T_JUNCTION, 0.0)


def test_on_a_camera_frame_the_fan_starts_at_the_drones_ground_point():
    frame = np.full((225, 400, 3), 90, np.uint8)
    mixture = Mixture(np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.5, -0.5]))
    out = draw_prediction_on_frame(frame, mixture, 0.2)
    # the network's band of a downward camera: rows 12-111, ending at the centre row
    np.testing.assert_array_equal(out[12:112], draw_prediction(frame[12:112], mixture, 0.2))
    np.testing.assert_array_equal(out[112:], frame[112:])
    np.testing.assert_array_equal(out[:12], frame[:12])
    assert (out[12:112] != frame[12:112]).any()
