import numpy as np
import pytest

from uavpatrol.data.dataset import Recording
from uavpatrol.data.split import split_by_recording
from uavpatrol.errors import UserError


def _rec(name, n):
    z = np.zeros(n, np.float32)
    return Recording(name, np.arange(n), np.zeros((n, 1, 1, 3), np.uint8), z, z, z)


def test_split_keeps_recordings_whole_and_reaches_the_fraction():
    recs = [_rec(f"r{i}", n) for i, n in enumerate([10, 20, 30, 40, 50])]
    train, val = split_by_recording(recs, 0.3, seed=4)
    assert {r.name for r in train}.isdisjoint({r.name for r in val})
    assert len(train) + len(val) == 5 and train
    val_frames = sum(len(r) for r in val)
    assert val_frames >= 0.3 * 150
    assert [r.name for r in split_by_recording(recs, 0.3, seed=4)[1]] == [r.name for r in val]


def test_zero_fraction_and_single_recording():
    recs = [_rec("a", 5)]
    assert split_by_recording(recs, 0.0, 0) == (recs, [])
    with pytest.raises(UserError, match="at least two recordings"):
        split_by_recording(recs, 0.2, 0)
    train, val = split_by_recording([_rec("a", 5), _rec("b", 5)], 0.9, 0)
    assert len(train) == 1 and len(val) == 1
