"""Distributed training: `lovmm fit` with Lightning's DDP on 2 CPU processes (gloo) ends with the same weights on both ranks.

The run goes through the real command in a subprocess, so Lightning's own launcher starts the
second rank the way it does for users (it re-runs the command with LOCAL_RANK set). Each rank
records a digest of its state dict at the start and the end of training (``WeightDigest``, a
callback given by the config), and the first batch it trained on.
"""

from __future__ import annotations

import hashlib
import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import lightning as L
import torch
import yaml

from lovmm.models import load_agent
from lovmm.models.checkpoints import tensors_digest as state_digest

ROOT = Path(__file__).resolve().parents[1]
TINY = ROOT / "configs" / "tiny.yaml"


class WeightDigest(L.Callback):
    """Writes ``rank<R>.json`` (digests before and after training, the first batch's digest) into ``out_dir``."""

    def __init__(self, out_dir: str) -> None:
        self.out_dir = Path(out_dir)
        self.record: dict = {}

    def on_train_start(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        self.record["start"] = state_digest(pl_module.state_dict())

    def on_train_batch_start(self, trainer: L.Trainer, pl_module: L.LightningModule, batch, batch_idx: int) -> None:
        if "first_batch" not in self.record:
            self.record["first_batch"] = hashlib.sha256(batch["pick_img"].cpu().numpy().tobytes()).hexdigest()

    def on_train_end(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        dist = torch.distributed
        self.record.update(
            rank=trainer.global_rank,
            world_size=trainer.world_size,
            global_step=trainer.global_step,
            strategy=type(trainer.strategy).__name__,
            backend=dist.get_backend() if dist.is_available() and dist.is_initialized() else None,
            end=state_digest(pl_module.state_dict()),
        )
        self.out_dir.mkdir(parents=True, exist_ok=True)
        (self.out_dir / f"rank{trainer.global_rank}.json").write_text(json.dumps(self.record))


def test_ddp_on_two_cpu_processes_keeps_the_ranks_in_step(tmp_path):
    digests = tmp_path / "digests"
    ddp = tmp_path / "ddp.yaml"
    ddp.write_text(yaml.safe_dump({
        "data": {"init_args": {"n_train": 16, "n_val": 4, "batch_size": 2}},
        "trainer": {
            "accelerator": "cpu", "devices": 2, "strategy": "ddp", "max_steps": 3,
            "val_check_interval": 3, "limit_val_batches": 1, "log_every_n_steps": 1,
            "enable_progress_bar": False, "enable_model_summary": False, "default_root_dir": str(tmp_path / "runs"),
            "callbacks": [{"class_path": "test_ddp.WeightDigest", "init_args": {"out_dir": str(digests)}}],
        },
    }))
    env = {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "PYTHONUNBUFFERED": "1",
           "PYTHONPATH": os.pathsep.join([str(ROOT / "tests"), *filter(None, [os.environ.get("PYTHONPATH")])])}
    env.pop("LOCAL_RANK", None)
    # its own process group, so that a hung run takes its second rank with it when it is killed
    proc = subprocess.Popen(
        [sys.executable, "-m", "lovmm.cli", "fit", "--config", str(TINY), "--config", str(ddp)],
        cwd=tmp_path, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
    )
    try:
        _, stderr = proc.communicate(timeout=600)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        _, stderr = proc.communicate()
        raise AssertionError(f"the DDP run did not finish: {stderr[-3000:]}") from None
    assert proc.returncode == 0, stderr[-3000:]
    ranks = [json.loads((digests / f"rank{r}.json").read_text()) for r in (0, 1)]
    for r, rec in enumerate(ranks):
        assert rec["rank"] == r and rec["world_size"] == 2 and rec["global_step"] == 3
        assert rec["strategy"] == "DDPStrategy" and rec["backend"] == "gloo"
        assert rec["end"] != rec["start"]  # it trained
    assert ranks[0]["start"] == ranks[1]["start"]  # DDP starts every rank from the same weights
    assert ranks[0]["first_batch"] != ranks[1]["first_batch"]  # each rank trained on its own share of the data
    assert ranks[0]["end"] == ranks[1]["end"]  # gradients were all-reduced: the same weights on both ranks
    last = next((tmp_path / "runs").rglob("last.ckpt"))
    # the checkpoint holds rank 0's weights (the installed text encoder's put back from the package)
    assert state_digest(load_agent(last).state_dict()) == ranks[0]["end"]
