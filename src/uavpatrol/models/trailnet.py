"""TrailNet (Smolyanskiy et al. 2017) as a baseline: S-ResNet-18 with two 3-way heads.

S-ResNet-18 is ResNet-18 (a 7x7 stride-2 stem, max-pool, four stages of two basic
blocks) without batch normalisation and with shifted ReLUs ``max(x, -1)``; widths here
are (32, 64, 128, 256). Without BN, each block's last convolution starts at zero so that
every block starts as the identity and the deep stack trains from scratch. It sees the
common 3x100x400 view rather than TrailNet's 320x180 frame.

Heads (raw logits; decoding and the mapping back are in :mod:`uavpatrol.models.decode`):
class index 0 / 1 / 2 = label below ``-bin`` / within / above ``+bin`` in OUR convention.

* ``direction_logits``: class 2 = direction > +0.33 = the road turns LEFT (TrailNet's
  "drone rotated right of the trail"); class 0 = the road turns right.
* ``translation_logits``: class 2 = translation > +0.1 = the road lies RIGHT (TrailNet's
  "drone shifted left of the trail"); class 0 = the road lies left.

So the paper's mapping ``(p_right - p_left) * scale`` is ``(p[2] - p[0]) * scale`` here and
has our sign: direction positive = left, translation positive = right.

(B, 3, 100, 400) -> {"direction_logits": (B, 3), "translation_logits": (B, 3)}.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn

from uavpatrol.data.preprocess import INPUT_SHAPE

DIRECTION_BIN = 0.33
TRANSLATION_BIN = 0.1
DIRECTION_SCALE = 0.5
TRANSLATION_SCALE = 0.2


def shifted_relu(x: torch.Tensor) -> torch.Tensor:
    return torch.clamp(x, min=-1.0)


class BasicBlock(nn.Module):
    """conv3x3(stride) -> SReLU -> conv3x3, plus identity or 1x1 conv(stride) shortcut, then SReLU."""

    def __init__(self, in_channels: int, out_channels: int, stride: int):
        super().__init__()
        self.conv1 = nn.Conv2d(in_channels, out_channels, 3, stride=stride, padding=1)
        self.conv2 = nn.Conv2d(out_channels, out_channels, 3, padding=1)
        nn.init.zeros_(self.conv2.weight)
        nn.init.zeros_(self.conv2.bias)
        self.shortcut = (
            nn.Identity() if stride == 1 and in_channels == out_channels
            else nn.Conv2d(in_channels, out_channels, 1, stride=stride)
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return shifted_relu(self.conv2(shifted_relu(self.conv1(x))) + self.shortcut(x))


@dataclass(frozen=True)
class TrailNetConfig:
    widths: tuple[int, int, int, int] = (32, 64, 128, 256)
    direction_bin: float = DIRECTION_BIN
    translation_bin: float = TRANSLATION_BIN
    direction_scale: float = DIRECTION_SCALE
    translation_scale: float = TRANSLATION_SCALE

    def __post_init__(self):
        if len(self.widths) != 4 or min(self.widths) < 1:
            raise ValueError(f"widths must be four positive stage widths, got {self.widths}")
        for name in ("direction_bin", "translation_bin", "direction_scale", "translation_scale"):
            if not 0 < getattr(self, name) <= 1:
                raise ValueError(f"{name} must lie in (0, 1], got {getattr(self, name)}")


class TrailNet(nn.Module):
    def __init__(self, config: TrailNetConfig):
        super().__init__()
        self.config = config
        w0 = config.widths[0]
        layers: list[nn.Module] = [nn.Conv2d(INPUT_SHAPE[0], w0, 7, stride=2, padding=3), nn.MaxPool2d(3, 2, 1)]
        in_channels = w0
        for stage, width in enumerate(config.widths):
            stride = 1 if stage == 0 else 2
            layers += [BasicBlock(in_channels, width, stride), BasicBlock(width, width, 1)]
            in_channels = width
        self.features = nn.Sequential(*layers)
        self.pool = nn.AdaptiveAvgPool2d(1)
        self.direction = nn.Linear(in_channels, 3)
        self.translation = nn.Linear(in_channels, 3)

    def forward(self, x: torch.Tensor) -> dict[str, torch.Tensor]:
        stem_out = shifted_relu(self.features[0](x))
        f = self.pool(self.features[1:](stem_out)).flatten(1)
        return {"direction_logits": self.direction(f), "translation_logits": self.translation(f)}
