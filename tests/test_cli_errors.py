"""Bad input to `lovmm fit|validate`: one clear error line on stderr, exit status 2, no traceback."""

from __future__ import annotations

import logging
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from lovmm.cli import main as lovmm_main

ROOT = Path(__file__).resolve().parents[1]
TINY = str(ROOT / "configs" / "tiny.yaml")


def _point_log_handlers_at_current_stderr() -> None:
    # Lightning adds a StreamHandler bound to the sys.stderr of import time; under pytest that is
    # an earlier test's (closed) capture stream, which would print "--- Logging error ---".
    for name in ("lightning.pytorch", "lightning.fabric", "lightning"):
        for h in logging.getLogger(name).handlers:
            if isinstance(h, logging.StreamHandler) and not isinstance(h, logging.FileHandler):
                h.stream = sys.stderr  # not setStream: it flushes the closed old stream


def run_err(args: list[str], capsys) -> str:
    _point_log_handlers_at_current_stderr()
    rc = lovmm_main(args)
    err = capsys.readouterr().err
    assert rc == 2, err
    lines = [line for line in err.splitlines() if line.strip() and "Warning" not in line]
    errors = [line for line in lines if line.startswith(f"lovmm {args[0]}: error: ")]
    assert len(errors) == 1, err
    assert "Traceback" not in err
    return errors[0]


def test_unknown_config_key_on_the_command_line(capsys):
    line = run_err(["fit", "--config", TINY, "--model.n_rotatoins=8"], capsys)
    assert "n_rotatoins" in line


def test_unknown_config_key_in_a_file(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("model:\n  n_rotatoins: 8\n")
    line = run_err(["fit", "--config", TINY, "--config", str(bad)], capsys)
    assert "n_rotatoins" in line


def test_unknown_data_argument(tmp_path, capsys):
    line = run_err(["fit", "--config", TINY, "--data.init_args.n_trian=3"], capsys)
    assert "n_trian" in line


def test_unknown_plugin_name(capsys, tmp_path):
    line = run_err(["fit", "--config", TINY, "--model.stream.spatial.name=no-such-encoder", "--trainer.fast_dev_run=true",
                    f"--trainer.default_root_dir={tmp_path}"], capsys)
    assert "unknown encoder 'no-such-encoder'" in line and "transporter-resnet" in line


def test_unknown_augmentation(capsys, tmp_path):
    line = run_err(["fit", "--config", TINY, "--data.init_args.augmentations=[se2, sparkle]", "--trainer.fast_dev_run=true",
                    f"--trainer.default_root_dir={tmp_path}"], capsys)
    assert "unknown augmentation 'sparkle'" in line


def test_missing_config_file(capsys):
    line = run_err(["fit", "--config", "configs/nope.yaml"], capsys)
    assert "configs/nope.yaml does not exist" in line


def test_missing_demo_folder(tmp_path, capsys):
    line = run_err(
        [
            "fit", "--config", TINY,
            "--data.class_path=lovmm.data.datasets.DemoDataModule",
            f"--data.init_args.root={tmp_path}", "--data.init_args.tasks=[carpet-bed-put-block-in-bowl]",
            "--trainer.fast_dev_run=true", f"--trainer.default_root_dir={tmp_path}",
        ],
        capsys,
    )
    assert "index.json does not exist" in line and "lovmm demos" in line


@pytest.fixture(scope="module")
def tiny_checkpoint(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("ckpt")
    rc = lovmm_main(
        [
            "fit", "--config", TINY, "--trainer.max_steps=1", "--trainer.limit_val_batches=1",
            "--trainer.val_check_interval=1", f"--trainer.default_root_dir={out}",
            "--data.init_args.n_train=4", "--data.init_args.n_val=2", "--data.init_args.batch_size=2",
            "--trainer.enable_progress_bar=false", "--trainer.enable_model_summary=false",
        ]
    )
    assert rc == 0
    return next(out.rglob("last.ckpt"))


def test_checkpoint_of_another_architecture_via_config(tiny_checkpoint, capsys):
    line = run_err(
        ["validate", "--config", TINY, "--config", str(ROOT / "configs/ablations/no_bottleneck.yaml"),
         "--ckpt_path", str(tiny_checkpoint)],
        capsys,
    )
    assert "another architecture" in line and "bottleneck" in line


def test_checkpoint_of_another_architecture_by_weights(tiny_checkpoint, tmp_path, capsys):
    # a checkpoint without hyper-parameters can only be judged by its weights
    import torch

    ckpt = torch.load(tiny_checkpoint, weights_only=True)
    ckpt.pop("hyper_parameters", None)
    bare = tmp_path / "bare.ckpt"
    torch.save(ckpt, bare)
    line = run_err(
        ["validate", "--config", TINY, "--config", str(ROOT / "configs/ablations/3dof.yaml"), "--ckpt_path", str(bare),
         "--trainer.limit_val_batches=1", f"--trainer.default_root_dir={tmp_path}"],
        capsys,
    )
    assert "another architecture" in line


def test_missing_checkpoint(capsys):
    line = run_err(["validate", "--config", TINY, "--ckpt_path", "runs/none/last.ckpt"], capsys)
    assert "runs/none/last.ckpt does not exist" in line


def test_the_installed_command_prints_one_line(tmp_path):
    exe = shutil.which("lovmm")
    cmd = [exe] if exe else [sys.executable, "-m", "lovmm.cli"]
    proc = subprocess.run(
        cmd + ["fit", "--config", TINY, "--model.no_such_key=1"], capture_output=True, text=True, timeout=300, cwd=tmp_path
    )
    assert proc.returncode == 2
    errors = [line for line in proc.stderr.splitlines() if line.startswith("lovmm fit: error:")]
    assert len(errors) == 1 and "no_such_key" in errors[0] and "Traceback" not in proc.stderr


def test_data_of_another_image_size_than_the_model(tmp_path, capsys):
    line = run_err(
        ["fit", "--config", TINY, "--data.init_args.image_size=[96, 48]", "--trainer.fast_dev_run=true",
         f"--trainer.default_root_dir={tmp_path}"],
        capsys,
    )
    assert "image_shape" in line and "(96, 48)" in line
