"""`lovmm eval --shard K/N`: shards partition the episodes, and `--tables` over the shard folders
gives the tables of one unsharded run."""

from __future__ import annotations

import json

import pytest

from lovmm.core.atomic import atomic_write_json
from lovmm.eval import cli
from lovmm.eval.runner import eval_seeds, in_shard, parse_shard
from lovmm.eval.tables import ResultsError, build_tables

TASKS = "carpet-bed-put-block-in-bowl,sofa-pack-boxes"


def _eval(out, *extra):
    return cli.main(["--checkpoint", "oracle", "--tasks", TASKS, "--episodes", "2", "--max-steps", "1",
                     "--out", str(out), "--no-progress", *extra])


def _files(folder):
    return {p.name: p.read_bytes() if p.suffix == ".png" else p.read_text() for p in sorted(folder.iterdir())}


def _episodes(folder):
    return sorted((p.parent.name, int(p.stem)) for p in folder.glob("episodes/*/*.json"))


def test_two_shards_give_the_tables_of_one_run(tmp_path, capsys):
    assert _eval(tmp_path / "full") == 0
    assert _eval(tmp_path / "s1", "--shard", "1/2") == 0
    assert _eval(tmp_path / "s2", "--shard", "2/2") == 0
    printed = capsys.readouterr().out
    assert "lovmm eval: 4 episodes, mean TSR" in printed
    assert "lovmm eval: 2 episodes (shard 1/2), mean TSR" in printed and "lovmm eval: 2 episodes (shard 2/2)" in printed
    full, s1, s2 = (_episodes(tmp_path / d) for d in ("full", "s1", "s2"))
    # every 2nd episode over tasks then seeds: each shard has one seed of each task
    a, b = eval_seeds("test", 2)
    assert s1 == [("carpet-bed-put-block-in-bowl", a), ("sofa-pack-boxes", a)]
    assert s2 == [("carpet-bed-put-block-in-bowl", b), ("sofa-pack-boxes", b)]
    assert sorted(s1 + s2) == full and len(full) == 4
    assert json.loads((tmp_path / "s2" / "run.json").read_text())["shard"] == "2/2"
    assert json.loads((tmp_path / "full" / "run.json").read_text())["shard"] is None

    assert cli.main(["--tables", str(tmp_path / "full"), "--out", str(tmp_path / "t_full")]) == 0
    assert cli.main(["--tables", str(tmp_path / "s1"), str(tmp_path / "s2"), "--out", str(tmp_path / "t_shards")]) == 0
    one, shards = _files(tmp_path / "t_full"), _files(tmp_path / "t_shards")
    assert one == shards
    assert "| Oracle [2 ep] |" in one["results_by_task.md"]  # one row of the run, not one per shard
    assert one["results_by_task.md"].count("| Oracle") == 1
    # a folder given again (or the full run beside its shards) counts each episode once
    assert cli.main(["--tables", str(tmp_path / "full"), str(tmp_path / "s1"), str(tmp_path / "s2"),
                     "--out", str(tmp_path / "t_all")]) == 0
    assert _files(tmp_path / "t_all") == one


def test_another_shard_into_the_same_folder_is_refused(tmp_path, capsys):
    assert _eval(tmp_path / "s", "--shard", "1/2") == 0
    capsys.readouterr()
    assert _eval(tmp_path / "s", "--shard", "2/2") == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "shard='1/2'" in err[0] and "one folder per shard" in err[0]


@pytest.mark.parametrize("bad", ["0/2", "3/2", "x", "2", "1/0", "-1/2", "1/2/3", ""])
def test_bad_shard_is_one_line(tmp_path, capsys, bad):
    assert _eval(tmp_path / "o", f"--shard={bad}") == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"lovmm eval: error: --shard '{bad}' is not K/N with 1 <= K <= N; "
                   "e.g. --shard 1/4 runs the first of four shards"]
    assert not (tmp_path / "o").exists()


def test_shard_with_select_or_tables_is_one_line(tmp_path, capsys):
    for what in (["--select", str(tmp_path)], ["--tables", str(tmp_path)]):
        assert cli.main([*what, "--shard", "1/2", "--out", str(tmp_path / "o")]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("lovmm eval: error: --") and "--shard" in err[0]


def test_shard_arithmetic():
    assert parse_shard("3/4") == (3, 4) and parse_shard(" 1/1 ") == (1, 1) and parse_shard(None) is None
    shards = [[i for i in range(10) if in_shard(i, (k, 3))] for k in (1, 2, 3)]
    assert shards == [[0, 3, 6, 9], [1, 4, 7], [2, 5, 8]]
    assert all(in_shard(i, None) for i in range(5))


def test_same_episode_from_two_checkpoints_is_an_error(tmp_path):
    for name, ckpt in (("a", "/runs/a.ckpt"), ("b", "/runs/b.ckpt")):
        atomic_write_json(tmp_path / name / "run.json", {"method": "lovmm", "n": 10, "nav": "map", "split": "test",
                                                        "checkpoint": ckpt})
        atomic_write_json(tmp_path / name / "episodes" / "sofa-pack-boxes" / "000002.json",
                          {"task": "sofa-pack-boxes", "seed": 2, "tsr": 1.0})
    with pytest.raises(ResultsError, match=r"same episode \(sofa-pack-boxes seed 2\) of method 'lovmm' from different "
                                           r"checkpoints \(/runs/a.ckpt vs /runs/b.ckpt\)"):
        build_tables([tmp_path / "a", tmp_path / "b"])
