"""Recordings held in memory -> augmented, preprocessed training batches.

Randomness is a pure function of (seed, epoch, sample index): each sample's augmentation
draws from ``numpy.random.default_rng([seed, epoch, index])``, so an epoch gives the same
batches whichever process, rank or resumed run computes it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from uavpatrol.data.augment import AugmentConfig, augment_with_branches
from uavpatrol.data.branch_targets import MAX_BRANCHES
from uavpatrol.data.dataset import Recording
from uavpatrol.data.preprocess import to_network_input


@dataclass
class Batch:
    """``views`` (B, 3, 100, 400) float32; ``direction``/``translation`` (B,) float32
    (0 where absent); ``has_direction``/``has_translation`` (B,) bool; ``branches`` (B, K)
    float32 branch targets (0 where absent), ``has_branch`` (B, K) bool."""

    views: torch.Tensor
    direction: torch.Tensor
    has_direction: torch.Tensor
    translation: torch.Tensor
    has_translation: torch.Tensor
    branches: torch.Tensor
    has_branch: torch.Tensor

    def to(self, device) -> "Batch":
        return Batch(*(t.to(device, non_blocking=True) for t in (self.views, self.direction, self.has_direction,
                                                                  self.translation, self.has_translation,
                                                                  self.branches, self.has_branch)))


class LabeledViews(torch.utils.data.Dataset):
    """All frames of some recordings, concatenated (uint8 in memory)."""

    def __init__(self, recordings: list[Recording]):
        if recordings:
            self.views = np.concatenate([r.views for r in recordings])
            self.direction = np.concatenate([r.direction for r in recordings])
            self.translation = np.concatenate([r.translation for r in recordings])
            self.branches = np.concatenate([r.branches for r in recordings])
        else:
            self.views = np.zeros((0, 100, 400, 3), np.uint8)
            self.direction = self.translation = np.zeros(0, np.float32)
            self.branches = np.zeros((0, MAX_BRANCHES), np.float32)

    def __len__(self) -> int:
        return len(self.views)

    def __getitem__(self, index: int):
        return self.views[index], self.direction[index], self.translation[index]

    def batch(self, indices, augment_config: AugmentConfig | None = None, seed: int = 0, epoch: int = 0) -> Batch:
        """The samples ``indices`` (augmented when ``augment_config`` is given and enabled)."""
        views, directions, translations, branch_rows = [], [], [], []
        for i in indices:
            view, d, t, b = self.views[i], float(self.direction[i]), float(self.translation[i]), self.branches[i]
            if augment_config is not None and augment_config.enabled:
                view, d, t, b = augment_with_branches(view, d, t, b, np.random.default_rng([seed, epoch, int(i)]),
                                                      augment_config)
            views.append(view)
            directions.append(d)
            translations.append(t)
            branch_rows.append(b)
        direction = np.asarray(directions, np.float32)
        translation = np.asarray(translations, np.float32)
        branches = np.asarray(branch_rows, np.float32).reshape(len(views), MAX_BRANCHES)
        has_direction, has_translation, has_branch = np.isfinite(direction), np.isfinite(translation), np.isfinite(branches)
        return Batch(
            views=torch.from_numpy(to_network_input(np.stack(views))),
            direction=torch.from_numpy(np.where(has_direction, direction, 0.0).astype(np.float32)),
            has_direction=torch.from_numpy(has_direction),
            translation=torch.from_numpy(np.where(has_translation, translation, 0.0).astype(np.float32)),
            has_translation=torch.from_numpy(has_translation),
            branches=torch.from_numpy(np.where(has_branch, branches, 0.0).astype(np.float32)),
            has_branch=torch.from_numpy(has_branch),
        )
