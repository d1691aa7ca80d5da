"""Table I with learned models: LOVMM tiny, the CLIPort and Transporter6DoF baselines and an untrained model.

The paper's main result at CPU scale (issue 10). Every trained method is trained multi-task on
n = 10 household demonstrations (the paper's D_i: the robot starts at a random pose, navigates
with the map and records the oracle's steps with its own view) of each of the 8 seen tasks A-H,
with the same wall-clock budget per run, two training seeds each, and its checkpoint selected
on validation episodes; all are then tested on the household versions of the seen tasks with map
navigation and the robot's own view (Table I), on the unseen tasks I-P (Table II), on the
tabletop versions of I-P (Table IV) and on the tabletop versions of A-H (household vs tabletop
of the same checkpoint)::

    python benchmarks/table1.py --dry-run                       # print every phase's commands
    python benchmarks/table1.py --budget-minutes 60             # the full run (hours; see --dry-run)
    python benchmarks/table1.py --tiny --out /tmp/t1            # every phase at the smallest size (a test)

Phases, each resumable (rerun the same command after an interruption):

1. ``demos``: ``lovmm demos --task X --split train|val`` for X in A-H (household demos);
2. ``fit``: ``lovmm fit`` of each (method, training seed), ``--parallel`` at a time with one
   torch thread each (``lovmm.threads.thread_env(1)``); an interrupted run resumes from its
   ``last.ckpt`` (``--ckpt_path``; Lightning's timer keeps the budget across the restart);
3. ``select``: ``lovmm eval --select`` of each run's checkpoints on validation episodes;
4. ``test``: ``lovmm eval`` of each selected checkpoint and of the untrained model on the seen
   OVMM tasks, the unseen OVMM tasks, and the tabletop versions of both;
5. ``report``: per method the TSR of each training seed, their mean and a 95 % interval
   bootstrapped over both training seeds and test episodes (``learning_budget.seed_episode_bootstrap``),
   the difference to each baseline with its interval, the household/tabletop ratio per seen
   task, the goals of issue 10; ``<out>/table1.{json,md}`` (``--publish`` also writes them to
   ``benchmarks/results/``), and the lovmm tables with labels and phase breakdowns in ``<out>/tables``.

Methods (each config merged onto ``configs/tiny.yaml``): ``lovmm`` (tiny.yaml), ``cliport``
(+ configs/baselines/cliport.yaml), ``transporter6dof`` (+ configs/baselines/transporter6dof.yaml);
``untrained`` is ``untrained:configs/tiny.yaml``. CLIPort's config changes only switches (input
crop, no bottleneck, 3-DoF), so merged onto tiny.yaml it is CLIPort at tiny widths; Transporter6DoF's
sets its published widths (ResNet-43, 29.5 M trained parameters), which replace tiny.yaml's: that row
is a larger network than the others, trained with the same CPU budget (so far fewer steps).
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import shlex
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]
TINY = "configs/tiny.yaml"
METHODS: dict[str, list[str]] = {
    "lovmm": [TINY],
    "cliport": [TINY, "configs/baselines/cliport.yaml"],
    "transporter6dof": [TINY, "configs/baselines/transporter6dof.yaml"],
    # Table III's ablation: no SE(3) heads (an SE(2) place, z from the heightmap, roll = pitch = 0)
    "lovmm-3dof": [TINY, "configs/ablations/3dof.yaml"],
    # LOVMM tiny whose SE(3) heads read the place image's heights (a CPU-scale option, not the
    # paper's correlation heads, which learn no roll or pitch in these budgets)
    "lovmm-se3local": [TINY, "configs/plugins/se3_local.yaml"],
    # the same heads reading the place heights at 160 x 80 and averaged over the window's quarter
    # turns and mirrorings; the rest of the model still at 64 x 32
    "lovmm-se3fine": [TINY, "configs/plugins/se3_local_fine.yaml"],
    # the same with the head's window centre jittered in training (up to 3 fine pixels)
    "lovmm-se3fine-jitter": [TINY, "configs/plugins/se3_local_fine_jitter.yaml"],
    # the fine heads with the input crop (the paper's Table III ablation, CLIPort's crop)
    "lovmm-se3fine-inputcrop": [TINY, "configs/plugins/se3_local_fine.yaml", "configs/ablations/input_crop.yaml"],
    # the precision comparison (issue 12): the same model trained and acting in bfloat16
    "lovmm-bf16": [TINY, "configs/trainer/bf16_cpu.yaml"],
    "cliport-bf16": [TINY, "configs/baselines/cliport.yaml", "configs/trainer/bf16_cpu.yaml"],
}
UNTRAINED = ("untrained", f"untrained:{TINY}")
# LOVMM variants compared with every other row as LOVMM is (their own paired differences and goals)
VARIANTS = ("lovmm-se3local", "lovmm-se3fine", "lovmm-se3fine-jitter", "lovmm-se3fine-inputcrop")
DATA_CONFIG = "configs/data/demos_household.yaml"
SEEN, UNSEEN = "ABCDEFGH", "IJKLMNOP"
# evaluation sets: name -> (the paper's table it is in the Table I benchmark, or "", what it is)
EVAL_SETS: dict[str, tuple[str, str]] = {
    "seen": ("Table I", "seen OVMM tasks A-H (household, map navigation, the robot's own view)"),
    "unseen": ("Table II", "unseen OVMM tasks I-P (household, map navigation, the robot's own view)"),
    "tabletop": ("Table IV", "tabletop versions of the unseen tasks I-P"),
    "tabletop-seen": ("", "tabletop versions of the seen tasks A-H"),
    "unseen-fnr": ("", ("unseen OVMM tasks I-P with fixed navigation routes (FNR: the scene's annotated standing "
                        "poses in the task's order) instead of the map, the robot's own view")),
    "seen-no-extra": ("", ("seen OVMM tasks A-H without the extra pick-and-place step (the same checkpoints and test "
                           "episodes; the demonstrations hold the step)")),
}
# Table VI (paper): the FNR runs of every model against LOVMM with the map, on the unseen tasks
# (the map row is the "unseen" set's LOVMM run; both sets run the same test seeds, so the
# comparison is paired by episode)
TABLE6 = ("Table VI", "unseen OVMM tasks I-P, FNR (fixed navigation routes) against LOVMM with the vision-language map")
FNR = "fnr+"
# rough costs on one core of this machine (quiet), for the printed estimate only
EST_SECONDS = {"household_demo": 3.0, "household_episode": 3.0, "tabletop_episode": 0.7, "fit_start": 20.0}
GOALS = {"lovmm_mean_tsr": 50.0, "household_over_tabletop": 0.8}


def _learning_budget() -> Any:
    spec = importlib.util.spec_from_file_location("learning_budget", Path(__file__).with_name("learning_budget.py"))
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


LB = _learning_budget()
lovmm_cmd, shown = LB.lovmm_cmd, LB.shown


def letters_to_tasks(letters: str) -> list[str]:
    """OVMM task names of paper letters."""
    from lovmm.task_table import BY_LETTER

    return [BY_LETTER[x].name for x in letters]


def tabletop_names(letters: str) -> list[str]:
    """Tabletop task names of paper letters."""
    from lovmm.task_table import BY_LETTER

    return [BY_LETTER[x].tabletop for x in letters]


def _absolute(arg: str, prev: str) -> str:
    """A config path of a command (``--config C``, ``untrained:C+D``) made absolute under the repository."""
    if prev == "--config" and not Path(arg).is_absolute():
        return str(REPO / arg)
    if arg.startswith("untrained:"):
        return "untrained:" + "+".join(c if Path(c).is_absolute() else str(REPO / c) for c in arg[10:].split("+"))
    return arg


# --- running commands ---------------------------------------------------------------------------


class Runner:
    """Runs (name, command, log) jobs ``parallel`` at a time with one torch thread each, or only prints them.

    ``in_process``: each ``lovmm`` command runs in this process, one after the other
    (``lovmm.cli.main``; no interpreter start-up per command: the tiny mode's test).
    """

    def __init__(self, out: Path, parallel: int, dry: bool, threads: int = 1, in_process: bool = False) -> None:
        from lovmm.threads import thread_env

        self.out, self.parallel, self.dry, self.in_process = out, max(1, parallel), dry, in_process
        self.env = thread_env(threads)
        self.commands: list[str] = []
        self.seconds: dict[str, float] = {}

    def _run_here(self, phase: str, jobs: list[tuple[str, list[str]]]) -> None:
        import contextlib

        import torch

        from lovmm.cli import main as lovmm_main

        torch.set_num_threads(1)
        for name, cmd in jobs:
            log = self.out / "logs" / f"{phase}-{name}.log"
            log.parent.mkdir(parents=True, exist_ok=True)
            t0 = time.time()
            # the configs are named relative to the repository (where the subprocesses run)
            argv = [_absolute(a, prev) for prev, a in zip(["", *cmd[3:]], cmd[3:])]
            with open(log, "a") as f, contextlib.redirect_stdout(f), contextlib.redirect_stderr(f):
                try:
                    rc = lovmm_main(argv)
                except SystemExit as exc:
                    rc = exc.code if isinstance(exc.code, int) else 1
            self.seconds[f"{phase} {name}"] = round(time.time() - t0, 1)
            if rc:
                raise SystemExit(f"table1: {phase} failed: {name} (exit {rc}; {log}); rerun the same command to resume")

    def run(self, phase: str, jobs: list[tuple[str, list[str]]]) -> None:
        """Run one phase's jobs; raises SystemExit naming the first job that failed (the others finish)."""
        print(f"## {phase}: {len(jobs)} job(s)", flush=True)
        for _, cmd in jobs:
            self.commands.append(shown(cmd))
            print(f"$ {shown(cmd)}", flush=True)
        if self.dry or not jobs:
            return
        if self.in_process:
            self._run_here(phase, jobs)
            return
        pending, running, failed = list(jobs), [], []
        while pending or running:
            while pending and len(running) < self.parallel:
                name, cmd = pending.pop(0)
                log = self.out / "logs" / f"{phase}-{name}.log"
                log.parent.mkdir(parents=True, exist_ok=True)
                f = open(log, "a")  # noqa: SIM115 - closed when the process ends
                f.write(f"$ {shown(cmd)}\n")
                f.flush()
                proc = subprocess.Popen(cmd, stdout=f, stderr=subprocess.STDOUT, cwd=REPO, env=self.env)
                running.append((name, proc, f, log, time.time()))
            time.sleep(0.5)
            for item in list(running):
                name, proc, f, log, t0 = item
                if proc.poll() is None:
                    continue
                running.remove(item)
                f.close()
                self.seconds[f"{phase} {name}"] = round(self.seconds.get(f"{phase} {name}", 0.0) + time.time() - t0, 1)
                if proc.returncode != 0:
                    tail = [ln for ln in log.read_text().splitlines() if ln.strip()][-1:]
                    failed.append(f"{name} (exit {proc.returncode}; {log}: {tail[0][:200] if tail else ''})")
        if failed:
            raise SystemExit(f"table1: {phase} failed: {failed[0]}; rerun the same command to resume")


# --- the phases ---------------------------------------------------------------------------------


def demo_jobs(args: argparse.Namespace) -> list[tuple[str, list[str]]]:
    """``lovmm demos`` of every seen task (train n, val n_val); ``lovmm demos`` itself resumes."""
    jobs = []
    for letter, task in zip(args.seen, letters_to_tasks(args.seen)):
        for split, n in (("train", args.demos), ("val", args.val_demos)):
            if n <= 0:
                continue
            cmd = lovmm_cmd("demos", "--task", task, "--split", split, "--n", str(n), "--out", str(args.out / "demos"),
                            "--quiet", *(["--embedder", args.embedder] if args.embedder else []))
            jobs.append((f"{letter}-{split}", cmd))
    return jobs


def run_dir(args: argparse.Namespace, method: str, seed: int) -> Path:
    return args.out / "train" / method / f"seed-{seed}"


def last_checkpoint(train_dir: Path) -> Path | None:
    """The ``last.ckpt`` a run wrote (the one to resume from), None before its first checkpoint."""
    found = sorted((train_dir / "checkpoints").glob("last*.ckpt"), key=lambda p: p.stat().st_mtime)
    return found[-1] if found else None


def fit_jobs(args: argparse.Namespace, everything: bool = False) -> list[tuple[str, list[str]]]:
    """``lovmm fit`` of every (method, seed) not done yet; one that stopped resumes from its last.ckpt.

    ``everything``: every run's command as from scratch (the plan ``--dry-run`` prints and the report lists).
    """
    everything = everything or args.dry_run
    hms = time.strftime("%H:%M:%S", time.gmtime(int(args.budget_minutes * 60 * args.wall_cap)))
    jobs = []
    for method in args.methods:
        for seed in seeds_of(args, method):
            d = run_dir(args, method, seed)
            if (d / "done.json").is_file() and not everything:
                continue
            cmd = ["fit"]
            for c in METHODS[method]:
                cmd += ["--config", c]
            cmd += [
                "--config", DATA_CONFIG,
                f"--seed_everything={seed}", f"--data.init_args.seed={seed}",
                f"--data.init_args.root={args.out / 'demos'}",
                "--data.init_args.tasks=[" + ",".join(letters_to_tasks(args.seen)) + "]",
                f"--data.init_args.n_demos={args.demos}", f"--data.init_args.n_val_demos={args.val_demos}",
                f"--data.init_args.batch_size={args.batch_size}",
                f"--trainer.max_steps={args.max_steps}",
                # the budget is CPU time (the same compute per run on a shared machine), with a
                # wall-clock cap at --wall-cap times it in case a run is starved
                "--trainer.callbacks+=lovmm.models.callbacks.CpuTimeBudget",
                f"--trainer.callbacks.minutes={args.budget_minutes}", f"--trainer.max_time=00:{hms}",
                f"--trainer.val_check_interval={min(args.ckpt_every, 250)}", "--trainer.limit_val_batches=8",
                f"--trainer.log_every_n_steps={min(args.ckpt_every, 50)}",
                "--trainer.enable_progress_bar=false",
                f"--trainer.default_root_dir={d}", f"--trainer.logger.init_args.save_dir={d}",
                f"--checkpoint.dirpath={d / 'checkpoints'}", f"--checkpoint.every_n_train_steps={args.ckpt_every}",
                "--checkpoint.save_top_k=-1", "--checkpoint.filename=step-{step}",
            ]
            last = None if everything else last_checkpoint(d)
            if last is not None:
                cmd.append(f"--ckpt_path={last}")  # resume: weights, optimiser, step and the timer's elapsed time
            jobs.append((f"{method}-seed{seed}", lovmm_cmd(*cmd)))
    return jobs


def budget_used(last: Path) -> tuple[float, int]:
    """(CPU minutes, steps) a run's checkpoint records (``CpuTimeBudget``'s state; 0 without one)."""
    import torch

    ck = torch.load(last, weights_only=True, map_location="cpu")
    used = float(((ck.get("callbacks") or {}).get("CpuTimeBudget") or {}).get("used_s", 0.0)) / 60
    return used, int(ck.get("global_step", 0))


def mark_fits_done(args: argparse.Namespace) -> list[str]:
    """Write ``done.json`` of every run that used its CPU budget (or reached --max-steps).

    A run the wall-clock cap stopped first is left to resume (the next invocation tops it up from
    its ``last.ckpt``; give a larger ``--wall-cap`` on a crowded machine). Returns those runs.
    """
    short = []
    for method in args.methods:
        for seed in seeds_of(args, method):
            d = run_dir(args, method, seed)
            last = last_checkpoint(d)
            if last is not None and not (d / "done.json").is_file():
                from lovmm.core.atomic import atomic_write_json

                used, steps = budget_used(last)
                if used < 0.99 * args.budget_minutes and steps < args.max_steps:
                    short.append(f"{method}-seed{seed} ({used:.2f} of {args.budget_minutes:g} CPU min, step {steps})")
                    continue
                atomic_write_json(d / "done.json", {"last": str(last), "budget_minutes": args.budget_minutes,
                                                    "cpu_minutes": round(used, 3), "steps": steps})
    return short


def _protocol(args: argparse.Namespace) -> list[str]:
    return (["--embedder", args.embedder] if args.embedder else []) + ([] if args.extra_step else ["--no-extra-step"])


def select_jobs(args: argparse.Namespace, everything: bool = False) -> list[tuple[str, list[str]]]:
    """``lovmm eval --select`` of each run's checkpoints on validation episodes of the seen tasks
    (not yet selected; ``everything``: all of them)."""
    everything = everything or args.dry_run
    jobs = []
    for method in args.methods:
        for seed in seeds_of(args, method):
            sel = args.out / "select" / method / f"seed-{seed}"
            if (sel / "selection.json").is_file() and not everything:
                continue
            jobs.append((f"{method}-seed{seed}", lovmm_cmd(
                "eval", "--select", str(run_dir(args, method, seed) / "checkpoints"), "--tasks", ",".join(args.seen),
                "--split", "val", "--episodes", str(args.select_episodes), "--method", f"{method}-seed{seed}",
                "--n", str(args.demos), "--threads", "1", "--out", str(sel), "--no-progress", *_protocol(args))))
    return jobs


def seeds_of(args: argparse.Namespace, method: str) -> list[int]:
    """The training seeds of ``method``: its ``--method-seeds`` entry, else ``--seeds``."""
    return args.method_seeds.get(method, args.seeds)


def n_training_runs(args: argparse.Namespace) -> int:
    """How many training runs the methods and their seeds make."""
    return sum(len(seeds_of(args, m)) for m in args.methods)


LAST = "@last"  # the suffix of a method's row tested with each run's last.ckpt (``--test-last``)


def selection_of(args: argparse.Namespace, method: str, seed: int) -> dict[str, Any] | None:
    """The run's ``selection.json`` (None before its selection ran)."""
    path = args.out / "select" / method / f"seed-{seed}" / "selection.json"
    return json.loads(path.read_text()) if path.is_file() else None


def last_of(selection: dict[str, Any]) -> dict[str, Any] | None:
    """The ``last.ckpt`` entry of a selection's scores."""
    return next((s for s in selection["scores"] if Path(s["checkpoint"]).name.startswith("last")), None)


def models(args: argparse.Namespace, with_last: bool = False) -> list[tuple[str, str, int | None, int]]:
    """(method, checkpoint spec, training seed or None, n) of every model tested.

    ``with_last``: also each run's ``last.ckpt`` as the row ``METHOD@last``, where the selection
    chose another checkpoint (where it chose ``last`` the row's episodes are the selected one's).
    """
    out = [(m, str(args.out / "select" / m / f"seed-{s}" / "best.ckpt"), s, args.demos)
           for m in args.methods for s in seeds_of(args, m)]
    if with_last:
        for m in args.methods:
            for s in seeds_of(args, m):
                sel = selection_of(args, m, s)
                last = None if sel is None else last_of(sel)
                if last is not None:
                    out.append((m + LAST, last["checkpoint"], s, args.demos))
    if args.untrained:
        out.append((UNTRAINED[0], UNTRAINED[1], None, 0))
    return out


def selection_summary(args: argparse.Namespace) -> dict[str, Any]:
    """Per method and training seed: the chosen checkpoint, every checkpoint's validation score and
    ``last.ckpt``'s beside it (what the selection decided, so a report can show it did not decide the result)."""
    out: dict[str, Any] = {}
    for m in args.methods:
        for s in seeds_of(args, m):
            sel = selection_of(args, m, s)
            if sel is None:
                continue
            last = last_of(sel)
            out.setdefault(m, {})[str(s)] = {
                "chosen": Path(sel["best"]["checkpoint"]).name, "chosen_val_tsr": round(100 * sel["best"]["mean_tsr"], 2),
                "last_val_tsr": None if last is None else round(100 * last["mean_tsr"], 2),
                "scores": {Path(x["checkpoint"]).name: round(100 * x["mean_tsr"], 2) for x in sel["scores"]},
                "episodes_per_task": sel.get("episodes"),
            }
    return out


def eval_folder(args: argparse.Namespace, name: str, method: str, seed: int | None) -> Path:
    return args.out / "eval" / name / method / ("seed-none" if seed is None else f"seed-{seed}")


def eval_sets(args: argparse.Namespace) -> dict[str, str]:
    """Evaluation set -> ``--tasks`` (letters or tabletop names), for the tasks this run covers."""
    return {"seen": ",".join(args.seen), "unseen": ",".join(args.unseen),
            "tabletop": ",".join(tabletop_names(args.unseen)), "tabletop-seen": ",".join(tabletop_names(args.seen)),
            "unseen-fnr": ",".join(args.unseen), "seen-no-extra": ",".join(args.seen)}


def set_episodes(args: argparse.Namespace, name: str) -> int:
    """Test episodes per task of an evaluation set (``--set-episodes`` or ``--episodes``)."""
    return int(args.set_episodes.get(name, args.episodes))


def test_jobs(args: argparse.Namespace) -> list[tuple[str, list[str]]]:
    """``lovmm eval`` of every model on every evaluation set (``lovmm eval`` resumes finished episodes)."""
    jobs = []
    for name, tasks in eval_sets(args).items():
        if not tasks or name in args.skip_sets:
            continue
        for method, spec, seed, n in models(args, with_last=args.test_last and name == "seen"):
            label = method if seed is None else f"{method}-seed{seed}"
            cmd = lovmm_cmd("eval", "--checkpoint", spec, "--tasks", tasks, "--episodes", str(set_episodes(args, name)),
                            "--split", "test", "--method", label, "--n", str(n), "--threads", "1",
                            "--out", str(eval_folder(args, name, method, seed)), "--no-progress", *_protocol(args),
                            *(["--nav", "fnr"] if name == "unseen-fnr" else []),
                            *(["--no-extra-step"] if name == "seen-no-extra" and args.extra_step else []))
            jobs.append((f"{name}-{label}", cmd))
    return jobs


# --- the report ---------------------------------------------------------------------------------


def load_records(args: argparse.Namespace, name: str) -> list[dict[str, Any]]:
    """The scored episode records of an evaluation set, with ``method`` (without seed) and ``train_seed``."""
    from lovmm.eval.tables import collect_episodes

    out = []
    for method, _, seed, _ in models(args, with_last=args.test_last and name == "seen"):
        folder = eval_folder(args, name, method, seed)
        if not folder.is_dir():
            continue
        for rec in collect_episodes([folder]):
            out.append({**rec, "method": method, "train_seed": -1 if seed is None else seed})
    return out


def method_summary(records: list[dict[str, Any]], method: str) -> dict[str, Any] | None:
    """Per training seed: mean TSR (tasks weigh the same) and per-task TSR; the mean over seeds with the
    seed-and-episode bootstrap interval."""
    mine = [r for r in records if r["method"] == method]
    if not mine:
        return None
    per_seed: dict[str, Any] = {}
    for s in sorted({r["train_seed"] for r in mine}):
        by_task: dict[str, list[float]] = {}
        for r in mine:
            if r["train_seed"] == s:
                by_task.setdefault(r["task"], []).append(float(r["tsr"]))
        tasks = {t: round(100 * sum(v) / len(v), 2) for t, v in sorted(by_task.items())}
        per_seed["untrained" if s == -1 else str(s)] = {"mean": round(sum(tasks.values()) / len(tasks), 2), "tasks": tasks,
                                                    "episodes": {t: len(v) for t, v in sorted(by_task.items())}}
    boot = LB.seed_episode_bootstrap(mine, method)
    return {"per_seed": per_seed, "mean": boot["mean"], "ci95": boot["ci95"], "train_seeds": boot["train_seeds"]}


def common_episodes(records: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The records of the test episodes every model has, per task (an interrupted, resumed or
    larger evaluation of one model leaves it more seeds than the others; the comparison is paired
    by episode, so each model is scored on the same seeds)."""
    seeds: dict[str, set[int]] = {}
    groups: dict[tuple[str, int, str], set[int]] = {}
    for r in records:
        groups.setdefault((r["method"], r["train_seed"], r["task"]), set()).add(int(r["seed"]))
    for (_, _, task), got in groups.items():
        seeds[task] = got if task not in seeds else seeds[task] & got
    return [r for r in records if int(r["seed"]) in seeds[r["task"]]]


def _set_title(args: argparse.Namespace, table: str, title: str) -> str:
    """A set's title: its paper table number in the Table I benchmark (another benchmark, Table III,
    reuses the sets, not their table numbers), with the task letters of this run."""
    if table and args.name == "table1":
        title = f"{table}: {title}"
    if args.seen != SEEN:
        title = title.replace("A-H", ", ".join(args.seen))
    if args.unseen != UNSEEN:
        title = title.replace("I-P", ", ".join(args.unseen))
    return title


def _summarise(records: list[dict[str, Any]], methods: list[str], title: str) -> dict[str, Any]:
    """Per method its summary, LOVMM minus each other method (paired), and what was oracle in each."""
    from lovmm.eval.labels import run_labels

    methods = [m for m in methods if any(r["method"] == m for r in records)]
    result: dict[str, Any] = {"title": title, "methods": {m: method_summary(records, m) for m in methods}}
    if "lovmm" in methods:
        result["differences"] = {b: LB.seed_episode_bootstrap(records, "lovmm", b) for b in methods if b != "lovmm"}
    variants = [v for v in VARIANTS if v in methods]
    if variants:
        result["variant_differences"] = {v: {b: LB.seed_episode_bootstrap(records, v, b) for b in methods if b != v}
                                         for v in variants}
    result["labels"] = {m: run_labels(r for r in records if r["method"] == m) for m in methods}
    return result


def summarise_set(args: argparse.Namespace, name: str) -> dict[str, Any] | None:
    records = common_episodes(load_records(args, name))
    if not records:
        return None
    lasts = [m + LAST for m in args.methods] if args.test_last and name == "seen" else []
    return _summarise(records, [*args.methods, *lasts, UNTRAINED[0]], _set_title(args, *EVAL_SETS[name]))


def summarise_table6(args: argparse.Namespace) -> dict[str, Any] | None:
    """Table VI: every model with fixed navigation routes (method ``fnr+<m>``) and LOVMM with the map,
    on the unseen tasks' common test episodes, with LOVMM (map) minus each FNR row (paired)."""
    fnr = [{**r, "method": FNR + r["method"]} for r in load_records(args, "unseen-fnr")]
    if not fnr:
        return None
    records = common_episodes(fnr + [r for r in load_records(args, "unseen") if r["method"] == "lovmm"])
    return _summarise(records, ["lovmm", *(FNR + x for x in (*args.methods, UNTRAINED[0]))], _set_title(args, *TABLE6))


def household_vs_tabletop(seen: dict[str, Any] | None, tabletop: dict[str, Any] | None) -> dict[str, Any]:
    """Per method and seen task: household TSR, tabletop TSR (the same checkpoints, seeds averaged) and their ratio."""
    from lovmm.eval.tasks import NAME_INDEX

    out: dict[str, Any] = {}
    if not seen or not tabletop:
        return out
    for method, hs in seen["methods"].items():
        ts = tabletop["methods"].get(method)
        if not hs or not ts:
            continue
        rows = {}
        for task in next(iter(hs["per_seed"].values()))["tasks"]:
            letter = NAME_INDEX[task][0].letter
            tab = NAME_INDEX[task][0].tabletop
            h = [s["tasks"].get(task) for s in hs["per_seed"].values()]
            t = [s["tasks"].get(tab) for s in ts["per_seed"].values()]
            h = sum(h) / len(h) if None not in h else None
            t = sum(t) / len(t) if None not in t and t else None
            rows[letter] = {"household": None if h is None else round(h, 2), "tabletop": None if t is None else round(t, 2),
                            "ratio": None if h is None or not t else round(h / t, 3)}
        out[method] = rows
    return out


def _above(out: dict[str, Any], prefix: str, diffs: dict[str, Any], skip: tuple[str, ...]) -> None:
    """``<prefix>above_<b>`` and ``<prefix>difference_to_<b>_ci_excludes_0`` of each paired difference."""
    for b, d in diffs.items():
        if b not in skip and d:
            out[f"{prefix}above_{b}"] = d["mean"] > 0
            out[f"{prefix}difference_to_{b}_ci_excludes_0"] = d["ci95"][0] > 0


def goals(report: dict[str, Any]) -> dict[str, Any]:
    """Issue 10's goals, checked on the numbers (None where a number is missing)."""
    seen = report.get("sets", {}).get("seen") or {}
    lov = (seen.get("methods") or {}).get("lovmm")
    diffs = seen.get("differences") or {}
    out: dict[str, Any] = {}
    if lov:
        out["lovmm_mean_tsr_at_least_50"] = lov["mean"] >= GOALS["lovmm_mean_tsr"]
        out["lovmm_ci_excludes_0"] = lov["ci95"][0] > 0
        _above(out, "", diffs, (UNTRAINED[0],))
    for v, vd in (seen.get("variant_differences") or {}).items():
        ms = (seen.get("methods") or {}).get(v)
        if ms:
            out[f"{v}_mean_tsr_at_least_50"] = ms["mean"] >= GOALS["lovmm_mean_tsr"]
            _above(out, f"{v}_", vd, (UNTRAINED[0], "lovmm"))
    for method, hvt in (report.get("household_vs_tabletop") or {}).items():
        if method != "lovmm" and method not in VARIANTS:
            continue
        key = "household_at_least_80pct_of_tabletop" if method == "lovmm" else f"{method}_household_at_least_80pct_of_tabletop"
        out[key] = {k: (None if v["ratio"] is None else v["ratio"] >= GOALS["household_over_tabletop"]) for k, v in hvt.items()}
    return out


LABELS = {"lovmm": "LOVMM (tiny)", "lovmm-se3local": "LOVMM (tiny, se3-local heads: CNN on the place heights)",
          "lovmm-se3fine": "LOVMM (tiny, se3-local heads on the place heights at 160 x 80, symmetrized)", "cliport": "CLIPort (tiny baseline config)", "lovmm-3dof": "LOVMM 3-DoF ablation (tiny)",
          "lovmm-bf16": "LOVMM (tiny), bf16-mixed", "cliport-bf16": "CLIPort (tiny baseline config), bf16-mixed",
          "transporter6dof": "Transporter6DoF (baseline config: published widths, 29.5 M parameters)", "untrained": "Untrained (tiny)"}


def label(method: str) -> str:
    """The display name of a method of the report (``fnr+cliport``: the CLIPort row with fixed routes)."""
    if method.startswith(FNR):
        return "FNR + " + LABELS.get(method[len(FNR):], method[len(FNR):])
    if method.endswith(LAST):
        return label(method[:-len(LAST)]) + ", last.ckpt"
    return LABELS.get(method, method)


def _num(v: float | None) -> str:
    return "–" if v is None else f"{v:.1f}"


def _seed_counts(seeds: Any) -> str:
    """"3" for one seed count per method, "3-5" when methods differ; old reports kept one list for all."""
    counts = sorted({len(v) for v in seeds.values()}) if isinstance(seeds, dict) else [len(seeds)]
    return str(counts[0]) if len(counts) == 1 else f"{counts[0]}-{counts[-1]}"


def report_markdown(report: dict[str, Any]) -> str:
    """The Markdown of ``table1.json``: one table per evaluation set, differences, household vs tabletop, goals."""
    from lovmm.eval.labels import caption_line

    name = report.get("name", "table1")
    heading = {"table1": "Table I with learned models",
               "table3": "Table III at CPU scale: LOVMM tiny against its 3-DoF ablation"}.get(name, name)
    lines = [(f"# {heading} ({report['budget_minutes']:g} CPU min of training per run, "
              f"{_seed_counts(report['seeds'])} training seeds, n = {report['demos']} household demos per seen task)"), ""]
    for s in report["sets"].values():
        if not s:
            continue
        seeds = sorted({k for m in s["methods"].values() if m for k in m["per_seed"]})
        lines += [f"## {s['title']}", "",
                  "| Method | " + " | ".join("no training" if k == "untrained" else f"seed {k}" for k in seeds)
                  + " | mean | 95 % CI (seeds x episodes) |",
                  "|:---|" + "---:|" * (len(seeds) + 1) + ":---:|"]
        for m, ms in s["methods"].items():
            if not ms:
                continue
            cells = [_num(ms["per_seed"].get(k, {}).get("mean")) for k in seeds]
            lines.append(f"| {label(m)} | " + " | ".join(cells)
                         + f" | **{ms['mean']:.1f}** | {ms['ci95'][0]:.1f} to {ms['ci95'][1]:.1f} |")
        pairs = [("LOVMM", b, d) for b, d in (s.get("differences") or {}).items()]
        pairs += [(label(v), b, d) for v, vd in (s.get("variant_differences") or {}).items()
                  for b, d in vd.items() if b != UNTRAINED[0]]
        for a, b, d in pairs:
            if d:
                lines.append(f"| {a} - {label(b)} | " + " | ".join("" for _ in seeds)
                             + f" | {d['mean']:+.1f} | {d['ci95'][0]:.1f} to {d['ci95'][1]:.1f} |")
        eps = {m: sorted({n for p in ms["per_seed"].values() for n in p["episodes"].values()}) for m, ms in
               s["methods"].items() if ms}
        lines += ["", (f"Mean TSR (%) over the tasks (each task weighs the same); test episodes per task: {eps}. "
                       "The interval resamples both the training seeds and the test episodes (paired for differences)."),
                  "", caption_line((label(m), lab) for m, lab in (s.get("labels") or {}).items()), ""]
    hvt = report.get("household_vs_tabletop") or {}
    if hvt:
        letters = sorted({k for rows in hvt.values() for k in rows})
        lines += ["## The same checkpoint on a task's household and tabletop versions (TSR %, seeds averaged)", "",
                  "| Method | " + " | ".join(f"Task-{x} house / table" for x in letters) + " |",
                  "|:---|" + ":---:|" * len(letters)]
        for m, rows in hvt.items():
            lines.append(f"| {LABELS.get(m, m)} | " + " | ".join(
                f"{_num(rows.get(x, {}).get('household'))} / {_num(rows.get(x, {}).get('tabletop'))}" for x in letters) + " |")
        lines.append("")
    train = report.get("training") or {}
    if train:
        lines += [f"## Training runs (CPU: {report.get('cpu_model', '?')})", "", "| Run | steps | CPU minutes |", "|:---|---:|---:|"]
        lines += [f"| {k} | {v['steps']} | {v['cpu_minutes']:.1f} |" for k, v in train.items()]
        lines.append("")
    sel = report.get("selection") or {}
    if sel:
        lines += [("## Checkpoint selection (validation TSR %, "
                   f"{report.get('select_episodes')} validation episodes per seen task)"), "",
                  "| Run | chosen | chosen val | last.ckpt val | every checkpoint |", "|:---|:---|---:|---:|:---|"]
        for m, runs in sel.items():
            for seed, r in runs.items():
                every = ", ".join(f"{k} {v:.1f}" for k, v in r["scores"].items())
                lines.append(f"| {label(m)} seed {seed} | {r['chosen']} | {_num(r['chosen_val_tsr'])} | "
                             f"{_num(r['last_val_tsr'])} | {every} |")
        lines += ["", (f"Rows `{LAST}` of the seen table test each run's last.ckpt on the same test episodes "
                       "(where the selection chose last.ckpt, the same checkpoint)."), ""]
    lines += ["## Goals (issue 10)" if name == "table1" else "## Checks", "", "```json", json.dumps(report.get("goals", {}), indent=1), "```", "",
              "## Seconds per phase (shared machine unless said otherwise)", "", "```json",
              json.dumps(report.get("seconds", {}), indent=1), "```", "", "## Commands", "", "```bash",
              *report.get("commands", []), "```", ""]
    return "\n".join(lines)


def estimate_hours(args: argparse.Namespace, cores: int) -> float:
    """A rough wall-time estimate of the whole run (hours), from ``EST_SECONDS``."""
    n_seen, n_unseen = len(args.seen), len(args.unseen)
    fits = n_training_runs(args)
    n_models = fits + int(args.untrained)
    demos = n_seen * (args.demos + args.val_demos) * EST_SECONDS["household_demo"] / cores
    train = -(-fits // min(cores, args.parallel)) * (args.budget_minutes * 60 + EST_SECONDS["fit_start"])
    n_ckpts = max(1, args.expected_steps // args.ckpt_every) + 1
    select = fits * n_ckpts * n_seen * args.select_episodes * EST_SECONDS["household_episode"] / cores
    house = n_models * (n_seen + n_unseen) * args.episodes * EST_SECONDS["household_episode"]
    table = n_models * (n_seen + n_unseen) * args.episodes * EST_SECONDS["tabletop_episode"]
    return (demos + train + select + (house + table) / cores) / 3600


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--budget-minutes", type=float, default=60.0, help="training CPU minutes per run (default 60, <= 60; see --wall-cap)")
    ap.add_argument("--wall-cap", type=float, default=3.0,
                    help="wall-clock cap of a training run, in multiples of its CPU budget (default 3)")
    ap.add_argument("--seeds", default="0,1", help="training seeds per method (default 0,1)")
    ap.add_argument("--method-seeds", action="append", default=[], metavar="METHOD:SEEDS",
                    help="training seeds of one method instead of --seeds, e.g. cliport:0,1,2,3,4 (repeatable)")
    ap.add_argument("--methods", default="lovmm,cliport,transporter6dof",
                    help="trained methods (default: Table I's three; lovmm-3dof is Table III's ablation)")
    ap.add_argument("--no-untrained", dest="untrained", action="store_false", help="leave out the untrained model")
    ap.add_argument("--demos", type=int, default=10, help="household training demos per seen task (default 10)")
    ap.add_argument("--val-demos", type=int, default=2, help="validation demos per seen task (val loss; default 2)")
    ap.add_argument("--episodes", type=int, default=50, help="test episodes per task (default 50)")
    ap.add_argument("--set-episodes", default="",
                    help="test episodes per task of some evaluation sets instead, e.g. unseen=10,tabletop=10")
    ap.add_argument("--select-episodes", type=int, default=5, help="validation episodes per task for selection (5)")
    ap.add_argument("--ckpt-every", type=int, default=1000, help="keep a checkpoint every N steps for selection")
    ap.add_argument("--also-no-extra", action="store_true",
                    help="also test the seen tasks without the extra step (set seen-no-extra), the same checkpoints")
    ap.add_argument("--test-last", action="store_true",
                    help="also test each run's last.ckpt on the seen tasks (rows METHOD@last) beside the selected one")
    ap.add_argument("--expected-steps", type=int, default=6000, help="training steps expected in the budget (estimate)")
    ap.add_argument("--max-steps", type=int, default=1_000_000, help="training step cap (time is the real limit)")
    ap.add_argument("--batch-size", type=int, default=8)
    ap.add_argument("--parallel", type=int, default=None, help="jobs at once (default: the CPU cores)")
    ap.add_argument("--embedder", default=None, help="map embedder of demos and eval (default: the agent's)")
    ap.add_argument("--no-extra-step", dest="extra_step", action="store_false", help="leave out the paper's extra step")
    ap.add_argument("--seen", default=SEEN, help="seen task letters (default A-H)")
    ap.add_argument("--unseen", default=UNSEEN, help="unseen task letters (default I-P)")
    ap.add_argument("--skip-sets", default="", help="evaluation sets to leave out: seen,unseen,tabletop,tabletop-seen,unseen-fnr")
    ap.add_argument("--tiny", action="store_true", help="every phase at the smallest size (a test runs it)")
    ap.add_argument("--in-process", action="store_true", help="run the lovmm commands in this process, one at a time")
    ap.add_argument("--out", default="runs/table1")
    ap.add_argument("--publish", action="store_true", help="also write <name>.json/.md into benchmarks/results/")
    ap.add_argument("--name", default="table1", help="file name of the report (table1; table3 for the 3-DoF ablation)")
    ap.add_argument("--dry-run", action="store_true", help="print every phase's commands and the time estimate; run nothing")
    return ap


def parse_set_episodes(text: str) -> dict[str, int]:
    """``unseen=10,tabletop=10`` -> {set: episodes}; a SystemExit line on a set or count that is not one."""
    out: dict[str, int] = {}
    for part in (p.strip() for p in str(text).split(",") if p.strip()):
        name, sep, n = part.partition("=")
        if not sep or name not in EVAL_SETS or not n.isdigit() or int(n) < 1:
            raise SystemExit(f"table1: --set-episodes takes SET=N with SET one of {', '.join(EVAL_SETS)} and N >= 1, got {part!r}")
        out[name] = int(n)
    return out


def parse_method_seeds(items: list[str], methods: list[str]) -> dict[str, list[int]]:
    """``["cliport:0,1,2,3,4", ...]`` -> {method: seeds}; a SystemExit line on an entry that is not one."""
    out: dict[str, list[int]] = {}
    for item in items:
        method, sep, seeds = str(item).partition(":")
        method = method.strip()
        parts = [p.strip() for p in seeds.split(",") if p.strip()]
        if not sep or method not in methods or not parts or not all(p.isdigit() for p in parts):
            raise SystemExit(f"table1: --method-seeds takes METHOD:SEED,SEED,... with METHOD one of --methods "
                             f"({', '.join(methods)}), got {item!r}")
        out[method] = [int(p) for p in parts]
    return out


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    args = build_parser().parse_args(argv)
    if args.tiny:
        args.seen, args.unseen = args.seen if args.seen != SEEN else "F", args.unseen if args.unseen != UNSEEN else ""
        args.demos, args.val_demos, args.episodes, args.select_episodes = 1, 1, 1, 1
        args.ckpt_every, args.max_steps, args.expected_steps, args.batch_size = 1, 2, 2, 2
        args.budget_minutes = min(args.budget_minutes, 5.0)
    args.seeds = [int(s) for s in str(args.seeds).split(",") if s.strip()]
    args.methods = [m.strip() for m in str(args.methods).split(",") if m.strip()]
    args.method_seeds = parse_method_seeds(args.method_seeds, args.methods)
    args.skip_sets = {s.strip() for s in str(args.skip_sets).split(",") if s.strip()}
    if not args.also_no_extra:
        args.skip_sets.add("seen-no-extra")
    args.set_episodes = parse_set_episodes(args.set_episodes)
    if not all(c.isalnum() or c in "-_" for c in args.name) or not args.name:
        raise SystemExit(f"table1: --name is a file name of letters, digits, '-' and '_', got {args.name!r}")
    bad = [m for m in args.methods if m not in METHODS]
    if bad:
        raise SystemExit(f"table1: unknown method(s) {', '.join(bad)}; choose from {', '.join(METHODS)}")
    if not 0 < args.budget_minutes <= 60:
        raise SystemExit(f"table1: --budget-minutes must be in (0, 60] (issue 10: <= 1 h per run), got {args.budget_minutes}")
    for name in ("seen", "unseen"):
        letters = getattr(args, name).upper().replace(",", "")
        if any(x not in SEEN + UNSEEN for x in letters):
            raise SystemExit(f"table1: --{name} takes paper task letters A-P, got {getattr(args, name)!r}")
        setattr(args, name, letters)
    out = Path(args.out)
    args.out = out if out.is_absolute() else REPO / out
    args.parallel = args.parallel or (os.cpu_count() or 1)
    return args


def main(argv: list[str] | None = None) -> int:
    """Run (or with --dry-run print) every phase; write table1.json/.md; 0 on success."""
    args = parse_args(argv)
    cores = os.cpu_count() or 1
    runner = Runner(args.out, args.parallel, args.dry_run, in_process=args.in_process)
    t0 = time.time()
    print(f"table1: {len(args.methods)} method(s), {n_training_runs(args)} training run(s), "
          f"{args.budget_minutes:g} min each, "
          f"{args.parallel} job(s) at once, one torch thread each; out {args.out}", flush=True)
    print(f"table1: estimated wall time on {cores} core(s): {estimate_hours(args, cores):.1f} h "
          f"(rough: {EST_SECONDS} s per unit, quiet machine)", flush=True)
    runner.run("demos", demo_jobs(args))
    runner.run("fit", fit_jobs(args))
    if not args.dry_run:
        short = mark_fits_done(args)
        if short:
            raise SystemExit(f"table1: the wall-clock cap stopped {', '.join(short)} before the CPU budget; "
                             "rerun the same command with a larger --wall-cap to top them up from their last.ckpt")
    runner.run("select", select_jobs(args))
    runner.run("test", test_jobs(args))
    print("## report", flush=True)
    if args.dry_run:
        return 0
    write_report(args, runner.seconds | {"total": round(time.time() - t0, 1)}, runner.commands,
                 "python benchmarks/table1.py " + shlex.join(argv if argv is not None else sys.argv[1:]))
    return 0


def training_summary(args: argparse.Namespace) -> dict[str, Any]:
    """Per trained run: the steps its last checkpoint reached and the CPU minutes it used (``CpuTimeBudget``)."""
    out: dict[str, Any] = {}
    for method in args.methods:
        for seed in seeds_of(args, method):
            last = last_checkpoint(run_dir(args, method, seed))
            if last is not None:
                used, steps = budget_used(last)
                out[f"{method}-seed{seed}"] = {"steps": steps, "cpu_minutes": round(used, 2)}
    return out


def cpu_model() -> str:
    from lovmm.models.precision import cpu_info

    return cpu_info()["model"] or "unknown"


def plan(args: argparse.Namespace) -> list[str]:
    """Every command of every phase, as run from scratch (what a rerun of the whole benchmark types)."""
    jobs = demo_jobs(args) + fit_jobs(args, everything=True) + select_jobs(args, everything=True) + test_jobs(args)
    return [shown(cmd) for _, cmd in jobs]


def write_report(args: argparse.Namespace, seconds: dict[str, float], ran: list[str], command: str) -> dict[str, Any]:
    """Read every evaluation folder under ``args.out``; write table1.json/.md (and the lovmm tables); the report.

    ``ran``: the commands this invocation ran (a resumed one skips what was done); ``commands``
    in the report is the whole plan.
    """
    from lovmm.core.atomic import atomic_write_bytes, atomic_write_json
    from lovmm.eval.cli import write_tables_and_chart

    cores = os.cpu_count() or 1
    sets = {name: summarise_set(args, name) for name in EVAL_SETS}
    sets["table6"] = summarise_table6(args)
    report: dict[str, Any] = {
        "name": args.name, "budget_minutes": args.budget_minutes, "seeds": {m: seeds_of(args, m) for m in args.methods}, "methods": {m: METHODS[m] for m in args.methods},
        "untrained": UNTRAINED[1] if args.untrained else None, "demos": args.demos, "val_demos": args.val_demos,
        "episodes": args.episodes, "set_episodes": args.set_episodes, "select_episodes": args.select_episodes,
        "ckpt_every": args.ckpt_every,
        "embedder": args.embedder, "extra_step": args.extra_step, "parallel": args.parallel, "cores": cores,
        "cpu_model": cpu_model(), "training": training_summary(args), "selection": selection_summary(args),
        "sets": sets, "household_vs_tabletop": household_vs_tabletop(sets.get("seen"), sets.get("tabletop-seen")),
        "seconds": seconds, "commands": plan(args), "ran_now": ran, "command": command,
    }
    report["goals"] = goals(report)
    folders = [p for p in (args.out / "eval").glob("*/*/*") if p.is_dir()]
    if folders:
        write_tables_and_chart(folders, args.out / "tables")
    md = report_markdown(report)
    atomic_write_json(args.out / f"{args.name}.json", report)
    atomic_write_bytes(args.out / f"{args.name}.md", md.encode())
    if args.publish:
        atomic_write_json(REPO / "benchmarks" / "results" / f"{args.name}.json", report)
        atomic_write_bytes(REPO / "benchmarks" / "results" / f"{args.name}.md", md.encode())
    print(md)
    return report


if __name__ == "__main__":
    sys.exit(main())
