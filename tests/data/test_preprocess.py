import numpy as np
import pytest

from uavpatrol.data.preprocess import (
    cut_flight_view, preprocess_frame, preprocess_frames, preprocess_view, resize_view, to_network_input,
)


def test_view_of_network_size_is_pixels_over_255_in_bgr_channel_order():
    rng = np.random.default_rng(0)
    view = rng.integers(0, 256, (100, 400, 3), dtype=np.uint8)
    x = preprocess_view(view)
    assert x.shape == (3, 100, 400) and x.dtype == np.float32 and x.flags["C_CONTIGUOUS"]
    assert x[2, 7, 300] == np.float32(view[7, 300, 2]) * np.float32(1 / 255)
    np.testing.assert_array_equal(x, np.moveaxis(view, -1, 0).astype(np.float32) * np.float32(1 / 255))


def test_double_size_view_is_averaged_over_2x2_boxes():
    rng = np.random.default_rng(1)
    big = rng.integers(0, 256, (200, 800, 3), dtype=np.uint8)
    box_mean = big.reshape(100, 2, 400, 2, 3).astype(float).mean(axis=(1, 3))
    assert np.abs(resize_view(big).astype(float) - box_mean).max() <= 0.5


def test_frame_entry_cuts_100_of_225_rows_ending_at_the_centre_then_uses_the_view_function():
    frame = np.full((1080, 1920, 3), 255, np.uint8)
    frame[60:540] = 0  # the flight view: 480 rows ahead of the drone's nadir (the centre row)
    band = cut_flight_view(frame)
    assert band.shape == (480, 1920, 3)
    x = preprocess_frame(frame)
    assert x.shape == (3, 100, 400) and x.max() == 0.0
    np.testing.assert_array_equal(preprocess_frames([frame, frame])[1], preprocess_view(band))


def test_batch_conversion_matches_single():
    views = np.random.default_rng(2).integers(0, 256, (3, 100, 400, 3), dtype=np.uint8)
    np.testing.assert_array_equal(to_network_input(views)[1], preprocess_view(views[1]))


@pytest.mark.parametrize("bad", [np.zeros((100, 400), np.uint8), np.zeros((100, 400, 3), np.float32)])
def test_non_bgr_uint8_input_is_refused(bad):
    with pytest.raises(ValueError, match="BGR uint8"):
        preprocess_view(bad)
