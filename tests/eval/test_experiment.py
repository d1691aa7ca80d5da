"""``lovmm experiment``: configs, the plan, resume by content, the job pool's backends, the report.

The default suite checks everything on hand-made evaluation folders and cheap commands (seconds);
the slow tests run ``configs/experiments/table1.yaml --tiny`` for real, killed and resumed.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from lovmm.core.atomic import atomic_write_json
from lovmm.eval.experiment import config as xcfg
from lovmm.eval.experiment import protocol, report
from lovmm.eval.experiment.cli import main as experiment_main
from lovmm.eval.jobs import Job, JobError, Pool, content_key, shard_of

REPO = Path(__file__).resolve().parents[2]
HOUSE = {"observation": "robot", "embedder": "lseg-tiny", "navigation": "map", "manipulation": "checkpoint"}
TABLE = {"observation": "robot", "embedder": "none", "navigation": "none", "manipulation": "checkpoint"}


def write_config(tmp_path: Path, **over) -> Path:
    cfg = {
        "name": "table1", "title": "Table I test", "out": str(tmp_path / "out"),
        "demos": {"tasks": "AF", "train": 10, "val": 2}, "unseen": "I",
        "fit": {"budget_minutes": 10, "ckpt_every": 1000},
        "select": {"episodes": 10},
        "methods": {"lovmm": {"seeds": [0, 1]}, "cliport": {"seeds": [0, 1]}},
        "untrained": "configs/tiny.yaml",
        "test": {"test_last": True, "sets": {"seen": {"episodes": 4}, "tabletop-seen": {"episodes": 4},
                                             "unseen": {"episodes": 4}, "unseen-fnr": {"episodes": 4}}},
        "goals": [{"name": "lovmm_mean_tsr_at_least_50", "set": "seen", "method": "lovmm", "mean_at_least": 50},
                  {"name": "above_cliport", "set": "seen", "a": "lovmm", "b": "cliport", "above": 0},
                  {"name": "difference_to_cliport_ci_excludes_0", "set": "seen", "a": "lovmm", "b": "cliport",
                   "difference_ci_excludes_0": True},
                  {"name": "household_at_least_80pct_of_tabletop", "method": "lovmm",
                   "household_over_tabletop_at_least": 0.8}],
    }
    cfg = xcfg.merge(cfg, over)
    path = tmp_path / "exp.yaml"
    path.write_text(yaml.safe_dump(cfg, sort_keys=False))
    return path


def fake_eval(folder: Path, method: str, tasks: dict[str, float], labels: dict, n: int = 4, n_demos: int = 10) -> None:
    nav = "fnr" if labels.get("navigation") == "fnr" else "map"
    atomic_write_json(folder / "run.json", {"method": method, "n": n_demos, "nav": nav, "split": "test",
                                            "checkpoint": str(folder)})
    for task, tsr in tasks.items():
        for e in range(n):
            atomic_write_json(folder / "episodes" / task / f"{e:06d}.json",
                              {"task": task, "seed": e, "tsr": tsr, "split": "test", "labels": labels,
                               "method": method, "steps": [{"ok": tsr > 0}]})


def model(exp, row, seed=None):
    return next(m for m in protocol.models(exp, with_last=True)
                if m.row == row and (m.run is None or m.run.seed == seed))


# --- configs ---------------------------------------------------------------------------------------


def test_the_shipped_experiment_configs_load_and_plan(capsys, tmp_path):
    for name in ("table1", "table3", "demos_grid"):
        path = REPO / "configs" / "experiments" / f"{name}.yaml"
        for tiny in (False, True):
            exp = xcfg.load_experiment(path, tiny=tiny)
            assert protocol.fit_jobs(exp) and protocol.test_jobs(exp)
    exp = xcfg.load_experiment(REPO / "configs" / "experiments" / "table1.yaml")
    assert [len(m.seeds) for m in exp.methods.values()] == [5, 5, 2] and exp.select_episodes == 10
    grid = xcfg.load_experiment(REPO / "configs" / "experiments" / "demos_grid.yaml")
    assert grid.demos == [1, 10, 100] and {r.n for r in protocol.runs(grid)} == {1, 10, 100}
    # (an empty --out: the dry run lists the jobs still to run, and the checkout's own runs/ may hold some)
    assert experiment_main([str(REPO / "configs" / "experiments" / "table1.yaml"), "--dry-run",
                            "--out", str(tmp_path / "table1")]) == 0
    out = capsys.readouterr().out
    for phrase in ("## demos: 16 job(s)", "## fit: 12 job(s)", "## select: 12 job(s)", "## test: ",
                   "lovmm fit --config configs/tiny.yaml --config configs/plugins/se3_local_fine.yaml",
                   "--method=lovmm-se3fine", "--trainer.callbacks.minutes=10.0", "--checkpoint.every_n_train_steps=1000",
                   "--split val --episodes 10", "--tasks A,B,C,D,E,F,G,H --episodes 50 --split test",
                   "--no-extra-step", "untrained:configs/tiny.yaml", "estimated wall time"):
        assert phrase in out, phrase


@pytest.mark.parametrize("over, match", [
    ({"bogus": 1}, "unknown key"),
    ({"methods": {"gpt": {"seeds": [0]}}}, "method config of 'gpt'"),
    ({"methods": {"lovmm": {"seeds": "0,1"}}}, "seeds must be a list"),
    ({"test": {"sets": {"everything": {"episodes": 3}}}}, "is not a set"),
    ({"demos": {"tasks": "AZ"}}, "letters A-P"),
    ({"fit": {"budget_minutes": 90}}, r"budget_minutes must be in \(0, 60\]"),
    ({"reference": "cliport-bf16"}, "not one of methods"),
    ({"select": {"by": "luck"}}, "select.by"),
    ({"methods": {"lovmm": {"seeds": [0], "n": [100]}}}, r"methods.lovmm.n names \[100\], not in demos.train"),
    ({"methods": {"lovmm": {"seeds": [0], "demos": 3}}}, r"methods.lovmm: unknown key\(s\) demos"),
    ({"test": {"sets": {"seen": {"episodes": 4, "n": [5]}}}}, "test.sets.seen.n must be a list of demo counts"),
    ({"test": {"sets": {"seen": {"episodes": 4, "episodes_by_n": {10: 0}}}}}, "episodes_by_n maps demo counts"),
    ({"test": {"sets": {"unseen": {"episodes": 4, "methods": ["lovm"]}}}}, r"test.sets.unseen.methods must be a list of methods"),
    ({"test": {"sets": {"unseen": {"episodes": 4, "epsiodes": 3}}}}, r"test.sets.unseen: unknown key\(s\) epsiodes"),
])
def test_a_bad_config_is_one_clear_error(tmp_path, over, match):
    with pytest.raises(xcfg.ExperimentConfigError, match=match):
        xcfg.load_experiment(write_config(tmp_path, **over))


def test_the_command_line_reports_a_bad_config_in_one_line(tmp_path, capsys):
    assert experiment_main([str(tmp_path / "missing.yaml"), "--dry-run"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("lovmm experiment: error: experiment config") and "does not exist" in err[0]
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: [unclosed\n")
    assert experiment_main([str(bad), "--dry-run"]) == 2
    assert "is not valid YAML" in capsys.readouterr().err


def test_set_overrides_and_tiny(tmp_path):
    path = write_config(tmp_path, tiny={"demos": {"train": 1}, "methods": {"cliport": None}})
    exp = xcfg.load_experiment(path, tiny=True, sets=["fit.budget_minutes=5", "methods.lovmm.seeds=[3]"])
    assert exp.demos == [1] and list(exp.methods) == ["lovmm"] and exp.methods["lovmm"].seeds == [3]
    assert exp.budget_minutes == 5
    with pytest.raises(xcfg.ExperimentConfigError, match="--set takes KEY=VALUE"):
        xcfg.load_experiment(path, sets=["fit.budget_minutes"])
    with pytest.raises(xcfg.ExperimentConfigError, match="no 'tiny' block"):
        xcfg.load_experiment(write_config(tmp_path), tiny=True)


# --- resume by content -------------------------------------------------------------------------------


def test_a_changed_config_is_a_new_run_and_an_unchanged_one_the_same(tmp_path):
    exp = xcfg.load_experiment(write_config(tmp_path))
    again = xcfg.load_experiment(write_config(tmp_path))
    assert [r.key for r in protocol.runs(exp)] == [r.key for r in protocol.runs(again)]
    longer = xcfg.load_experiment(write_config(tmp_path, fit={"budget_minutes": 20}))
    assert not {r.key for r in protocol.runs(exp)} & {r.key for r in protocol.runs(longer)}
    # a method config whose file content changes is a new run too (the key covers the configs' bytes)
    method = tmp_path / "mine.yaml"
    tiny_copy = tmp_path / "tiny_copy.yaml"
    tiny_copy.write_text((REPO / "configs" / "tiny.yaml").read_text())
    method.write_text(f"name: mine\nconfigs: [{tiny_copy}]\n")
    one = xcfg.load_experiment(write_config(tmp_path, methods={"lovmm": None, "cliport": None,
                                                                 "mine": {"config": str(method), "seeds": [0]}},
                                            reference="mine"))
    key = protocol.runs(one)[0].key
    tiny_copy.write_text(tiny_copy.read_text() + "\n# a comment changes the bytes\n")
    assert protocol.runs(one)[0].key != key
    # different runs, different folders: nothing of one is resumed into the other
    assert protocol.runs(exp)[0].folder(exp, "train") != protocol.runs(longer)[0].folder(longer, "train")


def test_a_stopped_fit_resumes_from_its_last_checkpoint_and_a_finished_job_is_skipped(tmp_path):
    exp = xcfg.load_experiment(write_config(tmp_path, methods={"cliport": None}))
    jobs = protocol.fit_jobs(exp)
    ckpts = protocol.runs(exp)[0].folder(exp, "train") / "checkpoints"
    ckpts.mkdir(parents=True)
    (ckpts / "step-1000.ckpt").write_bytes(b"x")
    (ckpts / "last.ckpt").write_bytes(b"x")
    jobs = protocol.fit_jobs(exp)
    assert jobs[0].resume_args == [f"--ckpt_path={ckpts / 'last.ckpt'}"] and not jobs[1].resume_args
    assert jobs[0].key == protocol.fit_jobs(exp, fresh=True)[0].key  # resuming is the same job
    atomic_write_json(jobs[0].done, {"key": jobs[0].key})
    assert jobs[0].finished() and not jobs[1].finished()
    atomic_write_json(jobs[0].done, {"key": "another config"})
    assert not jobs[0].finished()


def test_a_run_the_wall_cap_stopped_is_topped_up_not_left_finished(tmp_path):
    import torch

    exp = xcfg.load_experiment(write_config(tmp_path, methods={"cliport": None}))
    for run, used in zip(protocol.runs(exp), (600.0, 240.0)):
        ckpts = run.folder(exp, "train") / "checkpoints"
        ckpts.mkdir(parents=True)
        torch.save({"global_step": 100 + run.seed, "callbacks": {"CpuTimeBudget": {"used_s": used}}}, ckpts / "last.ckpt")
    for job in protocol.fit_jobs(exp):
        atomic_write_json(job.done, {"key": job.key})
    assert protocol.short_fits(exp) == ["lovmm-seed1-n10 (4.00 of 10 CPU min, step 101)"]
    assert [j.finished() for j in protocol.fit_jobs(exp)] == [True, False]
    assert report.training_summary(exp)["lovmm-seed1-n10"] == {"steps": 101, "cpu_minutes": 4.0,
                                                                "cpus": {"not recorded": 4.0}, "method": "lovmm", "n": 10}


def test_runs_of_one_config_whose_steps_are_far_apart_are_named():
    t = {f"lovmm-seed{i}-n100": {"steps": st, "cpu_minutes": 10.0, "method": "lovmm", "n": 100}
         for i, st in enumerate((4060, 2527, 2478))}
    t["cliport-seed0-n100"] = {"steps": 3149, "cpu_minutes": 10.0, "method": "cliport", "n": 100}
    t["cliport-seed1-n100"] = {"steps": 3500, "cpu_minutes": 10.0, "method": "cliport", "n": 100}
    t["cliport-seed2-n100"] = {"steps": 900, "cpu_minutes": 2.5, "method": "cliport", "n": 100}  # still training
    assert report.uneven_steps(t, 10.0) == ["lovmm n = 100: 2478 to 4060 steps"]


def test_the_training_table_names_the_cpu_each_run_trained_on_and_says_when_they_differ(tmp_path):
    """A grid that spans sessions may train on two CPU models, whose CPU minutes buy different steps."""
    import torch

    exp = xcfg.load_experiment(write_config(tmp_path, methods={"cliport": None}))
    zen3, zen5 = "AMD EPYC (family 25, model 1)", "AMD EPYC (family 26, model 2)"
    attempts = ([{"cpu": zen5, "from_step": 0, "cpu_s": 600.0}],
                [{"cpu": zen3, "from_step": 0, "cpu_s": 240.0}, {"cpu": zen5, "from_step": 900, "cpu_s": 360.0}])
    for run, att in zip(protocol.runs(exp), attempts):
        ckpts = run.folder(exp, "train") / "checkpoints"
        ckpts.mkdir(parents=True)
        torch.save({"global_step": 2000, "callbacks": {"CpuTimeBudget": {"used_s": 600.0, "attempts": att}}},
                   ckpts / "last.ckpt")
    training = report.training_summary(exp)
    assert training["lovmm-seed0-n10"]["cpus"] == {zen5: 10.0}
    assert training["lovmm-seed1-n10"]["cpus"] == {zen3: 4.0, zen5: 6.0}
    rep = report.build_report(exp, {"total": 1.0}, [], [], "lovmm experiment x")
    assert rep["training"] == training
    md = report.markdown(rep)
    assert f"| lovmm-seed0-n10 | 2000 | 10.0 | {zen5} |" in md
    assert f"| lovmm-seed1-n10 | 2000 | 10.0 | {zen3} 4.0 min + {zen5} 6.0 min |" in md
    assert "trained on 2 CPU models" in md
    assert "very different steps" not in md  # (both reached 2000)
    rep["training"] = {k: {**v, "cpus": {zen5: 10.0}} for k, v in training.items()}
    assert "CPU models" not in report.markdown(rep)


# --- the pool -------------------------------------------------------------------------------------


def _parse_jobs(tmp_path: Path, n: int = 3) -> list[Job]:
    return [Job(f"p{i}", ["parse", f"pack the mug {i} from the sofa to the box", "--json"],
                tmp_path / "logs" / f"p{i}.log", tmp_path / "done" / f"p{i}.json") for i in range(n)]


def test_the_pool_runs_each_job_once_and_names_a_failure(tmp_path):
    pool = Pool("local", parallel=2, cwd=REPO, quiet=True)
    jobs = _parse_jobs(tmp_path)
    assert len(pool.run("parse", jobs)) == 3 and all(j.finished() for j in jobs)
    from lovmm.models.precision import cpu_label

    assert json.loads(jobs[0].done.read_text())["cpu"] == cpu_label()  # the machine it ran on
    assert pool.run("parse", _parse_jobs(tmp_path)) == []  # finished before: nothing runs again
    bad = Job("bad", ["parse", "--parser", "no-such-parser", "x"], tmp_path / "logs" / "bad.log", tmp_path / "bad.json")
    with pytest.raises(JobError, match=r"parse failed: bad \(exit 2; .*bad\.log.*rerun the same command to resume"):
        pool.run("parse", [bad])
    assert not bad.finished()
    with pytest.raises(JobError, match="unknown job backend"):
        Pool("slurm")
    assert [j.name for j in shard_of(jobs, "2/2")] == ["p1"] and shard_of(jobs, None) == jobs
    with pytest.raises(JobError, match="--shard takes K/N"):
        shard_of(jobs, "3/2")


def test_the_ray_backend_runs_the_same_jobs_as_local(tmp_path):
    ray = pytest.importorskip("ray")
    local, remote = tmp_path / "local", tmp_path / "ray"
    Pool("local", parallel=2, cwd=REPO, quiet=True).run("parse", _parse_jobs(local))
    try:
        Pool("ray", parallel=2, cwd=REPO, quiet=True).run("parse", _parse_jobs(remote))
    finally:
        ray.shutdown()

    def outputs(root: Path) -> list[str]:
        return [json.dumps(json.loads((root / "logs" / f"p{i}.log").read_text().split("\n", 1)[1]), sort_keys=True)
                for i in range(3)]

    assert outputs(local) == outputs(remote) and all(j.finished() for j in _parse_jobs(remote))


def test_content_key_covers_the_config_files(tmp_path):
    c = tmp_path / "c.yaml"
    c.write_text("a: 1\n")
    k1 = content_key(["fit", "--config", str(c)])
    assert content_key(["fit", "--config", str(c), "--ckpt_path=/x/last.ckpt"]) == k1
    c.write_text("a: 2\n")
    assert content_key(["fit", "--config", str(c)]) != k1


def test_a_run_has_the_same_key_in_a_checkout_at_another_path(tmp_path, monkeypatch):
    """The key hashes the config paths as written and the bytes read from the checkout: a clone or
    worktree elsewhere finds the same finished runs; a changed config byte is still a new run."""
    exp = xcfg.load_experiment(write_config(tmp_path))
    here = [r.key for r in protocol.runs(exp)]
    clone = tmp_path / "elsewhere" / "lovmm"
    for run_cfg in {c for m in exp.methods.values() for c in m.configs} | {exp.data_config, exp.logger}:
        (clone / run_cfg).parent.mkdir(parents=True, exist_ok=True)
        (clone / run_cfg).write_bytes((REPO / run_cfg).read_bytes())
    monkeypatch.setattr(protocol, "REPO", clone)
    assert [r.key for r in protocol.runs(exp)] == here
    (clone / exp.data_config).write_bytes((REPO / exp.data_config).read_bytes() + b"# changed\n")
    assert not set(here) & {r.key for r in protocol.runs(exp)}


# --- the report -----------------------------------------------------------------------------------


def test_the_report_reads_the_evaluation_folders(tmp_path):
    exp = xcfg.load_experiment(write_config(tmp_path))
    level = {("lovmm", 0): 0.6, ("lovmm", 1): 0.8, ("cliport", 0): 0.3, ("cliport", 1): 0.4}
    for (method, seed), v in level.items():
        m = model(exp, method, seed)
        fake_eval(protocol.eval_folder(exp, "seen", m), f"{method}-seed{seed}",
                  {"bedroom-sofa-pack-boxes": v, "livingroom-carpet-bed-put-block-in-bowl": v / 2}, HOUSE)
        fake_eval(protocol.eval_folder(exp, "tabletop-seen", m), f"{method}-seed{seed}",
                  {"sofa-pack-boxes": v, "carpet-bed-put-block-in-bowl": v}, TABLE)
    fake_eval(protocol.eval_folder(exp, "seen", model(exp, "untrained")), "untrained",
              {"bedroom-sofa-pack-boxes": 0.0, "livingroom-carpet-bed-put-block-in-bowl": 0.0},
              {**HOUSE, "manipulation": "untrained"})
    rep = report.build_report(exp, {"total": 1.0}, protocol_plan(exp), [], "lovmm experiment x")
    seen = rep["sets"]["seen"]
    lov = seen["methods"]["lovmm"]
    assert lov["per_seed"]["0"]["mean"] == pytest.approx(45.0) and lov["per_seed"]["1"]["mean"] == pytest.approx(60.0)
    assert lov["mean"] == pytest.approx(52.5) and lov["train_seeds"] == 2
    assert seen["methods"]["untrained"]["per_seed"]["untrained"]["mean"] == 0.0
    assert seen["differences"]["lovmm"]["cliport"]["mean"] == pytest.approx(52.5 - 26.25)
    assert seen["labels"]["lovmm"] == HOUSE and rep["sets"]["unseen"] is None and rep["sets"]["table6"] is None
    hvt = rep["household_vs_tabletop"]["lovmm"]
    assert hvt["A"] == {"household": 70.0, "tabletop": 70.0, "ratio": 1.0} and hvt["F"]["ratio"] == pytest.approx(0.5)
    goals = rep["goals"]
    assert goals["lovmm_mean_tsr_at_least_50"] and goals["above_cliport"] and goals["difference_to_cliport_ci_excludes_0"]
    assert goals["household_at_least_80pct_of_tabletop"] == {"A": True, "F": False}
    md = report.markdown(rep)
    assert "| LOVMM (tiny) | 45.0 | 60.0 | – | **52.5** |" in md and "| Untrained | – | – | 0.0 | **0.0** |" in md
    assert "| LOVMM (tiny) - CLIPort (tiny baseline config) |" in md
    assert "Labels (what was oracle or ground truth): observation = the robot's own view" in md
    assert "| LOVMM (tiny) | 70.0 / 70.0 | 35.0 / 70.0 |" in md
    # the plan: 4 demo runs (A, F x train, val), 4 fits, 4 selections, then per set every model
    # (seen: 4 selected + 4 last + untrained; the other three sets: 4 + untrained)
    assert len(rep["commands"]) == 4 + 4 + 4 + 9 + 3 * 5
    assert sum("--nav fnr" in c for c in rep["commands"]) == 5


def test_each_set_gets_its_own_tables_folder_so_sets_on_the_same_episodes_are_not_merged(tmp_path):
    """seen and seen-no-extra test the same checkpoints on the same episodes: each set's tables folder
    holds its own records (one merged folder would keep one set's copy of each episode)."""
    from lovmm.eval.experiment.cli import write_outputs

    exp = xcfg.load_experiment(write_config(tmp_path, test={"test_last": False, "sets": {
        "seen": {"episodes": 4}, "seen-no-extra": {"episodes": 4}, "tabletop-seen": None, "unseen": None,
        "unseen-fnr": None}}))
    m = model(exp, "lovmm", 0)
    fake_eval(protocol.eval_folder(exp, "seen", m), "lovmm-seed0", {"bedroom-sofa-pack-boxes": 0.75}, HOUSE)
    fake_eval(protocol.eval_folder(exp, "seen-no-extra", m), "lovmm-seed0", {"bedroom-sofa-pack-boxes": 0.25}, HOUSE)
    rep = report.build_report(exp, {"total": 1.0}, [], [], "x")
    write_outputs(exp, rep, publish=False)
    assert "75.0" in (exp.root / "tables" / "seen" / "tables.md").read_text()
    no_extra = (exp.root / "tables" / "seen-no-extra" / "tables.md").read_text()
    assert "25.0" in no_extra and "75.0" not in no_extra
    assert (exp.root / "tables" / "seen-no-extra" / "phases.png").read_bytes()[:4] == b"\x89PNG"
    assert not (exp.root / "tables" / "tables.md").exists()


def test_the_review_phase_writes_each_sets_failure_classes(tmp_path):
    exp = xcfg.load_experiment(write_config(tmp_path))
    for seed, v in ((0, 0.5), (1, 1.0)):
        m = model(exp, "lovmm", seed)
        fake_eval(protocol.eval_folder(exp, "seen", m), f"lovmm-seed{seed}", {"bedroom-sofa-pack-boxes": v}, HOUSE)
    path = write_config(tmp_path)
    assert experiment_main([str(path), "--phase", "review", "--strips", "0"]) == 0
    md = (exp.root / "review" / "seen" / "review.md").read_text()
    assert "## lovmm n=10" in md and "| A | 8 | 50.0 |" in md  # 4 episodes per seed, seed 0's all partial
    assert "Command: `lovmm experiment table1 --phase review (set seen)`" in md
    assert not (exp.root / "review" / "unseen").exists()  # nothing evaluated there


def test_the_6dof_tasks_are_reported_under_both_success_checks(tmp_path):
    exp = xcfg.load_experiment(write_config(tmp_path, demos={"tasks": "GH"}))
    for method, seed in (("lovmm", 0), ("lovmm", 1)):
        folder = protocol.eval_folder(exp, "seen", model(exp, method, seed))
        fake_eval(folder, f"{method}-seed{seed}", {"livingroom-carpet-bed-pack-shapes-6dof": 0.5,
                                                   "livingroom-carpet-bed-put-block-in-bowl-6dof": 0.25}, HOUSE)
        for path in folder.glob("episodes/*/*.json"):  # the planar check counts more of the same episodes
            rec = json.loads(path.read_text())
            atomic_write_json(path, {**rec, "tsr_planar": min(1.0, rec["tsr"] * 2)})
    rep = report.build_report(exp, {"total": 1.0}, protocol_plan(exp), [], "lovmm experiment x")
    rows = rep["six_dof_checks"]["seen"]["lovmm"]
    assert rows["G"] == {"seated": 50.0, "planar": 100.0, "episodes": 8}
    assert rows["H"] == {"seated": 25.0, "planar": 50.0, "episodes": 8}
    assert "| LOVMM (tiny) | 50.0 / 100.0 | 25.0 / 50.0 |" in report.markdown(rep)


def protocol_plan(exp):
    from lovmm.eval.experiment.cli import plan

    return plan(exp)


def test_table6_pairs_the_fnr_runs_with_the_reference_on_the_map(tmp_path):
    exp = xcfg.load_experiment(write_config(tmp_path, demos={"tasks": "A"}, unseen="IJ", untrained=False))
    fnr = {**HOUSE, "embedder": "none", "navigation": "fnr"}
    tasks = ("guestroom-bed-table-organize-bottles", "laundry-bathroom-basket-pack-shoes")
    for seed in (0, 1):
        lov, cli = model(exp, "lovmm", seed), model(exp, "cliport", seed)
        fake_eval(protocol.eval_folder(exp, "unseen", lov), f"lovmm-seed{seed}", dict.fromkeys(tasks, 0.5), HOUSE)
        fake_eval(protocol.eval_folder(exp, "unseen", cli), f"cliport-seed{seed}", dict.fromkeys(tasks, 0.9), HOUSE)
        fake_eval(protocol.eval_folder(exp, "unseen-fnr", lov), f"lovmm-seed{seed}", dict.fromkeys(tasks, 0.25), fnr)
        # CLIPort's FNR run has one more episode per task than the others: it is left out
        fake_eval(protocol.eval_folder(exp, "unseen-fnr", cli), f"cliport-seed{seed}", dict.fromkeys(tasks, 0.0), fnr, n=5)
    rep = report.build_report(exp, {}, [], [], "x")
    t6 = rep["sets"]["table6"]
    assert list(t6["methods"]) == ["lovmm", "fnr+lovmm", "fnr+cliport"]  # CLIPort with the map is not a Table VI row
    assert t6["methods"]["lovmm"]["mean"] == pytest.approx(50.0) and t6["methods"]["fnr+lovmm"]["mean"] == pytest.approx(25.0)
    assert t6["differences"]["lovmm"]["fnr+cliport"]["mean"] == pytest.approx(50.0)
    assert {e for p in t6["methods"]["fnr+cliport"]["per_seed"].values() for e in p["episodes"].values()} == {4}
    md = report.markdown(rep)
    assert "## Table VI: unseen OVMM tasks I, J, FNR" in md
    assert "| FNR + CLIPort (tiny baseline config) | 0.0 | 0.0 | **0.0** |" in md
    per_task = t6["per_task_differences"]["lovmm"]
    assert per_task["fnr+lovmm"]["I"]["mean"] == pytest.approx(25.0) and per_task["fnr+cliport"]["J"]["mean"] == pytest.approx(50.0)
    assert "### Table VI per task: LOVMM (tiny) with the map minus each FNR row" in md


def test_a_grids_table6_is_its_fnr_models_against_the_reference_of_the_same_n(tmp_path):
    """In a grid whose FNR set tests the n = 100 models, the map row is the reference at n = 100, not
    its first n (which has no unseen episodes)."""
    exp = xcfg.load_experiment(write_config(
        tmp_path, demos={"tasks": "A", "train": [1, 100]}, unseen="I", untrained=False,
        test={"test_last": False, "sets": {"seen": {"episodes": 4}, "tabletop-seen": None,
                                           "unseen": {"episodes": 4, "n": [100]}, "unseen-fnr": {"episodes": 4, "n": [100]}}}))
    task = "guestroom-bed-table-organize-bottles"
    fnr = {**HOUSE, "embedder": "none", "navigation": "fnr"}
    for m in protocol.set_models(exp, "unseen"):
        fake_eval(protocol.eval_folder(exp, "unseen", m), f"{m.row}-seed{m.run.seed}", {task: 0.5}, HOUSE, n_demos=100)
    for m in protocol.set_models(exp, "unseen-fnr"):
        fake_eval(protocol.eval_folder(exp, "unseen-fnr", m), f"{m.row}-seed{m.run.seed}", {task: 0.25}, fnr, n_demos=100)
    t6 = report.build_report(exp, {}, [], [], "x")["sets"]["table6"]
    assert list(t6["methods"]) == ["lovmm@n100", "fnr+lovmm@n100", "fnr+cliport@n100"]
    assert t6["differences"]["lovmm@n100"]["fnr+cliport@n100"]["mean"] == pytest.approx(25.0)
    assert t6["per_task_differences"]["lovmm@n100"]["fnr+lovmm@n100"]["I"]["mean"] == pytest.approx(25.0)


def test_the_selection_and_the_last_checkpoint_are_reported_beside_the_chosen_one(tmp_path):
    exp = xcfg.load_experiment(write_config(tmp_path, methods={"cliport": None}))
    for run in protocol.runs(exp):
        ck = run.folder(exp, "train") / "checkpoints"
        best = "step-1000.ckpt" if run.seed == 0 else "last.ckpt"
        scores = [{"checkpoint": str(ck / "step-1000.ckpt"), "mean_tsr": 0.5 if run.seed == 0 else 0.4},
                  {"checkpoint": str(ck / "last.ckpt"), "mean_tsr": 0.45}]
        atomic_write_json(run.folder(exp, "select") / "selection.json",
                          {"best": next(s for s in scores if s["checkpoint"].endswith(best)), "scores": scores,
                           "episodes": 10})
    sel = report.selection_summary(exp)
    assert sel["lovmm"]["0"]["chosen"] == "step-1000.ckpt" and sel["lovmm"]["0"]["last_val_tsr"] == 45.0
    assert sel["lovmm"]["1"]["chosen"] == "last.ckpt" and sel["lovmm"]["1"]["scores"]["step-1000.ckpt"] == 40.0
    seen_jobs = [j.name for j in protocol.test_jobs(exp) if j.name.startswith("seen-")]
    assert "seen-lovmm@last-seed0" in seen_jobs and "seen-lovmm-seed0" in seen_jobs
    assert not any("@last" in j.name for j in protocol.test_jobs(exp) if not j.name.startswith("seen-"))
    rep = {"title": "t", "budget_minutes": 10, "demos": [10], "config": "c", "config_digest": "d", "cpu_model": "x",
           "methods": {"lovmm": {"label": "LOVMM (tiny)"}}, "sets": {}, "selection": sel, "select_episodes": 10}
    md = report.markdown(rep)
    assert "| LOVMM (tiny) seed 0 | step-1000.ckpt | 50.0 | 45.0 |" in md
    assert report.label(rep, "lovmm@last").endswith("last.ckpt")


def test_a_demo_count_grid_has_a_row_per_method_and_n(tmp_path):
    exp = xcfg.load_experiment(write_config(tmp_path, demos={"train": [1, 10]}, methods={"cliport": None}))
    rows = {m.row for m in protocol.models(exp)}
    assert rows == {"lovmm@n1", "lovmm@n10", "untrained"}
    fit = protocol.fit_jobs(exp)
    assert {a for j in fit for a in j.args if a.startswith("--data.init_args.n_demos")} == {
        "--data.init_args.n_demos=1", "--data.init_args.n_demos=10"}
    assert report.label({"methods": {"lovmm": {"label": "LOVMM"}}}, "lovmm@n10") == "LOVMM, n = 10"


def test_a_paper_grid_trains_each_method_on_its_n_and_tests_each_set_on_its_models(tmp_path):
    """Issue 25's grid in one config: the ablation trains at n = 100 only; Table II tests the n = 100
    models only; the n = 100 rows get 100 test episodes per task, the others 50, and the report keeps
    them (common episodes within each count)."""
    exp = xcfg.load_experiment(write_config(
        tmp_path, demos={"train": [1, 100]},
        methods={"cliport": None, "lovmm-3dof": {"seeds": [0], "n": [100]}},
        test={"test_last": False, "sets": {"seen": {"episodes": 50, "episodes_by_n": {100: 100}},
                                           "unseen": {"episodes": 50, "n": [100]},
                                           "tabletop-seen": None, "unseen-fnr": None}}))
    assert [(r.method, r.seed, r.n) for r in protocol.runs(exp)] == [
        ("lovmm", 0, 1), ("lovmm", 0, 100), ("lovmm", 1, 1), ("lovmm", 1, 100), ("lovmm-3dof", 0, 100)]
    episodes = {}
    for j in protocol.test_jobs(exp):
        episodes[j.name] = int(j.args[j.args.index("--episodes") + 1])
    assert episodes == {"seen-lovmm@n1-seed0": 50, "seen-lovmm@n100-seed0": 100, "seen-lovmm@n1-seed1": 50,
                        "seen-lovmm@n100-seed1": 100, "seen-lovmm-3dof@n100-seed0": 100, "seen-untrained": 50,
                        "unseen-lovmm@n100-seed0": 50, "unseen-lovmm@n100-seed1": 50,
                        "unseen-lovmm-3dof@n100-seed0": 50, "unseen-untrained": 50}
    for m in protocol.set_models(exp, "seen"):
        n = 4 if m.n == 100 else 2  # (a fake evaluation: 4 episodes where the config says 100, 2 where 50)
        fake_eval(protocol.eval_folder(exp, "seen", m), m.row, {"bedroom-sofa-pack-boxes": 0.5}, HOUSE, n=n)
    rep = report.build_report(exp, {"total": 1.0}, protocol_plan(exp), [], "lovmm experiment x")
    seen = rep["sets"]["seen"]["methods"]
    assert seen["lovmm@n100"]["per_seed"]["0"]["episodes"] == {"bedroom-sofa-pack-boxes": 4}
    assert seen["lovmm@n1"]["per_seed"]["0"]["episodes"] == {"bedroom-sofa-pack-boxes": 2}
    assert rep["sets"]["unseen"] is None  # nothing evaluated there yet


# --- end to end (slow) ---------------------------------------------------------------------------


def _experiment(out: Path, *extra: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "lovmm.cli", "experiment", "configs/experiments/table1.yaml",
                             "--tiny", "--out", str(out), *extra], cwd=REPO, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, start_new_session=True)


