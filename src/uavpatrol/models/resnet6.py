"""The paper's Fig. 4 comparison network: six residual blocks, one mixture head, no
translation output.

The figure itself is not in our copy of the paper; the text says it is a deeper
residual network that "only outputs the predicted parameters of the GMM", trained on
the same data for the same epochs. We build it from UAVPatrolNet's parts: its stem,
six pre-activation residual blocks (32, 32, 64, 64, 128, 128 channels, stride 2 on the
2nd, 4th and 6th), then Direction-Net's fully connected layers and mixture head.

(B, 3, 100, 400) -> {"mixture_logits": (B, n), "mixture_means": (B, n)}.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn

from uavpatrol.data.preprocess import INPUT_SHAPE
from uavpatrol.models.blocks import MixtureHead, PreActResidualBlock, Stem, direction_fc, feature_shape
from uavpatrol.models.mixture import DEFAULT_SIGMA


@dataclass(frozen=True)
class ResNet6Config:
    components: int = 3
    sigma: float = DEFAULT_SIGMA
    channels: tuple[int, ...] = (32, 32, 64, 64, 128, 128)
    strides: tuple[int, ...] = (1, 2, 1, 2, 1, 2)
    hidden: tuple[int, int] = (500, 100)
    dropout: float = 0.2

    def __post_init__(self):
        if self.components < 1:
            raise ValueError(f"components must be >= 1, got {self.components}")
        if not 0 < self.sigma < 1:
            raise ValueError(f"sigma must lie in (0, 1), got {self.sigma}")
        if len(self.channels) != 6 or len(self.strides) != 6:
            raise ValueError("resnet6 has exactly six residual blocks: give six channels and six strides")
        if not 0 <= self.dropout < 1:
            raise ValueError(f"dropout must lie in [0, 1), got {self.dropout}")


class ResNet6(nn.Module):
    def __init__(self, config: ResNet6Config):
        super().__init__()
        self.config = config
        self.sigma = config.sigma
        layers: list[nn.Module] = [Stem(INPUT_SHAPE[0], config.channels[0])]
        in_channels = config.channels[0]
        for channels, stride in zip(config.channels, config.strides):
            layers.append(PreActResidualBlock(in_channels, channels, stride))
            in_channels = channels
        self.features = nn.Sequential(*layers)
        flat = 1
        for n in feature_shape(self.features, INPUT_SHAPE):
            flat *= n
        self.fc = direction_fc(flat, config.hidden, config.dropout)
        self.head = MixtureHead(config.hidden[1], config.components)

    def forward(self, x: torch.Tensor) -> dict[str, torch.Tensor]:
        return self.head(self.fc(self.features(x)))
