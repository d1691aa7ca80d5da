"""`lovmm run --checkpoint CKPT` with the checkpoints `lovmm fit` writes, at 64x32 and at 320x160.

Both models are trained for two steps by the real `lovmm fit` (in a temporary folder, shared by
the tests of this module); `lovmm run` then drives the household agent with each checkpoint on
the simulator's 320x160 observations. Unreadable and mismatched checkpoints are one error line.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import torch

from lovmm.cli import main as lovmm_main
from lovmm.run import RUN_JSON_KEYS

ROOT = Path(__file__).resolve().parents[1]
TINY = str(ROOT / "configs" / "tiny.yaml")
INSTRUCTION = "put the brown blocks on the living room carpet to the green bowl on the balcony bed"
SCENE = "living-room-a"
SHAPES = {"64x32": [64, 32], "320x160": [320, 160]}


def _fit(root: Path, shape: list[int]) -> Path:
    """Two training steps of the tiny config at ``shape``; the checkpoint folder."""
    size = f"[{shape[0]},{shape[1]}]"
    ckpt_dir = root / "checkpoints"
    rc = lovmm_main([
        "fit", "--config", TINY,
        f"--model.image_shape={size}", f"--data.init_args.image_size={size}",
        "--data.init_args.n_train=4", "--data.init_args.n_val=2", "--data.init_args.batch_size=2",
        "--trainer.max_steps=2", "--trainer.val_check_interval=2", "--trainer.limit_val_batches=1",
        "--trainer.log_every_n_steps=1", "--trainer.enable_progress_bar=false", "--trainer.enable_model_summary=false",
        f"--trainer.default_root_dir={root}", f"--checkpoint.dirpath={ckpt_dir}",
    ])
    assert rc == 0
    return ckpt_dir


@pytest.fixture(scope="module")
def fitted(tmp_path_factory) -> dict[str, Path]:
    """Checkpoint folders of `lovmm fit` runs of the tiny config at 64x32 and 320x160."""
    root = tmp_path_factory.mktemp("fit")
    torch.set_num_threads(1)
    with pytest.MonkeyPatch.context() as mp:
        mp.chdir(root)  # whatever a logger writes relative to the working directory stays out of the checkout
        return {name: _fit(root / name, shape) for name, shape in SHAPES.items()}


def _run(argv: list[str], capsys) -> tuple[int, str, str]:
    rc = lovmm_main(["run", *argv])
    captured = capsys.readouterr()
    return rc, captured.out, captured.err


@pytest.mark.parametrize("shape", list(SHAPES))
def test_lovmm_run_acts_with_every_checkpoint_fit_writes(fitted, shape, tmp_path, capsys) -> None:
    ckpts = sorted(fitted[shape].glob("*.ckpt"))
    names = [p.name for p in ckpts]
    assert "last.ckpt" in names and any(n.startswith("best-") for n in names), names
    for i, ckpt in enumerate(ckpts):
        out = tmp_path / f"run{i}"
        # the map is built once, for the first checkpoint; the others drive the ground-truth routes
        nav = ["--nav", "gt"] if i else []
        argv = [INSTRUCTION, "--scene", SCENE, "--checkpoint", str(ckpt), "--max-steps", "1", "--out", str(out), *nav]
        rc, text, err = _run(argv, capsys)
        assert rc == 0, err
        assert f"model: {ckpt}" in text and "no --checkpoint given" not in text
        run = json.loads((out / "run.json").read_text())
        assert set(run) == {*RUN_JSON_KEYS, "argv", "command"}
        assert run["argv"] == argv and run["command"].startswith("lovmm run 'put the brown blocks")
        assert run["checkpoint"] == str(ckpt) and run["task"] == "livingroom-carpet-bed-put-block-in-bowl"
        assert run["scene"] == SCENE and run["nav"] == ("gt" if i else "map") and run["max_steps"] == 1
        assert [s["workspace"] for s in run["subtasks"]] == ["the living room carpet", "the balcony bed"]
        assert run["localized"]["the living room carpet"] is True
        # the model acted once on the simulator's 320x160 images, whatever its own image_shape
        assert run["n_steps"] == 1 and 0.0 <= run["tsr"] <= 1.0
        import imageio.v2 as imageio

        strip = imageio.imread(out / "strip.png")
        assert strip.shape[0] == 320 and strip.shape[1] == 2 * 160 + 4
        assert (out / "map.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def _one_error_line(argv: list[str], capsys) -> str:
    rc, _, err = _run(argv, capsys)
    lines = err.strip().splitlines()
    assert rc == 2 and len(lines) == 1, err
    assert lines[0].startswith("lovmm run: error: ") and "Traceback" not in err
    return lines[0]


def test_an_unreadable_checkpoint_is_one_error_line(tmp_path, capsys) -> None:
    bad = tmp_path / "garbage.ckpt"
    bad.write_bytes(b"\x00\x17 not a checkpoint \xff" * 64)
    line = _one_error_line([INSTRUCTION, "--scene", SCENE, "--checkpoint", str(bad), "--out", str(tmp_path / "r")], capsys)
    assert f"cannot read checkpoint {bad}" in line
    assert not (tmp_path / "r" / "run.json").exists()


def test_a_checkpoint_whose_weights_do_not_match_is_one_error_line(fitted, tmp_path, capsys) -> None:
    ckpt = torch.load(fitted["64x32"] / "last.ckpt", map_location="cpu", weights_only=True)
    dropped = min(ckpt["state_dict"])
    del ckpt["state_dict"][dropped]
    edited = tmp_path / "edited.ckpt"
    torch.save(ckpt, edited)
    line = _one_error_line([INSTRUCTION, "--scene", SCENE, "--checkpoint", str(edited), "--out", str(tmp_path / "r")],
                           capsys)
    assert str(edited) in line and "do not match" in line

    ckpt["hyper_parameters"] = {"width": 3}
    other = tmp_path / "other.ckpt"
    torch.save(ckpt, other)
    line = _one_error_line([INSTRUCTION, "--scene", SCENE, "--checkpoint", str(other), "--out", str(tmp_path / "r")], capsys)
    assert "is not a LOVMMModule checkpoint" in line