def _kill_when(proc: subprocess.Popen, out: Path, phase: str, timeout: float = 900) -> None:
    """kill -9 the experiment and every job it started once ``phase`` has begun."""
    logs = out / "logs"
    t0 = time.time()
    while time.time() - t0 < timeout:
        if logs.is_dir() and any(p.name.startswith(f"{phase}-") for p in logs.iterdir()):
            time.sleep(3)
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
            return
        if proc.poll() is not None:
            raise AssertionError(f"the experiment ended before its {phase} phase: {proc.stdout.read()[-2000:]}")
        time.sleep(0.5)
    raise AssertionError(f"no {phase} phase within {timeout} s")


def _comparable(rep: dict) -> dict:
    return {k: rep[k] for k in ("sets", "household_vs_tabletop", "goals")} | {
        "selection": {m: {s: {k: v for k, v in r.items()} for s, r in rs.items()} for m, rs in rep["selection"].items()},
        "steps": {k: v["steps"] for k, v in rep["training"].items()}}


@pytest.mark.slow
def test_tiny_table1_runs_end_to_end_and_resumes_after_kill_9_with_the_same_report(tmp_path):
    straight, killed = tmp_path / "straight", tmp_path / "killed"
    proc = _experiment(straight)
    assert proc.wait(timeout=1800) == 0, proc.stdout.read()[-3000:]
    want = json.loads((straight / "table1.json").read_text())
    assert want["sets"]["seen"]["methods"]["lovmm-se3fine"]["per_seed"]["0"]["episodes"] == {
        "livingroom-carpet-bed-put-block-in-bowl": 1}
    for phase in ("fit", "test"):
        _kill_when(_experiment(killed), killed, phase)
    proc = _experiment(killed)
    assert proc.wait(timeout=1800) == 0, proc.stdout.read()[-3000:]
    got = json.loads((killed / "table1.json").read_text())
    assert _comparable(got) == _comparable(want)
    # the last invocation ran no job that had finished before it (each done marker is older than it)
    ran = got["ran_now"]
    assert not any(" demos " in c for c in ran)
    # a rerun finds everything finished and only assembles the report
    proc = _experiment(killed)
    assert proc.wait(timeout=600) == 0
    assert json.loads((killed / "table1.json").read_text())["ran_now"] == []


