import math

import numpy as np
import pytest

from uavpatrol.geometry import conventions as cv


def test_direction_of_image_moves():
    assert cv.direction_from_displacement(0.0, -10.0) == 0.0
    assert cv.direction_from_displacement(-10.0, 0.0) == pytest.approx(1.0)  # left
    assert cv.direction_from_displacement(10.0, 0.0) == pytest.approx(-1.0)  # right
    assert cv.direction_from_displacement(-10.0, -10.0) == pytest.approx(0.5)  # 45 deg left
    assert cv.direction_from_displacement(5.0, 5.0) == pytest.approx(-1.0)  # backwards right saturates


def test_angle_direction_round_trip():
    for d in (-1.0, -0.3, 0.0, 0.25, 1.0):
        assert cv.direction_from_angle(cv.angle_from_direction(d)) == pytest.approx(d)
    assert cv.angle_from_direction(1 / 6) == pytest.approx(math.pi / 12)


def test_translation_columns():
    width = 1920
    assert cv.translation_from_column((width - 1) / 2, width) == 0.0
    assert cv.translation_from_column(width - 0.5, width) == pytest.approx(1.0)
    assert cv.translation_from_column(-0.5, width) == pytest.approx(-1.0)
    assert cv.column_from_translation(0.25, width) == pytest.approx(959.5 + 240.0)


def test_translation_label_intersects_the_view_bottom():
    # A walk up and to the right: 10 px right per 20 px up; the row lies 40 px above.
    t = cv.translation_label((959.5, 500.0), (969.5, 480.0), 460.0, 1920)
    assert t == pytest.approx(20.0 / 960.0)
    assert cv.translation_label((0.0, 0.0), (5.0, 0.0), 10.0, 100) == 1.0
    assert cv.translation_label((2000.0, 10.0), (2000.0, 0.0), 5.0, 100) == 1.0


def test_heading_error_is_modulo_pi_and_bounded():
    assert cv.heading_error_rad(0.0, math.pi) == pytest.approx(0.0)
    assert cv.heading_error_rad(0.1, -0.1) == pytest.approx(0.2)
    assert cv.heading_error_rad(math.pi / 2, 0.0) == pytest.approx(math.pi / 2)
    assert cv.heading_error_rad(3.0, -3.0) == pytest.approx(2 * math.pi - 6.0)


def test_body_world_velocity_round_trip_and_signs():
    east, north = cv.body_to_world_velocity(1.0, 0.0, math.pi / 2)  # facing north
    assert (east, north) == pytest.approx((0.0, 1.0))
    east, north = cv.body_to_world_velocity(0.0, 1.0, math.pi / 2)  # right of north is east
    assert (east, north) == pytest.approx((1.0, 0.0))
    fwd, right = cv.world_to_body_velocity(*cv.body_to_world_velocity(2.0, -0.5, 0.7), 0.7)
    assert (fwd, right) == pytest.approx((2.0, -0.5))


def test_wrap_angle():
    assert cv.wrap_angle_rad(math.pi) == pytest.approx(-math.pi)
    np.testing.assert_allclose(cv.wrap_angle_rad([3 * math.pi, -0.5]), [-math.pi, -0.5])
