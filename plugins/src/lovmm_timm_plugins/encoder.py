"""The timm-backed encoders of this plugin package (imported on first build, not at discovery).

``timm-spatial``: a spatial-stream encoder (stream interface of ``lovmm.models.encoders``) on a
timm CNN backbone created with ``features_only=True`` and ``pretrained=False`` (nothing is
downloaded), followed by a skip-connected upsampling decoder back to full resolution.
"""

from __future__ import annotations

import timm
import torch
import torch.nn.functional as F
from torch import nn

__all__ = ["TimmSpatialEncoder"]


class _Up(nn.Module):
    """2x bilinear upsampling, concatenation with the skip of that stride (if any), two 3x3 convs."""

    def __init__(self, in_ch: int, skip_ch: int, out_ch: int) -> None:
        super().__init__()
        self.body = nn.Sequential(
            nn.Conv2d(in_ch + skip_ch, out_ch, 3, padding=1),
            nn.ReLU(inplace=True),
            nn.Conv2d(out_ch, out_ch, 3, padding=1),
            nn.ReLU(inplace=True),
        )

    def forward(self, x: torch.Tensor, skip: torch.Tensor | None) -> torch.Tensor:
        x = F.interpolate(x, scale_factor=2.0, mode="bilinear", align_corners=False)
        if skip is not None:
            x = torch.cat([x, skip], dim=1)
        return self.body(x)


class TimmSpatialEncoder(nn.Module):
    """Spatial stream on a timm CNN backbone (features_only, random init) + skip-connected decoder.

    ``backbone``: any timm model with ``features_only`` support (``resnet18``, ``resnet34``,
    ``efficientnet_b0``, ...); ``depth``: how many of its feature stages to use (3 stops at
    stride 8 for resnets, cheaper on small images); ``decoder_width``: channels of the coarsest
    decoder level, halved at each 2x upsampling down to ``min_width``.
    """

    kind = "spatial"

    def __init__(
        self,
        in_channels: int = 6,
        backbone: str = "resnet18",
        depth: int = 5,
        decoder_width: int = 256,
        min_width: int = 16,
    ) -> None:
        super().__init__()
        if depth < 1:
            raise ValueError(f"timm-spatial depth must be >= 1, got {depth}")
        try:
            self.trunk = timm.create_model(
                backbone, pretrained=False, features_only=True, in_chans=in_channels, out_indices=tuple(range(depth))
            )
        except (RuntimeError, ValueError, IndexError) as exc:
            raise ValueError(f"timm-spatial cannot build backbone '{backbone}' with depth {depth}: {exc}") from None
        channels = list(self.trunk.feature_info.channels())
        strides = list(self.trunk.feature_info.reduction())
        if any(s & (s - 1) for s in strides):
            raise ValueError(f"timm-spatial needs power-of-two feature strides, '{backbone}' has {strides}")
        self.skip_channels = dict(zip(strides, channels))
        coarsest = strides[-1]
        n_up = coarsest.bit_length() - 1  # stride 32 -> 5 upsamplings to stride 1
        widths = [max(min_width, decoder_width >> i) for i in range(n_up + 1)]
        self.reduce = nn.Sequential(nn.Conv2d(channels[-1], widths[0], 1), nn.ReLU(inplace=True))
        self.up = nn.ModuleList(
            _Up(widths[i], self.skip_channels.get(coarsest >> (i + 1), 0), widths[i + 1]) for i in range(n_up)
        )
        self.decoder_channels = tuple(widths)
        self.decoder_strides = tuple(coarsest >> i for i in range(n_up + 1))
        self.input_multiple = coarsest

    def forward(self, x: torch.Tensor) -> list[torch.Tensor]:
        feats = self.trunk(x)
        by_stride = {s: f for s, f in zip(self.trunk.feature_info.reduction(), feats)}
        y = self.reduce(feats[-1])
        out = [y]
        for i, up in enumerate(self.up):
            y = up(y, by_stride.get(self.decoder_strides[i + 1]))
            out.append(y)
        return out
