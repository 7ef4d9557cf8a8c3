import csv
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from uavpatrol.cli.main import main
from uavpatrol.data.augment import AugmentConfig
from uavpatrol.data.synthetic import write_recording
from uavpatrol.errors import UserError
from uavpatrol.models.predictor import Predictor
from uavpatrol.models.checkpoint import read_checkpoint
from uavpatrol.training.run import TrainConfig, train

torch.set_num_threads(1)
TINY = {"head_channels": 8, "direction_hidden": [32, 16], "translation_hidden": 32}


@pytest.fixture(scope="module")
def recordings(tmp_path_factory):
    root = tmp_path_factory.mktemp("recordings")
    return tuple(str(write_recording(root / f"rec{i}", frames=16, seed=i)) for i in range(3))


def _config(recordings, out, **kw):
    base = dict(data=recordings, out=str(out), model_args=TINY, epochs=2, batch_size=8, threads=1,
                progress=False, val_fraction=0.3, lr=1e-3)
    base.update(kw)
    return TrainConfig(**base)


@pytest.mark.slow
def test_tiny_training_lowers_the_loss_and_writes_the_run(recordings, tmp_path):
    # Without augmentation and dropout a tiny network fits its few training frames within
    # a few epochs, so the training loss must fall. The validation loss of a few dozen
    # frames after a few dozen steps says little: batch-norm running statistics still lag.
    args = {**TINY, "direction_dropout": 0.0, "translation_dropout": 0.0}
    summary = train(_config(recordings, tmp_path / "run", epochs=10, batch_size=8, model_args=args,
                            augment=AugmentConfig(enabled=False)))
    losses = [row["train_loss"] for row in summary["history"]]
    assert min(losses[-2:]) < 0.5 * losses[0], losses
    run = tmp_path / "run"
    assert {p.name for p in run.iterdir()} >= {"config.json", "last.pt", "best.pt", "log.csv", "tensorboard"}
    with open(run / "log.csv") as f:
        assert [int(r["epoch"]) for r in csv.DictReader(f)] == list(range(1, 11))
    ckpt = read_checkpoint(run / "best.pt")
    assert ckpt["epoch"] == ckpt["best_epoch"] == summary["best_epoch"]
    stats = ckpt["data_stats"]
    assert stats["train"]["frames"] + stats["validation"]["frames"] == 48
    names_train = {r["name"] for r in stats["train"]["recordings"]}
    assert names_train.isdisjoint({r["name"] for r in stats["validation"]["recordings"]})
    assert ckpt["config"]["model_args"] == args and any(run.joinpath("tensorboard").iterdir())


def test_resume_continues_exactly_and_checkpoint_round_trip_is_bit_exact(recordings, tmp_path):
    train(_config(recordings, tmp_path / "straight", epochs=3))
    train(_config(recordings, tmp_path / "resumed", epochs=1))
    summary = train(_config(recordings, tmp_path / "resumed", epochs=3))
    assert summary["start_epoch"] == 1
    a, b = read_checkpoint(tmp_path / "straight" / "last.pt"), read_checkpoint(tmp_path / "resumed" / "last.pt")
    for key in a["model_state"]:
        assert torch.equal(a["model_state"][key], b["model_state"][key]), key
    with open(tmp_path / "resumed" / "log.csv") as f:
        assert [int(r["epoch"]) for r in csv.DictReader(f)] == [1, 2, 3]

    predictor = Predictor.load(tmp_path / "straight" / "last.pt")
    from uavpatrol.models import registry

    model = registry.build("uavpatrolnet", **TINY)
    model.load_state_dict(a["model_state"])
    x = np.random.default_rng(0).random((2, 3, 100, 400), dtype=np.float32)
    with torch.no_grad():
        expected = model.eval()(torch.from_numpy(x))
    got = predictor.backend(x)
    for k in expected:
        assert np.array_equal(got[k], expected[k].numpy()), k


def test_resuming_with_another_model_or_settings_is_refused(recordings, tmp_path):
    train(_config(recordings, tmp_path / "run", epochs=1))
    with pytest.raises(UserError, match="holds a uavpatrolnet model, not dronet"):
        train(_config(recordings, tmp_path / "run", model="dronet", model_args={}))
    with pytest.raises(UserError, match="other settings \\(batch_size differ\\)"):
        train(_config(recordings, tmp_path / "run", batch_size=4))


def test_bad_dataset_is_refused_naming_the_file(tmp_path, recordings):
    folder = write_recording(tmp_path / "bad", frames=3, seed=9)
    (folder / "views" / "000000.png").unlink()
    with pytest.raises(UserError, match="000000.png does not exist"):
        train(_config((*recordings, str(folder)), tmp_path / "run"))


def test_a_folder_without_labels_is_left_out_of_training_with_a_warning(tmp_path, recordings, capsys):
    folder = write_recording(tmp_path / "lost", frames=3, seed=9)
    header = (folder / "labels.csv").read_text().splitlines()[0]
    (folder / "labels.csv").write_text(header + "\n")
    summary = train(_config((*recordings, str(folder)), tmp_path / "run", epochs=1))
    assert summary["train_frames"] + summary["val_frames"] == 3 * 16
    warning = f"warning: {folder} has no labeled frames and is left out; refilm or relabel it to use it"
    assert warning in capsys.readouterr().err.splitlines()
    stats = json.loads((tmp_path / "run" / "config.json").read_text())["data_stats"]
    assert stats["left_out"] == [warning.removeprefix("warning: ")]