def test_a_job_is_new_when_the_job_it_follows_finished_again(tmp_path):
    exp = xcfg.load_experiment(write_config(tmp_path, methods={"cliport": None}))
    run = protocol.runs(exp)[0]
    select_key = protocol.select_jobs(exp)[0].key
    test_key = next(j.key for j in protocol.test_jobs(exp) if j.name == "seen-lovmm-seed0")
    untrained = [j.key for j in protocol.test_jobs(exp) if "untrained" in j.name]
    atomic_write_json(run.folder(exp, "train") / "done.json", {"key": run.key, "finished": "later"})
    assert protocol.select_jobs(exp)[0].key != select_key  # a fit topped up: select again
    atomic_write_json(run.folder(exp, "select") / "selection.json", {"best": {"checkpoint": "step-2.ckpt"}})
    assert next(j.key for j in protocol.test_jobs(exp) if j.name == "seen-lovmm-seed0") != test_key
    # the untrained model follows no job: its keys stay
    assert [j.key for j in protocol.test_jobs(exp) if "untrained" in j.name] == untrained and untrained


# --- borrow: another experiment's runs as this one's rows --------------------------------------------


def _borrowing(tmp_path: Path, **over):
    """Table I-like "v4" at n = 10 (lovmm, cliport), and a grid at n = 1 and 10 that borrows its n = 10."""
    (tmp_path / "v4").mkdir(exist_ok=True)
    (tmp_path / "grid").mkdir(exist_ok=True)
    other = write_config(tmp_path / "v4", name="v4", out=str(tmp_path / "v4" / "out"),
                         test={"sets": {"tabletop-seen": None, "unseen": None, "unseen-fnr": None}})
    grid = write_config(tmp_path / "grid", **xcfg.merge({
        "name": "table1", "out": str(tmp_path / "grid" / "out"), "demos": {"train": [1, 10]},
        "methods": {"lovmm-3dof": {"seeds": [0]}},
        "test": {"sets": {"tabletop-seen": None, "unseen": None, "unseen-fnr": None}},
        "borrow": [{"experiment": str(other), "n": [10], "sets": {"seen": "seen"}}]}, over))
    return xcfg.load_experiment(grid), other


