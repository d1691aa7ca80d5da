"""`lovmm eval`: the oracle solves its episodes, results are one JSON per episode, reruns resume,
and bad input gives one clear error line."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import torch

from lovmm.eval import cli, runner
from lovmm.eval.episodes import EvalError, episode_path
from lovmm.eval.runner import eval_seeds, evaluate

ROOT = Path(__file__).resolve().parents[2]
TASK = "carpet-bed-put-block-in-bowl"


def _error_line(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    return err[0]


def test_oracle_eval_writes_episode_json_tsr_one_and_resumes(tmp_path, monkeypatch, capsys):
    out = tmp_path / "oracle"
    rc = cli.main(["--checkpoint", "oracle", "--tasks", TASK, "--episodes", "2", "--out", str(out), "--no-progress"])
    assert rc == 0
    seeds = eval_seeds("test", 2)
    for seed in seeds:
        rec = json.loads(episode_path(out, TASK, seed).read_text())
        assert rec["task"] == TASK and rec["seed"] == seed and rec["split"] == "test"
        assert rec["tsr"] == pytest.approx(1.0) and rec["solved"] and rec["failure_reasons"] == []
        assert rec["method"] == "oracle" and rec["n_steps"] == len(rec["steps"]) >= 1
        step = rec["steps"][0]
        assert len(step["pick_pose"]) == 7 and len(step["place_pose"]) == 7 and step["ok"] is True
        assert step["pick_ok"] is True and step["place_ok"] is True and step["failed_phase"] is None
        assert rec["labels"]["manipulation"] == "oracle" and rec["labels"]["navigation"] == "none"
        assert rec["labels"]["embedder"] == "none" and rec["labels"]["observation"] in ("robot", "workspace-gt")
        assert rec["phases"]["success"] is True and rec["phases"]["parse"] is None
    meta = json.loads((out / "run.json").read_text())
    assert meta["method"] == "oracle" and meta["tasks"] == [TASK]
    assert meta["labels"]["tabletop"]["manipulation"] == "oracle" and meta["extra_step"] is True
    table = (out / "tables" / "tabletop_seen.md").read_text()
    assert "| Oracle |" in table and "100.0" in table
    assert "Labels (what was oracle or ground truth):" in table and "the simulator's oracle (ground truth)" in table
    phases = json.loads((out / "tables" / "phases.json").read_text())
    assert phases["tabletop_seen"]["rows"]["Oracle"]["share"]["success"] == 1.0
    assert (out / "tables" / "phases.png").read_bytes()[:4] == b"\x89PNG"
    assert "Where episodes fail" in (out / "tables" / "tables.md").read_text()
    # a rerun finds every episode finished and runs none
    monkeypatch.setattr(runner, "run_episode", lambda *a, **k: pytest.fail("a finished episode was rerun"))
    records = evaluate("oracle", [TASK], 2, out, progress=False)
    assert sorted(r["seed"] for r in records) == seeds
    # a third episode is all that runs when asking for three
    ran = []

    def fake(task, split, seed, policy, nav="map", keep_frames=False, max_steps=None, **options):
        assert options == {"embedder": None, "extra_step": True, "view": None}
        ran.append(seed)
        return {"task": task, "seed": seed, "tsr": 0.5, "split": split}, None

    monkeypatch.setattr(runner, "run_episode", fake)
    records = evaluate("oracle", [TASK], 3, out, progress=False)
    assert ran == [eval_seeds("test", 3)[2]] and len(records) == 3


def test_half_written_episode_file_is_rerun(tmp_path, monkeypatch):
    out = tmp_path / "r"
    seed = eval_seeds("test", 1)[0]
    path = episode_path(out, TASK, seed)
    path.parent.mkdir(parents=True)
    path.write_text('{"task": "x", "ts')  # a file cut short by a crash (not written by us: we write atomically)
    ran = []

    def fake(task, split, seed, policy, nav="map", keep_frames=False, max_steps=None, **options):
        assert options == {"embedder": None, "extra_step": True, "view": None}
        ran.append(seed)
        return {"task": task, "seed": seed, "tsr": 1.0, "split": split}, None

    monkeypatch.setattr(runner, "run_episode", fake)
    evaluate("oracle", [TASK], 1, out, progress=False)
    assert ran == [seed] and json.loads(path.read_text())["tsr"] == 1.0


def test_untrained_model_eval_records_poses(tmp_path):
    torch.set_num_threads(1)
    out = tmp_path / "untrained"
    records = evaluate(f"untrained:{ROOT / 'configs' / 'tiny.yaml'}", [TASK], 1, out, max_steps=1, progress=False)
    (rec,) = records
    assert rec["method"] == "untrained" and rec["n"] == 0 and rec["n_steps"] == 1
    assert 0.0 <= rec["tsr"] <= 1.0
    step = rec["steps"][0]
    assert len(step["pick_pose"]) == 7 and len(step["pick_px"]) == 2
    # the tiny model runs at 64 x 32; its pixels come back in the 320 x 160 observation
    assert 0 <= step["pick_px"][0] < 320 and 0 <= step["pick_px"][1] < 160


def test_unknown_task_is_one_line(tmp_path, capsys):
    rc = cli.main(["--checkpoint", "oracle", "--tasks", "sofa-pack-boxs", "--episodes", "1", "--out", str(tmp_path)])
    assert rc == 2
    line = _error_line(capsys)
    assert line.startswith("lovmm eval: error: unknown task 'sofa-pack-boxs'") and "sofa-pack-boxes" in line


def test_missing_checkpoint_is_one_line(tmp_path, capsys):
    rc = cli.main(["--checkpoint", str(tmp_path / "nope.ckpt"), "--tasks", TASK, "--episodes", "1", "--out", str(tmp_path / "o")])
    assert rc == 2
    line = _error_line(capsys)
    assert "nope.ckpt does not exist" in line and "oracle" in line


def test_checkpoint_of_another_architecture_is_one_line(tmp_path, capsys):
    ckpt = tmp_path / "resnet.ckpt"
    torch.save({"state_dict": {"fc.weight": torch.zeros(10, 4)}, "hyper_parameters": {"num_classes": 10}}, ckpt)
    rc = cli.main(["--checkpoint", str(ckpt), "--tasks", TASK, "--episodes", "1", "--out", str(tmp_path / "o")])
    assert rc == 2
    line = _error_line(capsys)
    assert line.startswith("lovmm eval: error: checkpoint") and "cannot be loaded as a LOVMM model" in line
    assert "num_classes" in line


def test_other_evaluation_in_the_same_folder_is_refused(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(runner, "run_episode", lambda task, split, seed, *a, **k: ({"task": task, "seed": seed, "tsr": 1.0}, None))
    evaluate("oracle", [TASK], 1, tmp_path, progress=False)
    with pytest.raises(EvalError, match="holds results of another evaluation"):
        evaluate("oracle", [TASK], 1, tmp_path, split="val", progress=False)


def test_select_links_the_best_checkpoint(tmp_path, monkeypatch):
    run = tmp_path / "run"
    (run / "checkpoints").mkdir(parents=True)
    for name in ("best-10.ckpt", "last.ckpt"):
        (run / "checkpoints" / name).write_bytes(b"x")
    scores = {"best-10.ckpt": 0.8, "last.ckpt": 0.5}
    monkeypatch.setattr(cli, "evaluate", lambda ckpt, *a, **k: [{"task": TASK, "tsr": scores[Path(ckpt).name]}])
    summary = cli.select_checkpoint(run, [TASK], 2, tmp_path / "sel", progress=False)
    assert Path(summary["best"]["checkpoint"]).name == "best-10.ckpt"
    assert (tmp_path / "sel" / "best.ckpt").resolve() == (run / "checkpoints" / "best-10.ckpt").resolve()
    assert "(best)" in (tmp_path / "sel" / "selection.md").read_text()


def test_fnr_oracle_ovmm_episode(tmp_path):
    """FNR: fixed, annotated routes (ground-truth standing poses) with the oracle solve a household task."""
    out = tmp_path / "fnr"
    records = evaluate("oracle", ["livingroom-carpet-bed-put-block-in-bowl"], 1, out, nav="fnr", progress=False)
    (rec,) = records
    assert rec["kind"] == "ovmm" and rec["nav"] == "fnr" and rec["scene"] == "living-room-a"
    assert rec["tsr"] == pytest.approx(1.0), rec["failure_reasons"]
    assert rec["path_length_m"] > 0 and all(rec["localized"].values())
    table = (tmp_path / "t")
    from lovmm.eval.tables import write_tables

    write_tables([out], table)
    assert "| FNR+Oracle | – | – | – | – |" in (table / "table1_seen_ovmm.md").read_text()
    assert "| FNR+Oracle | – | 100.0 | – | – | 100.0 |" in (table / "table1_seen_ovmm.md").read_text()


def test_the_method_is_what_the_checkpoint_stores_never_a_guess(tmp_path):
    import torch

    from lovmm.models.callbacks import RunIdentity

    stored, bare = tmp_path / "stored.ckpt", tmp_path / "bare.ckpt"
    ckpt = {"state_dict": {}}
    RunIdentity("cliport", "data:\n  init_args:\n    n_demos: 10\n").on_save_checkpoint(None, None, ckpt)
    torch.save(ckpt, stored)
    torch.save({"state_dict": {}}, bare)
    info = runner.describe_policy(str(stored))
    assert info["method"] == "cliport" and info["method_stored"] and info["n"] == 10
    # a checkpoint that stores no method is the package's model, said so; nothing is read from its config's shape
    info = runner.describe_policy(str(bare))
    assert info["method"] == "lovmm" and not info["method_stored"] and info["n"] is None


def test_process_pool_workers(tmp_path):
    records = evaluate("oracle", [TASK], 2, tmp_path / "pool", workers=2, progress=False)
    assert sorted(r["seed"] for r in records) == eval_seeds("test", 2)
    assert all(r["tsr"] == pytest.approx(1.0) for r in records)
    assert len(list((tmp_path / "pool" / "episodes" / TASK).glob("*.json"))) == 2


def test_untrained_model_with_a_bad_argument_is_one_line(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("model:\n  n_rotations: many\n")
    rc = cli.main(["--checkpoint", f"untrained:{ROOT / 'configs' / 'tiny.yaml'}+{bad}", "--tasks", TASK,
                   "--episodes", "1", "--out", str(tmp_path / "o")])
    assert rc == 2
    line = _error_line(capsys)
    assert line.startswith("lovmm eval: error: the model of untrained:") and "cannot be built: ValueError:" in line
    assert "'many'" in line
