import numpy as np

import math

import cv2
import pytest

from uavpatrol.data.augment import (
    AugmentConfig, augment, flip, photometric, rotate, rotated_labels, scale_and_shift,
)
from uavpatrol.geometry.conventions import translation_from_column


def _vertical_line(column):
    view = np.zeros((100, 400, 3), np.uint8)
    view[:, column] = 255
    return view


def test_flip_negates_both_labels_and_mirrors_columns():
    view = _vertical_line(300)
    flipped, d, t = flip(view, 0.25, float(translation_from_column(300, 400)))
    assert (d, t) == (-0.25, -float(translation_from_column(300, 400)))
    assert flipped[50].argmax(axis=0)[0] == 99 == 399 - 300
    assert t == float(translation_from_column(99, 400))
    assert np.isnan(flip(view, float("nan"), 0.0)[1])


def test_scale_and_shift_moves_the_bottom_row_road_where_the_label_says():
    column = 260
    view = _vertical_line(column)
    t = float(translation_from_column(column, 400))
    out, t_new = scale_and_shift(view, t, scale=1.1, shift_px=-12.0)
    expected_column = 1.1 * (column - 199.5) + 199.5 - 12.0
    assert t_new == np.clip(1.1 * t - 12.0 / 200.0, -1, 1)
    assert abs(t_new - translation_from_column(expected_column, 400)) < 1e-12
    seen = out[99, :, 0].astype(float)
    centroid = (seen * np.arange(400)).sum() / seen.sum()
    assert abs(centroid - expected_column) < 0.6


def test_neutral_photometric_is_identity_and_gains_scale_channels():
    view = np.random.default_rng(0).integers(0, 256, (100, 400, 3), dtype=np.uint8)
    np.testing.assert_array_equal(photometric(view, np.ones(3), 1.0, 0.0), view)
    half = photometric(np.full((2, 2, 3), 200, np.uint8), np.array([0.5, 1.0, 1.0]), 1.0, 10.0)
    assert half[0, 0].tolist() == [110, 210, 210]


def test_augment_is_a_function_of_its_generator_and_disabled_means_untouched():
    view = np.random.default_rng(1).integers(0, 256, (100, 400, 3), dtype=np.uint8)
    a = augment(view, 0.1, 0.2, np.random.default_rng([0, 1, 2]), AugmentConfig())
    b = augment(view, 0.1, 0.2, np.random.default_rng([0, 1, 2]), AugmentConfig())
    np.testing.assert_array_equal(a[0], b[0])
    assert a[1:] == b[1:] and min(abs(a[1] - 0.1), abs(a[1] + 0.1)) <= 15 / 90
    fixed = augment(view, 0.1, 0.2, np.random.default_rng([0, 1, 2]), AugmentConfig(max_rotation_deg=0.0))
    assert abs(fixed[1]) == 0.1
    off = augment(view, 0.1, 0.2, np.random.default_rng(0), AugmentConfig(enabled=False))
    assert off[0] is view and off[1:] == (0.1, 0.2)


def _walk_line(bottom_column, direction):
    """A bright line leaving the bottom row at ``bottom_column`` along ``direction`` (+ = left)."""
    view = np.zeros((100, 400, 3), np.uint8)
    phi = direction * math.pi / 2
    far = (bottom_column - 400 * math.sin(phi), 99 - 400 * math.cos(phi))
    cv2.line(view, (round(bottom_column * 16), 99 * 16), (round(far[0] * 16), round(far[1] * 16)),
             (255, 255, 255), 3, cv2.LINE_AA, shift=4)
    return view


def _centroid(row):
    seen = row[:, 0].astype(float)
    return (seen * np.arange(len(seen))).sum() / seen.sum()


@pytest.mark.parametrize("direction,column,angle_deg", [(0.0, 260.0, 12.0), (0.2, 150.0, -15.0), (-0.3, 230.0, 10.0)])
def test_rotation_turns_the_road_and_moves_its_bottom_crossing_where_the_labels_say(direction, column, angle_deg):
    t = (column - 199.5) / 200.0
    out, d_new, t_new = rotate(_walk_line(column, direction), direction, t, math.radians(angle_deg))
    assert d_new == pytest.approx(direction + angle_deg / 90.0, abs=1e-12)
    assert t_new == pytest.approx(rotated_labels(direction, t, math.radians(angle_deg))[1], abs=1e-12)
    # The rotated picture, measured on rows 40-85 (the bottom corners are reflections of
    # the view, since the road below the view is unknown): the line heads in the new
    # direction and, extended, crosses the bottom row at the new translation.
    rows = np.arange(40, 86)
    slope, intercept = np.polyfit(rows, [_centroid(out[r]) for r in rows], 1)
    assert math.degrees(math.atan(slope)) == pytest.approx(d_new * 90.0, abs=1.0)
    assert slope * 99 + intercept == pytest.approx(199.5 + 200.0 * t_new, abs=1.0)


def test_rotation_keeps_views_without_a_direction_and_never_passes_81_deg():
    view = _walk_line(200.0, 0.0)
    same = rotate(view, float("nan"), 0.1, math.radians(10.0))
    assert same[0] is view and np.isnan(same[1]) and same[2] == 0.1
    assert rotate(view, 0.85, 0.0, math.radians(10.0))[0] is view  # 0.85 + 0.11 > 0.9
    assert rotated_labels(0.0, 0.0, math.radians(10.0)) == pytest.approx((1 / 9, 0.0))