def test_a_borrowed_column_is_reported_but_never_trained_or_tested_here(tmp_path, monkeypatch):
    exp, other = _borrowing(tmp_path)
    own = [(r.method, r.seed, r.n) for r in protocol.runs(exp)]
    assert own == [("lovmm", 0, 1), ("lovmm", 1, 1), ("cliport", 0, 1), ("cliport", 1, 1),
                   ("lovmm-3dof", 0, 1), ("lovmm-3dof", 0, 10)]  # v4 has no 3-DoF run: trained here at n = 10
    borrowed = protocol.borrowed_runs(exp)
    assert [(r.method, r.seed, r.n) for r in borrowed] == [("lovmm", 0, 10), ("lovmm", 1, 10),
                                                            ("cliport", 0, 10), ("cliport", 1, 10)]
    v4 = xcfg.load_experiment(other)
    assert [r.key for r in borrowed] == [r.key for r in protocol.runs(v4)]  # the same folders as v4's own
    assert not any("@n10-seed" in j.name and "3dof" not in j.name for j in protocol.test_jobs(exp))
    assert all(str(tmp_path / "v4") not in " ".join(j.argv) for j in protocol.fit_jobs(exp) + protocol.test_jobs(exp))
    # v4 tested its runs (selected and last); the grid tested its own
    for m in protocol.set_models(v4, "seen"):
        if m.run is not None:
            fake_eval(protocol.eval_folder(v4, "seen", m), f"{m.row}-seed{m.run.seed}", {"bedroom-sofa-pack-boxes": 0.75},
                      HOUSE, n_demos=m.n)
    for m in protocol.set_models(exp, "seen"):
        if not protocol.is_borrowed(m):
            name = m.row if m.run is None else f"{m.row}-seed{m.run.seed}"
            fake_eval(protocol.eval_folder(exp, "seen", m), name, {"bedroom-sofa-pack-boxes": 0.25}, HOUSE, n_demos=m.n)
    rep = report.build_report(exp, {"total": 1.0}, protocol_plan(exp), [], "lovmm experiment x")
    seen = rep["sets"]["seen"]
    assert seen["methods"]["lovmm@n10"]["mean"] == 75.0 and seen["methods"]["cliport@n10@last"]["mean"] == 75.0
    assert seen["methods"]["lovmm@n1"]["mean"] == 25.0 and seen["methods"]["lovmm-3dof@n10"]["mean"] == 25.0
    assert seen["differences"]["lovmm@n10"]["lovmm-3dof@n10"]["mean"] == pytest.approx(50.0)  # paired across the two
    b = rep["borrowed"][0]
    assert b["experiment"] == "v4" and b["n"] == [10] and b["methods"] == ["lovmm", "cliport"] and len(b["runs"]) == 4
    md = report.markdown(rep)
    assert "Borrowed: the rows of lovmm, cliport at n = 10 are experiment `v4`'s" in md
    assert "## Against the paper's LOVMM, n = 10" in md and "| LOVMM (paper) | 19.7 |" in md
    assert rep["paper"]["10"]["at_or_above"] == {"A": True} and rep["paper"]["1"]["at_or_above"] == {"A": False}
    from lovmm.eval import plots
    from lovmm.eval.experiment.cli import write_outputs

    drawn = {}
    real = plots.plot_tsr_against_n
    monkeypatch.setattr(plots, "plot_tsr_against_n", lambda series, *a, **k: drawn.update(series) or real(series, *a, **k))
    write_outputs(exp, rep, publish=False)
    png = exp.root / "fig5_tsr_vs_demos.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert {k: sorted(p[0] for p in v) for k, v in drawn.items()} == {
        "LOVMM (tiny)": [1, 10], "CLIPort (tiny baseline config)": [1, 10], "LOVMM 3-DoF ablation (tiny)": [1, 10]}
    # Fig. 5 is about n: a method tested at one n only (a grid's Table III ablation) is not drawn
    rep["sets"]["seen"]["methods"].pop("lovmm-3dof@n1")
    drawn.clear()
    write_outputs(exp, rep, publish=False)
    assert sorted(drawn) == ["CLIPort (tiny baseline config)", "LOVMM (tiny)"]
    tables = (exp.root / "tables" / "seen" / "tables.md").read_text()
    assert "75.0" in tables and "25.0" in tables  # the phase tables hold the borrowed folders too


