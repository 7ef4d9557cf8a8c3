"""Branch targets from the world's geometry: rows, the file beside the labels, reading, augmentation, batches."""

import csv
import json
import math

import numpy as np
import pytest

from uavpatrol.data.augment import AugmentConfig, augment, augment_with_branches
from uavpatrol.data.batches import LabeledViews
from uavpatrol.data.branch_targets import BRANCHES_FILE, MAX_BRANCHES, parse_branches, read_branches
from uavpatrol.data.dataset import load_recording
from uavpatrol.data.synthetic import write_recording
from uavpatrol.errors import UserError
from uavpatrol.geometry.camera import CameraIntrinsics
from uavpatrol.sim.roads import Road, RoadNetwork
from uavpatrol.workflow.junction_branches import branch_rows, write_branches

CAMERA = CameraIntrinsics.from_hfov(1920, 1080, 70.0)


def cross(arm_m=100.0):
    """An X-junction (node 0) with dead-end arms east 1, west 2, north 3, south 4."""
    nodes = {0: (0.0, 0.0), 1: (arm_m, 0.0), 2: (-arm_m, 0.0), 3: (0.0, arm_m), 4: (0.0, -arm_m)}
    return RoadNetwork(nodes, [Road(i, 0, i, np.array([nodes[0], nodes[i]]), 8.0) for i in range(1, 5)])


def truth(walker_y_m):
    """Truth columns: the drone over the walker on the south arm, nadir, facing north (the walk)."""
    n = len(walker_y_m)
    y = np.asarray(walker_y_m, float)
    return {"frame": np.arange(n, dtype=float), "drone_x_m": np.zeros(n), "drone_y_m": y,
            "altitude_m": np.full(n, 60.0), "drone_yaw_rad": np.full(n, math.pi / 2), "navigator_x_m": np.zeros(n),
            "navigator_y_m": y, "walk_heading_rad": np.full(n, math.pi / 2), "navigator_y": np.full(n, 539.5),
            "box_h": np.full(n, 40.0)}


def test_rows_give_every_branch_of_the_crossing_ahead_and_nothing_far_from_it():
    rows = branch_rows(cross(), CAMERA, 0.0, truth([-10.0, -60.0]), [0, 1, 7])
    assert rows[0] == {"frame": "0", "junction_m": "10.000", "junction_degree": "4", "branches": "-1.0000 0.0000 1.0000"}
    assert rows[1] == rows[2] | {"frame": "1"} == {"frame": "1", "junction_m": "", "junction_degree": "", "branches": ""}
    assert rows[2]["frame"] == "7"  # a frame without truth: no targets


def test_the_file_beside_the_labels_is_read_back_per_frame(tmp_path):
    observation, labeled = tmp_path / "observation", tmp_path / "labeled"
    observation.mkdir()
    labeled.mkdir()
    columns = truth([-10.0, -60.0, -5.0])
    with open(observation / "truth.csv", "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(list(columns))
        writer.writerows(zip(*(v.tolist() for v in columns.values())))
    (observation / "meta.json").write_text(json.dumps({"camera": CAMERA.to_dict(), "pitch_from_nadir_deg": 0.0}))
    (labeled / "labels.csv").write_text("frame,image,direction,translation\n0,a.png,0,0\n2,b.png,0,0\n")
    path = write_branches(labeled, observation, cross())
    assert path == labeled / BRANCHES_FILE
    got = read_branches(labeled, [2, 0, 1])
    np.testing.assert_allclose(got[:2, :3], [[-1.0, 0.0, 1.0]] * 2, atol=1e-4)
    assert np.isnan(got[:2, 3:]).all() and np.isnan(got[2]).all()
    assert np.isnan(read_branches(tmp_path, [0])).all()  # no file: no targets
    (labeled / BRANCHES_FILE).write_text("frame,junction_m,junction_degree,branches\n0,1,3,left\n")
    with pytest.raises(UserError, match="row 2"):
        read_branches(labeled, [0])


def test_branch_cells_are_padded_and_checked():
    np.testing.assert_array_equal(parse_branches("0.5 -1")[:2], np.float32([0.5, -1.0]))
    assert parse_branches("").shape == (MAX_BRANCHES,) and np.isnan(parse_branches("")).all()
    with pytest.raises(ValueError):
        parse_branches("1.5")


def test_augmentation_moves_the_branches_with_the_direction():
    view = np.random.default_rng(0).integers(0, 255, (100, 400, 3), dtype=np.uint8)
    branches = np.float32([-0.5, 0.0, 0.95, np.nan, np.nan])
    flip_only = AugmentConfig(flip_probability=1.0, max_rotation_deg=0.0)
    _, d, _, b = augment_with_branches(view, 0.1, 0.2, branches, np.random.default_rng(1), flip_only)
    assert d == pytest.approx(-0.1)
    np.testing.assert_array_equal(b[:3], -branches[:3])
    for seed in range(20):  # a rotation adds to every branch what it adds to the direction
        a = augment(view, 0.1, 0.2, np.random.default_rng(seed), AugmentConfig(flip_probability=0.0))
        v, d, t, b = augment_with_branches(view, 0.1, 0.2, branches, np.random.default_rng(seed),
                                           AugmentConfig(flip_probability=0.0))
        np.testing.assert_array_equal(a[0], v)
        assert (a[1], a[2]) == (d, t)
        turned = np.float32(d - 0.1)
        expected = branches + turned
        np.testing.assert_allclose(b[:2], expected[:2], atol=1e-6)
        assert np.isnan(b[2]) if expected[2] > 1.0 else b[2] == pytest.approx(expected[2], abs=1e-6)


def test_a_recording_carries_its_branches_into_batches(tmp_path):
    folder = write_recording(tmp_path / "rec", frames=4, seed=1)
    (folder / BRANCHES_FILE).write_text("frame,junction_m,junction_degree,branches\n1,5,3,-1 1\n")
    rec = load_recording(folder)
    assert rec.branches.shape == (4, MAX_BRANCHES)
    np.testing.assert_array_equal(rec.branches[1, :2], [-1.0, 1.0])
    batch = LabeledViews([rec]).batch([0, 1])
    assert batch.has_branch.tolist() == [[False] * 5, [True, True, False, False, False]]
    assert batch.branches[1, :2].tolist() == [-1.0, 1.0] and batch.branches[0].abs().sum() == 0
