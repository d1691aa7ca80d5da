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

from lovmm.models.conv import Conv2d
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
        self.conv1 = Conv2d(in_ch, mid, 1, bias=norm == "none")
        self.n1 = _norm(norm, mid)
        self.conv2 = Conv2d(mid, mid, 3, stride=stride, padding=1, bias=norm == "none")
        self.n2 = _norm(norm, mid)
        self.conv3 = Conv2d(mid, out_ch, 1, bias=norm == "none")
        self.n3 = _norm(norm, out_ch)
        self.shortcut = (
            nn.Identity()
            if in_ch == out_ch and stride == 1
            else nn.Sequential(Conv2d(in_ch, out_ch, 1, stride=stride, bias=norm == "none"), _norm(norm, out_ch))
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        y = F.relu(self.n1(self.conv1(x)))
        y = F.relu(self.n2(self.conv2(y)))
        y = self.n3(self.conv3(y))
        return F.relu(y + self.shortcut(x))


def _upsample2(x: torch.Tensor) -> torch.Tensor:
    return F.interpolate(x, scale_factor=2.0, mode="bilinear", align_corners=False)


def _pair(in_ch: int, out_ch: int, stride: int, norm: str, mid_ratio: float) -> nn.Sequential:
    """Transporter's stage: a conv block (projected shortcut, optional stride) and an identity block."""
    return nn.Sequential(ResidualBlock(in_ch, out_ch, stride, norm, mid_ratio), ResidualBlock(out_ch, out_ch, 1, norm, mid_ratio))


@ENCODERS.register("transporter-resnet")
class TransporterResNet(nn.Module):
    """Transporter ResNet hourglass on RGB-D: encoder stages, optional bottleneck blocks, decoder.

    ``widths`` are the encoder's channels at strides 1, 2, 4, ... (each stage: a residual conv
    block, strided from the second stage on, and an identity block); ``bottleneck`` adds
    ``n_bottleneck`` identity blocks at the lowest resolution (LOVMM); ``mid_ratio`` is the inner
    width of every residual block relative to its output (at least 16 channels): 1.0 is
    Transporter's own ``[f, f, f]`` blocks, 0.25 a ResNet-50-style bottleneck;
    ``bottleneck_mid_ratio`` that of the bottleneck blocks alone (default: ``mid_ratio``).

    Two decoders:

    * ``decoder_widths=None`` (the default, ``lovmm-lite`` and ``tiny``): the encoder mirrored;
      each level upsamples x2 and then runs a stage to the encoder width of that stride.
    * ``decoder_widths=[...]``: Transporter's order (Ravens ResNet43_8s, CLIPort ResNet45_10s):
      each level runs a stage to its width at the current stride and then upsamples x2, until
      stride 1; further widths are stages at stride 1. Transporter ResNet-43:
      ``widths [64, 128, 256, 512], decoder_widths [256, 128, 64, 16]``; CLIPort's spatial
      stream: ``widths [64, 128, 256, 512, 1024], decoder_widths [512, 256, 128, 64, 32]``
      (CLIPort upsamples once more, to twice the input size, and ends with a 16-channel stage
      there before resizing back; here the streams end at the input size).

    The decoder features are the lowest-resolution map (after the bottleneck blocks) and every
    decoder level's output, coarse to fine.
    """

    kind = "spatial"

    def __init__(
        self,
        in_channels: int = 6,
        widths: tuple[int, ...] = (64, 128, 256, 512),
        bottleneck: bool = True,
        n_bottleneck: int = 2,
        norm: str = "none",
        mid_ratio: float = 0.25,
        decoder_widths: tuple[int, ...] | None = None,
        bottleneck_mid_ratio: float | None = None,
    ) -> None:
        super().__init__()
        widths = tuple(int(w) for w in widths)
        b_mid = mid_ratio if bottleneck_mid_ratio is None else float(bottleneck_mid_ratio)
        if decoder_widths is None and len(widths) != 4:
            raise ValueError(f"transporter-resnet widths are 4 channel counts (strides 1, 2, 4, 8), got {widths}")
        if len(widths) < 2 or min(widths) < 1:
            raise ValueError(f"transporter-resnet widths are 2 or more positive channel counts (strides 1, 2, 4, ...), got {widths}")
        n = len(widths)
        coarsest = 1 << (n - 1)
        self.stem = nn.Sequential(Conv2d(in_channels, widths[0], 3, padding=1), nn.ReLU(inplace=True))
        self.down = nn.ModuleList(
            [_pair(widths[max(i - 1, 0)], widths[i], 1 if i == 0 else 2, norm, mid_ratio) for i in range(n)]
        )
        self.bottleneck = (
            nn.Sequential(*[ResidualBlock(widths[-1], widths[-1], 1, norm, b_mid) for _ in range(n_bottleneck)])
            if bottleneck and n_bottleneck > 0
            else None
        )
        self.upsample_first = decoder_widths is None
        if decoder_widths is None:
            # mirrored: level i upsamples to stride 2^(n-2-i), then a stage to that stride's width
            dec = [widths[n - 2 - i] for i in range(n - 1)]
            ins = [widths[-1], *dec[:-1]]
            self.up = nn.ModuleList([_pair(i, o, 1, norm, mid_ratio) for i, o in zip(ins, dec)])
            strides = [coarsest >> (i + 1) for i in range(n - 1)]
        else:
            dec = [int(w) for w in decoder_widths]
            if not dec or min(dec) < 1:
                raise ValueError(f"transporter-resnet decoder_widths are positive channel counts, got {tuple(decoder_widths)}")
            ins = [widths[-1], *dec[:-1]]
            self.up = nn.ModuleList([_pair(i, o, 1, norm, mid_ratio) for i, o in zip(ins, dec)])
            strides = [max(coarsest >> (i + 1), 1) for i in range(len(dec))]
        self.decoder_channels = (widths[-1], *dec)
        self.decoder_strides = (coarsest, *strides)
        self.input_multiple = coarsest

    def forward(self, x: torch.Tensor) -> list[torch.Tensor]:
        x = self.stem(x)
        for stage in self.down:
            x = stage(x)
        if self.bottleneck is not None:
            x = self.bottleneck(x)
        feats = [x]
        stride = self.decoder_strides[0]
        for stage in self.up:
            if self.upsample_first:
                x = stage(_upsample2(x))
            else:
                x = stage(x)
                if stride > 1:
                    x = _upsample2(x)
                    stride //= 2
            feats.append(x)
        return feats


class UpBlock(nn.Module):
    """Decoder layer: 2x bilinear upsampling, optional skip concatenation, two 3x3 convs."""

    def __init__(self, in_ch: int, skip_ch: int, out_ch: int, upsample: bool = True) -> None:
        super().__init__()
        self.upsample = upsample
        self.conv = nn.Sequential(
            Conv2d(in_ch + skip_ch, out_ch, 3, padding=1),
            nn.ReLU(inplace=True),
            Conv2d(out_ch, out_ch, 3, padding=1),
            nn.ReLU(inplace=True),
        )

    def forward(self, x: torch.Tensor, skip: torch.Tensor | None = None) -> torch.Tensor:
        if self.upsample:
            x = _upsample2(x)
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
        self.reduce = nn.Sequential(Conv2d(trunk_channels[0], widths[0], 1), nn.ReLU(inplace=True))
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


class LingUNetDecoder(nn.Module):
    """CLIPort's semantic decoder over a trunk's pyramid, conditioned after every level.

    Level 0 is a 3x3 convolution of the coarsest trunk map to ``widths[0]`` (CLIPort: 2048 ->
    1024 at stride 32). Each following level at a stride where the trunk has a skip map is a
    U-Net up level: x2 bilinear upsampling, concatenation with the skip, and two 3x3 conv +
    norm + ReLU layers whose inner width is half their input (CLIPort: 1024 + 1024 -> 1024 ->
    512 at stride 16, 512 + 512 -> 512 -> 256, 256 + 256 -> 256 -> 128). The remaining levels
    are Transporter stages (a residual conv block and an identity block, inner width = output)
    followed by x2 upsampling, and stages at stride 1 once it is reached (CLIPort: 64, 32, 16).
    """

    def __init__(
        self, trunk_channels: tuple[int, ...], trunk_strides: tuple[int, ...], widths: tuple[int, ...], norm: str = "batch"
    ) -> None:
        super().__init__()
        widths = tuple(int(w) for w in widths)
        skips = dict(zip(trunk_strides[1:], trunk_channels[1:]))
        coarsest = trunk_strides[0]
        bias = norm == "none"
        self.first = nn.Sequential(Conv2d(trunk_channels[0], widths[0], 3, padding=1, bias=bias), nn.ReLU(inplace=True))
        layers, kinds, strides = [], [], [coarsest]
        stride = coarsest
        for i in range(1, len(widths)):
            prev, out = widths[i - 1], widths[i]
            if stride > 1 and (stride // 2) in skips and "res" not in kinds:
                cat = prev + skips[stride // 2]
                mid = cat // 2
                layers.append(
                    nn.Sequential(
                        Conv2d(cat, mid, 3, padding=1, bias=bias), _norm(norm, mid), nn.ReLU(inplace=True),
                        Conv2d(mid, out, 3, padding=1, bias=bias), _norm(norm, out), nn.ReLU(inplace=True),
                    )
                )
                kinds.append("up")
                stride //= 2
            else:
                layers.append(_pair(prev, out, 1, "none", 1.0))
                kinds.append("res")
                stride = max(stride // 2, 1)
            strides.append(stride)
        if stride != 1:
            raise ValueError(
                f"the lingunet decoder needs {stride.bit_length() - 1} more width(s) to reach stride 1 "
                f"(strides {tuple(strides)}), got {widths}"
            )
        self.layers = nn.ModuleList(layers)
        self.kinds = tuple(kinds)
        self.channels = widths
        self.strides = tuple(strides)

    def forward(self, pyramid: dict[int, torch.Tensor], condition: Condition | None) -> list[torch.Tensor]:
        x = self.first(pyramid[self.strides[0]])
        if condition is not None:
            x = condition(0, x)
        feats = [x]
        for i, (layer, kind) in enumerate(zip(self.layers, self.kinds), start=1):
            if kind == "up":
                x = layer(torch.cat([_upsample2(x), pyramid[self.strides[i]]], dim=1))
            else:
                x = layer(x)
                if self.strides[i] < self.strides[i - 1]:
                    x = _upsample2(x)
            if condition is not None:
                x = condition(i, x)
            feats.append(x)
        return feats


@ENCODERS.register("clip-rn50")
class ClipRN50Encoder(nn.Module):
    """CLIP ResNet-50 image trunk (open_clip) before attention pooling + an upsampling decoder.

    ``pretrained``: ``"openai"`` (local cache), a checkpoint path, or ``None`` (random, logged).
    ``freeze`` keeps the trunk fixed (CLIPort does the same); its BatchNorms stay in eval mode.
    ``decoder``: ``"skip"`` (the default, ``lovmm-lite``): a 1x1 reduction and :class:`UpBlock`
    levels at strides 32, 16, 8, 4, 2, 1 with ``decoder_widths`` (default (256, 128, 64, 32, 16,
    16), 2.7 GFLOP per 320 x 160 forward); ``"lingunet"``: CLIPort's decoder
    (:class:`LingUNetDecoder`, ``decoder_widths`` (1024, 512, 256, 128, 64, 32, 16) at strides 32,
    16, 8, 4, 2, 1, 1, ``decoder_norm`` its BatchNorm).
    """

    kind = "semantic"

    def __init__(
        self,
        pretrained: str | None = "openai",
        freeze: bool = True,
        decoder_widths: tuple[int, ...] | None = None,
        decoder: str = "skip",
        decoder_norm: str = "batch",
    ) -> None:
        super().__init__()
        if decoder not in ("skip", "lingunet"):
            raise ValueError(f"clip-rn50 decoder must be 'skip' or 'lingunet', not {decoder!r}")
        clip = create_open_clip("RN50", pretrained, "encoder 'clip-rn50'", tower="visual")
        self.trunk = clip.visual
        self.trunk.attnpool = nn.Identity()  # features before attention pooling
        self.freeze = freeze
        if freeze:
            self.trunk.requires_grad_(False)
            self.trunk.eval()
        # stem: stride 4, 64 ch; layers 1-4: strides 4, 8, 16, 32 with 256, 512, 1024, 2048 ch
        pyramid = ((2048, 1024, 512, 256), (32, 16, 8, 4))
        if decoder == "skip":
            widths = (256, 128, 64, 32, 16, 16) if decoder_widths is None else tuple(decoder_widths)
            self.decoder = SkipDecoder(*pyramid, widths)
        else:
            widths = (1024, 512, 256, 128, 64, 32, 16) if decoder_widths is None else tuple(decoder_widths)
            self.decoder = LingUNetDecoder(*pyramid, widths, decoder_norm)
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
            return nn.Sequential(Conv2d(i, o, 3, stride=2, padding=1), nn.ReLU(inplace=True))

        self.stem = nn.Sequential(Conv2d(3, w1, 3, padding=1), nn.ReLU(inplace=True))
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