def test_a_borrowed_run_made_from_another_checkout_is_found_by_its_folder(tmp_path):
    exp, other = _borrowing(tmp_path)
    v4 = xcfg.load_experiment(other)
    run = protocol.runs(v4)[0]
    moved = run.folder(v4, "train").with_name(f"n10-seed{run.seed}-0123abcd")
    moved.mkdir(parents=True)
    assert protocol.borrowed_runs(exp)[0].key == "0123abcd"
    moved.with_name(f"n10-seed{run.seed}-4567ef01").mkdir()
    with pytest.raises(xcfg.ExperimentConfigError, match="has 2 runs in"):
        protocol.borrowed_runs(exp)


@pytest.mark.parametrize("over, match", [
    ({"fit": {"budget_minutes": 20}}, "budget_minutes differs"),
    ({"select": {"episodes": 3}}, "select_episodes differs"),
    ({"test": {"sets": {"seen": {"episodes": 5}}}}, "test n = 10 differently"),
    ({"borrow": [{"experiment": "x.yaml", "n": [10], "sets": {"seen": "seen"}, "from": 1}]}, r"unknown key\(s\) from"),
    ({"demos": {"train": [1, 100]}}, r"n = 10 must be in demos.train of both"),
])
def test_a_borrow_that_would_mix_protocols_is_one_clear_error(tmp_path, over, match):
    if "borrow" in over:
        over["borrow"][0]["experiment"] = str(tmp_path / "v4" / "exp.yaml")
    with pytest.raises(xcfg.ExperimentConfigError, match=match):
        _borrowing(tmp_path, **over)


