"""The encoders at Transporter's and CLIPort's structure (at small widths): levels, strides, lateral pairing."""

from __future__ import annotations

import pytest
import torch

from lovmm.models.encoders import ClipRN50Encoder, LingUNetDecoder, TransporterResNet
from lovmm.models.streams import Stream, lateral_levels


def test_transporter_order_decoder_levels_and_shapes():
    # ResNet-43's structure at an eighth of its widths: encoder strides 1..8, decoder 4 levels
    enc = TransporterResNet(widths=(8, 16, 32, 64), decoder_widths=(32, 16, 8, 2), mid_ratio=1.0, bottleneck=False)
    assert enc.decoder_channels == (64, 32, 16, 8, 2) and enc.decoder_strides == (8, 4, 2, 1, 1)
    assert enc.input_multiple == 8
    feats = enc(torch.randn(1, 6, 32, 16))
    assert [tuple(f.shape[1:]) for f in feats] == [(64, 4, 2), (32, 8, 4), (16, 16, 8), (8, 32, 16), (2, 32, 16)]
    # every block of Transporter's [f, f, f] kind: inner width = output width
    block = enc.down[3][0]
    assert block.conv1.out_channels == block.conv2.out_channels == block.conv3.out_channels == 64
    # CLIPort's spatial stream: one level more, to stride 16
    clip_like = TransporterResNet(widths=(4, 8, 16, 32, 64), decoder_widths=(32, 16, 8, 4, 2), mid_ratio=1.0)
    assert clip_like.decoder_strides == (16, 8, 4, 2, 1, 1) and clip_like.input_multiple == 16
    with pytest.raises(ValueError, match="4 channel counts"):
        TransporterResNet(widths=(8, 16, 32))  # the mirrored decoder stays the 4-level one


def test_lingunet_decoder_is_cliports_structure():
    dec = LingUNetDecoder((64, 32, 16, 8), (32, 16, 8, 4), (32, 16, 8, 4, 4, 2, 2))
    assert dec.strides == (32, 16, 8, 4, 2, 1, 1) and dec.kinds == ("up", "up", "up", "res", "res", "res")
    first = dec.first[0]
    assert (first.in_channels, first.out_channels, first.kernel_size) == (64, 32, (3, 3))
    up1 = dec.layers[0]  # upsample, concatenate the stride-16 skip, 3x3 convs with half the input inside
    assert (up1[0].in_channels, up1[0].out_channels, up1[3].out_channels) == (32 + 32, 32, 16)
    pyramid = {32: torch.randn(1, 64, 2, 1), 16: torch.randn(1, 32, 4, 2), 8: torch.randn(1, 16, 8, 4), 4: torch.randn(1, 8, 16, 8)}
    feats = dec(pyramid, None)
    assert [tuple(f.shape[1:]) for f in feats] == [(32, 2, 1), (16, 4, 2), (8, 8, 4), (4, 16, 8), (4, 32, 16),
                                                   (2, 64, 32), (2, 64, 32)]
    with pytest.raises(ValueError, match="needs 1 more width"):
        LingUNetDecoder((64, 32, 16, 8), (32, 16, 8, 4), (32, 16, 8, 4, 4))


def test_same_stride_lateral_pairing_is_cliports():
    sem = (32, 16, 8, 4, 2, 1, 1)
    sp = (16, 8, 4, 2, 1, 1)
    assert lateral_levels(sem, sp, "same-stride") == [None, 0, 1, 2, 3, 4, 5]
    assert lateral_levels(sem, sp, "nearest")[:2] == [0, 0]  # the default fuses every level (resized)
    with pytest.raises(ValueError, match="pairs no level"):
        lateral_levels((8, 4), (16, 2), "same-stride")


def test_clip_lingunet_stream_trains_end_to_end():
    spatial = {"name": "transporter-resnet", "widths": [4, 8, 8, 16, 16], "decoder_widths": [8, 8, 4, 4, 4], "mid_ratio": 1.0}
    semantic = {"name": "clip-rn50", "pretrained": None, "decoder": "lingunet", "decoder_widths": [16, 8, 8, 8, 4, 4, 4]}
    stream = Stream({"spatial": spatial, "semantic": semantic, "text": None, "lateral": "same-stride"}, lang_dim=6)
    assert isinstance(stream.semantic, ClipRN50Encoder) and stream.lateral_levels == [None, 0, 1, 2, 3, 4, 5]
    assert type(stream.lateral_fusions[0]).__name__ == "Identity"
    out = stream(torch.rand(1, 4, 64, 32), torch.randn(1, 6))
    assert out.shape == (1, 4, 64, 32) and torch.isfinite(out).all()
    out.mean().backward()
    assert stream.semantic.decoder.first[0].weight.grad is not None
    assert all(p.grad is None for p in stream.semantic.trunk.parameters())  # frozen trunk
    with pytest.raises(ValueError, match="stream lateral must be one of"):
        Stream({"spatial": spatial, "lateral": "all"}, lang_dim=0)
