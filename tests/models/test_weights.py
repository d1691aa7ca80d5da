"""Pretrained weights: checkpoint paths load real values, missing weights fail with one line."""

from __future__ import annotations

import logging

import open_clip
import pytest
import torch

from lovmm.models.weights import PretrainedWeightsError
from lovmm.registry import ENCODERS, TEXT_ENCODERS


@pytest.fixture(scope="module")
def clip_checkpoints(tmp_path_factory):
    """A randomly initialised open_clip RN50 as safetensors, and its image tower as a torch state dict."""
    from safetensors.torch import save_file

    torch.manual_seed(123)
    model = open_clip.create_model("RN50", pretrained=None)
    sd = {k: v.contiguous() for k, v in model.state_dict().items()}
    d = tmp_path_factory.mktemp("clip")
    save_file(sd, str(d / "rn50.safetensors"))
    torch.save({k[len("visual."):]: v for k, v in sd.items() if k.startswith("visual.")}, d / "rn50_visual.pt")
    return d, sd


@pytest.mark.parametrize("fname", ["rn50.safetensors", "rn50_visual.pt"])
def test_image_trunk_loads_checkpoint_path(clip_checkpoints, fname: str) -> None:
    d, sd = clip_checkpoints
    enc = ENCODERS.build({"name": "clip-rn50", "pretrained": str(d / fname)})
    own = enc.trunk.state_dict()
    for k in ("conv1.weight", "layer4.2.conv3.weight", "bn1.running_mean"):
        assert torch.equal(own[k], sd["visual." + k])


def test_text_tower_loads_checkpoint_path(clip_checkpoints) -> None:
    d, sd = clip_checkpoints
    enc = TEXT_ENCODERS.build({"name": "clip-text", "pretrained": str(d / "rn50.safetensors")})
    assert torch.equal(enc.clip.token_embedding.weight, sd["token_embedding.weight"])
    with pytest.raises(PretrainedWeightsError, match="text-tower"):
        TEXT_ENCODERS.build({"name": "clip-text", "pretrained": str(d / "rn50_visual.pt")})


def test_missing_or_foreign_checkpoint_fails_with_one_line(tmp_path) -> None:
    with pytest.raises(PretrainedWeightsError) as exc:
        ENCODERS.build({"name": "clip-rn50", "pretrained": str(tmp_path / "nope.pt")})
    assert "does not exist" in str(exc.value) and "pretrained: null" in str(exc.value) and "\n" not in str(exc.value)
    torch.save({"weight": torch.zeros(3)}, tmp_path / "other.pt")
    with pytest.raises(PretrainedWeightsError, match="missing key"):
        ENCODERS.build({"name": "clip-rn50", "pretrained": str(tmp_path / "other.pt")})
    with pytest.raises(PretrainedWeightsError, match="unknown pretrained"):
        ENCODERS.build({"name": "clip-rn50", "pretrained": "laion9000"})


def test_openai_weights_absent_from_cache_fail_clearly(monkeypatch, tmp_path) -> None:
    # an empty cache stands for a machine without the weights (no download is attempted)
    monkeypatch.setenv("HF_HOME", str(tmp_path / "hf"))
    monkeypatch.setenv("HF_HUB_CACHE", str(tmp_path / "hf" / "hub"))
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    for name, registry in (("clip-rn50", ENCODERS), ("clip-text", TEXT_ENCODERS)):
        with pytest.raises(PretrainedWeightsError) as exc:
            registry.build({"name": name, "pretrained": "openai"})
        msg = str(exc.value)
        assert "not in the local cache" in msg and "pretrained: null" in msg and "\n" not in msg


def test_random_init_only_on_request_and_logged(caplog) -> None:
    with caplog.at_level(logging.WARNING, logger="lovmm.models.weights"):
        ENCODERS.build({"name": "clip-rn50", "pretrained": None})
    assert any("RANDOMLY INITIALISED" in r.getMessage() for r in caplog.records)


def test_openai_weights_load_from_a_populated_cache(monkeypatch, tmp_path, clip_checkpoints) -> None:
    """The 'openai' tag reads open_clip's file from the HF cache layout (here: test weights)."""
    import shutil

    d, sd = clip_checkpoints
    hub = tmp_path / "hub"
    repo = hub / "models--timm--resnet50_clip.openai"
    snap = repo / "snapshots" / "0123abcd"
    snap.mkdir(parents=True)
    (repo / "refs").mkdir()
    (repo / "refs" / "main").write_text("0123abcd")
    shutil.copy(d / "rn50.safetensors", snap / "open_clip_model.safetensors")
    monkeypatch.setenv("HF_HUB_CACHE", str(hub))
    enc = ENCODERS.build({"name": "clip-rn50", "pretrained": "openai"})
    assert torch.equal(enc.trunk.state_dict()["layer1.0.conv1.weight"], sd["visual.layer1.0.conv1.weight"])
    txt = TEXT_ENCODERS.build({"name": "clip-text", "pretrained": "openai"})
    assert torch.equal(txt.clip.positional_embedding, sd["positional_embedding"])
