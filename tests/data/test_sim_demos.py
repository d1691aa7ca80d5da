"""DemoDataModule on real oracle demos of the simulator: files, on the fly, and `lovmm fit` on two tasks."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest
import torch
import yaml

from lovmm import geometry as g
from lovmm.data.datasets import DemoDataModule, DemoDataset, OnTheFlyDemoDataset, read_index

sim_demos = pytest.importorskip("lovmm.sim.demos")
make = pytest.importorskip("lovmm.demos.make")

ROOT = Path(__file__).resolve().parents[2]
TASKS = ["sofa-pack-boxes", "carpet-bed-put-block-in-bowl"]


@pytest.fixture(scope="module")
def demo_root(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("demos")
    for task in TASKS:
        make.make_demos(task, "train", 2, root, progress=False)
        make.make_demos(task, "val", 1, root, progress=False)
    return root


def check_sample(s: dict) -> None:
    assert s["pick_img"].shape == (4, *g.IMAGE_SHAPE) and s["place_img"].dtype == np.float32
    assert 0 <= s["pick_img"][:3].min() and s["pick_img"][:3].max() <= 1
    for key in ("pick_px", "place_px"):
        assert g.in_image(tuple(int(v) for v in s[key])), (key, s[key])
    assert 0 <= float(s["place_yaw"]) < 2 * np.pi
    assert s["task"] in TASKS and s["lang"]


def test_real_demo_folders_give_one_sample_per_step(demo_root):
    ds = DemoDataset(demo_root, TASKS)
    index_steps = [
        sum(ep["n_steps"] for ep in read_index(demo_root, t, "train")["episodes"])
        for t in TASKS
    ]
    assert ds.samples_per_task() == index_steps
    for i in range(len(ds)):
        check_sample(ds[i])


def test_on_the_fly_with_the_real_oracle():
    ds = OnTheFlyDemoDataset(["sofa-pack-boxes"], "train", episodes_per_epoch=1)
    samples = list(ds)
    assert samples, "the oracle episode of train seed 0 failed"
    for s in samples:
        check_sample(s)
    steps, meta = sim_demos.generate_episode("sofa-pack-boxes", "train", sim_demos.split_seed("train", 0))
    assert len(samples) == len(steps) and samples[0]["lang"] == steps[0].lang


@pytest.mark.parametrize("model_shape", [[], ["--model.image_shape=[320, 160]"]], ids=["64x32", "320x160"])
def test_lovmm_fit_on_demos_of_two_tasks_trains_and_validates(demo_root, tmp_path, model_shape):
    """The tiny config trains at its 64 x 32 on the 320 x 160 demos directly (the data config follows the model)."""
    from lovmm.cli import main

    rc = main(
        [
            "fit", "--config", str(ROOT / "configs/tiny.yaml"),
            "--config", str(ROOT / "configs/data/demos_two_tasks.yaml"),
            *model_shape,
            f"--data.init_args.root={demo_root}", "--data.init_args.tasks=[" + ",".join(TASKS) + "]",
            "--data.init_args.batch_size=2", "--data.init_args.sampling=task-balanced",
            "--trainer.max_steps=2", "--trainer.val_check_interval=2", "--trainer.limit_val_batches=2", "--trainer.log_every_n_steps=1",
            f"--trainer.default_root_dir={tmp_path}",
            "--trainer.enable_progress_bar=false", "--trainer.enable_model_summary=false",
        ]
    )
    assert rc == 0
    metrics = next(tmp_path.rglob("metrics.csv"))
    rows = list(csv.DictReader(metrics.open()))
    assert any(r.get("val/loss") for r in rows) and any(r.get("train/loss_step") for r in rows)
    last = next(tmp_path.rglob("last.ckpt"), None)
    assert last is not None
    shape = [320, 160] if model_shape else [64, 32]
    assert list(torch.load(last, weights_only=True)["hyper_parameters"]["image_shape"]) == shape
    saved = yaml.safe_load((last.parents[1] / "config.yaml").read_text())
    assert saved["data"]["init_args"]["image_shape"] == shape and saved["model"]["image_shape"] == shape


def test_datamodule_over_real_demos_balances_tasks(demo_root):
    dm = DemoDataModule(root=str(demo_root), tasks=TASKS, sampling="task-balanced", samples_per_epoch=200, batch_size=50)
    dm.setup("fit")
    tasks = [t for b in dm.train_dataloader() for t in b["task"]]
    share = tasks.count(TASKS[0]) / len(tasks)
    assert 0.4 < share < 0.6
