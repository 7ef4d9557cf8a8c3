"""UAVPatrolNet (paper section III.B): Perception-Net, Direction-Net (mixture density
network, n Gaussians of fixed sigma) and Translation-Net, as the authors' code builds it.

Input (B, 3, 100, 400) float32 from :mod:`uavpatrol.data.preprocess`. Raw outputs:
``mixture_logits`` (B, n), ``mixture_means`` (B, n) in (-1, 1), ``translation`` (B,).
The fixed sigma is not an output: it is a build argument kept with the model (and used
by the loss and by :mod:`uavpatrol.models.decode`).
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn

from uavpatrol.data.preprocess import INPUT_SHAPE
from uavpatrol.models.blocks import MixtureHead, PreActResidualBlock, Stem, direction_fc, feature_shape
from uavpatrol.models.mixture import DEFAULT_SIGMA


@dataclass(frozen=True)
class UAVPatrolNetConfig:
    """Explicit build arguments. Defaults are those of the authors' published Keras code."""

    components: int = 3
    sigma: float = DEFAULT_SIGMA
    stem_channels: int = 32
    head_channels: int = 64
    direction_hidden: tuple[int, int] = (500, 100)
    direction_dropout: float = 0.2
    translation_hidden: int = 500
    translation_dropout: float = 0.5

    def __post_init__(self):
        if self.components < 1:
            raise ValueError(f"components must be >= 1, got {self.components}")
        if not 0 < self.sigma < 1:
            raise ValueError(f"sigma must lie in (0, 1), got {self.sigma}")
        if min(self.stem_channels, self.head_channels, self.translation_hidden, *self.direction_hidden) < 1:
            raise ValueError("channel and layer widths must be positive")
        for p in (self.direction_dropout, self.translation_dropout):
            if not 0 <= p < 1:
                raise ValueError(f"dropout must lie in [0, 1), got {p}")


COMPACT_ARGS = {"head_channels": 16, "direction_hidden": (256, 100), "translation_hidden": 256}
"""The deployment size: the paper's layers with narrower heads. The paper's flattened
6x25x64 features feed two 9600x500 layers (9.8 M parameters, 39 MB) whose weights alone
take ~2.4 ms to stream from memory at batch 1 on a 2-core CPU; with 16 head channels
and 256-wide layers the model has 1.3 M parameters (5 MB) and runs in ~1 ms."""


class PerceptionNet(nn.Module):
    """conv 32 5x5 s2 -> max-pool 3x3 s2 -> one pre-activation residual block (32, s2).

    (B, 3, 100, 400) -> (B, 32, 12, 50).
    """

    def __init__(self, channels: int):
        super().__init__()
        self.stem = Stem(INPUT_SHAPE[0], channels)
        self.block = PreActResidualBlock(channels, channels, stride=2)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.block(self.stem(x))


class DirectionNet(nn.Module):
    """residual block (64, s2) -> flatten -> ReLU -> FC -> BN -> dropout -> FC -> BN ->
    dropout -> n means (tanh) + n logits."""

    def __init__(self, in_channels: int, in_hw: tuple[int, int], config: UAVPatrolNetConfig):
        super().__init__()
        self.block = PreActResidualBlock(in_channels, config.head_channels, stride=2)
        flat = config.head_channels * ((in_hw[0] + 1) // 2) * ((in_hw[1] + 1) // 2)
        self.fc = direction_fc(flat, config.direction_hidden, config.direction_dropout)
        self.head = MixtureHead(config.direction_hidden[1], config.components)

    def forward(self, features: torch.Tensor) -> dict[str, torch.Tensor]:
        return self.head(self.fc(self.block(features)))


class TranslationNet(nn.Module):
    """residual block (64, s2) -> flatten -> ReLU -> FC -> BN -> dropout -> 1 linear output."""

    def __init__(self, in_channels: int, in_hw: tuple[int, int], config: UAVPatrolNetConfig):
        super().__init__()
        self.block = PreActResidualBlock(in_channels, config.head_channels, stride=2)
        flat = config.head_channels * ((in_hw[0] + 1) // 2) * ((in_hw[1] + 1) // 2)
        self.fc = nn.Sequential(
            nn.Flatten(), nn.ReLU(),
            nn.Linear(flat, config.translation_hidden), nn.BatchNorm1d(config.translation_hidden),
            nn.Dropout(config.translation_dropout), nn.Linear(config.translation_hidden, 1),
        )

    def forward(self, features: torch.Tensor) -> torch.Tensor:
        return self.fc(self.block(features))[:, 0]


class UAVPatrolNet(nn.Module):
    """(B, 3, 100, 400) -> {"mixture_logits": (B, n), "mixture_means": (B, n), "translation": (B,)}."""

    def __init__(self, config: UAVPatrolNetConfig):
        super().__init__()
        self.config = config
        self.sigma = config.sigma
        self.perception = PerceptionNet(config.stem_channels)
        channels, h, w = feature_shape(self.perception, INPUT_SHAPE)
        self.direction = DirectionNet(channels, (h, w), config)
        self.translation = TranslationNet(channels, (h, w), config)

    def forward(self, x: torch.Tensor) -> dict[str, torch.Tensor]:
        features = self.perception(x)
        out = self.direction(features)
        out["translation"] = self.translation(features)
        return out
