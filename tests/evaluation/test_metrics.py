import math

import numpy as np
import pytest

from uavpatrol.evaluation.metrics import (
    DIRECTION_TOLERANCE, Labels, ModelOutputs, accuracy_by_tolerance, direction_candidates, fit_slope, response, table_row,
    width_split,
)
from uavpatrol.models.mixture import Mixture

NAN = math.nan


def hand_made():
    """Four samples; sample 3 has no direction label, sample 2 no road width."""
    labels = Labels(
        direction=np.array([0.0, 0.5, -0.2, NAN]),
        translation=np.array([0.1, -0.3, 0.0, 0.5]),
        road_width_frac=np.array([0.2, 0.1, NAN, 0.3]),
    )
    outputs = ModelOutputs(
        candidates=([0.1], [0.05, 0.55], [-0.5], [0.0]),
        translation=np.array([0.25, -0.3, 0.1, 0.2]),
    )
    return outputs, labels


def test_table_row_hand_computed():
    row = table_row(*hand_made())
    # straightest candidates 0.1, 0.05, -0.5 -> errors 0.1, -0.45, -0.3
    assert row["rmse_d"] == pytest.approx(math.sqrt((0.01 + 0.2025 + 0.09) / 3))
    mean = (0.1 - 0.45 - 0.3) / 3
    assert row["sd_d"] == pytest.approx(math.sqrt((0.01 + 0.2025 + 0.09) / 3 - mean**2))
    # closest candidates 0.1, 0.55, -0.5 -> errors 0.1, 0.05, -0.3
    assert row["rmse_d_oracle"] == pytest.approx(math.sqrt((0.01 + 0.0025 + 0.09) / 3))
    assert row["acc_d"] == pytest.approx(2 / 3)
    assert row["n_d"] == 3
    # translation errors 0.15, 0, 0.1, -0.3
    assert row["rmse_t"] == pytest.approx(0.175)
    assert row["sd_t"] == pytest.approx(math.sqrt(0.030625 - 0.0125**2))
    assert row["acc_t"] == pytest.approx(0.75)
    assert row["n_t"] == 4


def test_model_without_translation_has_no_t_columns():
    outputs, labels = hand_made()
    row = table_row(ModelOutputs(outputs.candidates, None), labels)
    assert row["rmse_t"] is None and row["acc_t"] is None and row["sd_t"] is None and row["n_t"] == 0
    assert row["acc_d"] == pytest.approx(2 / 3)


def test_response_hand_computed():
    r = response(*hand_made())
    # labels 0, 0.5, -0.2 against straightest 0.1, 0.05, -0.5: sum dx dy 0.16, sum dx^2 0.26, sum dy^2 0.221667
    assert r["slope_d"] == pytest.approx(0.16 / 0.26)
    assert r["corr_d"] == pytest.approx(0.16 / math.sqrt(0.26 * (0.665 / 3)))
    # turning (|label| >= 0.2): 0.5 (candidate 0.55, hit) and -0.2 (candidate -0.5, miss)
    assert r["n_turning"] == 2 and r["acc_d_turning"] == pytest.approx(0.5)
    # translation labels 0.1, -0.3, 0, 0.5 against 0.25, -0.3, 0.1, 0.2
    assert r["slope_t"] == pytest.approx(0.19625 / 0.3275)


def test_a_constant_answer_has_slope_zero():
    outputs, labels = hand_made()
    r = response(ModelOutputs(tuple([0.0] for _ in range(4)), np.zeros(4)), labels)
    assert r["slope_d"] == 0.0 and r["slope_t"] == 0.0
    assert math.isnan(r["corr_d"]) and math.isnan(r["corr_t"])
    assert response(ModelOutputs(outputs.candidates, None), labels)["slope_t"] is None
    assert all(math.isnan(v) for v in fit_slope(np.array([0.3, 0.3]), np.array([0.1, 0.2])))
    assert fit_slope(np.array([0.0, 1.0, 2.0]), np.array([1.0, 3.0, 5.0])) == pytest.approx((2.0, 1.0))


def test_width_split_hand_computed():
    split = width_split(*hand_made())
    # wide: samples 0 and 3 (3 has no direction label); narrow: sample 1; sample 2 has no width
    assert split["wide"]["n_d"] == 1 and split["wide"]["n_t"] == 2
    assert split["wide"]["rmse_d"] == pytest.approx(0.1)
    assert split["wide"]["rmse_t"] == pytest.approx(math.sqrt((0.15**2 + 0.3**2) / 2))
    assert split["narrow"]["n_d"] == 1 and split["narrow"]["n_t"] == 1
    assert split["narrow"]["rmse_d"] == pytest.approx(0.45)
    assert split["narrow"]["rmse_t"] == pytest.approx(0.0)


def test_width_split_boundary_is_narrow():
    labels = Labels(np.array([0.0, 0.0]), np.array([0.0, 0.0]), np.array([0.15, 0.1501]))
    split = width_split(ModelOutputs(([0.3], [0.1]), None), labels)
    assert split["narrow"]["rmse_d"] == pytest.approx(0.3)
    assert split["wide"]["rmse_d"] == pytest.approx(0.1)


def test_direction_tolerance_is_fifteen_degrees():
    assert DIRECTION_TOLERANCE == pytest.approx(1 / 6)
    labels = Labels(np.zeros(2), np.zeros(2), np.full(2, NAN))
    row = table_row(ModelOutputs(([0.16], [0.17]), None), labels)
    assert row["acc_d"] == pytest.approx(0.5)


def test_accuracy_by_tolerance():
    outputs, labels = hand_made()
    acc = accuracy_by_tolerance(outputs, labels, [0.04, 0.06, 0.2, 0.31])
    assert acc.tolist() == pytest.approx([0.0, 1 / 3, 2 / 3, 1.0])


def test_candidates_at_evaluation_threshold():
    lone = Mixture(np.array([1.0, 0.0, 0.0]), np.array([0.3, -0.5, 0.5]), sigma=0.05)
    # density > 0.6 where |x - 0.3| < 0.05 * sqrt(2 ln(1/0.6)) = 0.0505: grid points 62..66 of
    # x_k = -1 + 2k/99, whose midpoint is -1 + 128/99
    assert direction_candidates(lone).tolist() == pytest.approx([-1 + 128 / 99])
    # two components of weight 0.45 / 0.55 peak below 0.6: the heaviest mean is the candidate
    split = Mixture(np.array([0.45, 0.55, 0.0]), np.array([-0.8, 0.8, 0.0]), sigma=0.05)
    assert direction_candidates(split).tolist() == [0.8]
    assert len(direction_candidates(split, threshold=0.3)) == 2


def test_mismatched_lengths_are_refused():
    outputs, labels = hand_made()
    with pytest.raises(ValueError, match="3 predictions for 4"):
        table_row(ModelOutputs(outputs.candidates[:3], None), labels)
    with pytest.raises(ValueError, match="at least one candidate"):
        ModelOutputs(([],), None)
