"""`lovmm fit|validate|test|predict` through the real entry point, on the tiny config."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest
import torch
import yaml

from lovmm.cli import main as lovmm_main

ROOT = Path(__file__).resolve().parents[1]
TINY = str(ROOT / "configs" / "tiny.yaml")
QUICK = ["--trainer.enable_progress_bar=false", "--trainer.enable_model_summary=false"]


def short_fit(tmp_path: Path, *extra: str) -> Path:
    """Two training steps with a validation at the end; returns the run folder."""
    rc = lovmm_main(
        [
            "fit", "--config", TINY,
            "--trainer.max_steps=2", "--trainer.val_check_interval=2", "--trainer.limit_val_batches=1", "--trainer.log_every_n_steps=1",
            f"--trainer.default_root_dir={tmp_path}",
            "--data.init_args.n_train=16", "--data.init_args.n_val=4", "--data.init_args.batch_size=2",
            *QUICK, *extra,
        ]
    )
    assert rc == 0
    runs = sorted((tmp_path / "tiny").glob("version_*"))
    assert runs, f"no run folder under {tmp_path}"
    return runs[-1]


def test_fast_dev_run_of_the_tiny_config(tmp_path):
    # fast_dev_run replaces the logger; its checkpoint still goes under default_root_dir
    assert lovmm_main(["fit", "--config", TINY, "--trainer.fast_dev_run=true", f"--trainer.default_root_dir={tmp_path}", *QUICK]) == 0
    assert (tmp_path / "checkpoints" / "last.ckpt").is_file()


def test_fit_saves_config_metrics_best_and_last_checkpoints(tmp_path):
    from lovmm.models.checkpoints import checkpoint_identity

    run = short_fit(tmp_path, "--method=cliport")
    saved = yaml.safe_load((run / "config.yaml").read_text())
    assert saved["model"]["n_rotations"] == 8 and saved["trainer"]["max_steps"] == 2 and saved["method"] == "cliport"
    # every checkpoint says which method it is and the resolved config that made it
    identity = checkpoint_identity(run / "checkpoints" / "last.ckpt")
    assert identity["method"] == "cliport" and yaml.safe_load(identity["config"])["trainer"]["max_steps"] == 2
    ckpts = sorted(p.name for p in (run / "checkpoints").glob("*.ckpt"))
    assert "last.ckpt" in ckpts and any(n.startswith("best-") for n in ckpts)
    rows = list(csv.DictReader((run / "metrics.csv").open()))
    logged = {k for row in rows for k, v in row.items() if v}
    assert {"val/loss", "val/pick_px_err", "val/place_px_err", "train/loss_pick_step"} <= logged

    # resume from last.ckpt: training continues to the new max_steps
    last = run / "checkpoints" / "last.ckpt"
    rc = lovmm_main(
        [
            "fit", "--config", TINY, "--ckpt_path", str(last),
            "--trainer.max_steps=3", "--trainer.val_check_interval=1", "--trainer.limit_val_batches=1",
            f"--trainer.default_root_dir={tmp_path}",
            "--data.init_args.n_train=16", "--data.init_args.n_val=4", "--data.init_args.batch_size=2", *QUICK,
        ]
    )
    assert rc == 0
    import torch

    resumed = sorted((tmp_path / "tiny").glob("version_*"))[-1] / "checkpoints" / "last.ckpt"
    assert torch.load(resumed, weights_only=True)["global_step"] == 3

    # validate and test the checkpoint; with no model settings its own hyper-parameters are used
    data = ["--config", str(ROOT / "configs" / "tiny.yaml"), f"--trainer.default_root_dir={tmp_path / 'eval'}"]
    assert lovmm_main(["validate", *data, "--ckpt_path", str(last), "--trainer.limit_val_batches=1", *QUICK]) == 0
    assert lovmm_main(["test", *data, "--ckpt_path", str(last), "--trainer.limit_test_batches=1", *QUICK]) == 0
    assert lovmm_main(["predict", *data, "--ckpt_path", str(last), "--trainer.limit_predict_batches=1", *QUICK]) == 0


def test_print_config_shows_the_merged_config(capsys):
    rc = lovmm_main(["fit", "--config", TINY, "--config", str(ROOT / "configs/ablations/no_bottleneck.yaml"), "--print_config"])
    assert rc == 0
    cfg = yaml.safe_load(capsys.readouterr().out)
    spatial = cfg["model"]["stream"]["spatial"]
    assert spatial["bottleneck"] is False and spatial["widths"] == [8, 16, 16, 32]
    assert cfg["checkpoint"]["monitor"] == "val/loss" and cfg["checkpoint"]["save_last"] is True


def test_plugin_config_runs_fast_dev_run(tmp_path):
    rc = lovmm_main(
        ["fit", "--config", TINY, "--config", str(ROOT / "configs/plugins/timm_spatial.yaml"), "--trainer.fast_dev_run=true",
         f"--trainer.default_root_dir={tmp_path}", *QUICK]
    )
    assert rc == 0


@pytest.mark.parametrize("override", ["baselines/transporter6dof.yaml", "baselines/cliport.yaml"])
def test_baselines_run_fast_dev_run(override, tmp_path):
    rc = lovmm_main(["fit", "--config", TINY, "--config", str(ROOT / "configs" / override), "--trainer.fast_dev_run=true",
                     f"--trainer.default_root_dir={tmp_path}", *QUICK])
    assert rc == 0


@pytest.mark.parametrize("mode", [None, "online"])
def test_wandb_logger_is_offline_unless_wandb_mode_says_otherwise(tmp_path, monkeypatch, mode):
    pytest.importorskip("wandb")
    from lovmm.models.cli import instantiate

    if mode is None:
        monkeypatch.delenv("WANDB_MODE", raising=False)
    else:
        monkeypatch.setenv("WANDB_MODE", mode)
    cli = instantiate([TINY, str(ROOT / "configs/trainer/wandb.yaml")], [f"--trainer.default_root_dir={tmp_path}"])
    logger = cli.trainer.logger
    assert type(logger).__name__ == "WandbLogger"
    assert logger._offline is (mode is None)


def test_tensorboard_logger_config(tmp_path):
    from lovmm.models.cli import instantiate

    cli = instantiate([TINY, str(ROOT / "configs/trainer/tensorboard.yaml")], [f"--trainer.default_root_dir={tmp_path}"])
    assert type(cli.trainer.logger).__name__ == "TensorBoardLogger"
    assert Path(cli.trainer.logger.save_dir) == tmp_path


def test_checkpoints_are_read_weights_only_unless_asked(tmp_path):
    from lovmm.models.cli import prepare_argv

    argv = prepare_argv(["fit", "--ckpt_path", "x.ckpt"], str(tmp_path)).argv
    assert "--weights_only=true" in argv
    argv = prepare_argv(["fit", "--ckpt_path=x.ckpt", "--weights_only=false"], str(tmp_path)).argv
    assert argv.count("--weights_only=false") == 1 and "--weights_only=true" not in argv
    argv = prepare_argv(["fit"], str(tmp_path)).argv
    assert not any(a.startswith("--weights_only") for a in argv)


@pytest.mark.parametrize("amx", [True, False])
def test_precision_auto_sets_the_trainer_precision_from_the_cpu(tmp_path, monkeypatch, amx):
    # amx: bfloat16 measured faster on this CPU (an AMX-BF16 one) or not
    from lovmm.models import precision as prec
    from lovmm.models.cli import prepare_argv

    monkeypatch.setattr(prec, "measured_cpu_precision", lambda: ("bf16-mixed" if amx else "32", {}))
    monkeypatch.setattr(torch.cuda, "is_available", lambda: False)
    expected = "bf16-mixed" if amx else "32-true"

    def trainer_precision(*args):
        argv = prepare_argv(["fit", "--config", TINY, *args], str(tmp_path)).argv
        cfg = yaml.safe_load(Path(argv[argv.index("--config") + 1]).read_text())
        return cfg.get("trainer", {}).get("precision"), [a for a in argv if a.startswith("--trainer.precision")]

    assert trainer_precision() == (None, [])  # tiny.yaml: float32, the trainer's default
    assert trainer_precision("--model.precision=auto") == (expected, [])
    assert trainer_precision("--trainer.precision=auto") == (expected, [])
    # the trainer's own setting wins
    assert trainer_precision("--model.precision=auto", "--trainer.precision=32-true") == (None, ["--trainer.precision=32-true"])
    gpu = str(ROOT / "configs/trainer/gpu.yaml")
    assert trainer_precision("--model.precision=auto", "--config", gpu)[0] == "bf16-mixed"
