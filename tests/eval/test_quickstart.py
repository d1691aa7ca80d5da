"""`lovmm quickstart`: the README's main job writes a report folder with real results.

The default suite runs every stage for real except the `lovmm fit` subprocess (a checkpoint of a
freshly built tiny model stands in for it), with the ground-truth `semantic` map embedder (fast;
the report's labels say so); the slow test runs the whole job with --tiny and the defaults.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import torch

from lovmm import quickstart

ROOT = Path(__file__).resolve().parents[2]


def _tiny_checkpoint(path: Path) -> Path:
    """A loadable LOVMMModule checkpoint of the tiny config (random weights), as `lovmm fit` writes them."""
    from lovmm.models.loading import model_from_configs

    torch.manual_seed(0)
    model = model_from_configs([str(ROOT / "configs" / "tiny.yaml")])
    path.parent.mkdir(parents=True, exist_ok=True)
    torch.save({"state_dict": model.state_dict(), "hyper_parameters": dict(model.hparams)}, path)
    return path


def _check_report(out: Path, with_ovmm: bool = True) -> None:
    readme = (out / "README.md").read_text()
    assert "## Task success rate (household tasks" in readme and "| LOVMM (tiny) (n=" in readme
    assert "Labels (what was oracle or ground truth): observation = the robot's own view" in readme
    assert "navigation = the vision-language map" in readme and "## Where the episodes fail" in readme
    assert "| parse | localise | navigate | pick | place | success |" in readme
    pngs = ["phases.png", "affordance.png", "episode_strip.png"] + (["ovmm_map.png"] if with_ovmm else [])
    if with_ovmm and json.loads((out / "ovmm" / "run.json").read_text())["n_steps"] > 0:
        pngs.append("ovmm_strip.png")  # a strip exists once the robot reached a workspace and acted
    for png in pngs:
        data = (out / png).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 500, png
        assert f"]({png})" in readme
    assert (out / "index.html").read_text().count("<img") == len(pngs)
    rows = (out / "tables" / "results_by_task.csv").read_text().splitlines()
    assert rows[0].startswith("method,") and "livingroom-carpet-bed-put-block-in-bowl" in rows[0]
    assert "bedroom-sofa-pack-boxes" in rows[0]
    assert any(r.startswith("LOVMM (tiny)") for r in rows[1:])
    summary = json.loads((out / "summary.json").read_text())
    stages = [s["stage"] for s in summary["stages"]]
    assert stages == ["demos", "fit", "eval", "figures"] + (["ovmm"] if with_ovmm else [])
    # real episode results behind the table
    episodes = [json.loads(p.read_text()) for p in (out / "eval" / "lovmm-tiny" / "episodes").rglob("*.json")]
    assert len(episodes) == 2 and all(0.0 <= r["tsr"] <= 1.0 for r in episodes)
    assert all(r["kind"] == "ovmm" and r["labels"]["manipulation"] == "checkpoint" for r in episodes)
    assert all(r["labels"]["navigation"] == "map" and r["labels"]["observation"] == "robot" for r in episodes)
    # trained on household demos of the OVMM tasks
    demos = out / "demos"
    assert {p.name for p in demos.iterdir() if p.is_dir()} == {"bedroom-sofa-pack-boxes",
                                                                "livingroom-carpet-bed-put-block-in-bowl"}
    if with_ovmm:
        run = json.loads((out / "ovmm" / "run.json").read_text())
        assert run["task"] == "livingroom-carpet-bed-put-block-in-bowl" and len(run["subtasks"]) == 2
        assert "Parsed subtasks" in readme
        # the report names the `lovmm run` command that wrote this run.json, and it is that command's own record
        assert run["command"].startswith("lovmm run --task livingroom-carpet-bed-put-block-in-bowl --seed 0 --checkpoint ")
        assert run["command"] in summary["commands"] and f"`{run['command']}`" in readme


def test_quickstart_all_stages_with_a_stand_in_checkpoint(tmp_path, monkeypatch, capsys):
    torch.set_num_threads(1)
    ckpt = _tiny_checkpoint(tmp_path / "ckpt" / "last.ckpt")

    def fake_fit(args, demos, report):
        assert (demos / "bedroom-sofa-pack-boxes" / "train" / "index.json").is_file()
        report.stage("fit", 0.0, checkpoint=str(ckpt), steps=0)
        return ckpt

    monkeypatch.setattr(quickstart, "stage_fit", fake_fit)
    out = tmp_path / "report"
    rc = quickstart.main(["--tiny", "--out", str(out), "--no-progress", "--embedder", "semantic"])
    assert rc == 0
    printed = capsys.readouterr()
    assert printed.out.strip().splitlines()[-1] == str((out / "README.md").resolve())
    assert "[quickstart] 1/6 demonstrations" in printed.err and "[quickstart] 6/6 writing the report" in printed.err
    _check_report(out)
    # the command the report names, pasted, writes the same run.json (all but the wall time it took)
    import shlex

    from lovmm.cli import main as lovmm_main

    first = json.loads((out / "ovmm" / "run.json").read_text())
    (out / "ovmm" / "run.json").unlink()
    assert lovmm_main(shlex.split(first["command"])[1:]) == 0
    again = json.loads((out / "ovmm" / "run.json").read_text())
    assert again.pop("wall_s") > 0 and first.pop("wall_s") > 0
    assert again == first


def test_quickstart_bad_tasks_are_one_line(tmp_path, capsys):
    rc = quickstart.main(["--tiny", "--out", str(tmp_path), "--tasks", "A,no-such-task"])
    assert rc == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("lovmm quickstart: error: unknown task 'no-such-task'")
    rc = quickstart.main(["--tiny", "--out", str(tmp_path), "--tasks", "sofa-pack-boxes"])
    assert rc == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "sofa-pack-boxes is a tabletop task" in err[0]


def test_fit_command_trains_on_demo_folders(tmp_path):
    argv = quickstart.fit_argv(["configs/tiny.yaml"], tmp_path / "demos", ["a", "b"], 10, 2, 300, tmp_path / "train",
                               5.0, ["--trainer.accelerator=cpu"])
    assert argv[0] == "fit" and argv[1:3] == ["--config", "configs/tiny.yaml"]
    assert "--data.init_args.tasks=[a,b]" in argv and "--data.init_args.n_demos=10" in argv and "--method=lovmm" in argv
    assert "--trainer.max_steps=300" in argv and "--trainer.max_time=00:00:05:00" in argv
    assert f"--checkpoint.dirpath={tmp_path / 'train' / 'checkpoints'}" in argv and argv[-1] == "--trainer.accelerator=cpu"


@pytest.mark.slow
def test_quickstart_end_to_end_tiny(tmp_path, capsys):
    out = tmp_path / "report"
    assert quickstart.main(["--tiny", "--out", str(out), "--no-progress"]) == 0
    _check_report(out)
    ckpt = json.loads((out / "summary.json").read_text())["stages"][1]["checkpoint"]
    assert Path(ckpt).is_file() and Path(ckpt).is_relative_to(out)
