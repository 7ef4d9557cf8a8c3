import numpy as np
import pytest

from uavpatrol.data.sampling import balance_weights, direction_bins, epoch_indices


def test_bins_of_absolute_direction_with_nan_as_straight():
    d = np.array([0.0, 0.05, -0.15, 0.95, -1.0, np.nan, 0.3])
    assert direction_bins(d).tolist() == [0, 0, 1, 9, 9, 0, 3]


def test_full_balance_gives_every_occupied_bin_the_same_share():
    # 6 straight, 2 in bin 3, 1 in bin 8
    d = np.array([0.0] * 6 + [0.31, -0.35] + [0.85])
    w = balance_weights(d, 1.0)
    assert w.sum() == pytest.approx(1.0)
    assert w[:6].sum() == pytest.approx(1 / 3) and w[6:8].sum() == pytest.approx(1 / 3)
    assert w[8] == pytest.approx(1 / 3)
    # strength 0: uniform; strength 0.5: count^-0.5
    np.testing.assert_allclose(balance_weights(d, 0.0), np.full(9, 1 / 9))
    half = balance_weights(d, 0.5)
    assert half[8] / half[0] == pytest.approx(np.sqrt(6.0))
    with pytest.raises(ValueError, match="balance strength"):
        balance_weights(d, 1.5)


def test_epoch_indices_are_a_pure_function_of_seed_and_epoch_and_split_across_ranks():
    a = epoch_indices(10, seed=3, epoch=2)
    assert sorted(a) == list(range(10)) and a == epoch_indices(10, seed=3, epoch=2)
    assert a != epoch_indices(10, seed=3, epoch=3)
    ranks = [epoch_indices(10, 3, 2, rank=r, world_size=3) for r in range(3)]
    assert [len(r) for r in ranks] == [4, 4, 4]
    assert set(sum(ranks, [])) == set(range(10))
    weighted = epoch_indices(1000, 0, 1, weights=np.r_[np.zeros(999), 1.0])
    assert weighted == [999] * 1000
