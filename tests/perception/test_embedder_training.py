"""Training the pixel embedder: a few steps learn, `lovmm fit` writes a checkpoint the map embedder reads."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import torch

from lovmm.perception.data import FrameDataset, render_frames

CONFIG = Path(__file__).resolve().parents[2] / "configs" / "perception" / "lseg_tiny.yaml"


def test_a_few_steps_on_a_tiny_frame_set_lower_the_loss():
    from lovmm.perception.module import PixelEmbedderModule

    torch.manual_seed(0)
    frames = render_frames(["bedroom-sofa-pack-boxes"], seeds=[0], frames_per_episode=4, recolor=0.0)
    x, y = zip(*(FrameDataset(frames)[i] for i in range(len(frames))))
    batch = torch.stack(x), torch.stack(y)
    module = PixelEmbedderModule(widths=(8, 16, 16, 16), lr=1e-2)
    opt = torch.optim.Adam(module.net.parameters(), lr=1e-2)
    losses = []
    for _ in range(25):
        loss, _, _ = module._loss(batch)
        opt.zero_grad()
        loss.backward()
        opt.step()
        losses.append(loss.item())
    assert losses[-1] < 0.6 * losses[0]


def test_lovmm_fit_trains_it_and_the_checkpoint_builds_a_map(tmp_path, capsys):
    from lovmm.cli import main
    from lovmm.mapping import QueryError, build_map, build_test_room, localize
    from lovmm.mapping.camera import PinholeCamera, coverage_poses

    tiny = tmp_path / "tiny.yaml"
    tiny.write_text(
        "model: {init_args: {widths: [8, 16, 16, 16]}}\n"
        "data: {init_args: {tasks: [bedroom-sofa-pack-boxes], train_seeds: 1, val_seeds: 1, frames_per_episode: 2,"
        " batch_size: 2, extra_furniture: 1}}\n"
        "trainer: {max_steps: 2, val_check_interval: 1, limit_val_batches: 1, log_every_n_steps: 1}\n"
    )
    root = tmp_path / "runs"
    rc = main(["fit", "--config", str(CONFIG), "--config", str(tiny), f"--trainer.default_root_dir={root}"])
    assert rc == 0
    (ckpt,) = root.glob("*/version_0/checkpoints/last.ckpt")
    out = tmp_path / "mine.safetensors"
    capsys.readouterr()
    assert main(["map", "export-embedder", str(ckpt), "--out", str(out)]) == 0
    info = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert info["steps"] == 2 and "tasks A (bedroom-a)" in info["trained_on"]
    room = build_test_room()
    try:
        import pybullet as p

        poses = list(coverage_poses([[1.0, 1.5]], n_yaws=2))
        for weights in (ckpt, out):
            grid = build_map(room, embedder={"name": "lseg-tiny", "weights": str(weights)}, camera_poses=poses,
                             camera=PinholeCamera(80, 60), cell_size=0.1)
            assert grid.meta["embedder"]["name"] == "lseg-tiny" and grid.meta["embedder_info"]["oracle"] is False
            assert len(grid.observed) > 50 and grid.dim == 32
        grid.meta["embedder_info"]["sha256"] = "0" * 16  # as if the weights file had changed since
        with pytest.raises(QueryError, match="rebuild the map"):
            localize(grid, "sofa")
    finally:
        p.disconnect(room.client)
