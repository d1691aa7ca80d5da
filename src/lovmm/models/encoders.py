"""Image encoders of the two streams (registry ``ENCODERS``).

Stream interface (what a third-party encoder implements to plug in)
-------------------------------------------------------------------
Every encoder is an ``nn.Module`` with these attributes, fixed at construction:

* ``kind``: ``"spatial"`` or ``"semantic"``.
* ``decoder_channels: tuple[int, ...]``: channels of each decoder level, coarse -> fine.
* ``decoder_strides: tuple[int, ...]``: the downsampling factor of each level, coarse -> fine;
  the last one is 1 (full input resolution).
* ``input_multiple: int``: the input height and width must be multiples of this (the stream pads).

**Spatial** encoders (``kind = "spatial"``) take ``forward(x)`` with ``x`` the (B, 6, H, W)
input of :func:`lovmm.models.preprocess.spatial_input` (normalised RGB + height 3x) and
return the list of decoder features coarse -> fine, level ``i`` of shape
``(B, decoder_channels[i], H / decoder_strides[i], W / decoder_strides[i])``.

**Semantic** encoders (``kind = "semantic"``) take ``forward(rgb, condition=None)`` with
``rgb`` the (B, 3, H, W) colour in [0, 1] (each normalises it as its trunk expects) and
``condition(level: int, features) -> features`` a callback the stream uses to inject the
language product and the lateral fusion with the spatial features after each decoder layer
(level indices as in ``decoder_channels``; it must return the same shape). They return the
list of conditioned decoder features coarse -> fine, like spatial encoders.

The lateral fusion pairs each semantic level with the spatial level of the same stride (or
the nearest one, resized), so a spatial encoder only needs to report its strides honestly.

Optional, for speed: a semantic encoder with a frozen pretrained trunk may expose ``freeze =
True``, ``trunk`` (the module), ``encode(rgb) -> pyramid`` and ``decoder(pyramid, condition)``;
the streams then share one trunk between f_pick, ψ and φ and run it once per image and step.
Activations arrive in channels_last memory format (faster convolutions on CPU); use
``reshape`` rather than ``view`` on them.
"""

from __future__ import annotations

from collections.abc import Callable

import torch
import torch.nn.functional as F
from torch import nn

from lovmm.models.preprocess import clip_normalize
from lovmm.models.weights import create_open_clip
from lovmm.registry import ENCODERS

Condition = Callable[[int, torch.Tensor], torch.Tensor]


def _norm(kind: str, channels: int) -> nn.Module:
    if kind == "none":
        return nn.Identity()
    if kind == "batch":
        return nn.BatchNorm2d(channels)
    if kind == "group":
        return nn.GroupNorm(min(8, channels), channels)
    raise ValueError(f"norm must be 'none', 'batch' or 'group', not {kind!r}")


