"""The example plugin package in plugins/: installed, discovered through its entry point, usable."""

from __future__ import annotations

from importlib import metadata

import pytest
import torch

from lovmm.registry import ENCODERS, ENTRY_POINT_GROUP


def test_the_package_is_installed_with_its_entry_point():
    eps = {ep.name: ep.value for ep in metadata.entry_points(group=ENTRY_POINT_GROUP)}
    assert eps.get("timm") == "lovmm_timm_plugins", (
        "the example plugin package is not installed; run `pip install -e ./plugins`"
    )
    assert metadata.distribution("lovmm-timm-plugins").version


def test_the_registry_lists_the_plugin_encoder():
    assert "timm-spatial" in ENCODERS.names()
    assert ENCODERS.get("timm-spatial").__module__ == "lovmm_timm_plugins"


@pytest.mark.parametrize("depth", [3, 5])
def test_timm_spatial_follows_the_stream_interface(depth):
    enc = ENCODERS.build({"name": "timm-spatial", "depth": depth, "decoder_width": 32})
    assert enc.kind == "spatial" and enc.decoder_strides[-1] == 1
    x = torch.randn(2, 6, 64, 32)
    feats = enc(x)
    assert len(feats) == len(enc.decoder_channels)
    for f, ch, s in zip(feats, enc.decoder_channels, enc.decoder_strides):
        assert f.shape == (2, ch, 64 // s, 32 // s)
    feats[-1].mean().backward()
    assert all(p.grad is not None for p in enc.parameters() if p.requires_grad)


def test_bad_backbone_fails_with_one_clear_line():
    with pytest.raises(ValueError, match="timm-spatial cannot build backbone 'no-such-net'"):
        ENCODERS.build({"name": "timm-spatial", "backbone": "no-such-net"})


def test_plugin_discovery_does_not_import_torch_or_timm():
    """Entry points load on every first lookup, so discovering the plugin must stay cheap."""
    import subprocess
    import sys

    code = (
        "import sys; from lovmm.registry import PLANNERS; PLANNERS.names(); "
        "import lovmm.registry as r; assert r._ENTRY_POINTS_LOADED; "
        "print('timm' in sys.modules, 'torch' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.split() == ["False", "False"]
