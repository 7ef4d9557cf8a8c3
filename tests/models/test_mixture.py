import math

import numpy as np
import pytest

from uavpatrol.models.mixture import (
    Mixture, candidates, direction_grid, probability_density, relative_density, softmax, straightest,
)


def test_lone_component_peaks_at_one():
    m = Mixture(np.array([1.0, 0.0, 0.0]), np.array([0.2, -0.5, 0.5]), sigma=0.05)
    assert relative_density(m, [0.2])[0] == pytest.approx(1.0)
    assert probability_density(m, [0.2])[0] == pytest.approx(1.0 / (0.05 * math.sqrt(2 * math.pi)))


def test_density_integrates_to_one():
    m = Mixture(np.array([0.5, 0.3, 0.2]), np.array([0.0, -0.5, 0.6]), sigma=0.05)
    x = np.linspace(-2, 2, 40001)
    assert np.trapezoid(probability_density(m, x), x) == pytest.approx(1.0, abs=1e-6)


def test_t_junction_gives_two_candidates_and_straightest():
    m = Mixture(np.array([0.5, 0.5, 0.0]), np.array([-0.8, 0.8, 0.0]), sigma=0.05)
    cands = candidates(m, threshold=0.3)
    assert [round(c.direction, 2) for c in cands] == [-0.8, 0.8]
    # On the 100-point grid the run around 0.8 is symmetric: 0.7778..0.8182 -> midpoint 0.798
    grid = direction_grid()
    above = grid[relative_density(m, grid) > 0.3]
    assert cands[1].direction == pytest.approx((above[above > 0].min() + above.max()) / 2)
    assert straightest(cands).direction == pytest.approx(-cands[1].direction)
    assert straightest([]) is None


def test_low_weight_component_is_not_a_candidate():
    m = Mixture(np.array([0.8, 0.2, 0.0]), np.array([0.0, 0.5, -0.5]), sigma=0.05)
    assert len(candidates(m, threshold=0.3)) == 1


def test_softmax_and_validation():
    np.testing.assert_allclose(softmax([0.0, 0.0]), [0.5, 0.5])
    with pytest.raises(ValueError):
        Mixture(np.array([1.0]), np.array([0.0, 1.0]))