def test_a_relocated_out_relocates_the_borrowed_experiments_relative_out(tmp_path):
    (tmp_path / "v4").mkdir()
    other = write_config(tmp_path / "v4", name="v4", out="runs/experiments/v4")
    grid = write_config(tmp_path, name="grid", out="runs/experiments/grid", demos={"train": [1, 10]},
                        borrow=[{"experiment": str(other), "n": [10], "sets": {"seen": "seen"}}])
    assert xcfg.load_experiment(grid).borrow[0].experiment.root == REPO / "runs/experiments/v4"
    moved = xcfg.load_experiment(grid, out=str(tmp_path / "else" / "runs/experiments/grid"))
    assert moved.borrow[0].experiment.root == tmp_path / "else" / "runs/experiments/v4"


def test_a_set_with_a_methods_list_tests_only_those_methods(tmp_path):
    exp = xcfg.load_experiment(write_config(tmp_path, test={"sets": {"unseen": {"episodes": 4, "methods": ["cliport"]}}}))
    assert {m.row for m in protocol.set_models(exp, "unseen")} == {"cliport", "untrained"}
    assert {m.row for m in protocol.set_models(exp, "seen")} >= {"lovmm", "cliport"}
    assert not [j for j in protocol.test_jobs(exp) if j.name.startswith("unseen-lovmm")]


