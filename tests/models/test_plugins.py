"""Every plugin in the model registries builds and runs forward on tiny inputs.

Parametrised over the registries, so a newly registered plugin is tested automatically; a
plugin that needs arguments to be tiny gets them from TINY_ARGS (defaults otherwise).
"""

from __future__ import annotations

import pytest
import torch

from lovmm.registry import CROPS, ENCODERS, FUSIONS, HEADS, TEXT_ENCODERS

TINY_ARGS = {
    "transporter-resnet": {"widths": [8, 8, 16, 16]},
    "small-semantic": {"widths": [8, 8, 16, 16]},
    "clip-rn50": {"pretrained": None, "decoder_widths": [16, 16, 8, 8, 8, 8]},
    "clip-text": {"pretrained": None},
    "hashed-bow": {"dim": 16},
    "transport": {"n_rotations": 4, "crop_size": 8, "feature_dim": 3},
    "se3": {"n_rotations": 4, "crop_size": 8, "window": 3, "hidden": 8},
    "se3-local": {"n_rotations": 4, "size": 5, "widths": [4, 8], "hidden": 8},
}


@pytest.mark.parametrize("name", ENCODERS.names())
def test_encoder_builds_and_forwards(name: str) -> None:
    enc = ENCODERS.build({"name": name, **TINY_ARGS.get(name, {})})
    assert enc.kind in ("spatial", "semantic")
    assert len(enc.decoder_channels) == len(enc.decoder_strides) and enc.decoder_strides[-1] == 1
    h, w = 2 * enc.input_multiple, enc.input_multiple
    if enc.kind == "spatial":
        feats = enc(torch.randn(2, 6, h, w))
    else:
        seen = []

        def condition(level: int, x: torch.Tensor) -> torch.Tensor:
            seen.append(level)
            return x * 2

        feats = enc(torch.rand(2, 3, h, w), condition)
        assert seen == list(range(len(enc.decoder_channels)))
    assert len(feats) == len(enc.decoder_channels)
    for f, c, s in zip(feats, enc.decoder_channels, enc.decoder_strides):
        assert f.shape == (2, c, h // s, w // s)
        assert torch.isfinite(f).all()
    feats[-1].mean().backward()  # differentiable end to end (a frozen trunk simply gets no grad)


@pytest.mark.parametrize("name", TEXT_ENCODERS.names())
def test_text_encoder_builds_and_embeds(name: str) -> None:
    enc = TEXT_ENCODERS.build({"name": name, **TINY_ARGS.get(name, {})})
    texts = ["pack all the red blocks to the brown box", "stack the green cups", "pack all the red blocks to the brown box"]
    emb = enc(texts)
    assert emb.shape == (3, enc.dim)
    assert torch.isfinite(emb).all()
    if enc.dim:
        assert torch.allclose(emb[0], emb[2])  # deterministic, cached
        assert not torch.allclose(emb[0], emb[1])  # different sentences differ
    assert not any(p.requires_grad for p in enc.parameters())  # frozen


@pytest.mark.parametrize("name", FUSIONS.names())
def test_fusion_builds_and_forwards(name: str) -> None:
    fusion = FUSIONS.build(name, channels=5, context_channels=7)
    x = torch.randn(2, 5, 8, 4)
    ctx = torch.randn(2, 7) if fusion.context == "vector" else torch.randn(2, 7, 4, 2)
    y = fusion(x, ctx)
    assert y.shape == x.shape and torch.isfinite(y).all()
    y.sum().backward()


@pytest.mark.parametrize("name", CROPS.names())
def test_crop_builds_and_crops(name: str) -> None:
    crop = CROPS.build(name)
    image = torch.rand(2, 4, 32, 16)
    lang = torch.randn(2, 3)
    pick = torch.tensor([[5, 5], [30, 0]])
    conv = torch.nn.Conv2d(4, 6, 3, padding=1)

    def query_fn(img: torch.Tensor, emb: torch.Tensor) -> torch.Tensor:
        assert emb.shape[0] == img.shape[0]
        return conv(img)

    out = crop(query_fn, image, lang, pick, 4, 8)
    assert out.shape == (2, 4, 6, 8, 8)
    assert torch.isfinite(out).all()


@pytest.mark.parametrize("name", HEADS.names())
def test_head_builds_and_forwards(name: str) -> None:
    head = HEADS.build({"name": name, **TINY_ARGS.get(name, {})}, in_channels=6)
    feats = torch.randn(2, 6, 16, 8, requires_grad=True)
    if head.role == "pick":
        logits = head(feats)
        assert logits.shape == (2, 16, 8)
        loss = head.loss(logits, torch.tensor([[0, 0], [15, 7]]))
    elif head.role == "place":
        k, c = head.n_rotations, head.crop_size
        q = torch.randn(2, k, head.feature_dim, c, c)
        key = head.project_key(feats)
        logits = head(q, key)
        assert logits.shape == (2, k, 16, 8)
        loss = head.loss(logits, torch.tensor([[0, 0], [15, 7]]), torch.tensor([0, k - 1]))
    elif head.role == "se3" and getattr(head, "reads", "features") == "image":
        k = head.n_rotations
        image = torch.rand(2, 4, 16, 8, requires_grad=True)
        pred = head(image, torch.tensor([[0, 0], [15, 7]]), torch.tensor([0, k - 1]))
        assert pred.shape == (2, len(head.dofs))
        loss = sum(head.loss(pred, torch.zeros(2, len(head.dofs))).values())
        loss.backward()
        assert image.grad is not None and torch.isfinite(image.grad).all()
        return
    elif head.role == "se3":
        k, c = head.n_rotations, head.crop_size
        q = torch.randn(2, k, head.channels, c, c)
        pred = head(q, head.project_key(feats), torch.tensor([[0, 0], [15, 7]]), torch.tensor([0, k - 1]))
        assert pred.shape == (2, len(head.dofs))
        loss = sum(head.loss(pred, torch.zeros(2, len(head.dofs))).values())
    else:
        pytest.fail(f"head '{name}' has unknown role {head.role!r}")
    assert torch.isfinite(loss)
    loss.backward()
    assert feats.grad is not None and torch.isfinite(feats.grad).all()
