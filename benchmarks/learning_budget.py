"""The CPU learning result: LOVMM (tiny) vs the CLIPort baseline vs an untrained model, in one budget.

Within one fixed wall-clock budget (default 2 hours on 2 cores), trained on n = 10 oracle
demonstrations of each of two seen tabletop tasks, both trained models get the same share of
the budget for training (Lightning's ``--trainer.max_time``). By default they train at the same
time, one core and one torch thread each (``--sequential``: one after the other, sharing the
training share). As in the paper, each model's checkpoint is then selected on validation
episodes (``lovmm eval --select``, every ``--ckpt-every`` steps), and all three are tested on
100 test episodes per task::

    python benchmarks/learning_budget.py                       # the full run (2 h budget)
    python benchmarks/learning_budget.py --budget-minutes 30 --episodes 20
    python benchmarks/learning_budget.py --dry-run             # print the commands only

It runs exactly the commands it prints (``lovmm demos``, ``lovmm fit``, ``lovmm eval``), each
resumable, and writes ``<out>/learning_budget.json`` and ``<out>/learning_budget.md`` (TSR per
task and method, seconds per phase, the commands).
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
DEFAULT_TASKS = "carpet-bed-put-block-in-bowl,sofa-pack-boxes"

# method name -> training configs (the CLIPort baseline at the tiny config's size: tiny + its override)
METHODS: dict[str, list[str]] = {
    "lovmm-tiny": ["configs/tiny.yaml"],
    "cliport-tiny": ["configs/tiny.yaml", "configs/baselines/cliport.yaml"],
}
DATA_CONFIG = "configs/data/demos_two_tasks.yaml"
ENV: dict[str, str] | None = None  # the subprocesses' environment (torch threads), set in main


def lovmm_cmd(*args: str) -> list[str]:
    """``lovmm ARGS`` as run by this interpreter."""
    return [sys.executable, "-m", "lovmm.cli", *args]


def shown(cmd: list[str]) -> str:
    """The command as a user would type it."""
    return shlex.join(["lovmm", *cmd[3:]] if cmd[:3] == [sys.executable, "-m", "lovmm.cli"] else cmd)


def run(cmd: list[str], log: Path, dry: bool, commands: list[str]) -> float:
    """Run one command (output to ``log``); its wall-clock seconds."""
    return run_parallel([(cmd, log)], dry, commands, 1)[0]


def run_parallel(jobs: list[tuple[list[str], Path]], dry: bool, commands: list[str], at_once: int) -> list[float]:
    """Run (command, log) jobs, ``at_once`` at a time; the wall-clock seconds of each."""
    for cmd, _ in jobs:
        commands.append(shown(cmd))
        print(f"$ {shown(cmd)}", flush=True)
    if dry:
        return [0.0] * len(jobs)
    seconds = [0.0] * len(jobs)
    pending = list(enumerate(jobs))
    running: list[tuple[int, subprocess.Popen, Path, float, object]] = []
    while pending or running:
        while pending and len(running) < max(1, at_once):
            i, (cmd, log) = pending.pop(0)
            log.parent.mkdir(parents=True, exist_ok=True)
            f = open(log, "a")
            f.write(f"$ {shown(cmd)}\n")
            f.flush()
            proc = subprocess.Popen(cmd, stdout=f, stderr=subprocess.STDOUT, cwd=REPO, env=ENV)
            running.append((i, proc, log, time.time(), f))
        time.sleep(0.5)
        for item in list(running):
            i, proc, log, t0, f = item
            rc = proc.poll()
            if rc is None:
                continue
            running.remove(item)
            f.close()
            seconds[i] = time.time() - t0
            if rc != 0:
                for _, other, *_ in running:
                    other.terminate()
                tail = [ln for ln in log.read_text().splitlines() if ln.strip()][-1:]
                raise SystemExit(f"learning_budget: `{shown(jobs[i][0])}` failed (exit {rc}); see {log}: {tail[0] if tail else ''}")
    return seconds


def best_checkpoint(train_dir: Path) -> Path | None:
    """The best-on-validation-loss checkpoint of a run (``best-*.ckpt``), else its last one."""
    ckpts = sorted(train_dir.rglob("*.ckpt")) if train_dir.is_dir() else []
    best = [p for p in ckpts if p.name.startswith("best")]
    pool = best or ckpts
    return max(pool, key=lambda p: p.stat().st_mtime) if pool else None


def paired_difference(records: list[dict], a: str, b: str, n_boot: int = 10000, seed: int = 0) -> dict | None:
    """TSR of method ``a`` minus method ``b`` over the (task, seed) episodes both ran: mean, standard
    error and a 95 % bootstrap interval, in TSR points (0-100). None when they share no episode."""
    import numpy as np

    by = {(r["method"], r["task"], r["seed"]): float(r["tsr"]) for r in records}
    keys = sorted({(t, s) for m, t, s in by if m == a} & {(t, s) for m, t, s in by if m == b})
    if not keys:
        return None
    d = 100.0 * np.array([by[(a, t, s)] - by[(b, t, s)] for t, s in keys])
    boot = np.random.default_rng(seed).choice(d, (n_boot, len(d))).mean(axis=1)
    return {
        "a": a, "b": b, "episodes": len(d), "mean": round(float(d.mean()), 2),
        "se": round(float(d.std(ddof=1) / np.sqrt(len(d))) if len(d) > 1 else 0.0, 2),
        "ci95": [round(float(np.percentile(boot, 2.5)), 2), round(float(np.percentile(boot, 97.5)), 2)],
        "a_better": int((d > 0).sum()), "b_better": int((d < 0).sum()),
    }


def _tsr_arrays(records: list[dict], method: str) -> tuple[list, list[str], list[list[int]]]:
    """Per training seed of ``method``: a (tasks, test seeds) array of TSR (NaN where missing).

    ``records`` carry ``method``, ``train_seed``, ``task``, ``seed`` (the test episode) and ``tsr``.
    Returns (arrays, tasks, test seeds per task); tasks and test seeds are those any seed ran.
    """
    import numpy as np

    mine = [r for r in records if r["method"] == method and r.get("tsr") is not None]
    tasks = sorted({r["task"] for r in mine})
    seeds_of = {t: sorted({int(r["seed"]) for r in mine if r["task"] == t}) for t in tasks}
    width = max((len(v) for v in seeds_of.values()), default=0)
    arrays = []
    for ts in sorted({r.get("train_seed", 0) for r in mine}):
        a = np.full((len(tasks), width), np.nan)
        for r in mine:
            if r.get("train_seed", 0) == ts:
                a[tasks.index(r["task"]), seeds_of[r["task"]].index(int(r["seed"]))] = float(r["tsr"])
        arrays.append(a)
    return arrays, tasks, [seeds_of[t] for t in tasks]


def seed_episode_bootstrap(records: list[dict], a: str, b: str | None = None, n_boot: int = 4000,
                           seed: int = 0) -> dict | None:
    """Mean TSR (0-100, every task weighs the same) of method ``a`` over its training seeds, or of ``a``
    minus ``b``, with a 95 % interval bootstrapped over both training seeds and test episodes.

    Each replicate draws the training seeds of each method with replacement, and the test episodes
    of each task with replacement (the same draw for ``a`` and ``b``: both ran the same test seeds,
    so the difference is paired by episode); a seed's value is the mean over tasks of its mean TSR
    over the drawn episodes. ``records`` as ``_tsr_arrays``. None when ``a`` (or ``b``) has none.
    """
    import numpy as np

    rng = np.random.default_rng(seed)
    arr_a, tasks, seeds = _tsr_arrays(records, a)
    if not arr_a:
        return None
    arr_b = None
    if b is not None:
        arr_b, tasks_b, seeds_b = _tsr_arrays(records, b)
        if not arr_b or tasks_b != tasks or seeds_b != seeds:
            return None
    width = arr_a[0].shape[1]

    def value(arrays: list, pick_seeds: np.ndarray, idx: np.ndarray) -> np.ndarray:
        # arrays: seeds x (tasks, width); idx: (n_boot, tasks, width) episode draws; -> (n_boot,)
        stack = np.stack(arrays)  # (S, T, W)
        drawn = stack[pick_seeds[:, :, None, None], np.arange(len(tasks))[None, None, :, None], idx[:, None]]
        return np.nanmean(np.nanmean(drawn, axis=3), axis=2).mean(axis=1)  # episodes, tasks, seeds

    counts = np.array([len(s) for s in seeds])
    idx = (rng.random((n_boot, len(tasks), width)) * counts[None, :, None]).astype(int)
    def point(arrays: list) -> float:
        return float(np.mean([np.nanmean(np.nanmean(x, axis=1)) for x in arrays]))

    boot = value(arr_a, rng.integers(0, len(arr_a), (n_boot, len(arr_a))), idx)
    est = point(arr_a)
    if arr_b is not None:
        boot = boot - value(arr_b, rng.integers(0, len(arr_b), (n_boot, len(arr_b))), idx)
        est -= point(arr_b)
    return {
        "a": a, "b": b, "train_seeds": len(arr_a) if b is None else [len(arr_a), len(arr_b)],
        "tasks": len(tasks), "episodes_per_task": int(counts.max()) if len(counts) else 0,
        "mean": round(100 * est, 2),
        "ci95": [round(100 * float(np.percentile(boot, 2.5)), 2), round(100 * float(np.percentile(boot, 97.5)), 2)],
    }


def main(argv: list[str] | None = None) -> int:
    """Run the learning-budget benchmark; print the table; 0 on success."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--budget-minutes", type=float, default=120.0, help="total wall-clock budget (default 120)")
    ap.add_argument("--train-share", type=float, default=0.5,
                    help="share of the budget for training, split equally between the trained models (default 0.5)")
    ap.add_argument("--tasks", default=DEFAULT_TASKS, help="seen tabletop tasks (default: two)")
    ap.add_argument("--demos", type=int, default=10, help="training demos per task (default 10)")
    ap.add_argument("--val-demos", type=int, default=2, help="validation demos per task (val loss, best checkpoint)")
    ap.add_argument("--episodes", type=int, default=100, help="test episodes per task (default 100)")
    ap.add_argument("--max-steps", type=int, default=100000, help="training step cap (time is the real limit)")
    ap.add_argument("--batch-size", type=int, default=8)
    ap.add_argument("--workers", type=int, default=1, help="eval worker processes")
    ap.add_argument("--sequential", action="store_true",
                    help="train the models one after the other (default: at the same time, one core each)")
    ap.add_argument("--ckpt-every", type=int, default=1000, help="keep a checkpoint every N steps for selection")
    ap.add_argument("--select-episodes", type=int, default=10,
                    help="validation episodes per task for checkpoint selection (0: best validation loss instead)")
    ap.add_argument("--threads", type=int, default=None,
                    help="torch threads per process (default: auto, one per core nothing else is running on; see lovmm.threads)")
    ap.add_argument("--out", default="runs/learning_budget")
    ap.add_argument("--dry-run", action="store_true", help="print the commands, run nothing")
    args = ap.parse_args(argv)
    tasks = [t.strip() for t in args.tasks.split(",") if t.strip()]
    global ENV
    from lovmm.threads import auto_threads, thread_env

    cores = os.cpu_count() or 1
    parallel = not args.sequential and cores >= 2
    threads = args.threads or (max(1, cores // len(METHODS)) if parallel else auto_threads())
    ENV = thread_env(threads)
    print(f"torch threads per process: {threads}", flush=True)
    out = (REPO / args.out) if not Path(args.out).is_absolute() else Path(args.out)
    commands: list[str] = []
    phases: dict[str, float] = {}
    t_start = time.time()

    def run_phase(phase: str, jobs: list[tuple[str, list[str]]], at_once: int) -> None:
        """Run one (method, command) job per method, logs in logs/PHASE-METHOD.log; time each."""
        secs = run_parallel([(cmd, out / "logs" / f"{phase}-{m}.log") for m, cmd in jobs], args.dry_run, commands, at_once)
        for (method, _), sec in zip(jobs, secs):
            phases[f"{phase} {method}"] = round(sec, 1)

    demos = out / "demos"
    t0 = time.time()
    for task in tasks:
        for split, n in (("train", args.demos), ("val", args.val_demos)):
            run(lovmm_cmd("demos", "--task", task, "--split", split, "--n", str(n), "--out", str(demos)),
                out / "logs" / "demos.log", args.dry_run, commands)
    phases["demos"] = round(time.time() - t0, 1)

    # in parallel each model trains for the whole training share; in sequence they split it
    train_seconds = args.budget_minutes * 60 * args.train_share / (1 if parallel else len(METHODS))
    hms = time.strftime("%H:%M:%S", time.gmtime(int(train_seconds)))
    ckpts: dict[str, str] = {}
    fit_jobs: list[tuple[str, list[str]]] = []
    for method, configs in METHODS.items():
        train_dir = out / "train" / method
        data_root = demos  # at 320 x 160: the data config resizes them to the model's image_shape (64 x 32)
        if (train_dir / "done").is_file() and best_checkpoint(train_dir) is not None:
            continue  # resumable: this model has trained
        cmd = ["fit"]
        for c in configs:
            cmd += ["--config", c]
        cmd += [
            "--config", DATA_CONFIG,
            f"--data.init_args.root={data_root}",
            "--data.init_args.tasks=[" + ",".join(tasks) + "]",
            f"--data.init_args.n_demos={args.demos}",
            f"--data.init_args.n_val_demos={args.val_demos}",
            f"--data.init_args.batch_size={args.batch_size}",
            f"--trainer.max_steps={args.max_steps}",
            f"--trainer.max_time=00:{hms}",
            f"--trainer.val_check_interval={min(250, args.ckpt_every)}",
            "--trainer.limit_val_batches=8",
            f"--trainer.default_root_dir={train_dir}",
            f"--trainer.logger.init_args.save_dir={train_dir}",
            f"--checkpoint.dirpath={train_dir / 'checkpoints'}",
            f"--checkpoint.every_n_train_steps={args.ckpt_every}",
        ]
        if args.select_episodes > 0:  # keep every periodic checkpoint; validation episodes choose
            cmd += ["--checkpoint.save_top_k=-1", "--checkpoint.filename=step-{step}"]
        fit_jobs.append((method, lovmm_cmd(*cmd)))
    if fit_jobs:
        run_phase("fit", fit_jobs, len(fit_jobs) if parallel else 1)
        for method, _ in fit_jobs:
            if not args.dry_run:
                (out / "train" / method / "done").write_text("ok\n")
    select_jobs = []
    for method in METHODS:
        train_dir = out / "train" / method
        if args.select_episodes > 0:
            sel = out / "select" / method
            ckpts[method] = str(sel / "best.ckpt")
            if not (sel / "selection.json").is_file():
                select_jobs.append((method, lovmm_cmd(
                    "eval", "--select", str(train_dir / "checkpoints"), "--tasks", ",".join(tasks),
                    "--episodes", str(args.select_episodes), "--split", "val", "--method", method, "--n", str(args.demos),
                    "--threads", str(threads), "--out", str(sel), "--no-progress")))
        else:
            ckpt = best_checkpoint(train_dir) if not args.dry_run else train_dir / "checkpoints" / "best.ckpt"
            if ckpt is None:
                raise SystemExit(f"learning_budget: lovmm fit wrote no checkpoint under {train_dir}")
            ckpts[method] = str(ckpt)
    if select_jobs:
        run_phase("select", select_jobs, len(select_jobs) if parallel else 1)
    ckpts["untrained-tiny"] = "untrained:configs/tiny.yaml"

    folders, eval_jobs = [], []
    for method, ckpt in ckpts.items():
        res = out / "eval" / method
        folders.append(res)
        cmd = lovmm_cmd("eval", "--checkpoint", ckpt, "--tasks", ",".join(tasks), "--episodes", str(args.episodes),
                        "--split", "test", "--method", method, "--n", str(args.demos if "untrained" not in method else 0),
                        "--workers", str(args.workers), "--threads", str(threads), "--out", str(res), "--no-progress")
        eval_jobs.append((method, cmd))
    run_phase("eval", eval_jobs, max(1, cores // max(1, threads * args.workers)) if parallel else 1)
    phases["total"] = round(time.time() - t_start, 1)
    if args.dry_run:
        return 0

    from lovmm.eval.tables import collect_episodes, summarise, table_by_task

    records = collect_episodes(folders)
    summary = summarise(records)
    table = table_by_task(summary)
    per_method: dict[str, dict[str, float]] = {}
    for rec in records:
        per_method.setdefault(rec["method"], {}).setdefault(rec["task"], []).append(float(rec["tsr"]))
    results = {
        m: {**{t: sum(v) / len(v) for t, v in per_task.items()},
            "mean": sum(sum(v) / len(v) for v in per_task.values()) / len(per_task),
            "episodes": {t: len(v) for t, v in per_task.items()}}
        for m, per_task in per_method.items()
    }
    first = next(iter(METHODS))
    paired = [p for p in (paired_difference(records, first, m) for m in ckpts if m != first) if p]
    report = {
        "budget_minutes": args.budget_minutes, "threads": threads, "parallel": parallel,
        "train_seconds_per_model": round(train_seconds, 1), "tasks": tasks,
        "selection": f"{args.select_episodes} val episodes per task" if args.select_episodes > 0 else "best val loss",
        "demos_per_task": args.demos, "episodes_per_task": args.episodes, "checkpoints": ckpts,
        "results": results, "paired_differences": paired, "seconds": phases, "commands": commands,
    }
    from lovmm.core.atomic import atomic_write_bytes, atomic_write_json

    atomic_write_json(out / "learning_budget.json", report)
    md = table.to_markdown() + "\n" + "\n".join(
        ["### Paired differences (same test seeds; TSR points, 95 % bootstrap interval)", "",
         "| comparison | mean | SE | 95 % CI | episodes better / worse |", "|:---|---:|---:|:---:|:---:|",
         *[f"| {p['a']} - {p['b']} | {p['mean']:+.1f} | {p['se']:.1f} | {p['ci95'][0]:.1f} to {p['ci95'][1]:.1f} | "
           f"{p['a_better']} / {p['b_better']} |" for p in paired], "",
         "### Seconds per phase", "", "| phase | seconds |", "|:---|---:|", *[f"| {k} | {v} |" for k, v in phases.items()],
         "", "### Commands", "", "```bash", *commands, "```", ""]
    )
    atomic_write_bytes(out / "learning_budget.md", md.encode())
    print(md)
    print(json.dumps({"results": results, "seconds": phases}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
