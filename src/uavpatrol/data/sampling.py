"""Which training samples an epoch draws: uniform, or balanced over road directions. Pure numpy.

Turns are rare in walking footage (often under 5 % of the frames have |direction| > 0.3),
yet the drone must see branches at crossings. *Direction balancing* draws each sample
with a chance proportional to ``count(bin)^-strength``, the bins being
:data:`BIN_WIDTH`-wide ranges of ``|direction|``: ``strength = 0`` is uniform sampling,
``strength = 1`` gives every occupied bin the same share of the epoch. Frames without a
direction label (translation only) count in the bin of straight roads.
"""

from __future__ import annotations

import numpy as np

BIN_WIDTH = 0.1
"""Width of a |direction| bin (normalised direction: 0.1 = 9 deg)."""


def direction_bins(direction: np.ndarray, bin_width: float = BIN_WIDTH) -> np.ndarray:
    """Bin index of each sample's |direction| (shape (N,), int); NaN -> bin 0."""
    d = np.abs(np.nan_to_num(np.asarray(direction, float), nan=0.0))
    top = int(np.ceil(1.0 / bin_width)) - 1
    return np.minimum(np.floor(np.round(d / bin_width, 9)).astype(int), top)  # 0.3 / 0.1 is bin 3, not 2


def balance_weights(direction: np.ndarray, strength: float, bin_width: float = BIN_WIDTH) -> np.ndarray:
    """Sampling probabilities (shape (N,), sum 1) ``~ count(bin)^-strength``; strength in [0, 1]."""
    if not 0.0 <= strength <= 1.0:
        raise ValueError(f"balance strength must lie in [0, 1], got {strength}")
    bins = direction_bins(direction, bin_width)
    if bins.size == 0:
        return np.zeros(0)
    counts = np.bincount(bins)
    w = counts[bins].astype(float) ** -strength
    return w / w.sum()


def epoch_indices(n: int, seed: int, epoch: int, rank: int = 0, world_size: int = 1,
                  weights: np.ndarray | None = None) -> list[int]:
    """This rank's sample indices for one epoch: a permutation of ``range(n)`` (``weights``
    None), else ``n`` draws with replacement by ``weights``; a pure function of
    (seed, epoch), split across ranks by stride so that every rank gets ``ceil(n / world_size)``
    (the list is padded by wrapping, as torch's DistributedSampler does)."""
    rng = np.random.default_rng([seed, epoch, 0x5A3])
    order = rng.permutation(n) if weights is None else rng.choice(n, size=n, replace=True, p=weights)
    per_rank = -(-n // world_size)
    order = np.resize(order, per_rank * world_size)
    return [int(i) for i in order[rank::world_size]]
