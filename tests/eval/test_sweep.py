"""`lovmm sweep`: configs parse, a finished run is skipped, a half-finished fit resumes from last.ckpt,
tables and the Fig. 5 plot are assembled from the runs' results."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from lovmm.core.atomic import atomic_write_json
from lovmm.eval import sweep

ROOT = Path(__file__).resolve().parents[2]
TASK = "carpet-bed-put-block-in-bowl"


def _write_sweep(tmp_path: Path, extra_fit_args: list[str] | None = None, grid: list[int] | None = None) -> Path:
    cfg = {
        "name": "mini",
        "out": str(tmp_path / "sweep"),
        "demos": {"root": str(tmp_path / "demos"), "tasks": [TASK], "train": 2, "val": 1},
        "fit": {
            "configs": [str(ROOT / "configs" / "tiny.yaml"), str(ROOT / "configs" / "data" / "demos_two_tasks.yaml")],
            "args": ["--trainer.max_steps=2", "--trainer.val_check_interval=1", "--trainer.limit_val_batches=1",
                     "--data.init_args.batch_size=2", *(extra_fit_args or [])],
        },
        "eval": {"tasks": TASK, "episodes": 1, "select_episodes": 0, "max_steps": 1},
        "runs": [{"name": "original", "method": "lovmm"},
                 {"name": "no_bottleneck", "method": "no_bottleneck",
                  "configs": [str(ROOT / "configs" / "ablations" / "no_bottleneck.yaml")]}],
    }
    if grid:
        cfg["grid"] = {"n": grid}
    import yaml

    path = tmp_path / "mini.yaml"
    path.write_text(yaml.safe_dump(cfg))
    return path


@pytest.mark.parametrize("path", sorted((ROOT / "configs" / "sweeps").glob("*.yaml")), ids=lambda p: p.name)
def test_every_sweep_config_loads(path):
    s = sweep.load_sweep(path)
    assert s.runs and all(Path(c).is_file() for r in s.runs for c in s.base_configs + r.configs)
    assert {r.method for r in s.runs} <= {"lovmm", "cliport", "transporter6dof", "no_aug", "input_crop", "no_bottleneck", "3dof"}


def test_repository_sweep_configs_parse():
    abl = sweep.load_sweep(ROOT / "configs" / "sweeps" / "ablations.yaml")
    assert [r.name for r in abl.runs] == ["original", "no_aug", "input_crop", "no_bottleneck", "3dof"]
    assert all(r.n == 100 for r in abl.runs) and abl.eval_tasks == "seen" and not abl.plot
    grid = sweep.load_sweep(ROOT / "configs" / "sweeps" / "demos_grid.yaml")
    assert len(grid.runs) == 9 and {r.n for r in grid.runs} == {1, 10, 100} and grid.plot
    assert "cliport-n10" in [r.name for r in grid.runs]
    cmd = sweep.fit_command(grid, grid.runs[0], Path("/x/lovmm-n1"), ["--trainer.devices=4", "--trainer.strategy=ddp"])
    assert cmd[-2:] == ["--trainer.devices=4", "--trainer.strategy=ddp"]
    assert "--data.init_args.n_demos=1" in cmd and "--checkpoint.dirpath=/x/lovmm-n1/train/checkpoints" in cmd


def test_finished_run_is_skipped_and_tables_assembled(tmp_path, monkeypatch, capsys):
    path = _write_sweep(tmp_path)
    monkeypatch.setattr(sweep, "ensure_demos", lambda *a, **k: None)
    monkeypatch.setattr(sweep, "run_fit", lambda *a, **k: pytest.fail("a finished run was trained again"))
    out = tmp_path / "sweep"
    for name, method, tsr in (("original", "lovmm", 1.0), ("no_bottleneck", "no_bottleneck", 0.5)):
        run = out / name
        atomic_write_json(run / "done.json", {"name": name, "method": method, "n": 2, "mean_tsr": tsr})
        atomic_write_json(run / "eval" / "run.json", {"method": method, "n": 2, "nav": "map", "split": "test"})
        atomic_write_json(run / "eval" / "episodes" / TASK / "000002.json", {"task": TASK, "seed": 2, "tsr": tsr})
    assert sweep.main(["--config", str(path), "--no-progress"]) == 0
    printed = capsys.readouterr().out
    assert printed.count("finished before, skipped") == 2
    t3 = (out / "tables" / "table3_ablations.md").read_text()
    assert "| No additional bottleneck layers | 50.0 | 50.0 |" in t3 and "| Original | **100.0** | **100.0** |" in t3


def test_half_finished_fit_resumes_from_last_checkpoint(tmp_path):
    s = sweep.load_sweep(_write_sweep(tmp_path))
    run = s.runs[0]
    cmd = sweep.fit_command(s, run, s.out / run.name, [])
    assert not any(a.startswith("--ckpt_path=") for a in cmd)
    last = s.out / run.name / "train" / "checkpoints" / "last.ckpt"
    last.parent.mkdir(parents=True)
    last.write_bytes(b"ckpt")
    cmd = sweep.fit_command(s, run, s.out / run.name, [])
    assert cmd[-1] == f"--ckpt_path={last}"


def test_grid_and_plot(tmp_path, monkeypatch):
    s = sweep.load_sweep(_write_sweep(tmp_path, grid=[1, 10]))
    assert [r.name for r in s.runs] == ["original-n1", "original-n10", "no_bottleneck-n1", "no_bottleneck-n10"] and s.plot
    for r, tsr in zip(s.runs, (0.2, 0.6, 0.1, 0.3)):
        run = s.out / r.name
        atomic_write_json(run / "done.json", {"name": r.name})
        atomic_write_json(run / "eval" / "run.json", {"method": r.method, "n": r.n, "nav": "map"})
        atomic_write_json(run / "eval" / "episodes" / TASK / "000002.json", {"task": TASK, "seed": 2, "tsr": tsr})
    written = sweep.assemble(s)
    png = s.out / "fig5_tsr_vs_demos.png"
    assert png in written and png.read_bytes()[:4] == b"\x89PNG"
    md = (s.out / "tables" / "tabletop_seen.md").read_text()
    assert "carpet-bed-put-block-in-bowl n=1 | carpet-bed-pack-shapes-6dof n=1" not in md
    assert "| LOVMM | – | – | **20.0** | **60.0** | – | – | – | – | **20.0** | **60.0** |" in md
    assert "| LOVMM (no bottleneck) | – | – | 10.0 | 30.0 |" in md


@pytest.mark.parametrize(
    "text, message",
    [
        ("runs: []\n", "has no 'runs'"),
        ("demos: {tasks: [no-such-task]}\nruns: [{name: a}]\n", "unknown task 'no-such-task'"),
        ("demos: {tasks: [sofa-pack-boxes]}\nrunz: 1\nruns: [{name: a}]\n", "unknown key(s) runz"),
        ("demos: {tasks: [sofa-pack-boxes]}\nruns: [{name: a, configs: [nope.yaml]}]\n", "nope.yaml does not exist"),
    ],
)
def test_bad_sweep_config_is_one_line(tmp_path, capsys, text, message):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    assert sweep.main(["--config", str(path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("lovmm sweep: error:") and message in err[0]


@pytest.mark.slow
def test_sweep_end_to_end_tiny_and_resume(tmp_path, capsys):
    path = _write_sweep(tmp_path)
    assert sweep.main(["--config", str(path), "--runs", "original", "--no-progress"]) == 0
    run = tmp_path / "sweep" / "original"
    done = json.loads((run / "done.json").read_text())
    assert Path(done["checkpoint"]).is_file() and done["episodes"] == 1
    assert (run / "fit.log").read_text().count("$ ") == 1
    capsys.readouterr()
    assert sweep.main(["--config", str(path), "--runs", "original", "--no-progress"]) == 0
    assert "finished before, skipped" in capsys.readouterr().out
    assert (run / "fit.log").read_text().count("$ ") == 1
