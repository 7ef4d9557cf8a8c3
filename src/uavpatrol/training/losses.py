"""Training losses: raw model outputs + labels -> a scalar to minimise, plus sums for logs.

Every loss returns a :class:`LossTerms`: the batch loss (for the gradient) and, per term,
the sum over the batch and the number of samples it covers, so that epoch and
validation means (and their all-reduce across DDP ranks) are exact.

* :class:`MixtureLoss` (UAVPatrolNet, DroNet, resnet6): mixture NLL with the model's fixed
  sigma, masked to samples with a direction label; a sample with branch targets (simulator
  footage before a junction, :mod:`uavpatrol.data.branch_targets`) takes the weighted mean
  NLL of its label (weight 1) and of every branch not on the label's road (within 15 deg of it;
  weight ``branch_weight`` each, 0.8), so that at the optimum the label's road keeps the largest
  share (1 / 2.6 = 0.38 at a crossing, the evaluation's fall-back candidate) and every other
  branch gets 0.8 / 2.6 = 0.31, above the controller's candidate threshold 0.3; + MSE on
  translation when the model has a translation output, masked to samples with a translation label; weights 1:1 by
  default (the authors').
* :class:`TrailNetLoss`: per head, cross-entropy on binned labels, minus an entropy bonus,
  plus a penalty on the probability of the side opposite to the label.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F

from uavpatrol.models.mixture_loss import masked_mixture_nll, masked_set_nll

SAME_BRANCH = 1.0 / 6.0
"""A label within this normalised direction (15 deg) of a branch target is that branch's road."""


@dataclass(frozen=True)
class LossConfig:
    direction_weight: float = 1.0
    translation_weight: float = 1.0
    trailnet_entropy_weight: float = 0.1
    trailnet_opposite_weight: float = 0.5
    branch_weight: float = 0.8
    """Weight of each branch target of a sample against its label's 1 (:class:`MixtureLoss`)."""

    def __post_init__(self):
        for name in ("direction_weight", "translation_weight", "trailnet_entropy_weight", "trailnet_opposite_weight",
                     "branch_weight"):
            if getattr(self, name) < 0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)}")


@dataclass
class LossTerms:
    loss: torch.Tensor
    """Scalar to back-propagate: sum_t weight_t * sum_t / max(count_t, 1)."""
    sums: dict[str, torch.Tensor]
    counts: dict[str, torch.Tensor]


def translation_mask(translation: torch.Tensor, has_translation: torch.Tensor | None) -> torch.Tensor:
    """Float mask (B,) of the samples carrying a translation label (all when not given)."""
    if has_translation is None:
        return torch.ones_like(translation)
    return has_translation.to(translation.dtype)


def combine(sums: dict, counts: dict, weights: dict) -> torch.Tensor:
    """Weighted sum of per-term means (an empty term counts 0)."""
    total = torch.zeros(())
    for name, s in sums.items():
        total = total + weights[name] * s / counts[name].clamp(min=1)
    return total


class MixtureLoss:
    def __init__(self, sigma: float, config: LossConfig):
        self.sigma = sigma
        self.branch_weight = config.branch_weight
        self.weights = {"direction": config.direction_weight, "translation": config.translation_weight}

    def __call__(self, outputs: dict, direction: torch.Tensor, has_direction: torch.Tensor,
                 translation: torch.Tensor, has_translation: torch.Tensor | None = None,
                 branches: torch.Tensor | None = None, has_branch: torch.Tensor | None = None) -> LossTerms:
        """``outputs`` raw model outputs; labels (B,) float, ``has_*`` (B,) bool masks; ``branches`` (B, K)
        branch targets where ``has_branch`` (B, K) (none given: the single-label loss)."""
        logits, means = outputs["mixture_logits"], outputs["mixture_means"]
        if branches is None or not bool(has_branch.any()):
            d_sum, d_count = masked_mixture_nll(logits, means, direction, has_direction, self.sigma)
        else:
            safe = torch.where(has_branch, branches, torch.zeros_like(branches))
            labels_road = has_branch & has_direction[:, None] & ((safe - direction[:, None]).abs() < SAME_BRANCH)
            targets = torch.cat([direction[:, None], safe], dim=1)
            weights = torch.cat([has_direction[:, None].to(logits.dtype),
                                 (has_branch & ~labels_road).to(logits.dtype) * self.branch_weight], dim=1)
            d_sum, d_count = masked_set_nll(logits, means, targets, weights, self.sigma)
        sums, counts = {"direction": d_sum}, {"direction": d_count}
        if "translation" in outputs:
            mask = translation_mask(translation, has_translation)
            sums["translation"] = (((outputs["translation"] - translation) ** 2) * mask).sum()
            counts["translation"] = mask.sum()
        return LossTerms(combine(sums, counts, self.weights), sums, counts)


