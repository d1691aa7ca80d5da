"""Eval errors are errors: a fault of the policy or model stops the run with one line naming the
episode (no quiet failed episode); a seed whose layout cannot be built is recorded as such, left
out of the means and tables, and listed in run.json; the oracle having no move ends an episode."""

from __future__ import annotations

import ast
import json
import pickle
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from lovmm.eval import cli, runner
from lovmm.eval.episodes import EpisodeError, OraclePolicy, PolicyStop, episode_path, run_tabletop_episode
from lovmm.eval.runner import eval_seeds, evaluate
from lovmm.sim.tasks.base import TaskResetError

ROOT = Path(__file__).resolve().parents[2]
TASK = "carpet-bed-put-block-in-bowl"
OVMM_TASK = "livingroom-carpet-bed-put-block-in-bowl"
OOM = "CUDA out of memory. Tried to allocate 2.00 GiB\n(more detail on a second line)"


class RaisingPolicy:
    """A policy whose model fails the way a real one can (out of memory)."""

    name = "raising"

    def __init__(self) -> None:
        self.model = self  # the household agent calls model.act

    def act(self, *args):
        raise RuntimeError(OOM)


def test_policy_fault_stops_the_cli_with_one_line_naming_the_episode(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(runner, "build_policy", lambda spec, device="auto": RaisingPolicy())
    out = tmp_path / "r"
    rc = cli.main(["--checkpoint", "oracle", "--tasks", TASK, "--episodes", "2", "--out", str(out), "--no-progress"])
    assert rc == 2
    err = capsys.readouterr().err.strip().splitlines()
    seed = eval_seeds("test", 1)[0]
    assert err == [f"lovmm eval: error: episode {TASK} seed {seed}: RuntimeError: CUDA out of memory. Tried to allocate 2.00 GiB"]
    # no failed-episode record was written for it (a rerun after the fix runs it)
    assert not episode_path(out, TASK, seed).exists()


def test_debug_shows_the_original_exception(tmp_path, monkeypatch):
    monkeypatch.setattr(runner, "build_policy", lambda spec, device="auto": RaisingPolicy())
    monkeypatch.setenv("LOVMM_DEBUG", "1")
    with pytest.raises(EpisodeError, match=f"episode {TASK} seed") as info:
        cli.main(["--checkpoint", "oracle", "--tasks", TASK, "--episodes", "1", "--out", str(tmp_path), "--no-progress"])
    assert isinstance(info.value.__cause__, RuntimeError) and str(info.value.__cause__) == OOM


def test_model_fault_in_an_ovmm_episode_is_not_a_failed_episode(tmp_path):
    """The household agent's model raising stops the run (glue turned this into TSR 0)."""
    seed = eval_seeds("test", 1)[0]
    with pytest.raises(EpisodeError) as info:
        evaluate("oracle", [OVMM_TASK], 1, tmp_path, nav="fnr", policy=RaisingPolicy(), progress=False)
    assert str(info.value).startswith(f"episode {OVMM_TASK} seed {seed}: RuntimeError: CUDA out of memory")
    assert not episode_path(tmp_path, OVMM_TASK, seed).exists()


def test_a_fault_in_a_worker_names_the_episode_and_survives_the_process_boundary(tmp_path, monkeypatch):
    monkeypatch.setattr(runner, "_WORKER_POLICY", RaisingPolicy())
    seed = eval_seeds("test", 1)[0]
    job = (TASK, "test", seed, "none", str(tmp_path), {"method": "x", "n": None, "checkpoint": "x"}, None, {})
    with pytest.raises(EpisodeError) as info:
        runner._worker_run(job)
    # the pool sends the worker's exception back pickled: same type, same one line
    back = pickle.loads(pickle.dumps(info.value))
    assert type(back) is EpisodeError and str(back) == str(info.value)
    assert str(back) == f"episode {TASK} seed {seed}: RuntimeError: CUDA out of memory. Tried to allocate 2.00 GiB"


@pytest.mark.slow
def test_a_model_fault_in_worker_processes_stops_the_cli_with_one_error_line(tmp_path, capsys):
    """Two spawned workers, each with an untrained model of a size the observations are no multiple of
    (slow: three processes load the text encoder; the default suite runs the worker function in-process)."""
    odd = tmp_path / "odd.yaml"
    odd.write_text("model:\n  image_shape: [96, 48]\n")
    out = tmp_path / "o"
    rc = cli.main(["--checkpoint", f"untrained:{ROOT / 'configs' / 'tiny.yaml'}+{odd}", "--tasks", TASK,
                   "--episodes", "2", "--workers", "2", "--max-steps", "1", "--out", str(out), "--no-progress"])
    assert rc == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    seeds = "|".join(str(s) for s in eval_seeds("test", 2))
    assert re.match(rf"lovmm eval: error: episode {TASK} seed ({seeds}): ValueError: .*96x48", err[0]), err[0]
    assert not list(out.glob("episodes/*/*.json"))


class _FakeEnv:
    """A tabletop env whose oracle raises ``exc`` (to tell 'no move' from a bug)."""

    max_steps, done, tsr, lang, same_workspace = 3, False, 0.0, "put it there", True

    def __init__(self, exc: BaseException) -> None:
        self.exc = exc

    def reset(self) -> None:
        pass

    def observe(self, role: str):
        from lovmm.core.observation import Observation

        return Observation(np.zeros((4, 2, 3), np.uint8), np.zeros((4, 2), np.float32), np.zeros((3, 2)))

    def oracle_act(self):
        raise self.exc

    def close(self) -> None:
        pass


def test_oracle_without_a_move_ends_the_episode_but_an_oracle_bug_is_raised():
    rec, _ = run_tabletop_episode(TASK, "test", 0, OraclePolicy(),
                                  env_factory=lambda *a, **k: _FakeEnv(TaskResetError("nothing left to move")))
    assert rec["status"] == "finished" and rec["n_steps"] == 0
    assert rec["failure_reasons"][0] == "step 1: oracle has no move: nothing left to move"
    with pytest.raises(KeyError):
        run_tabletop_episode(TASK, "test", 0, OraclePolicy(), env_factory=lambda *a, **k: _FakeEnv(KeyError("body 7")))
    with pytest.raises(PolicyStop):
        OraclePolicy().act(_FakeEnv(TaskResetError("x")), None, None, "")


# --- seeds whose layout cannot be built -------------------------------------------------------


@pytest.fixture
def second_seed_unbuildable(monkeypatch):
    """TabletopEnv.reset raising TaskResetError (as a crowded layout does) for the second test seed."""
    from lovmm.sim.env import TabletopEnv

    bad = eval_seeds("test", 2)[1]
    real_reset = TabletopEnv.reset

    def reset(self):
        if self.seed == bad:
            raise TaskResetError(f"no free spot of radius 0.040 m left on the sofa workspace (seed {self.seed})")
        real_reset(self)

    monkeypatch.setattr(TabletopEnv, "reset", reset)
    return bad


def test_unbuildable_seed_is_recorded_listed_and_left_out(tmp_path, monkeypatch, capsys, second_seed_unbuildable):
    bad = second_seed_unbuildable
    out = tmp_path / "o"
    rc = cli.main(["--checkpoint", "oracle", "--tasks", TASK, "--episodes", "3", "--out", str(out), "--no-progress"])
    assert rc == 0
    printed = capsys.readouterr().out
    assert f"1 unbuildable seed(s) left out of the means and tables (layout cannot be built): {TASK} seed {bad}" in printed
    assert "3 episodes, mean TSR 1.000" in printed
    rec = json.loads(episode_path(out, TASK, bad).read_text())
    assert rec["status"] == "unbuildable" and rec["tsr"] is None and rec["steps"] == []
    assert rec["failure_reasons"][0].startswith("layout cannot be built: no free spot")
    meta = json.loads((out / "run.json").read_text())
    assert [(e["task"], e["seed"]) for e in meta["unbuildable_seeds"]] == [(TASK, bad)]
    assert "no free spot" in meta["unbuildable_seeds"][0]["reason"]
    # the tables count the two buildable episodes only
    assert f"| Oracle [2 ep] | 100.0 | 100.0 |" in (out / "tables" / "results_by_task.md").read_text()
    assert (out / "tables" / "results_long.csv").read_text().splitlines()[1].split(",")[6] == "2"
    # a rerun does not retry it, and reports it again
    monkeypatch.setattr(runner, "run_episode", lambda *a, **k: pytest.fail("a finished episode was rerun"))
    assert cli.main(["--checkpoint", "oracle", "--tasks", TASK, "--episodes", "3", "--out", str(out), "--no-progress"]) == 0
    assert f"{TASK} seed {bad}" in capsys.readouterr().out
    assert json.loads((out / "run.json").read_text())["unbuildable_seeds"] == meta["unbuildable_seeds"]
    # --tables over the folder says so too
    assert cli.main(["--tables", str(out), "--out", str(tmp_path / "t")]) == 0
    assert "1 unbuildable seed(s)" in capsys.readouterr().out


def test_unbuildable_ovmm_seed_uses_the_same_record(monkeypatch):
    from lovmm.eval.ovmm import run_ovmm_episode
    from lovmm.sim.household_env import OvmmEnv

    def reset(self):
        raise TaskResetError("more targets than box cells")

    monkeypatch.setattr(OvmmEnv, "reset", reset)
    rec, frames = run_ovmm_episode(OVMM_TASK, "test", 5, OraclePolicy(), nav="fnr")
    assert frames is None and rec["kind"] == "ovmm" and rec["status"] == "unbuildable" and rec["tsr"] is None
    assert rec["failure_reasons"] == ["layout cannot be built: more targets than box cells"]
    assert runner.mean_tsr([rec, {"task": OVMM_TASK, "seed": 6, "tsr": 0.5}]) == 0.5


# --- module structure ----------------------------------------------------------------------


def _eval_imports() -> dict[str, set[str]]:
    """For each module of lovmm.eval, the lovmm.eval modules it imports (top level or in functions)."""
    pkg = ROOT / "src" / "lovmm" / "eval"
    graph: dict[str, set[str]] = {}
    for path in pkg.glob("*.py"):
        name = path.stem
        deps: set[str] = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module:
                if node.module.startswith("lovmm.eval."):
                    deps.add(node.module.split(".")[2])
                elif node.module == "lovmm.eval":
                    deps |= {a.name for a in node.names}
            elif isinstance(node, ast.Import):
                deps |= {a.name.split(".")[2] for a in node.names if a.name.startswith("lovmm.eval.")}
        graph[name] = deps - {name}
    return graph


def test_no_two_eval_modules_import_each_other():
    graph = _eval_imports()
    assert "glue" not in graph, "eval/glue.py is gone: its pieces live in lovmm.config, lovmm.models, lovmm.run"
    pairs = sorted({tuple(sorted((a, b))) for a, deps in graph.items() for b in deps if a in graph.get(b, set())})
    assert pairs == []
    assert "ovmm" not in graph["episodes"] and "episodes" in graph["ovmm"]


def test_tabletop_evaluation_does_not_import_the_household_stack():
    code = ("import sys, lovmm.eval.episodes, lovmm.eval.runner, lovmm.eval.tables, lovmm.eval.cli; "
            "print(sorted(m for m in sys.modules if 'household' in m or m in ('lovmm.agent', 'lovmm.eval.ovmm')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"
