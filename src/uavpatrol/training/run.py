"""A training run: labeled folders -> RUN/{config.json, last.pt, best.pt, log.csv, tensorboard/}.

Running the same command again on the same RUN continues from ``last.pt``: the epoch
counter, weights, optimizer state and best-so-far come back, and since every random draw
of an epoch is a function of (seed, epoch) (shuffle, augmentation, dropout), the resumed
run produces the same weights as one that was never stopped.
"""

from __future__ import annotations

import dataclasses
import json
import math
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import torch
from tqdm import tqdm

from uavpatrol.data.augment import AugmentConfig
from uavpatrol.data.batches import LabeledViews
from uavpatrol.data.dataset import data_statistics, load_recordings
from uavpatrol.data.sampling import balance_weights, epoch_indices
from uavpatrol.data.split import split_by_recording
from uavpatrol.errors import UserError
from uavpatrol.fileio import atomic_write_json
from uavpatrol.models import registry
from uavpatrol.training import distributed
from uavpatrol.models.checkpoint import (
    BEST, LAST, model_from_checkpoint, read_checkpoint, resolve_checkpoint_path, save_checkpoint,
)
from uavpatrol.training.engine import EpochTotals, evaluate, train_one_epoch
from uavpatrol.training.logs import EpochLog
from uavpatrol.training.losses import LossConfig, build_loss

RESUMABLE_CHANGES = ("epochs", "device", "threads", "progress")
"""Settings that may differ between a run and its resumption."""
LR_SCHEDULES = ("constant", "cosine")
COSINE_FLOOR = 0.05
"""The cosine schedule's last-epoch learning rate over the first one."""


@dataclass(frozen=True)
class TrainConfig:
    """Everything a run depends on (saved in RUN/config.json and in each checkpoint)."""

    data: tuple[str, ...]
    out: str
    model: str = "uavpatrolnet"
    model_args: dict = field(default_factory=dict)
    val_data: tuple[str, ...] = ()
    val_fraction: float = 0.2
    epochs: int = 250
    batch_size: int = 5
    lr: float = 1e-4
    seed: int = 0
    device: str = "auto"
    threads: int | None = None
    progress: bool = True
    loss: LossConfig = LossConfig()
    augment: AugmentConfig = AugmentConfig()
    frame_step: int = 1
    """Use every ``frame_step``-th labeled frame of each ``data`` recording (``val_data`` is read whole)."""
    init: str | None = None
    """Weights to start from (fine-tuning): a RUN folder or .pt of the same model and build arguments.
    Ignored when the run resumes from its own last.pt."""
    balance: float = 0.0
    """Direction balancing strength in [0, 1] (:mod:`uavpatrol.data.sampling`); 0 = uniform epochs."""
    lr_schedule: str = "constant"
    """``constant``, or ``cosine``: lr decays from ``lr`` to ``COSINE_FLOOR * lr`` over ``epochs``."""
    freeze_batchnorm: bool = False
    """Keep the batch-norm running statistics of ``init`` (fine-tuning on a few recordings:
    re-estimated there, they cost the shipped model 28 points of D accuracy on another world)."""
    allow_unfinished: bool = False
    """Train on label folders whose labelling did not run to the end (meta.json status
    ``interrupted`` or ``failed``), with a warning; refused otherwise."""

    def __post_init__(self):
        if not self.data:
            raise UserError("no training data; pass one or more labeled folders with --data")
        if self.model not in registry.model_names():
            raise UserError(f"unknown model {self.model!r}; choose from {', '.join(registry.model_names())}")
        if self.epochs < 1 or self.batch_size < 2:
            raise UserError(f"--epochs must be >= 1 and --batch-size >= 2 (batch norm), got {self.epochs}, "
                            f"{self.batch_size}")
        if not self.lr > 0:
            raise UserError(f"--lr must be positive, got {self.lr}")
        if not 0.0 <= self.balance <= 1.0:
            raise UserError(f"--balance must lie in [0, 1], got {self.balance}")
        if self.lr_schedule not in LR_SCHEDULES:
            raise UserError(f"--lr-schedule must be one of {', '.join(LR_SCHEDULES)}, got {self.lr_schedule!r}")
        if self.frame_step < 1:
            raise UserError(f"--frame-step must be >= 1, got {self.frame_step}")
        if self.threads is not None and self.threads < 1:
            raise UserError(f"--threads must be >= 1, got {self.threads}")
        try:
            registry.build_config(self.model, **self.model_args)
        except (ValueError, TypeError) as exc:
            raise UserError(f"bad --model-arg for {self.model}: {exc}") from exc

    def to_dict(self) -> dict:
        return json.loads(json.dumps(dataclasses.asdict(self)))


