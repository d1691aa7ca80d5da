"""configs/trainer/wandb.yaml: `lovmm fit` logs to an offline Weights & Biases run (no network, no account)."""

from __future__ import annotations

import json
import struct
from collections.abc import Iterator
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
TINY = str(ROOT / "configs" / "tiny.yaml")
WANDB = str(ROOT / "configs" / "trainer" / "wandb.yaml")


def offline_records(path: Path) -> Iterator[object]:
    """The protobuf records of an offline run file (``run-<id>.wandb``, what ``wandb sync`` uploads).

    The file is a 7-byte ``:W&B`` header, then LevelDB-log chunks (crc32 u32, length u16, type u8:
    1 full, 2 first, 3 middle, 4 last) in 32 KiB blocks, each record a ``wandb_internal_pb2.Record``.
    """
    from wandb.proto import wandb_internal_pb2 as pb

    data = path.read_bytes()
    assert data[:4] == b":W&B", f"{path} is not a wandb run file"
    block, pos, parts = 32768, 7, b""
    while pos + 7 <= len(data):
        left = block - pos % block
        if left < 7:  # a block's tail too short for a chunk header is padding
            pos += left
            continue
        _crc, n, kind = struct.unpack("<IHB", data[pos:pos + 7])
        parts += data[pos + 7:pos + 7 + n]
        pos += 7 + n
        if kind in (1, 4):
            record = pb.Record()
            record.ParseFromString(parts)
            parts = b""
            yield record


def _key(item) -> str:
    return item.key or "/".join(item.nested_key)


def test_fit_writes_an_offline_run_with_the_logged_metrics_and_config(tmp_path, monkeypatch):
    pytest.importorskip("wandb")
    from lovmm.models.cli import run_cli

    monkeypatch.delenv("WANDB_MODE", raising=False)  # offline is the default, not something the test sets
    monkeypatch.delenv("WANDB_API_KEY", raising=False)
    for var in ("WANDB_CONFIG_DIR", "WANDB_CACHE_DIR", "WANDB_DATA_DIR"):
        monkeypatch.setenv(var, str(tmp_path / "home" / var.lower()))
    monkeypatch.setenv("WANDB_SILENT", "true")
    out = tmp_path / "runs"
    cli = run_cli([
        "fit", "--config", TINY, "--config", WANDB,
        "--trainer.max_steps=2", "--trainer.val_check_interval=2", "--trainer.limit_val_batches=1",
        "--trainer.log_every_n_steps=1", f"--trainer.default_root_dir={out}",
        "--data.init_args.n_train=16", "--data.init_args.n_val=4", "--data.init_args.batch_size=2",
        "--trainer.enable_progress_bar=false", "--trainer.enable_model_summary=false",
    ])
    logger = cli.trainer.logger
    assert type(logger).__name__ == "WandbLogger" and logger._offline
    val_loss = float(cli.trainer.callback_metrics["val/loss"])
    run_id = logger.experiment.id
    logger.experiment.finish()

    # one offline run under the run folder, named by the logger's run id
    runs = list((out / "wandb").glob("offline-run-*"))
    assert [r.name.endswith(f"-{run_id}") for r in runs] == [True], runs
    records = list(offline_records(runs[0] / f"run-{run_id}.wandb"))
    kinds = [r.WhichOneof("record_type") for r in records]
    assert kinds[0] == "header" and "run" in kinds and kinds[-1] == "exit"

    # every step's training loss and the validation loss, as the trainer computed them
    history = [{_key(i): json.loads(i.value_json) for i in r.history.item} for r in records if r.history.item]
    train_steps = sorted(h["trainer/global_step"] for h in history if "train/loss_step" in h)
    assert train_steps == [0, 1]
    assert [h["val/loss"] for h in history if "val/loss" in h] == [pytest.approx(val_loss)]
    # the model's hyper-parameters went to the run's config
    config = {_key(i): json.loads(i.value_json) for r in records if r.config.update for i in r.config.update}
    assert config["n_rotations"] == 8
