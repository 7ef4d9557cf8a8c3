from uavpatrol.geometry.view import ViewRect, flight_view, view_ahead_of_navigator


def test_flight_view_is_bottom_band():
    assert flight_view(1920, 1080) == ViewRect(0, 600, 1920, 480)
    assert flight_view(400, 225) == ViewRect(0, 125, 400, 100)
    assert flight_view(1920, 1080).bottom_row == 1079


def test_view_ahead_ends_one_box_above_navigator():
    rect = view_ahead_of_navigator(1920, 1080, navigator_centre_row_px=800.0, navigator_box_height_px=40.0)
    assert rect == ViewRect(0, 280, 1920, 480)
    assert rect.y0 + rect.height == 760  # first row below the band
    assert rect.inside(1920, 1080)
    assert not view_ahead_of_navigator(1920, 1080, 300.0, 40.0).inside(1920, 1080)