def bin_labels(values: torch.Tensor, threshold: float) -> torch.Tensor:
    """Class per label: 0 below -threshold, 2 above +threshold, 1 in between (long, (B,))."""
    classes = torch.ones_like(values, dtype=torch.long)
    classes = torch.where(values < -threshold, torch.zeros_like(classes), classes)
    return torch.where(values > threshold, torch.full_like(classes, 2), classes)


def trailnet_head_loss(logits: torch.Tensor, classes: torch.Tensor, entropy_weight: float,
                       opposite_weight: float) -> torch.Tensor:
    """Per-sample loss (B,): CE - entropy_weight * H(p) + opposite_weight * p[opposite side]."""
    log_p = torch.log_softmax(logits, dim=1)
    p = log_p.exp()
    ce = F.nll_loss(log_p, classes, reduction="none")
    entropy = -(p * log_p).sum(dim=1)
    opposite = torch.where(classes == 0, p[:, 2], torch.where(classes == 2, p[:, 0], torch.zeros_like(p[:, 0])))
    return ce - entropy_weight * entropy + opposite_weight * opposite


class TrailNetLoss:
    def __init__(self, direction_bin: float, translation_bin: float, config: LossConfig):
        self.direction_bin = direction_bin
        self.translation_bin = translation_bin
        self.entropy_weight = config.trailnet_entropy_weight
        self.opposite_weight = config.trailnet_opposite_weight
        self.weights = {"direction": config.direction_weight, "translation": config.translation_weight}

    def __call__(self, outputs: dict, direction: torch.Tensor, has_direction: torch.Tensor,
                 translation: torch.Tensor, has_translation: torch.Tensor | None = None,
                 branches: torch.Tensor | None = None, has_branch: torch.Tensor | None = None) -> LossTerms:
        """As :class:`MixtureLoss`; branch targets are not used (a 3-way classifier has no modes to give them)."""
        safe_direction = torch.where(has_direction, direction, torch.zeros_like(direction))
        d = trailnet_head_loss(outputs["direction_logits"], bin_labels(safe_direction, self.direction_bin),
                               self.entropy_weight, self.opposite_weight)
        mask = has_direction.to(d.dtype)
        t = trailnet_head_loss(outputs["translation_logits"], bin_labels(translation, self.translation_bin),
                               self.entropy_weight, self.opposite_weight)
        t_mask = translation_mask(translation, has_translation)
        sums = {"direction": (d * mask).sum(), "translation": (t * t_mask).sum()}
        counts = {"direction": mask.sum(), "translation": t_mask.sum()}
        return LossTerms(combine(sums, counts, self.weights), sums, counts)


def build_loss(model_name: str, model_args: dict, config: LossConfig):
    """The loss that trains model ``model_name`` built with ``model_args``."""
    if model_name == "trailnet":
        from uavpatrol.models.trailnet import DIRECTION_BIN, TRANSLATION_BIN

        return TrailNetLoss(model_args.get("direction_bin", DIRECTION_BIN),
                            model_args.get("translation_bin", TRANSLATION_BIN), config)
    return MixtureLoss(model_args["sigma"], config)
