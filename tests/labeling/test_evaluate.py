import math

import numpy as np
import pytest

from uavpatrol.labeling.evaluate import cumulative_share, direction_errors_deg, evaluate


def test_metrics_by_hand():
    truth_frames = [0, 1, 2, 3, 4]
    truth_d = [0.0, 0.1, 0.2, 0.3, math.nan]   # last frame has no label
    truth_t = [0.0, 0.0, 0.1, 0.1, math.nan]
    # errors: frame 0: 0.02*90 = 1.8 deg, frame 1: 0.1*90 = 9 deg, frame 3: 0.2*90 = 18 deg; frame 2 unlabelled
    m = evaluate([0, 1, 3], [0.02, 0.2, 0.5], [0.1, -0.1, 0.1], truth_frames, truth_d, truth_t)
    assert m.frames_with_truth == 4 and m.labelled == 3 and m.compared == 3
    assert m.coverage == 0.75
    assert m.within_5_deg == pytest.approx(1 / 3)
    assert m.within_10_deg == pytest.approx(2 / 3)
    assert m.median_direction_error_deg == pytest.approx(9.0)
    assert m.p90_direction_error_deg == pytest.approx(9.0 + 0.8 * 9.0)
    assert m.max_direction_error_deg == pytest.approx(18.0)
    assert m.translation_mae == pytest.approx(0.2 / 3)
    assert m.translation_rmse == pytest.approx(math.sqrt(0.02 / 3))


def test_translation_only_labels_count_for_coverage_not_direction():
    m = evaluate([0], [math.nan], [0.0], [0, 1], [0.0, 0.0], [0.0, 0.0])
    assert m.coverage == 0.5 and m.compared == 0 and math.isnan(m.within_5_deg)
    assert direction_errors_deg([0], [math.nan], [0], [0.0]).size == 0


def test_cumulative_share():
    edges, counts, cumulative = cumulative_share([0.5, 1.5, 1.7, 40.0], bin_deg=1.0, max_deg=3.0)
    np.testing.assert_array_equal(edges, [0, 1, 2, 3])
    np.testing.assert_array_equal(counts, [1, 2, 1])
    np.testing.assert_allclose(cumulative, [0.25, 0.75, 1.0])


def test_lengths_must_match():
    with pytest.raises(ValueError):
        evaluate([0, 1], [0.0], [0.0], [0], [0.0], [0.0])