def epoch_lr(config: "TrainConfig", epoch: int) -> float:
    """Learning rate of ``epoch`` (1-based), a pure function of the config (resumes exactly)."""
    if config.lr_schedule == "constant" or config.epochs == 1:
        return config.lr
    progress = (epoch - 1) / (config.epochs - 1)
    return config.lr * (COSINE_FLOOR + (1.0 - COSINE_FLOOR) * 0.5 * (1.0 + math.cos(math.pi * progress)))


def epoch_seed(seed: int, epoch: int) -> int:
    return (seed * 1_000_003 + epoch * 7_919) % (2**63)


def _index_batches(indices: list[int], batch_size: int) -> list[list[int]]:
    """Consecutive batches; a last batch of one sample is dropped (batch norm needs two)."""
    batches = [indices[i:i + batch_size] for i in range(0, len(indices), batch_size)]
    return [b for b in batches if len(b) >= 2]


def _check_resume(ckpt: dict, config: TrainConfig, path: Path) -> None:
    saved, now = ckpt["config"], config.to_dict()
    # A setting added after the checkpoint was written counts as its default there.
    defaults = {f.name: f.default for f in dataclasses.fields(TrainConfig)
                if f.default is not dataclasses.MISSING and not isinstance(f.default, (dict, list))}
    for name, default in defaults.items():  # a field added to a nested setting (loss, augment) likewise
        if dataclasses.is_dataclass(default) and isinstance(saved.get(name), dict):
            saved = {**saved, name: {**dataclasses.asdict(default), **saved[name]}}
    changed = sorted(k for k in now if k not in RESUMABLE_CHANGES and saved.get(k, defaults.get(k)) != now[k])
    if changed:
        raise UserError(f"{path} was started with other settings ({', '.join(changed)} differ); rerun the same "
                        "command to resume it, or choose a new --out folder")


def _load_initial_weights(model, args: dict, config: TrainConfig) -> None:
    path = resolve_checkpoint_path(config.init)
    ckpt = read_checkpoint(path)
    model_from_checkpoint(ckpt, path, expected_model=config.model)
    if json.dumps(ckpt["model_args"], sort_keys=True) != json.dumps(args, sort_keys=True):
        raise UserError(f"{path} was built with {ckpt['model_args']}, this run with {args}; "
                        "fine-tune with the same --model-arg values (or none, to take the checkpoint's)")
    model.load_state_dict(ckpt["model_state"])


def train(config: TrainConfig) -> dict:
    """Train (or resume) the run described by ``config``; returns a summary dict."""
    ctx = distributed.setup(config.device)
    try:
        return _train(config, ctx)
    finally:
        distributed.teardown(ctx)


