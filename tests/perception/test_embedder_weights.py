"""Pixel-embedder weights: the shipped safetensors file, round trips, and one-line errors for bad files."""

from __future__ import annotations

import numpy as np
import pybullet as p
import pytest
import torch

from lovmm.perception.model import PixelEmbedderNet
from lovmm.perception.weights import EmbedderWeightsError, load_weights, save_weights, shipped_weights


def test_the_shipped_weights_load_and_say_how_they_were_made():
    if not shipped_weights().is_file():  # the trained lseg-tiny weights are not in the repository yet (issue 11)
        pytest.xfail("lseg-tiny weights not shipped yet: src/lovmm/perception/weights/lseg_tiny.safetensors")
    net, info = load_weights()
    assert info["path"] == str(shipped_weights()) and shipped_weights().stat().st_size < 5_000_000
    assert info["text_encoder"] == "minilm" and "bedroom-a, living-room-a" in info["trained_on"]
    assert info["command"].startswith("lovmm fit --config configs/perception/lseg_tiny.yaml")
    assert {"sofa", "bed", "rug"} <= set(info["trained_labels"])
    assert not net.training and net.text_basis.shape == (384, info["dim"])


def test_save_then_load_is_exact(tmp_path):
    if not shipped_weights().is_file():  # the trained lseg-tiny weights are not in the repository yet (issue 11)
        pytest.xfail("lseg-tiny weights not shipped yet: src/lovmm/perception/weights/lseg_tiny.safetensors")
    net = PixelEmbedderNet(6, (4, 8, 8, 8))
    path = save_weights(net, tmp_path / "w.safetensors", {"text_encoder": "minilm", "note": "test"})
    back, info = load_weights(path)
    assert info["note"] == "test" and info["dim"] == 6
    for (k, a), (_, b) in zip(net.state_dict().items(), back.state_dict().items()):
        torch.testing.assert_close(a, b, msg=k)


@pytest.mark.parametrize("content,match", [
    (b"\x00" * 64, "cannot read pixel-embedder weights"),
    (b"not a checkpoint", "cannot read checkpoint"),
])
def test_a_corrupt_file_is_one_error_line(tmp_path, capsys, content, match):
    from lovmm.cli import main

    suffix = ".ckpt" if "checkpoint" in match else ".safetensors"
    bad = tmp_path / f"bad{suffix}"
    bad.write_bytes(content)
    with pytest.raises(EmbedderWeightsError, match=match):
        load_weights(bad)
    assert main(["map", "build", "--scene", "test-room", "--embedder", f"lseg-tiny:{bad}", "--out",
                 str(tmp_path / "m.npz")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("lovmm map: error:") and match in err[0]
    assert not (tmp_path / "m.npz").exists()


def test_a_safetensors_file_of_something_else_is_refused(tmp_path):
    from safetensors.torch import save_file

    other = tmp_path / "other.safetensors"
    save_file({"w": torch.zeros(2)}, str(other))
    with pytest.raises(EmbedderWeightsError, match="without lovmm pixel-embedder metadata"):
        load_weights(other)
    with pytest.raises(EmbedderWeightsError, match="do not exist"):
        load_weights(tmp_path / "none.safetensors")


def test_the_shipped_weights_localise_a_seen_scene_workspace():
    if not shipped_weights().is_file():  # the trained lseg-tiny weights are not in the repository yet (issue 11)
        pytest.xfail("lseg-tiny weights not shipped yet: src/lovmm/perception/weights/lseg_tiny.safetensors")
    from lovmm.mapping import build_map, localize
    from lovmm.registry import SCENES

    client = p.connect(p.DIRECT)
    try:
        layout = SCENES.build("bedroom-a").load(client)
        grid = build_map(layout, embedder="lseg-tiny", scene_name="bedroom-a")
    finally:
        p.disconnect(client)
    assert grid.meta["embedder_info"]["oracle"] is False
    q = localize(grid, "the sofa in the bedroom")
    assert layout.workspaces["bedroom sofa"].observed_from(q.standing_xy_yaw), q.standing_xy_yaw
    assert np.isfinite(q.score)
