"""Building blocks shared by UAVPatrolNet and its baselines (PyTorch)."""

from __future__ import annotations

import torch
from torch import nn


class PreActResidualBlock(nn.Module):
    """ResNet-v2 (pre-activation) block: BN-ReLU-conv3x3(stride), BN-ReLU-conv3x3, plus a
    1x1 conv(stride) shortcut. (B, C_in, H, W) -> (B, C_out, ceil(H/s), ceil(W/s)).

    This is the block of the authors' UAVPatrolNet and of DroNet's ResNet-8.
    """

    def __init__(self, in_channels: int, out_channels: int, stride: int = 2):
        super().__init__()
        self.bn1 = nn.BatchNorm2d(in_channels)
        self.conv1 = nn.Conv2d(in_channels, out_channels, 3, stride=stride, padding=1, bias=False)
        self.bn2 = nn.BatchNorm2d(out_channels)
        self.conv2 = nn.Conv2d(out_channels, out_channels, 3, padding=1)
        self.shortcut = nn.Conv2d(in_channels, out_channels, 1, stride=stride)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        y = self.conv1(torch.relu(self.bn1(x)))
        y = self.conv2(torch.relu(self.bn2(y)))
        return y + self.shortcut(x)


class Stem(nn.Module):
    """conv 5x5 stride 2 -> max-pool 3x3 stride 2: (B, C_in, H, W) -> (B, C, ~H/4, ~W/4)."""

    def __init__(self, in_channels: int, out_channels: int):
        super().__init__()
        self.conv = nn.Conv2d(in_channels, out_channels, 5, stride=2, padding=2)
        self.pool = nn.MaxPool2d(3, stride=2)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.pool(self.conv(x))


def feature_shape(module: nn.Module, input_shape: tuple[int, int, int]) -> tuple[int, ...]:
    """Shape (C, H, W) of ``module``'s output for one input of ``input_shape``."""
    was_training = module.training
    module.eval()
    with torch.no_grad():
        shape = tuple(module(torch.zeros(1, *input_shape)).shape[1:])
    module.train(was_training)
    return shape


INITIAL_MEAN_SPREAD = 0.5
"""The components' initial means are spread evenly over [-0.5, 0.5] (+-45 deg)."""


def initial_means(components: int) -> torch.Tensor:
    """(n,) evenly spaced initial component means in [-INITIAL_MEAN_SPREAD, INITIAL_MEAN_SPREAD]; 0 for n = 1."""
    if components == 1:
        return torch.zeros(1)
    return torch.linspace(-INITIAL_MEAN_SPREAD, INITIAL_MEAN_SPREAD, components)


class MixtureHead(nn.Module):
    """Linear layers -> ``n`` mixture logits and ``n`` means in (-1, 1) (tanh).

    (B, F) -> {"mixture_logits": (B, n), "mixture_means": (B, n)}.
    """

    def __init__(self, in_features: int, components: int):
        super().__init__()
        self.logits = nn.Linear(in_features, components)
        self.means = nn.Linear(in_features, components)
        with torch.no_grad():
            # Components start apart (right, straight, left for n = 3): with the fixed sigma,
            # components that start together get the same gradients and stay together, and
            # the mixture collapses into one Gaussian that can never propose a side branch.
            self.means.bias.copy_(torch.atanh(initial_means(components)))

    def forward(self, x: torch.Tensor) -> dict[str, torch.Tensor]:
        return {"mixture_logits": self.logits(x), "mixture_means": torch.tanh(self.means(x))}


def direction_fc(in_features: int, hidden: tuple[int, int], dropout: float) -> nn.Sequential:
    """The Direction-Net's fully connected part: flatten -> ReLU -> FC -> BN -> dropout ->
    FC -> BN -> dropout; (B, C, H, W) features -> (B, hidden[1])."""
    h1, h2 = hidden
    return nn.Sequential(
        nn.Flatten(), nn.ReLU(),
        nn.Linear(in_features, h1), nn.BatchNorm1d(h1), nn.Dropout(dropout),
        nn.Linear(h1, h2), nn.BatchNorm1d(h2), nn.Dropout(dropout),
    )
