import math

import numpy as np
import pytest

from uavpatrol.evaluation.metrics import Labels
from uavpatrol.evaluation.random_baseline import random_baseline, random_outputs


def test_same_seed_same_guesses():
    a, b, c = random_outputs(50, 3), random_outputs(50, 3), random_outputs(50, 4)
    assert np.array_equal(a.translation, b.translation)
    assert all(np.array_equal(x, y) for x, y in zip(a.candidates, b.candidates))
    assert not np.array_equal(a.translation, c.translation)
    assert all(len(x) == 1 and -1 <= x[0] <= 1 for x in a.candidates)


@pytest.mark.slow
def test_statistics_over_seeds():
    n = 20000
    labels = Labels(np.zeros(n), np.zeros(n), np.where(np.arange(n) % 2 == 0, 0.3, 0.1))
    result = random_baseline(labels)
    assert result["seeds"] == list(range(10))
    table = result["table"]
    # uniform guesses against labels at 0: P(|u| < 1/6) = 1/6, P(|u| < 0.2) = 0.2, RMSE sqrt(1/3)
    assert table["acc_d"]["mean"] == pytest.approx(1 / 6, abs=0.01)
    assert table["acc_t"]["mean"] == pytest.approx(0.2, abs=0.01)
    assert table["rmse_d"]["mean"] == pytest.approx(math.sqrt(1 / 3), abs=0.01)
    assert table["rmse_t"]["mean"] == pytest.approx(math.sqrt(1 / 3), abs=0.01)
    per_seed = [row["acc_d"] for row in result["per_seed"]]
    assert table["acc_d"]["mean"] == pytest.approx(np.mean(per_seed))
    assert table["acc_d"]["sd"] == pytest.approx(np.std(per_seed, ddof=1))
    assert 0 < table["acc_d"]["sd"] < 0.01
    assert result["width_split"]["wide"]["n_d"] == n // 2
    assert result["width_split"]["narrow"]["rmse_d"]["mean"] == pytest.approx(math.sqrt(1 / 3), abs=0.02)


def test_reproducible():
    labels = Labels(np.linspace(-0.5, 0.5, 30), np.zeros(30), np.full(30, 0.2))
    assert random_baseline(labels)["table"] == random_baseline(labels)["table"]
