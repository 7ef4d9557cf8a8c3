import numpy as np

from uavpatrol.data.augment import AugmentConfig, augment, flip, photometric, scale_and_shift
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
    assert a[1:] == b[1:] and abs(a[1]) == 0.1
    off = augment(view, 0.1, 0.2, np.random.default_rng(0), AugmentConfig(enabled=False))
    assert off[0] is view and off[1:] == (0.1, 0.2)