class ResidualBlock(nn.Module):
    """Residual block 1x1 -> 3x3 -> 1x1 with a (projected) shortcut; the inner width is
    ``mid_ratio`` x ``out_ch`` but at least min(out_ch, 16) (Transporter: 1.0, ResNet-50: 0.25)."""

    def __init__(self, in_ch: int, out_ch: int, stride: int = 1, norm: str = "none", mid_ratio: float = 1.0) -> None:
        super().__init__()
        # never thinner than 16 channels (or the block's width): tiny configs keep full blocks
        mid = max(1, round(out_ch * mid_ratio), min(out_ch, 16))
        self.conv1 = nn.Conv2d(in_ch, mid, 1, bias=norm == "none")
        self.n1 = _norm(norm, mid)
        self.conv2 = nn.Conv2d(mid, mid, 3, stride=stride, padding=1, bias=norm == "none")
        self.n2 = _norm(norm, mid)
        self.conv3 = nn.Conv2d(mid, out_ch, 1, bias=norm == "none")
        self.n3 = _norm(norm, out_ch)
        self.shortcut = (
            nn.Identity()
            if in_ch == out_ch and stride == 1
            else nn.Sequential(nn.Conv2d(in_ch, out_ch, 1, stride=stride, bias=norm == "none"), _norm(norm, out_ch))
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        y = F.relu(self.n1(self.conv1(x)))
        y = F.relu(self.n2(self.conv2(y)))
        y = self.n3(self.conv3(y))
        return F.relu(y + self.shortcut(x))


_Block = ResidualBlock


@ENCODERS.register("transporter-resnet")
class TransporterResNet(nn.Module):
    """Transporter ResNet-43-style hourglass on RGB-D: 8x down, optional bottleneck blocks, 8x up.

    ``widths`` are the channels at strides 1, 2, 4, 8 (the decoder mirrors them);
    ``bottleneck`` adds ``n_bottleneck`` extra residual blocks at the lowest resolution (LOVMM);
    ``mid_ratio`` is the inner width of every residual block relative to its output (at least
    16 channels): 0.25 (the default, ResNet-50 style) costs 11 GFLOP per 320 x 160 forward at
    the default widths, 1.0 (Transporter's [64, 64, 64] blocks) 80 GFLOP.
    """

    kind = "spatial"

    def __init__(
        self,
        in_channels: int = 6,
        widths: tuple[int, int, int, int] = (64, 128, 256, 512),
        bottleneck: bool = True,
        n_bottleneck: int = 2,
        norm: str = "none",
        mid_ratio: float = 0.25,
    ) -> None:
        super().__init__()
        if len(widths) != 4:
            raise ValueError(f"transporter-resnet widths are 4 channel counts (strides 1, 2, 4, 8), got {widths}")
        w1, w2, w4, w8 = (int(w) for w in widths)

        def BottleneckBlock(i: int, o: int, stride: int, norm: str) -> nn.Module:
            return _Block(i, o, stride, norm, mid_ratio)

        self.stem = nn.Sequential(nn.Conv2d(in_channels, w1, 3, padding=1), nn.ReLU(inplace=True))
        self.down = nn.ModuleList(
            [
                nn.Sequential(BottleneckBlock(w1, w1, 1, norm), BottleneckBlock(w1, w1, 1, norm)),
                nn.Sequential(BottleneckBlock(w1, w2, 2, norm), BottleneckBlock(w2, w2, 1, norm)),
                nn.Sequential(BottleneckBlock(w2, w4, 2, norm), BottleneckBlock(w4, w4, 1, norm)),
                nn.Sequential(BottleneckBlock(w4, w8, 2, norm), BottleneckBlock(w8, w8, 1, norm)),
            ]
        )
        self.bottleneck = (
            nn.Sequential(*[BottleneckBlock(w8, w8, 1, norm) for _ in range(n_bottleneck)])
            if bottleneck and n_bottleneck > 0
            else None
        )
        self.up = nn.ModuleList(
            [
                nn.Sequential(BottleneckBlock(w8, w4, 1, norm), BottleneckBlock(w4, w4, 1, norm)),
                nn.Sequential(BottleneckBlock(w4, w2, 1, norm), BottleneckBlock(w2, w2, 1, norm)),
                nn.Sequential(BottleneckBlock(w2, w1, 1, norm), BottleneckBlock(w1, w1, 1, norm)),
            ]
        )
        self.decoder_channels = (w8, w4, w2, w1)
        self.decoder_strides = (8, 4, 2, 1)
        self.input_multiple = 8

    def forward(self, x: torch.Tensor) -> list[torch.Tensor]:
        x = self.stem(x)
        for stage in self.down:
            x = stage(x)
        if self.bottleneck is not None:
            x = self.bottleneck(x)
        feats = [x]
        for stage in self.up:
            x = stage(F.interpolate(x, scale_factor=2.0, mode="bilinear", align_corners=False))
            feats.append(x)
        return feats


class UpBlock(nn.Module):
    """Decoder layer: 2x bilinear upsampling, optional skip concatenation, two 3x3 convs."""

    def __init__(self, in_ch: int, skip_ch: int, out_ch: int, upsample: bool = True) -> None:
        super().__init__()
        self.upsample = upsample
        self.conv = nn.Sequential(
            nn.Conv2d(in_ch + skip_ch, out_ch, 3, padding=1),
            nn.ReLU(inplace=True),
            nn.Conv2d(out_ch, out_ch, 3, padding=1),
            nn.ReLU(inplace=True),
        )

    def forward(self, x: torch.Tensor, skip: torch.Tensor | None = None) -> torch.Tensor:
        if self.upsample:
            x = F.interpolate(x, scale_factor=2.0, mode="bilinear", align_corners=False)
        if skip is not None:
            x = torch.cat([x, skip], dim=1)
        return self.conv(x)


class SkipDecoder(nn.Module):
    """Skip-connected upsampling decoder over a trunk's pyramid, conditioned after every layer."""

    def __init__(self, trunk_channels: tuple[int, ...], trunk_strides: tuple[int, ...], widths: tuple[int, ...]) -> None:
        super().__init__()
        # trunk_channels/strides: the trunk's feature maps, coarse -> fine (the first is the input
        # of the decoder, the others are skips). widths: one decoder level per factor of 2 down to 1.
        coarsest = trunk_strides[0]
        n_levels = coarsest.bit_length()  # stride 32 -> levels at 32, 16, 8, 4, 2, 1
        if len(widths) != n_levels:
            raise ValueError(
                f"the decoder needs {n_levels} widths (strides {[coarsest >> i for i in range(n_levels)]}), got {widths}"
            )
        skips = dict(zip(trunk_strides[1:], trunk_channels[1:]))
        self.skip_strides = [coarsest >> i if (coarsest >> i) in skips else None for i in range(n_levels)]
        self.reduce = nn.Sequential(nn.Conv2d(trunk_channels[0], widths[0], 1), nn.ReLU(inplace=True))
        layers = [UpBlock(widths[0], 0, widths[0], upsample=False)]
        for i in range(1, n_levels):
            s = coarsest >> i
            layers.append(UpBlock(widths[i - 1], skips.get(s, 0), widths[i]))
        self.layers = nn.ModuleList(layers)
        self.channels = tuple(int(w) for w in widths)
        self.strides = tuple(coarsest >> i for i in range(n_levels))

    def forward(self, pyramid: dict[int, torch.Tensor], condition: Condition | None) -> list[torch.Tensor]:
        x = self.reduce(pyramid[self.strides[0]])
        feats = []
        for i, layer in enumerate(self.layers):
            skip = pyramid.get(self.strides[i]) if i > 0 else None
            x = layer(x, skip)
            if condition is not None:
                x = condition(i, x)
            feats.append(x)
        return feats


@ENCODERS.register("clip-rn50")
class ClipRN50Encoder(nn.Module):
    """CLIP ResNet-50 image trunk (open_clip) before attention pooling + skip-connected decoder.

    ``pretrained``: ``"openai"`` (local cache), a checkpoint path, or ``None`` (random, logged).
    ``freeze`` keeps the trunk fixed (CLIPort does the same); its BatchNorms stay in eval mode.
    ``decoder_widths``: channels at strides 32, 16, 8, 4, 2, 1 (the default costs 2.7 GFLOP per
    320 x 160 forward; CLIPort-like (512, 256, 128, 64, 32, 16) 7 GFLOP).
    """

    kind = "semantic"

    def __init__(
        self,
        pretrained: str | None = "openai",
        freeze: bool = True,
        decoder_widths: tuple[int, ...] = (256, 128, 64, 32, 16, 16),
    ) -> None:
        super().__init__()
        clip = create_open_clip("RN50", pretrained, "encoder 'clip-rn50'", tower="visual")
        self.trunk = clip.visual
        self.trunk.attnpool = nn.Identity()  # features before attention pooling
        self.freeze = freeze
        if freeze:
            self.trunk.requires_grad_(False)
            self.trunk.eval()
        # stem: stride 4, 64 ch; layers 1-4: strides 4, 8, 16, 32 with 256, 512, 1024, 2048 ch
        self.decoder = SkipDecoder((2048, 1024, 512, 256), (32, 16, 8, 4), tuple(decoder_widths))
        self.decoder_channels = self.decoder.channels
        self.decoder_strides = self.decoder.strides
        self.input_multiple = 32

    def train(self, mode: bool = True) -> ClipRN50Encoder:
        super().train(mode)
        if self.freeze:
            self.trunk.eval()
        return self

    def encode(self, rgb: torch.Tensor) -> dict[int, torch.Tensor]:
        """The trunk's feature pyramid {stride: features} of RGB in [0, 1]."""
        t = self.trunk
        with torch.set_grad_enabled(torch.is_grad_enabled() and not self.freeze):
            x = clip_normalize(rgb).to(t.conv1.weight.dtype)
            x = t.stem(x)
            c4 = t.layer1(x)
            c8 = t.layer2(c4)
            c16 = t.layer3(c8)
            c32 = t.layer4(c16)
        return {4: c4, 8: c8, 16: c16, 32: c32}

    def forward(self, rgb: torch.Tensor, condition: Condition | None = None) -> list[torch.Tensor]:
        return self.decoder(self.encode(rgb), condition)


@ENCODERS.register("small-semantic")
class SmallSemanticEncoder(nn.Module):
    """A small from-scratch conv encoder-decoder with the semantic interface (for CPU and tests)."""

    kind = "semantic"

    def __init__(self, widths: tuple[int, int, int, int] = (16, 32, 64, 128)) -> None:
        super().__init__()
        if len(widths) != 4:
            raise ValueError(f"small-semantic widths are 4 channel counts (strides 1, 2, 4, 8), got {widths}")
        w1, w2, w4, w8 = (int(w) for w in widths)

        def down(i: int, o: int) -> nn.Module:
            return nn.Sequential(nn.Conv2d(i, o, 3, stride=2, padding=1), nn.ReLU(inplace=True))

        self.stem = nn.Sequential(nn.Conv2d(3, w1, 3, padding=1), nn.ReLU(inplace=True))
        self.down2, self.down4, self.down8 = down(w1, w2), down(w2, w4), down(w4, w8)
        self.decoder = SkipDecoder((w8, w4, w2), (8, 4, 2), (w8, w4, w2, w1))
        self.decoder_channels = self.decoder.channels
        self.decoder_strides = self.decoder.strides
        self.input_multiple = 8

    def encode(self, rgb: torch.Tensor) -> dict[int, torch.Tensor]:
        """Feature pyramid {stride: features} of RGB in [0, 1]."""
        c1 = self.stem(rgb * 2.0 - 1.0)
        c2 = self.down2(c1)
        c4 = self.down4(c2)
        c8 = self.down8(c4)
        return {2: c2, 4: c4, 8: c8}

    def forward(self, rgb: torch.Tensor, condition: Condition | None = None) -> list[torch.Tensor]:
        return self.decoder(self.encode(rgb), condition)
