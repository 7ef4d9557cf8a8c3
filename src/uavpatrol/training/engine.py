"""One training epoch and one validation pass (DETR's engine.py, for our losses)."""

from __future__ import annotations

from collections.abc import Callable, Iterable

import torch
from torch import nn

from uavpatrol.data.batches import Batch


class EpochTotals:
    """Running sums and counts of each loss term; exact means, all-reducible across ranks."""

    def __init__(self):
        self.sums: dict[str, float] = {}
        self.counts: dict[str, float] = {}
        self.samples = 0

    def add(self, terms, samples: int) -> None:
        for name, value in terms.sums.items():
            self.sums[name] = self.sums.get(name, 0.0) + float(value.detach())
            self.counts[name] = self.counts.get(name, 0.0) + float(terms.counts[name])
        self.samples += samples

    def all_reduce(self) -> None:
        """Sum over DDP ranks (no-op when not distributed). Every rank must call it."""
        if not (torch.distributed.is_available() and torch.distributed.is_initialized()):
            return
        names = sorted(self.sums)
        packed = torch.tensor([self.sums[n] for n in names] + [self.counts[n] for n in names] + [self.samples],
                              dtype=torch.float64)
        torch.distributed.all_reduce(packed)
        for i, n in enumerate(names):
            self.sums[n], self.counts[n] = float(packed[i]), float(packed[len(names) + i])
        self.samples = int(packed[-1])

    def means(self, weights: dict[str, float]) -> dict[str, float]:
        """{"loss": weighted sum of term means, term: mean, ...}."""
        out = {n: self.sums[n] / max(self.counts[n], 1.0) for n in self.sums}
        out["loss"] = sum(weights[n] * out[n] for n in self.sums)
        return out


def freeze_batchnorm_statistics(model: nn.Module) -> int:
    """Put every batch-norm layer in eval mode (it normalises with, and no longer updates,
    its running statistics; its scale and shift still train). Returns how many."""
    layers = [m for m in model.modules() if isinstance(m, nn.modules.batchnorm._BatchNorm)]
    for layer in layers:
        layer.eval()
    return len(layers)


def train_one_epoch(model: nn.Module, loss_fn, optimizer: torch.optim.Optimizer, batches: Iterable[Batch],
                    device: torch.device, on_step: Callable[[float], None] | None = None,
                    freeze_batchnorm: bool = False) -> EpochTotals:
    """One pass over ``batches`` with gradient steps; ``on_step(batch_loss)`` after each.
    ``freeze_batchnorm`` keeps the batch-norm statistics as they are (fine-tuning on a
    little data: re-estimated on a few recordings they no longer fit other roads)."""
    model.train()
    if freeze_batchnorm:
        freeze_batchnorm_statistics(model)
    totals = EpochTotals()
    for batch in batches:
        batch = batch.to(device)
        terms = loss_fn(model(batch.views), batch.direction, batch.has_direction, batch.translation,
                        batch.has_translation, batch.branches, batch.has_branch)
        optimizer.zero_grad(set_to_none=True)
        terms.loss.backward()
        optimizer.step()
        totals.add(terms, len(batch.views))
        if on_step is not None:
            on_step(float(terms.loss.detach()))
    return totals


@torch.no_grad()
def evaluate(model: nn.Module, loss_fn, batches: Iterable[Batch], device: torch.device) -> EpochTotals:
    """Loss sums over ``batches`` in eval mode (no augmentation is applied here)."""
    model.eval()
    totals = EpochTotals()
    for batch in batches:
        batch = batch.to(device)
        totals.add(loss_fn(model(batch.views), batch.direction, batch.has_direction, batch.translation,
                           batch.has_translation, batch.branches, batch.has_branch),
                   len(batch.views))
    return totals
