"""benchmarks/table1.py: every phase's commands, resuming, the seed-and-episode bootstrap, the report.

The default suite checks the plan (--dry-run), the resume logic, the statistics and the report on
hand-made evaluation folders (seconds); the slow test runs the tiny mode for real, in process.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from lovmm.core.atomic import atomic_write_json


@pytest.fixture
def t1(load_benchmark):
    return load_benchmark("table1")


def test_dry_run_prints_every_phase(t1, tmp_path, capsys):
    assert t1.main(["--dry-run", "--out", str(tmp_path / "t1")]) == 0
    out = capsys.readouterr().out
    for phrase in ("## demos: 16 job(s)", "## fit: 6 job(s)", "## select: 6 job(s)", "## test: 35 job(s)", "## report",
                   "lovmm demos --task bedroom-sofa-pack-boxes --split train --n 10",
                   "--config configs/baselines/cliport.yaml", "--config configs/baselines/transporter6dof.yaml",
                   "--seed_everything=1", "--trainer.max_time=00:03:00:00", "--trainer.callbacks+=lovmm.models.callbacks.CpuTimeBudget",
                   "--trainer.callbacks.minutes=60.0", "--checkpoint.save_top_k=-1",
                   "lovmm eval --select", "--split val", "--tasks A,B,C,D,E,F,G,H --episodes 50 --split test",
                   "--tasks I,J,K,L,M,N,O,P --episodes 50", "--nav fnr", "untrained:configs/tiny.yaml", "estimated wall time"):
        assert phrase in out, phrase
    assert not (tmp_path / "t1").exists()  # a dry run writes nothing


def test_bad_arguments_are_one_line(t1, tmp_path):
    with pytest.raises(SystemExit, match=r"--budget-minutes must be in \(0, 60\]"):
        t1.main(["--dry-run", "--budget-minutes", "90", "--out", str(tmp_path)])
    with pytest.raises(SystemExit, match="unknown method"):
        t1.main(["--dry-run", "--methods", "lovmm,gpt", "--out", str(tmp_path)])
    with pytest.raises(SystemExit, match="letters A-P"):
        t1.main(["--dry-run", "--seen", "AZ", "--out", str(tmp_path)])


def test_a_stopped_run_resumes_from_its_last_checkpoint_and_a_done_one_is_skipped(t1, tmp_path):
    args = t1.parse_args(["--out", str(tmp_path), "--methods", "lovmm", "--seeds", "0,1"])
    ckpts = t1.run_dir(args, "lovmm", 0) / "checkpoints"
    ckpts.mkdir(parents=True)
    (ckpts / "step-1000.ckpt").write_bytes(b"x")
    (ckpts / "last.ckpt").write_bytes(b"x")
    jobs = dict(t1.fit_jobs(args))
    assert f"--ckpt_path={ckpts / 'last.ckpt'}" in jobs["lovmm-seed0"]
    assert not any(a.startswith("--ckpt_path") for a in jobs["lovmm-seed1"])
    atomic_write_json(t1.run_dir(args, "lovmm", 0) / "done.json", {})
    assert [n for n, _ in t1.fit_jobs(args)] == ["lovmm-seed1"]
    # the plan still lists every run, from scratch
    assert [n for n, _ in t1.fit_jobs(args, everything=True)] == ["lovmm-seed0", "lovmm-seed1"]
    assert not any("--ckpt_path" in " ".join(c) for _, c in t1.fit_jobs(args, everything=True))


def test_method_seeds_give_one_method_more_training_seeds(t1, tmp_path):
    args = t1.parse_args(["--out", str(tmp_path), "--methods", "lovmm,cliport", "--seeds", "0,1",
                          "--method-seeds", "cliport:0,1,2,3"])
    assert [n for n, _ in t1.fit_jobs(args)] == ["lovmm-seed0", "lovmm-seed1", *(f"cliport-seed{k}" for k in range(4))]
    assert [n for n, _ in t1.select_jobs(args)][-1] == "cliport-seed3"
    assert [(m, s) for m, _, s, _ in t1.models(args)] == [("lovmm", 0), ("lovmm", 1), *(("cliport", k) for k in range(4)),
                                                          ("untrained", None)]
    for bad in ("cliport", "cliport:", "gpt:0,1", "cliport:0,x"):
        with pytest.raises(SystemExit, match="--method-seeds takes METHOD:SEED,SEED"):
            t1.parse_args(["--out", str(tmp_path), "--methods", "lovmm,cliport", "--method-seeds", bad])


def _rec(method, seed, task, test_seed, tsr):
    return {"method": method, "train_seed": seed, "task": task, "seed": test_seed, "tsr": tsr}


def test_seed_episode_bootstrap(load_benchmark):
    lb = load_benchmark("learning_budget")
    recs = []
    for s, level in ((0, 0.6), (1, 0.8)):  # two training seeds of a, the same on both tasks
        recs += [_rec("a", s, t, e, level) for t in ("t1", "t2") for e in range(20)]
    recs += [_rec("b", s, t, e, 0.1 * (e % 2)) for s in (0, 1) for t in ("t1", "t2") for e in range(20)]
    a = lb.seed_episode_bootstrap(recs, "a")
    assert a["mean"] == pytest.approx(70.0) and a["train_seeds"] == 2 and a["episodes_per_task"] == 20
    # the seed spread is all there is: the interval spans the two seeds' values, not more
    assert 60.0 <= a["ci95"][0] < 70.0 < a["ci95"][1] <= 80.0
    d = lb.seed_episode_bootstrap(recs, "a", "b")
    assert d["mean"] == pytest.approx(65.0) and d["ci95"][0] > 0
    one = lb.seed_episode_bootstrap([r for r in recs if r["train_seed"] == 0], "a")
    assert one["ci95"] == [60.0, 60.0]  # one seed, no episode spread: no interval
    assert lb.seed_episode_bootstrap(recs, "c") is None


def _episode(task, seed, tsr, method, labels):
    return {"task": task, "seed": seed, "tsr": tsr, "split": "test", "kind": "ovmm" if "-" in task[:12] else "tabletop",
            "method": method, "labels": labels, "steps": [], "status": "finished"}


def _fake_eval(folder: Path, method: str, tasks: dict[str, float], labels: dict, n: int = 4) -> None:
    nav = "fnr" if labels.get("navigation") == "fnr" else "map"
    atomic_write_json(folder / "run.json", {"method": method, "n": 10, "nav": nav, "split": "test",
                                            "checkpoint": str(folder)})
    for task, tsr in tasks.items():
        for e in range(n):
            atomic_write_json(folder / "episodes" / task / f"{e:06d}.json",
                              {"task": task, "seed": e, "tsr": tsr, "split": "test", "labels": labels,
                               "method": method, "steps": [{"ok": tsr > 0}]})


def test_the_report_reads_the_evaluation_folders(t1, tmp_path):
    args = t1.parse_args(["--out", str(tmp_path), "--seen", "AF", "--unseen", "I", "--methods", "lovmm,cliport"])
    house = {"observation": "robot", "embedder": "lseg-tiny", "navigation": "map", "manipulation": "checkpoint"}
    table = {"observation": "robot", "embedder": "none", "navigation": "none", "manipulation": "checkpoint"}
    level = {("lovmm", 0): 0.6, ("lovmm", 1): 0.8, ("cliport", 0): 0.3, ("cliport", 1): 0.4}
    for (method, seed), v in level.items():
        label = f"{method}-seed{seed}"
        _fake_eval(t1.eval_folder(args, "seen", method, seed), label,
                   {"bedroom-sofa-pack-boxes": v, "livingroom-carpet-bed-put-block-in-bowl": v / 2}, house)
        _fake_eval(t1.eval_folder(args, "tabletop-seen", method, seed), label,
                   {"sofa-pack-boxes": v, "carpet-bed-put-block-in-bowl": v}, table)
    _fake_eval(t1.eval_folder(args, "seen", "untrained", None), "untrained",
               {"bedroom-sofa-pack-boxes": 0.0, "livingroom-carpet-bed-put-block-in-bowl": 0.0},
               {**house, "manipulation": "untrained"})
    report = t1.write_report(args, {"total": 1.0}, [], "python benchmarks/table1.py")
    seen = report["sets"]["seen"]
    lov = seen["methods"]["lovmm"]
    assert lov["per_seed"]["0"]["mean"] == pytest.approx(45.0) and lov["per_seed"]["1"]["mean"] == pytest.approx(60.0)
    assert lov["mean"] == pytest.approx(52.5) and lov["train_seeds"] == 2
    assert seen["methods"]["untrained"]["per_seed"]["untrained"]["mean"] == 0.0
    assert seen["differences"]["cliport"]["mean"] == pytest.approx(52.5 - 26.25)
    assert seen["labels"]["lovmm"] == house and report["sets"]["unseen"] is None
    hvt = report["household_vs_tabletop"]["lovmm"]
    assert hvt["A"] == {"household": 70.0, "tabletop": 70.0, "ratio": 1.0} and hvt["F"]["ratio"] == pytest.approx(0.5)
    goals = report["goals"]
    assert goals["lovmm_mean_tsr_at_least_50"] and goals["above_cliport"] and goals["difference_to_cliport_ci_excludes_0"]
    assert goals["household_at_least_80pct_of_tabletop"] == {"A": True, "F": False}
    assert not any(k.startswith("cliport_household") for k in goals)  # the goal is LOVMM's (and its variants')
    md = (tmp_path / "table1.md").read_text()
    assert "| LOVMM (tiny) | 45.0 | 60.0 | – | **52.5** |" in md and "| Untrained (tiny) | – | – | 0.0 | **0.0** |" in md and "| LOVMM - CLIPort (tiny baseline config) |" in md
    assert "Labels (what was oracle or ground truth): observation = the robot's own view" in md
    assert "| LOVMM (tiny) | 70.0 / 70.0 | 35.0 / 70.0 |" in md
    assert json.loads((tmp_path / "table1.json").read_text())["goals"] == goals
    assert (tmp_path / "tables" / "phases.json").is_file() and (tmp_path / "tables" / "table1_seen_ovmm.md").is_file()
    # the plan: 4 demo runs (A, F x train, val), 4 fits and 4 selections (2 methods x 2 seeds), 5 models x 5 sets
    assert len(report["commands"]) == 4 + 4 + 4 + 5 * 5
    assert sum("--nav fnr" in c for c in report["commands"]) == 5 and report["sets"]["table6"] is None


@pytest.mark.slow
def test_tiny_mode_runs_every_phase_in_process(t1, tmp_path):
    out = tmp_path / "t1"
    argv = ["--tiny", "--in-process", "--methods", "lovmm", "--seeds", "0", "--embedder", "semantic", "--out", str(out)]
    assert t1.main(argv) == 0
    report = json.loads((out / "table1.json").read_text())
    assert report["sets"]["seen"]["methods"]["lovmm"]["per_seed"]["0"]["episodes"] == {
        "livingroom-carpet-bed-put-block-in-bowl": 1}
    assert (out / "select" / "lovmm" / "seed-0" / "selection.json").is_file()
    assert (out / "train" / "lovmm" / "seed-0" / "done.json").is_file()
    # a rerun finds everything done and only assembles the report again
    assert t1.main(argv) == 0
    assert not any("lovmm fit" in c for c in json.loads((out / "table1.json").read_text())["ran_now"])


def test_table3_is_the_same_benchmark_with_the_3dof_ablation(t1, tmp_path, capsys):
    out_dir = tmp_path / "t3"
    assert t1.main(["--dry-run", "--methods", "lovmm,lovmm-3dof", "--no-untrained", "--seen", "GH", "--unseen", "",
                    "--skip-sets", "unseen,tabletop", "--name", "table3", "--out", str(out_dir)]) == 0
    out = capsys.readouterr().out
    assert "## fit: 4 job(s)" in out and "--config configs/ablations/3dof.yaml" in out
    assert "--tasks G,H --episodes 50 --split test" in out and "untrained:" not in out
    with pytest.raises(SystemExit, match="--name is a file name"):
        t1.main(["--dry-run", "--name", "../x", "--out", str(out_dir)])


def test_a_run_the_wall_cap_stopped_is_topped_up_not_marked_done(t1, tmp_path):
    import torch

    args = t1.parse_args(["--out", str(tmp_path), "--methods", "lovmm", "--seeds", "0,1", "--budget-minutes", "10"])
    for seed, used in ((0, 600.0), (1, 240.0)):
        ckpts = t1.run_dir(args, "lovmm", seed) / "checkpoints"
        ckpts.mkdir(parents=True)
        torch.save({"global_step": 100 + seed, "callbacks": {"CpuTimeBudget": {"used_s": used, "minutes": 10.0}}},
                   ckpts / "last.ckpt")
    short = t1.mark_fits_done(args)
    assert short == ["lovmm-seed1 (4.00 of 10 CPU min, step 101)"]
    assert (t1.run_dir(args, "lovmm", 0) / "done.json").is_file()
    assert not (t1.run_dir(args, "lovmm", 1) / "done.json").is_file()
    jobs = dict(t1.fit_jobs(args))
    assert list(jobs) == ["lovmm-seed1"] and any(a.startswith("--ckpt_path=") for a in jobs["lovmm-seed1"])
    assert t1.training_summary(args)["lovmm-seed1"] == {"steps": 101, "cpu_minutes": 4.0}


def test_models_are_scored_on_the_test_seeds_they_all_have(t1):
    recs = [{"method": "lovmm", "train_seed": 0, "task": "A", "seed": s, "tsr": 1.0} for s in (0, 3, 6, 9)]
    recs += [{"method": "cliport", "train_seed": 0, "task": "A", "seed": s, "tsr": 0.0} for s in (0, 3)]
    recs += [{"method": "lovmm", "train_seed": 0, "task": "B", "seed": 1, "tsr": 1.0}]
    kept = t1.common_episodes(recs)
    assert sorted((r["method"], r["task"], r["seed"]) for r in kept) == [
        ("cliport", "A", 0), ("cliport", "A", 3), ("lovmm", "A", 0), ("lovmm", "A", 3), ("lovmm", "B", 1)]


def test_table6_pairs_the_fnr_runs_with_lovmm_on_the_map(t1, tmp_path):
    args = t1.parse_args(["--out", str(tmp_path), "--seen", "A", "--unseen", "IJ", "--methods", "lovmm,cliport"])
    house = {"observation": "robot", "embedder": "lseg-tiny", "navigation": "map", "manipulation": "checkpoint"}
    fnr = {**house, "embedder": "none", "navigation": "fnr"}
    tasks = ("guestroom-bed-table-organize-bottles", "laundry-bathroom-basket-pack-shoes")
    for seed in (0, 1):
        _fake_eval(t1.eval_folder(args, "unseen", "lovmm", seed), f"lovmm-seed{seed}", dict.fromkeys(tasks, 0.5), house)
        _fake_eval(t1.eval_folder(args, "unseen", "cliport", seed), f"cliport-seed{seed}", dict.fromkeys(tasks, 0.9), house)
        _fake_eval(t1.eval_folder(args, "unseen-fnr", "lovmm", seed), f"lovmm-seed{seed}", dict.fromkeys(tasks, 0.25), fnr)
        # CLIPort's FNR run has one more episode per task than the others: it is left out
        _fake_eval(t1.eval_folder(args, "unseen-fnr", "cliport", seed), f"cliport-seed{seed}", dict.fromkeys(tasks, 0.0), fnr, n=5)
    report = t1.write_report(args, {"total": 1.0}, [], "python benchmarks/table1.py")
    t6 = report["sets"]["table6"]
    assert list(t6["methods"]) == ["lovmm", "fnr+lovmm", "fnr+cliport"]  # CLIPort with the map is not a Table VI row
    assert t6["methods"]["lovmm"]["mean"] == pytest.approx(50.0) and t6["methods"]["fnr+lovmm"]["mean"] == pytest.approx(25.0)
    assert t6["differences"]["fnr+lovmm"]["mean"] == pytest.approx(25.0)
    assert t6["differences"]["fnr+cliport"]["mean"] == pytest.approx(50.0)
    assert {e for p in t6["methods"]["fnr+cliport"]["per_seed"].values() for e in p["episodes"].values()} == {4}
    assert t6["labels"]["lovmm"]["navigation"] == "map" and t6["labels"]["fnr+cliport"]["navigation"] == "fnr"
    md = (tmp_path / "table1.md").read_text()
    assert "## Table VI: unseen OVMM tasks I, J, FNR" in md
    assert "| FNR + CLIPort (tiny baseline config) | 0.0 | 0.0 | **0.0** |" in md
    assert "| LOVMM - FNR + LOVMM (tiny) |  |  | +25.0 |" in md


def test_a_report_without_the_paper_head_row_checks_the_goals_on_the_variant(t1, tmp_path):
    args = t1.parse_args(["--out", str(tmp_path), "--seen", "AF", "--unseen", "I", "--methods", "lovmm-se3fine,cliport",
                          "--no-untrained"])
    house = {"observation": "robot", "embedder": "lseg-tiny", "navigation": "map", "manipulation": "checkpoint"}
    table = {"observation": "robot", "embedder": "none", "navigation": "none", "manipulation": "checkpoint"}
    for (method, seed), v in {("lovmm-se3fine", 0): 0.6, ("lovmm-se3fine", 1): 0.8, ("cliport", 0): 0.3,
                              ("cliport", 1): 0.4}.items():
        label = f"{method}-seed{seed}"
        _fake_eval(t1.eval_folder(args, "seen", method, seed), label,
                   {"bedroom-sofa-pack-boxes": v, "livingroom-carpet-bed-put-block-in-bowl": v / 2}, house)
        _fake_eval(t1.eval_folder(args, "tabletop-seen", method, seed), label,
                   {"sofa-pack-boxes": v, "carpet-bed-put-block-in-bowl": v}, table)
    goals = t1.write_report(args, {"total": 1.0}, [], "python benchmarks/table1.py")["goals"]
    assert goals["lovmm-se3fine_mean_tsr_at_least_50"] and goals["lovmm-se3fine_above_cliport"]
    assert goals["lovmm-se3fine_household_at_least_80pct_of_tabletop"] == {"A": True, "F": False}
    assert "household_at_least_80pct_of_tabletop" not in goals and "lovmm_mean_tsr_at_least_50" not in goals


def test_the_selection_and_the_last_checkpoint_are_reported_beside_the_chosen_one(t1, tmp_path):
    args = t1.parse_args(["--out", str(tmp_path), "--seen", "A", "--unseen", "I", "--methods", "lovmm", "--seeds", "0,1",
                          "--test-last", "--select-episodes", "10"])
    ck = tmp_path / "train" / "ckpts"
    for seed, best in ((0, "step-1000.ckpt"), (1, "last.ckpt")):
        scores = [{"checkpoint": str(ck / "step-1000.ckpt"), "mean_tsr": 0.5 if seed == 0 else 0.4},
                  {"checkpoint": str(ck / "last.ckpt"), "mean_tsr": 0.45}]
        atomic_write_json(tmp_path / "select" / "lovmm" / f"seed-{seed}" / "selection.json",
                          {"best": next(s for s in scores if s["checkpoint"].endswith(best)), "scores": scores,
                           "episodes": 10})
    rows = [(m, spec, s) for m, spec, s, _ in t1.models(args, with_last=True)]
    assert ("lovmm@last", str(ck / "last.ckpt"), 0) in rows and ("lovmm@last", str(ck / "last.ckpt"), 1) in rows
    assert not any(m.endswith("@last") for m, *_ in t1.models(args))  # the other sets test the chosen one only
    seen_jobs = [name for name, _ in t1.test_jobs(args) if name.startswith("seen-")]
    assert "seen-lovmm@last-seed0" in seen_jobs and "seen-lovmm-seed0" in seen_jobs
    sel = t1.selection_summary(args)
    assert sel["lovmm"]["0"]["chosen"] == "step-1000.ckpt" and sel["lovmm"]["0"]["last_val_tsr"] == 45.0
    assert sel["lovmm"]["1"]["chosen"] == "last.ckpt" and sel["lovmm"]["1"]["scores"]["step-1000.ckpt"] == 40.0
    md = t1.report_markdown({"name": "table1", "budget_minutes": 10, "seeds": {"lovmm": [0, 1]}, "demos": 10,
                             "sets": {}, "selection": sel, "select_episodes": 10})
    assert "| LOVMM (tiny) seed 0 | step-1000.ckpt | 50.0 | 45.0 |" in md and t1.label("lovmm@last").endswith("last.ckpt")


def test_the_seen_tasks_without_the_extra_step_are_an_opt_in_set(t1, tmp_path):
    base = ["--out", str(tmp_path), "--seen", "A", "--unseen", "I", "--methods", "lovmm", "--seeds", "0"]
    assert not [n for n, _ in t1.test_jobs(t1.parse_args(base)) if n.startswith("seen-no-extra")]
    jobs = dict(t1.test_jobs(t1.parse_args([*base, "--also-no-extra"])))
    assert "--no-extra-step" in jobs["seen-no-extra-lovmm-seed0"] and "--no-extra-step" not in jobs["seen-lovmm-seed0"]
