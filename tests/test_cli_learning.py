"""Learning tests: the tiny config, trained through `lovmm fit`, picks and places far better than chance.

Errors are read from the validation metrics the run logs (held-out synthetic scenes); the
assertions are on the errors, never on time.
"""

from __future__ import annotations

import csv
from pathlib import Path

import pytest
import torch

from lovmm.cli import main as lovmm_main
from lovmm.data.synthetic import chance_pixel_error

ROOT = Path(__file__).resolve().parents[1]
TINY = str(ROOT / "configs" / "tiny.yaml")
IMAGE = (64, 32)  # the tiny config's image size


@pytest.fixture()
def one_thread():
    # the 2 cores are shared: one intra-op thread avoids OpenMP spin-waits under contention
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


def fit_and_validate(tmp_path: Path, steps: int, *extra: str) -> dict[str, float]:
    rc = lovmm_main(
        [
            "fit", "--config", TINY, f"--trainer.max_steps={steps}", f"--trainer.val_check_interval={steps}",
            "--trainer.limit_val_batches=8", f"--trainer.logger.init_args.save_dir={tmp_path}",
            "--trainer.enable_progress_bar=false", "--trainer.enable_model_summary=false", *extra,
        ]
    )
    assert rc == 0
    rows = list(csv.DictReader(next(tmp_path.rglob("metrics.csv")).open()))
    final = [r for r in rows if r.get("val/pick_px_err")][-1]
    return {k: float(v) for k, v in final.items() if k.startswith("val/") and v}


def test_tiny_learns_to_pick_and_place_one_block_one_bowl(tmp_path, one_thread):
    chance = chance_pixel_error(IMAGE)  # about 25.7 px
    m = fit_and_validate(tmp_path, 120, "--data.init_args.n_blocks=1", "--data.init_args.n_bowls=1")
    assert m["val/pick_px_err"] < chance / 4, m
    assert m["val/place_px_err"] < chance / 4, m


@pytest.mark.slow
def test_tiny_learns_which_block_goes_to_which_bowl(tmp_path, one_thread):
    # Two blocks and two bowls: only the language says which; picking the wrong one of the two
    # errs by about half the chance error, so passing needs language grounded in the features.
    # Measured (1500 steps, seed 0): pick 9.2 px, place 5.3 px against a chance of 25.7 px.
    chance = chance_pixel_error(IMAGE)
    m = fit_and_validate(tmp_path, 1500)
    assert m["val/pick_px_err"] < chance / 2, m
    assert m["val/place_px_err"] < chance / 4, m