def test_wall_time_per_phase_is_the_union_of_the_finished_jobs_runs(tmp_path):
    """Two jobs running side by side count once, the gap between two sessions not at all, and a
    job without a done marker not at all."""
    from lovmm.eval.experiment.cli import phase_walls, status_lines
    from lovmm.eval.jobs import done_times, wall_seconds

    assert wall_seconds([(0, 10), (5, 12), (100, 110), (101, 105)]) == 22.0
    assert wall_seconds([]) == 0.0
    exp = xcfg.load_experiment(write_config(tmp_path))
    fits = protocol.fit_jobs(exp)
    for job, (end, secs) in zip(fits[:3], (("2026-12-24T08:00:00Z", 600), ("2026-12-24T08:05:00Z", 600),
                                           ("2026-12-25T09:00:00Z", 1800))):
        atomic_write_json(job.done, {"key": job.key, "seconds": secs, "finished": end})
    assert len(done_times(fits)) == 3
    walls = phase_walls(exp)
    assert walls == {"fit": {"wall_h": round((900 + 1800) / 3600, 3), "job_h": round(3000 / 3600, 3), "jobs": 3}}
    assert "; wall 0.75 h while its finished jobs ran (their own 0.83 h)" in status_lines(exp, parallel=2)[2]
    md = report._wall_lines(walls)
    assert "| fit | 3 | 0.75 | 0.83 |" in md


def test_status_counts_the_jobs_and_episodes_done_and_names_what_runs(tmp_path):
    from lovmm.eval.experiment.cli import status_lines

    exp = xcfg.load_experiment(write_config(tmp_path))
    fit = protocol.fit_jobs(exp)[0]
    atomic_write_json(fit.done, {"key": fit.key})
    test = protocol.test_jobs(exp)[0]
    out = Path(test.args[test.args.index("--out") + 1])
    for e in range(3):
        atomic_write_json(out / "episodes" / "bedroom-sofa-pack-boxes" / f"{e:06d}.json", {"tsr": 1.0})
    test.log.parent.mkdir(parents=True, exist_ok=True)
    test.log.write_text("running\n")
    lines = status_lines(exp, parallel=2)
    want = sum(int(j.args[j.args.index("--episodes") + 1]) * len(j.args[j.args.index("--tasks") + 1].split(","))
               for j in protocol.test_jobs(exp))
    assert lines[1] == "demos: 0/4 job(s) done" and lines[2] == "fit: 1/4 job(s) done"
    assert lines[3] == "  fits trained on: not recorded (1)"  # a done marker from before lovmm named the CPU
    assert lines[5].startswith(f"test: 0/{len(protocol.test_jobs(exp))} job(s) done; 3/{want:,} episodes; running now: {test.name}")
    assert lines[-1].startswith("left: about ") and "2 job(s) at once" in lines[-1]
    assert experiment_main([str(write_config(tmp_path)), "--status"]) == 0

    # fits that trained on another CPU model than this machine's: the status says so
    from lovmm.models.precision import cpu_label

    atomic_write_json(fit.done, {"key": fit.key, "cpu": "Some CPU (family 1, model 2)"})
    note = status_lines(exp, parallel=2)[3]
    assert note.startswith("  fits trained on: Some CPU (family 1, model 2) (1); this machine is ")
    assert "would get different steps from the same CPU minutes" in note
    atomic_write_json(fit.done, {"key": fit.key, "cpu": cpu_label()})
    assert status_lines(exp, parallel=2)[3] == f"  fits trained on: {cpu_label()} (1)"