def _train(config: TrainConfig, ctx: distributed.DistContext) -> dict:
    if config.threads is not None:
        torch.set_num_threads(config.threads)
    run_dir = Path(config.out)
    if ctx.is_main:
        run_dir.mkdir(parents=True, exist_ok=True)
    left_out = []

    def warn(text):
        left_out.append(text)
        if ctx.is_main:
            print(f"warning: {text}", file=sys.stderr, flush=True)

    recordings = load_recordings(config.data, config.frame_step, on_warning=warn,
                                 allow_unfinished=config.allow_unfinished)
    if config.val_data:
        train_recs, val_recs = recordings, load_recordings(config.val_data, on_warning=warn,
                                                           allow_unfinished=config.allow_unfinished)
    else:
        train_recs, val_recs = split_by_recording(recordings, config.val_fraction, config.seed)
    stats = {"train": data_statistics(train_recs), "validation": data_statistics(val_recs), "left_out": left_out}
    train_set, val_set = LabeledViews(train_recs), LabeledViews(val_recs)
    if len(train_set) < 2:
        raise UserError("the training set holds fewer than two frames; give more labeled data")

    torch.manual_seed(config.seed)
    model = registry.build(config.model, **config.model_args)
    args = registry.model_args(model)
    loss_fn = build_loss(config.model, args, config.loss)
    model.to(ctx.device)
    optimizer = torch.optim.NAdam(model.parameters(), lr=config.lr)
    start_epoch, best_loss, best_epoch = 0, math.inf, 0
    last_path = run_dir / LAST
    if config.init and not last_path.exists():
        _load_initial_weights(model, args, config)
    if last_path.exists():
        ckpt = read_checkpoint(last_path)
        model_from_checkpoint(ckpt, last_path, expected_model=config.model)
        _check_resume(ckpt, config, last_path)
        model.load_state_dict(ckpt["model_state"])
        optimizer.load_state_dict(ckpt["optimizer_state"])
        start_epoch, best_loss, best_epoch = ckpt["epoch"], ckpt["best_val_loss"], ckpt["best_epoch"]
    summary = {"run": str(run_dir), "model": config.model, "start_epoch": start_epoch, "epochs": config.epochs,
               "world_size": ctx.world_size, "train_frames": len(train_set), "val_frames": len(val_set)}
    if start_epoch >= config.epochs:
        return {**summary, "best_val_loss": best_loss, "best_epoch": best_epoch, "history": []}

    net = model
    if ctx.distributed:
        net = torch.nn.parallel.DistributedDataParallel(
            model, device_ids=[ctx.device.index] if ctx.device.type == "cuda" else None)
    if ctx.is_main:
        atomic_write_json(run_dir / "config.json", {
            "config": config.to_dict(), "model_name": config.model, "model_args": args,
            "world_size": ctx.world_size, "data_stats": stats})
    log = EpochLog(run_dir, start_epoch) if ctx.is_main else None
    sample_weights = balance_weights(train_set.direction, config.balance) if config.balance > 0 else None
    val_indices = list(range(ctx.rank, len(val_set), ctx.world_size))
    weights = {"direction": config.loss.direction_weight, "translation": config.loss.translation_weight}
    history = []
    for epoch in range(start_epoch + 1, config.epochs + 1):
        started = time.perf_counter()
        lr = epoch_lr(config, epoch)
        for group in optimizer.param_groups:
            group["lr"] = lr
        torch.manual_seed(epoch_seed(config.seed, epoch) + ctx.rank)
        indices = epoch_indices(len(train_set), config.seed, epoch, ctx.rank, ctx.world_size, sample_weights)
        index_batches = _index_batches(indices, config.batch_size)
        batches = (train_set.batch(b, config.augment, config.seed, epoch) for b in index_batches)
        bar = tqdm(total=len(index_batches), desc=f"epoch {epoch}/{config.epochs}", unit="batch",
                   disable=not (config.progress and ctx.is_main), leave=False)
        def step(loss_value, bar=bar):
            bar.update(1)
            bar.set_postfix(loss=f"{loss_value:.4f}")
        train_totals = train_one_epoch(net, loss_fn, optimizer, batches, ctx.device, step, config.freeze_batchnorm)
        bar.close()
        train_totals.all_reduce()
        val_totals = EpochTotals()
        if len(val_set):
            val_batches = (val_set.batch(val_indices[i:i + 64]) for i in range(0, len(val_indices), 64))
            val_totals = evaluate(model, loss_fn, val_batches, ctx.device)
            val_totals.all_reduce()
        train_means = train_totals.means(weights)
        val_means = val_totals.means(weights) if len(val_set) else {}
        selection = val_means.get("loss", train_means["loss"])
        improved = selection < best_loss
        if improved:
            best_loss, best_epoch = selection, epoch
        seconds = time.perf_counter() - started
        row = {"epoch": epoch, "lr": lr, "seconds": round(seconds, 3), "best": int(improved),
               "samples_per_s": round(train_totals.samples / seconds, 2),
               **{f"train_{k}": v for k, v in train_means.items()}, **{f"val_{k}": v for k, v in val_means.items()}}
        history.append(row)
        if ctx.is_main:
            log.write(row)
            ckpt = {"model_name": config.model, "model_args": args, "model_state": model.state_dict(),
                    "config": config.to_dict(), "data_stats": stats, "epoch": epoch,
                    "optimizer_state": optimizer.state_dict(), "best_val_loss": best_loss, "best_epoch": best_epoch}
            if improved:
                save_checkpoint(run_dir / BEST, ckpt)
            save_checkpoint(last_path, ckpt)
            print(f"epoch {epoch}/{config.epochs}: train loss {train_means['loss']:.4f}"
                  + (f", val loss {val_means['loss']:.4f}" if val_means else "")
                  + f", {row['samples_per_s']:.1f} samples/s" + (" (best)" if improved else ""), flush=True)
        ctx.barrier()
    if log is not None:
        log.close()
    return {**summary, "best_val_loss": best_loss, "best_epoch": best_epoch, "history": history}
