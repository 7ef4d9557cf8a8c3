"""Test folders for evaluation, read by the training code's reader (:mod:`uavpatrol.data.dataset`).

Each folder is one labelled recording (``labels.csv`` + 4:1 views); every view is resized
by the one preprocessing function (``data.preprocess.resize_view``) and held as uint8.
Labels missing in a folder (an empty ``direction`` or ``road_width_frac`` cell) are NaN
and count for no metric of that label. Every problem in a folder (no labels.csv, a missing
or unreadable image, a non-finite label, a folder given twice) is a UserError naming the file.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uavpatrol.data.dataset import load_recordings
from uavpatrol.evaluation.metrics import Labels


@dataclass(frozen=True)
class TestSet:
    """Every sample of the test folders, in folder then row order.

    ``views``: (N, 100, 400, 3) uint8 BGR; ``labels``: float64 labels of the N views.
    """

    views: np.ndarray
    labels: Labels
    folders: tuple[str, ...]

    def __len__(self) -> int:
        return len(self.views)


def load_test_set(folders) -> TestSet:
    """All samples of ``folders`` (a list of labelled dataset folders)."""
    recordings = load_recordings(folders)
    labels = Labels(
        direction=np.concatenate([r.direction for r in recordings]).astype(np.float64),
        translation=np.concatenate([r.translation for r in recordings]).astype(np.float64),
        road_width_frac=np.concatenate([r.road_width_frac for r in recordings]).astype(np.float64),
    )
    return TestSet(np.concatenate([r.views for r in recordings]), labels, tuple(str(f) for f in folders))
