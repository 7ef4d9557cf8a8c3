from uavpatrol.geometry.view import ViewRect, flight_view, view_ahead_of_navigator


def test_flight_view_ends_at_the_nadir_of_a_downward_camera():
    # bottom edge on the centre row: the road ahead of the drone, as the road ahead of
    # the navigator in training
    assert flight_view(1920, 1080) == ViewRect(0, 60, 1920, 480)
    assert flight_view(400, 225) == ViewRect(0, 12, 400, 100)
    assert flight_view(1920, 1080).bottom_row == 539


def test_flight_view_stays_inside_the_frame():
    # nadir below the frame (gimbal tilted forward): the authors' bottom band
    assert flight_view(1920, 1080, nadir_row_fraction=1.3) == ViewRect(0, 600, 1920, 480)
    assert flight_view(400, 225, nadir_row_fraction=1.0) == ViewRect(0, 125, 400, 100)
    # nadir near the top: the band cannot start above row 0
    assert flight_view(400, 225, nadir_row_fraction=0.1) == ViewRect(0, 0, 400, 100)


def test_flight_view_rejects_a_negative_nadir_row():
    import pytest

    with pytest.raises(ValueError, match="nadir_row_fraction"):
        flight_view(400, 225, nadir_row_fraction=-0.1)


def test_view_ahead_ends_one_box_above_navigator():
    rect = view_ahead_of_navigator(1920, 1080, navigator_centre_row_px=800.0, navigator_box_height_px=40.0)
    assert rect == ViewRect(0, 280, 1920, 480)
    assert rect.y0 + rect.height == 760  # first row below the band
    assert rect.inside(1920, 1080)
    assert not view_ahead_of_navigator(1920, 1080, 300.0, 40.0).inside(1920, 1080)
