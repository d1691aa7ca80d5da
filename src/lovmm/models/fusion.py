"""Fusion of a feature map with a context (registry ``FUSIONS``).

Interface: ``Fusion(channels, context_channels)`` is an ``nn.Module`` whose
``forward(x, context)`` returns a tensor shaped like ``x`` (B, channels, h, w). The class
attribute ``context`` says what the context is: ``"vector"`` (B, context_channels), e.g. a
sentence embedding, or ``"map"`` (B, context_channels, h', w'), e.g. spatial-stream features
(resized to x's size when it differs).
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from lovmm.models.conv import Conv2d
from lovmm.registry import FUSIONS


@FUSIONS.register("lang-product")
class LangProduct(nn.Module):
    """Language fusion: project the sentence embedding to the layer's channels, tile, multiply."""

    context = "vector"

    def __init__(self, channels: int, context_channels: int) -> None:
        super().__init__()
        self.proj = nn.Linear(context_channels, channels)

    def forward(self, x: torch.Tensor, context: torch.Tensor) -> torch.Tensor:
        return x * self.proj(context.to(x.dtype))[:, :, None, None]


@FUSIONS.register("lateral-concat")
class LateralConcat(nn.Module):
    """Lateral fusion: concatenate semantic and spatial features, 1x1 conv back to semantic channels."""

    context = "map"

    def __init__(self, channels: int, context_channels: int) -> None:
        super().__init__()
        self.conv = Conv2d(channels + context_channels, channels, 1)

    def forward(self, x: torch.Tensor, context: torch.Tensor) -> torch.Tensor:
        if context.shape[-2:] != x.shape[-2:]:
            context = F.interpolate(context, size=x.shape[-2:], mode="bilinear", align_corners=False)
        return self.conv(torch.cat([x, context.to(x.dtype)], dim=1))
