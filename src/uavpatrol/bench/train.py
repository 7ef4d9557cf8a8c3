"""``uavpatrol bench train``: training samples/s (forward + loss + backward + Nadam step)
on the CPU at 1 and 2 threads, and on the GPU when one is visible; plus the data
pipeline alone (augmentation + conversion of in-memory uint8 views)."""

from __future__ import annotations

import os
import time



def add_arguments(group) -> None:
    group.add_argument("--train-batch", type=int, default=32, help="batch size")
    group.add_argument("--train-steps", type=int, default=6, help="timed steps per configuration")


def _samples_per_s(model_name: str, model_args: dict, batch: int, steps: int, device: str) -> float:
    import torch

    from uavpatrol.models import registry
    from uavpatrol.training.losses import LossConfig, build_loss

    torch.manual_seed(0)
    model = registry.build(model_name, **model_args).to(device).train()
    loss_fn = build_loss(model_name, registry.model_args(model), LossConfig())
    optimizer = torch.optim.NAdam(model.parameters(), lr=1e-4)
    views = torch.rand(batch, 3, 100, 400, device=device)
    direction = torch.rand(batch, device=device) * 2 - 1
    has_direction = torch.ones(batch, dtype=torch.bool, device=device)
    translation = torch.rand(batch, device=device) * 2 - 1

    def step():
        terms = loss_fn(model(views), direction, has_direction, translation)
        optimizer.zero_grad(set_to_none=True)
        terms.loss.backward()
        optimizer.step()

    for _ in range(2):
        step()
    if device == "cuda":
        torch.cuda.synchronize()
    start = time.perf_counter()
    for _ in range(steps):
        step()
    if device == "cuda":
        torch.cuda.synchronize()
    return batch * steps / (time.perf_counter() - start)


def _pipeline_samples_per_s(batch: int) -> float:
    import numpy as np

    from uavpatrol.data.augment import AugmentConfig
    from uavpatrol.data.batches import LabeledViews
    from uavpatrol.data.dataset import Recording

    n = 4 * batch
    rng = np.random.default_rng(0)
    rec = Recording("bench", np.arange(n), rng.integers(0, 256, (n, 100, 400, 3), dtype=np.uint8),
                    rng.uniform(-1, 1, n).astype(np.float32), rng.uniform(-1, 1, n).astype(np.float32),
                    np.full(n, np.nan, np.float32))
    views = LabeledViews([rec])
    start = time.perf_counter()
    for epoch in range(3):
        for i in range(0, n, batch):
            views.batch(range(i, i + batch), AugmentConfig(), seed=0, epoch=epoch)
    return 3 * n / (time.perf_counter() - start)


def run(args):
    import torch

    from uavpatrol.bench import BenchResult
    from uavpatrol.models.uavpatrolnet import COMPACT_ARGS

    rows, numbers = [], {}
    batch = args.train_batch
    rate = _pipeline_samples_per_s(batch)
    rows.append(("data pipeline (augment + convert), 1 process", f"{rate:.0f} samples/s", "must exceed training"))
    numbers["pipeline_samples_per_s"] = round(rate, 1)
    threads_before = torch.get_num_threads()
    for label, model_name, model_args in (("uavpatrolnet paper size", "uavpatrolnet", {}),
                                          ("uavpatrolnet compact", "uavpatrolnet", COMPACT_ARGS),
                                          ("dronet", "dronet", {}), ("trailnet", "trailnet", {})):
        for threads in (1, 2):
            torch.set_num_threads(threads)
            rate = _samples_per_s(model_name, model_args, batch, args.train_steps, "cpu")
            rows.append((f"{label}, CPU {threads} thread(s), batch {batch}", f"{rate:.1f} samples/s", "reported"))
            numbers[f"{label.replace(' ', '_')}_cpu{threads}"] = round(rate, 2)
        if torch.cuda.is_available():
            rate = _samples_per_s(model_name, model_args, batch, 4 * args.train_steps, "cuda")
            rows.append((f"{label}, GPU {torch.cuda.get_device_name()}, batch {batch}", f"{rate:.0f} samples/s",
                         "reported"))
            numbers[f"{label.replace(' ', '_')}_gpu"] = round(rate, 1)
    torch.set_num_threads(threads_before)
    notes = [f"{args.train_steps} timed steps after 2 warm-up steps, random inputs, masked mixture NLL + MSE "
             "(TrailNet: its own loss), Nadam."]
    if not torch.cuda.is_available():
        notes.append("No GPU visible on this machine: GPU throughput not measured here.")
    notes.append("1-minute load average at the end: %.1f on %d cores (other processes share them; "
                 "contention inflates these figures)" % (os.getloadavg()[0], os.cpu_count()))
    return BenchResult("train", "Training throughput", rows, notes, numbers)
