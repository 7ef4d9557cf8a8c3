"""Validation split by recording: frames of one recording never land on both sides."""

from __future__ import annotations

import numpy as np

from uavpatrol.data.dataset import Recording
from uavpatrol.errors import UserError


def split_by_recording(recordings: list[Recording], val_fraction: float, seed: int
                       ) -> tuple[list[Recording], list[Recording]]:
    """(train, validation): recordings in a seeded random order go to validation until it
    holds at least ``val_fraction`` of all frames; at least one recording stays for
    training. ``val_fraction`` 0 gives no validation set.

    UserError if a split is asked for with fewer than two recordings.
    """
    if not 0 <= val_fraction < 1:
        raise UserError(f"--val-fraction must lie in [0, 1), got {val_fraction}")
    if val_fraction == 0:
        return list(recordings), []
    if len(recordings) < 2:
        raise UserError("a validation split by recording needs at least two recordings; give more --data folders, "
                        "give --val-data, or use --val-fraction 0")
    order = np.random.default_rng(seed).permutation(len(recordings))
    total = sum(len(r) for r in recordings)
    val_idx: list[int] = []
    val_frames = 0
    for i in order[:-1]:
        if val_frames >= val_fraction * total:
            break
        val_idx.append(int(i))
        val_frames += len(recordings[i])
    val = set(val_idx)
    return ([r for i, r in enumerate(recordings) if i not in val],
            [recordings[i] for i in sorted(val)])
