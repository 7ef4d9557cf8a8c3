"""DroNet (Loquercio et al. 2018) as a baseline: ResNet-8 with a single steering output.

The original sees a 200x200 grayscale crop and predicts steering plus a collision
probability. Here it sees the same view as every other model (the one preprocessing
function; a 200x200 crop of a 400x100 view would not exist), turned to grayscale inside
the network (ITU-R BT.601 luma of the BGR input) so that it keeps DroNet's colour-blind
input. The collision head has no label in this task and is left out. Steering becomes the
road direction: a one-component mixture of weight 1 (its logit is a constant 0), its mean
``tanh`` of the regression output, trained with the same mixture NLL as UAVPatrolNet
(for one fixed-sigma component that is the MSE scaled by 1 / (2 sigma^2)).

(B, 3, 100, 400) -> {"mixture_logits": (B, 1) zeros, "mixture_means": (B, 1)}.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn

from uavpatrol.data.preprocess import INPUT_SHAPE
from uavpatrol.models.blocks import PreActResidualBlock, Stem, feature_shape
from uavpatrol.models.mixture import DEFAULT_SIGMA

BGR_LUMA_WEIGHTS = (0.114, 0.587, 0.299)


@dataclass(frozen=True)
class DroNetConfig:
    sigma: float = DEFAULT_SIGMA
    channels: tuple[int, int, int] = (32, 64, 128)
    dropout: float = 0.5

    def __post_init__(self):
        if not 0 < self.sigma < 1:
            raise ValueError(f"sigma must lie in (0, 1), got {self.sigma}")
        if len(self.channels) != 3 or min(self.channels) < 1:
            raise ValueError(f"channels must be three positive widths, got {self.channels}")
        if not 0 <= self.dropout < 1:
            raise ValueError(f"dropout must lie in [0, 1), got {self.dropout}")


class DroNet(nn.Module):
    """Gray -> conv 32 5x5 s2 -> max-pool -> 3 pre-activation residual blocks (s2) ->
    flatten -> ReLU -> dropout -> steering."""

    def __init__(self, config: DroNetConfig):
        super().__init__()
        self.config = config
        self.sigma = config.sigma
        self.register_buffer("luma", torch.tensor(BGR_LUMA_WEIGHTS).view(1, 3, 1, 1), persistent=False)
        c1, c2, c3 = config.channels
        self.features = nn.Sequential(
            Stem(1, c1), PreActResidualBlock(c1, c1), PreActResidualBlock(c1, c2), PreActResidualBlock(c2, c3),
        )
        flat = 1
        for n in feature_shape(self.features, (1, *INPUT_SHAPE[1:])):
            flat *= n
        self.steering = nn.Sequential(nn.Flatten(), nn.ReLU(), nn.Dropout(config.dropout), nn.Linear(flat, 1))

    def forward(self, x: torch.Tensor) -> dict[str, torch.Tensor]:
        gray = (x * self.luma).sum(dim=1, keepdim=True)
        mean = torch.tanh(self.steering(self.features(gray)))
        return {"mixture_logits": mean * 0.0, "mixture_means": mean}