@pytest.mark.slow
def test_ddp_with_two_gloo_processes(recordings, tmp_path):
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    cmd = [sys.executable, "-m", "torch.distributed.run", "--standalone", "--nproc_per_node", "2",
           "-m", "uavpatrol.cli.main", "train", "--data", *recordings, "--out", str(tmp_path / "ddp"),
           "--epochs", "1", "--batch-size", "4", "--threads", "1", "--device", "cpu", "--no-progress",
           "--val-fraction", "0.3", *[a for k, v in TINY.items() for a in ("--model-arg", f"{k}={v}".replace(" ", ""))]]
    result = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=180)
    assert result.returncode == 0, result.stderr[-3000:]
    import json

    config = json.loads(Path(tmp_path / "ddp" / "config.json").read_text())
    assert config["world_size"] == 2
    assert result.stdout.count("epoch 1/1") == 1  # only rank 0 reports and writes
    ckpt = read_checkpoint(tmp_path / "ddp" / "last.pt")
    train_frames = config["data_stats"]["train"]["frames"]
    assert ckpt["epoch"] == 1 and train_frames > 0


def test_fine_tuning_starts_from_the_given_weights(recordings, tmp_path):
    train(_config(recordings, tmp_path / "base", epochs=2))
    base = read_checkpoint(tmp_path / "base" / "best.pt")
    # lr 0 keeps the weights: what the fine-tuned run holds is exactly what it started from.
    summary = train(_config(recordings, tmp_path / "tuned", epochs=1, lr=1e-30, init=str(tmp_path / "base"),
                            augment=AugmentConfig(enabled=False)))
    assert summary["start_epoch"] == 0
    tuned = read_checkpoint(tmp_path / "tuned" / "last.pt")
    for key, value in base["model_state"].items():
        if value.is_floating_point() and "running" not in key:
            assert torch.allclose(value, tuned["model_state"][key], atol=1e-6), key
    with pytest.raises(UserError, match="same --model-arg"):
        train(_config(recordings, tmp_path / "other", epochs=1, init=str(tmp_path / "base"),
                      model_args={**TINY, "translation_hidden": 16}))


def test_fine_tuning_with_frozen_batchnorm_keeps_the_statistics_of_the_initial_weights(recordings, tmp_path):
    train(_config(recordings, tmp_path / "base", epochs=1))
    tuned = train(_config(recordings, tmp_path / "tuned", epochs=1, init=str(tmp_path / "base" / "last.pt"),
                          freeze_batchnorm=True, lr=1e-2))
    assert tuned["history"]
    a = read_checkpoint(tmp_path / "base" / "last.pt")["model_state"]
    b = read_checkpoint(tmp_path / "tuned" / "last.pt")["model_state"]
    stats = [k for k in a if k.endswith(("running_mean", "running_var"))]
    assert stats and all(torch.equal(a[k], b[k]) for k in stats)
    trained = [k for k in a if k.endswith("weight") and not k.startswith("perception.stem.bn")]
    assert any(not torch.equal(a[k], b[k]) for k in trained)  # the weights did move


def test_cosine_learning_rate_is_a_pure_function_of_the_epoch(recordings, tmp_path):
    from uavpatrol.training.run import epoch_lr

    config = _config(recordings, tmp_path / "x", epochs=3, lr=1e-3, lr_schedule="cosine")
    assert [epoch_lr(config, e) for e in (1, 2, 3)] == pytest.approx([1e-3, 0.525e-3, 0.05e-3])
    assert epoch_lr(_config(recordings, tmp_path / "y", epochs=3, lr=1e-3), 2) == 1e-3
    with pytest.raises(UserError, match="--lr-schedule"):
        _config(recordings, tmp_path / "z", lr_schedule="step")


def test_a_run_from_before_a_new_loss_setting_resumes_and_branch_targets_train(recordings, tmp_path):
    from uavpatrol.training.run import _check_resume

    config = _config(recordings, tmp_path / "run")
    saved = config.to_dict()
    del saved["loss"]["branch_weight"]
    _check_resume({"config": saved}, config, tmp_path / "last.pt")  # the new field at its default: same run
    saved["loss"]["direction_weight"] = 2.0
    with pytest.raises(UserError, match="loss differ"):
        _check_resume({"config": saved}, config, tmp_path / "last.pt")
    for folder in recordings:  # branch targets beside the labels go into the loss
        (Path(folder) / "branches.csv").write_text("frame,junction_m,junction_degree,branches\n0,5,3,-1 0.5\n")
    try:
        summary = train(_config(recordings, tmp_path / "branched", epochs=1))
    finally:
        for folder in recordings:
            (Path(folder) / "branches.csv").unlink()
    assert np.isfinite(summary["history"][0]["train_loss"])


def test_a_negative_branch_weight_is_refused_in_one_line(tmp_path, capsys):
    assert main(["train", "--data", str(tmp_path), "--out", str(tmp_path / "run"), "--branch-weight", "-1"]) != 0
    assert "branch_weight must be >= 0, got -1.0 (check --direction-weight, --translation-weight, --branch-weight" \
        in capsys.readouterr().err