def test_a_report_before_the_test_phase_has_finished_says_it_is_partial_per_set(tmp_path):
    """A report rebuilt while tests still run (to commit a table as it completes) names every set
    whose test jobs are not all done, with its jobs and episodes; a finished set says nothing."""
    exp = xcfg.load_experiment(write_config(tmp_path, test={"test_last": False, "sets": {
        "seen": {"episodes": 4}, "tabletop-seen": None, "unseen": {"episodes": 4}, "unseen-fnr": None}}))
    for seed in (0, 1):
        fake_eval(protocol.eval_folder(exp, "seen", model(exp, "lovmm", seed)), f"lovmm-seed{seed}",
                  {"bedroom-sofa-pack-boxes": 0.5}, HOUSE)
    rep = report.build_report(exp, {}, [], [], "x")
    seen_jobs = protocol.set_test_jobs(exp, "seen")
    assert len(seen_jobs) == 5 and {j.name for j in seen_jobs} < {j.name for j in protocol.test_jobs(exp)}
    # 2 of 5 models wrote 4 of their 8 episodes (2 tasks x 4); none is done
    assert rep["progress"]["seen"] == {"jobs": 5, "done": 0, "episodes": 8, "planned": 40}
    assert rep["progress"]["unseen"] == {"jobs": 5, "done": 0, "episodes": 0, "planned": 20}  # 4 runs + untrained, task I
    md = report.markdown(rep)
    assert "set `seen` 0 of 5 test jobs done, 8 of 40 episodes written" in md
    assert md.count("**Partial**") == 3  # the head, the seen table, the goals
    assert md.count("Each table scores the episodes") == 2 and md.count("The table scores the episodes") == 1
    for j in seen_jobs:
        atomic_write_json(j.done, {"key": j.key})
    rep = report.build_report(exp, {}, [], [], "x")
    assert rep["progress"]["seen"] == {"jobs": 5, "done": 5, "episodes": 40, "planned": 40}
    md = report.markdown(rep)
    seen_section = md[md.index("## Table I"):].split("\n## ")[0]
    assert "Partial" not in seen_section and "set `unseen` 0 of 5 test jobs done" in md
    for j in protocol.test_jobs(exp):
        atomic_write_json(j.done, {"key": j.key})
    assert "Partial" not in report.markdown(report.build_report(exp, {}, [], [], "x"))


def test_publishing_copies_fig5_and_each_sets_tables_beside_the_report(tmp_path):
    from lovmm.eval.experiment.cli import publish_figures, write_outputs

    exp = xcfg.load_experiment(write_config(tmp_path, test={"test_last": False, "sets": {
        "seen": {"episodes": 4}, "tabletop-seen": None, "unseen": {"episodes": 4}, "unseen-fnr": None}}))
    fake_eval(protocol.eval_folder(exp, "seen", model(exp, "lovmm", 0)), "lovmm-seed0",
              {"bedroom-sofa-pack-boxes": 0.75}, HOUSE)
    write_outputs(exp, report.build_report(exp, {}, [], [], "x"), publish=False)
    (exp.root / "fig5_tsr_vs_demos.png").write_bytes(b"\x89PNG fig5")
    results = tmp_path / "results"
    stale = results / "table1_tables" / "seen" / "old.md"
    stale.parent.mkdir(parents=True)
    stale.write_text("from an earlier report")
    written = publish_figures(exp, results)
    assert (results / "table1_fig5_tsr_vs_demos.png").read_bytes() == b"\x89PNG fig5"
    seen = results / "table1_tables" / "seen"
    assert "75.0" in (seen / "tables.md").read_text() and (seen / "phases.png").read_bytes()[:4] == b"\x89PNG"
    assert not stale.exists() and not list(seen.glob("*.csv")) and not list(seen.glob("*.json"))
    assert not (results / "table1_tables" / "unseen").exists()  # nothing evaluated there
    assert all(p.is_file() for p in written)


def test_each_methods_changes_win_over_the_data_config():
    """A method's configs after its base come after the data config, so an ablation of the data
    (no_aug: augmentations [none]) is not set back by configs/data/demos_household.yaml."""
    from lovmm.config import merge_configs

    exp = xcfg.load_experiment(xcfg.REPO / "configs" / "experiments" / "paper_grid.yaml")
    seen = {}
    for job in protocol.fit_jobs(exp):
        configs = [job.args[i + 1] for i, a in enumerate(job.args) if a == "--config"]
        method = next(a.split("=", 1)[1] for a in job.args if a.startswith("--method="))
        merged = merge_configs(configs)
        seen[method] = merged["data"]["init_args"]["augmentations"]
        # the data config changes no model key of the method's own configs
        assert merged["model"] == merge_configs(list(exp.methods[method].configs))["model"], method
    assert seen["lovmm-no-aug"] == ["none"]
    assert all(v == ["se2", "photometric"] for m, v in seen.items() if m != "lovmm-no-aug"), seen


def test_a_run_an_earlier_fit_command_wrote_is_reported_beside_the_current_one_and_never_rerun(tmp_path):
    """The grid's no-augmentation runs trained with augmentation (the data config came last); the fixed
    command has a new content key. The earlier runs' episodes are a labelled row, with what changed."""
    exp = xcfg.load_experiment(write_config(tmp_path, methods={"cliport": None}))
    current = next(r for r in protocol.runs(exp) if r.seed == 0)
    old = protocol.Run(current.method, 0, current.n, "0ldf1t00")
    for run, aug in ((current, ["none"]), (old, ["se2", "photometric"])):
        d = run.folder(exp, "train")
        atomic_write_json(d / "done.json", {"finished": "2026-12-24T14:12:17Z", "cpu": "x"})
        (d / "lovmm" / "version_0").mkdir(parents=True)
        (d / "lovmm" / "version_0" / "config.yaml").write_text(yaml.safe_dump(
            {"data": {"init_args": {"augmentations": aug, "root": str(d / "demos")}}, "seed_everything": 0}))
    # a folder without a done marker (a fit that never finished) is not an earlier run
    (current.folder(exp, "train").with_name(f"n{current.n}-seed1-unfinish")).mkdir(parents=True)
    assert protocol.earlier_runs(exp) == [old]
    jobs_before = [j.name for j in protocol.test_jobs(exp)]
    fake_eval(protocol.eval_folder(exp, "seen", model(exp, "lovmm", 0)), "lovmm-seed0",
              {"bedroom-sofa-pack-boxes": 0.2}, HOUSE)
    earlier = protocol.earlier_models(exp, "seen")
    assert [m.row for m in earlier] == ["lovmm@earlier"]
    fake_eval(protocol.eval_folder(exp, "seen", earlier[0]), "lovmm-seed0", {"bedroom-sofa-pack-boxes": 0.6}, HOUSE)
    assert [j.name for j in protocol.test_jobs(exp)] == jobs_before  # nothing tests it here
    rep = report.build_report(exp, {"total": 1.0}, [], [], "lovmm experiment x")
    seen = rep["sets"]["seen"]
    assert seen["methods"]["lovmm"]["mean"] == pytest.approx(20.0)
    assert seen["methods"]["lovmm@earlier"]["mean"] == pytest.approx(60.0)
    assert seen["differences"]["lovmm"]["lovmm@earlier"]["mean"] == pytest.approx(-40.0)
    assert rep["goals"]["lovmm_mean_tsr_at_least_50"] is False  # the goals read the current row
    (e,) = rep["earlier"]
    assert e["key"] == "0ldf1t00" and e["current_key"] == current.key[:8]
    assert e["config_differences"] == {"data.init_args.augmentations": {"earlier": ["se2", "photometric"],
                                                                        "current": ["none"]}}
    md = report.markdown(rep)
    assert "| LOVMM (tiny), earlier fit command | 60.0 |" in md
    assert '`data.init_args.augmentations`: ["se2", "photometric"] (current ["none"])' in md
