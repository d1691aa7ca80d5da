"""``lovmm sweep --config configs/sweeps/ablations.yaml``: train and evaluate a set of runs, resumably.

A sweep config (YAML, see ``configs/sweeps/*.yaml`` for the documented keys) names the
demonstrations, the base training config(s), the evaluation, and a list of runs; each run is
a method name plus the config files and arguments that make it (an ablation or a baseline is
a config file, never code). ``grid: {n: [1, 10, 100]}`` repeats every run for each number of
demonstrations per task.

Per run, in ``<out>/<run>/``:

1. demos: ``lovmm demos`` for every training task up to the largest n (shared by all runs,
   generated once, resumed when interrupted);
2. ``lovmm fit`` in a subprocess (so Lightning's own DDP launcher works with
   ``--trainer.devices=N --trainer.strategy=ddp``) with the run's configs and overrides,
   logging to ``fit.log``; a half-finished fit resumes from its ``last.ckpt``;
3. checkpoint selection on validation episodes (``lovmm eval --select``), or the last
   checkpoint when ``eval.select_episodes`` is 0;
4. ``lovmm eval`` of the chosen checkpoint; ``done.json`` marks the run finished and a rerun
   skips it.

At the end the sweep writes the paper's tables from every run's results (Table III for the
ablations) and, when the runs span several n, the TSR-vs-demonstrations plot (Fig. 5).
"""

from __future__ import annotations

import argparse
import json
import shlex
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from lovmm.core.atomic import atomic_write_json
from lovmm.errors import LovmmError, exit_on_user_error
from lovmm.eval.episodes import EvalError
from lovmm.eval.tables import ResultsError
from lovmm.eval.tasks import UnknownTaskError, resolve_tasks


class SweepConfigError(LovmmError, ValueError):
    """A sweep config that is missing, malformed or names something that does not exist."""


DEFAULT_DATA_ARGS = (
    "--data.init_args.root={root}",
    "--data.init_args.tasks={tasks}",
    "--data.init_args.n_demos={n}",
    "--data.init_args.n_val_demos={val}",
)

TOP_KEYS = {"name", "out", "demos", "fit", "eval", "runs", "grid", "plot"}


@dataclass
class RunSpec:
    """One run of a sweep: its folder name, method, n, configs and extra fit arguments."""

    name: str
    method: str
    n: int
    configs: list[str] = field(default_factory=list)
    args: list[str] = field(default_factory=list)


@dataclass
class Sweep:
    """A parsed sweep config."""

    name: str
    out: Path
    demos_root: Path
    train_tasks: list[str]
    n_train: int
    n_val: int
    base_configs: list[str]
    fit_args: list[str]
    data_args: list[str]
    eval_tasks: str
    eval_episodes: int
    eval_split: str
    eval_workers: int
    eval_nav: str
    eval_max_steps: int | None
    select_tasks: str
    select_episodes: int
    runs: list[RunSpec]
    plot: bool
    source: Path


def _as_list(v: Any, what: str) -> list[str]:
    if v is None:
        return []
    if isinstance(v, str):
        return shlex.split(v) if what.endswith("args") else [v]
    if isinstance(v, list):
        return [str(x) for x in v]
    raise SweepConfigError(f"sweep key '{what}' must be a list, got {type(v).__name__}")


def _resolve_path(p: str, base: Path) -> str:
    """Config paths are relative to the working directory, else to the repository root."""
    path = Path(p)
    if path.is_absolute() or path.exists():
        return str(path)
    repo = Path(__file__).resolve().parents[3]
    cand = repo / p
    return str(cand) if cand.exists() else str(path)


def load_sweep(path: str | Path, out: str | None = None) -> Sweep:
    """Read and check a sweep config; every error is one line naming the key."""
    import yaml

    path = Path(path)
    if not path.is_file():
        raise SweepConfigError(f"sweep config {path} does not exist; see configs/sweeps/ for examples")
    try:
        cfg = yaml.safe_load(path.read_text()) or {}
    except yaml.YAMLError as exc:
        raise SweepConfigError(f"sweep config {path} is not valid YAML: {str(exc).splitlines()[0]}") from None
    if not isinstance(cfg, dict):
        raise SweepConfigError(f"sweep config {path} must be a mapping with keys {', '.join(sorted(TOP_KEYS))}")
    unknown = set(cfg) - TOP_KEYS
    if unknown:
        raise SweepConfigError(f"sweep config {path}: unknown key(s) {', '.join(sorted(unknown))}; known: {', '.join(sorted(TOP_KEYS))}")
    demos = cfg.get("demos") or {}
    fit = cfg.get("fit") or {}
    ev = cfg.get("eval") or {}
    if not cfg.get("runs"):
        raise SweepConfigError(f"sweep config {path} has no 'runs'")
    train_tasks = _as_list(demos.get("tasks"), "demos.tasks")
    if not train_tasks:
        raise SweepConfigError(f"sweep config {path}: 'demos.tasks' names no training task")
    try:
        resolve_tasks(",".join(train_tasks))
        resolve_tasks(str(ev.get("tasks", "tabletop-seen")))
    except UnknownTaskError as exc:
        raise SweepConfigError(f"sweep config {path}: {exc}") from None
    n_default = int(demos.get("train", 100))
    grid_n = [int(x) for x in (cfg.get("grid") or {}).get("n", [])] or [None]
    runs: list[RunSpec] = []
    for i, r in enumerate(cfg["runs"]):
        if not isinstance(r, dict) or "name" not in r:
            raise SweepConfigError(f"sweep config {path}: run {i} needs a 'name' (and usually 'method', 'configs')")
        for n in grid_n:
            runs.append(
                RunSpec(
                    name=str(r["name"]) + (f"-n{n}" if n is not None else ""),
                    method=str(r.get("method", r["name"])),
                    n=int(n if n is not None else r.get("n", n_default)),
                    configs=[_resolve_path(c, path.parent) for c in _as_list(r.get("configs"), "configs")],
                    args=_as_list(r.get("args"), "runs.args"),
                )
            )
    names = [r.name for r in runs]
    if len(set(names)) != len(names):
        raise SweepConfigError(f"sweep config {path}: run names repeat ({', '.join(names)})")
    base_configs = [_resolve_path(c, path.parent) for c in _as_list(fit.get("configs"), "fit.configs")]
    for c in base_configs + [c for r in runs for c in r.configs]:
        if not Path(c).is_file():
            raise SweepConfigError(f"sweep config {path}: training config {c} does not exist")
    return Sweep(
        name=str(cfg.get("name", path.stem)),
        out=Path(out or cfg.get("out") or f"runs/sweeps/{path.stem}"),
        demos_root=Path(demos.get("root", "runs/demos")),
        train_tasks=train_tasks,
        n_train=max([n_default] + [r.n for r in runs]),
        n_val=int(demos.get("val", 10)),
        base_configs=base_configs,
        fit_args=_as_list(fit.get("args"), "fit.args"),
        data_args=_as_list(fit.get("data_args"), "fit.data_args") or list(DEFAULT_DATA_ARGS),
        eval_tasks=str(ev.get("tasks", "tabletop-seen")),
        eval_episodes=int(ev.get("episodes", 100)),
        eval_split=str(ev.get("split", "test")),
        eval_workers=int(ev.get("workers", 1)),
        eval_nav=str(ev.get("nav", "map")),
        eval_max_steps=None if ev.get("max_steps") is None else int(ev["max_steps"]),
        select_tasks=str(ev.get("select_tasks", ev.get("tasks", "tabletop-seen"))),
        select_episodes=int(ev.get("select_episodes", 10)),
        runs=runs,
        plot=bool(cfg.get("plot", len({r.n for r in runs}) > 1)),
        source=path,
    )


# --- stages ------------------------------------------------------------------------------------------


def ensure_demos(root: Path, tasks: list[str], n_train: int, n_val: int, log: Any = print) -> None:
    """Generate (or finish) ``n_train`` train and ``n_val`` val demos per task with ``lovmm demos``."""
    from lovmm.demos import make as sim_demos

    for task in tasks:
        for split, n in (("train", n_train), ("val", n_val)):
            if n <= 0:
                continue
            index = root / task / split / "index.json"
            have = len(json.loads(index.read_text()).get("episodes", [])) if index.is_file() else 0
            if have >= n:
                continue
            log(f"[sweep] demos: {task} {split} {have} -> {n}")
            rc = sim_demos.main(["--task", task, "--split", split, "--n", str(n), "--out", str(root)])
            if rc:
                raise EvalError(f"`lovmm demos --task {task} --split {split} --n {n}` failed with exit code {rc}")


def find_last_checkpoint(train_dir: Path) -> Path | None:
    """The newest ``last*.ckpt`` under a run's training folder (to resume from), or None."""
    cands = [p for p in train_dir.rglob("last*.ckpt") if p.is_file()] if train_dir.is_dir() else []
    return max(cands, key=lambda p: p.stat().st_mtime) if cands else None


def fit_command(sweep: Sweep, run: RunSpec, run_dir: Path, extra: list[str]) -> list[str]:
    """The ``lovmm fit`` command line of a run (LightningCLI; resumes from last.ckpt when present)."""
    cmd = [sys.executable, "-m", "lovmm.cli", "fit"]
    for c in sweep.base_configs + run.configs:
        cmd += ["--config", c]
    # the demos as the simulator wrote them: the data config resizes them to the model's image_shape
    fields = {
        "root": str(sweep.demos_root),
        "tasks": "[" + ",".join(sweep.train_tasks) + "]",
        "n": str(run.n),
        "val": str(sweep.n_val),
    }
    cmd += [a.format(**fields) for a in sweep.data_args]
    train = run_dir / "train"
    # checkpoints and logs inside the run folder, so resuming and selection find them
    cmd += [f"--trainer.default_root_dir={train}", f"--trainer.logger.init_args.save_dir={train}",
            f"--checkpoint.dirpath={train / 'checkpoints'}"]
    cmd += sweep.fit_args + run.args + extra
    last = find_last_checkpoint(run_dir / "train")
    if last is not None:
        cmd += [f"--ckpt_path={last}"]
    return cmd


def run_fit(cmd: list[str], log_path: Path, log: Any = print, threads: int | None = None) -> None:
    """Run ``lovmm fit`` as a subprocess, its output appended to ``log_path``; a failure names the log."""
    log_path.parent.mkdir(parents=True, exist_ok=True)
    with open(log_path, "a") as f:
        f.write(f"\n$ {shlex.join(cmd)}\n")
        f.flush()
        from lovmm.threads import thread_env

        proc = subprocess.run(cmd, check=False, stdout=f, stderr=subprocess.STDOUT, env=thread_env(threads))
    if proc.returncode != 0:
        tail = log_path.read_text().strip().splitlines()[-1:] or [""]
        raise EvalError(f"lovmm fit failed (exit {proc.returncode}); see {log_path}: {tail[0][:300]}")


def choose_checkpoint(sweep: Sweep, run: RunSpec, run_dir: Path, progress: bool) -> Path:
    """Best checkpoint on validation episodes (or the newest when selection is off)."""
    ckpts = sorted(p for p in (run_dir / "train").rglob("*.ckpt") if p.is_file() and not p.is_symlink())
    if not ckpts:
        raise EvalError(f"lovmm fit wrote no checkpoint under {run_dir / 'train'}; see {run_dir / 'fit.log'}")
    if sweep.select_episodes <= 0 or len(ckpts) == 1:
        return max(ckpts, key=lambda p: p.stat().st_mtime)
    from lovmm.eval.cli import select_checkpoint

    summary = select_checkpoint(
        run_dir / "train", resolve_tasks(sweep.select_tasks), sweep.select_episodes, run_dir / "select",
        split="val", workers=sweep.eval_workers, progress=progress, method=run.method, n=run.n,
    )
    return Path(summary["best"]["checkpoint"])


def run_one(sweep: Sweep, run: RunSpec, extra: list[str], progress: bool = True, log: Any = print,
            threads: int | None = None) -> dict[str, Any]:
    """Fit, select and evaluate one run (each stage skipped when already done); its done.json."""
    from lovmm.eval.runner import evaluate, mean_tsr

    run_dir = sweep.out / run.name
    done_path = run_dir / "done.json"
    if done_path.is_file():
        log(f"[sweep] {run.name}: finished before, skipped")
        return json.loads(done_path.read_text())
    meta = {"name": run.name, "method": run.method, "n": run.n, "configs": sweep.base_configs + run.configs,
            "sweep": str(sweep.source)}
    atomic_write_json(run_dir / "sweep_run.json", meta)
    t0 = time.time()
    if not (run_dir / "fit_done.json").is_file():
        cmd = fit_command(sweep, run, run_dir, extra)
        resumed = any(a.startswith("--ckpt_path=") for a in cmd)
        log(f"[sweep] {run.name}: {'resuming' if resumed else 'starting'} lovmm fit (log: {run_dir / 'fit.log'})")
        log(f"[sweep]   $ {shlex.join(cmd)}")
        run_fit(cmd, run_dir / "fit.log", log, threads=threads)
        atomic_write_json(run_dir / "fit_done.json", {"command": cmd, "seconds": round(time.time() - t0, 1)})
    best = choose_checkpoint(sweep, run, run_dir, progress)
    log(f"[sweep] {run.name}: evaluating {best}")
    records = evaluate(
        str(best), resolve_tasks(sweep.eval_tasks), sweep.eval_episodes, run_dir / "eval", split=sweep.eval_split,
        nav=sweep.eval_nav, workers=sweep.eval_workers, method=run.method, n=run.n, progress=progress,
        max_steps=sweep.eval_max_steps,
    )
    result = {**meta, "checkpoint": str(best), "mean_tsr": mean_tsr(records), "episodes": len(records),
              "seconds": round(time.time() - t0, 1)}
    atomic_write_json(done_path, result)
    log(f"[sweep] {run.name}: mean TSR {result['mean_tsr']:.3f} over {len(records)} episodes")
    return result


def assemble(sweep: Sweep, log: Any = print) -> list[Path]:
    """Tables (Table III for the ablations, IV/I for the grid) and the Fig. 5 plot from the finished runs."""
    from lovmm.eval.cli import write_tables_and_chart
    from lovmm.eval.plots import plot_tsr_vs_demos

    folders = [sweep.out / r.name / "eval" for r in sweep.runs if (sweep.out / r.name / "done.json").is_file()]
    if not folders:
        return []
    written = write_tables_and_chart(folders, sweep.out / "tables")
    if sweep.plot:
        try:
            written.append(plot_tsr_vs_demos(folders, sweep.out / "fig5_tsr_vs_demos.png"))
        except ResultsError as exc:
            log(f"[sweep] no Fig. 5 plot: {exc}")
    return written


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``lovmm sweep``."""
    p = argparse.ArgumentParser(
        prog="lovmm sweep",
        description="Train and evaluate the runs of a sweep config (ablations, the n = 1, 10, 100 grid); resumable.",
        epilog="Arguments after `--` go to every `lovmm fit`, e.g. -- --trainer.devices=4 --trainer.strategy=ddp",
    )
    p.add_argument("--config", required=True, help="sweep YAML, e.g. configs/sweeps/ablations.yaml")
    p.add_argument("--out", default=None, help="output folder (default: the config's 'out')")
    p.add_argument("--runs", default=None, help="only these runs (comma-separated names)")
    p.add_argument("--dry-run", action="store_true", help="print each run's lovmm fit command and stop")
    p.add_argument("--threads", type=int, default=None,
                   help="torch threads of each fit and of the evaluation (default: auto; ignored on GPUs)")
    p.add_argument("--no-progress", action="store_true")
    return p


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``lovmm sweep`` (argv without the verb)."""
    argv = list(argv or [])
    extra: list[str] = []
    if "--" in argv:
        i = argv.index("--")
        argv, extra = argv[:i], argv[i + 1:]
    args = build_parser().parse_args(argv)
    return exit_on_user_error(lambda a: sweep_main(a, extra), args, "lovmm sweep")


def sweep_main(args: argparse.Namespace, extra: list[str]) -> int:
    """``lovmm sweep`` with parsed arguments and the fit arguments after ``--``; raises user errors."""
    sweep = load_sweep(args.config, args.out)
    runs = sweep.runs
    if args.runs:
        wanted = [r.strip() for r in args.runs.split(",") if r.strip()]
        missing = [w for w in wanted if w not in {r.name for r in runs}]
        if missing:
            raise SweepConfigError(f"unknown run(s) {', '.join(missing)}; this sweep has {', '.join(r.name for r in runs)}")
        runs = [r for r in runs if r.name in wanted]
    if args.dry_run:
        for run in runs:
            print(f"# {run.name} (method {run.method}, n={run.n})")
            print(shlex.join(fit_command(sweep, run, sweep.out / run.name, extra)))
        return 0
    import torch

    from lovmm.threads import auto_threads

    threads = args.threads or auto_threads()
    torch.set_num_threads(threads)
    print(f"[sweep] {sweep.name}: {len(runs)} run(s) -> {sweep.out} ({threads} torch thread(s) per process)")
    ensure_demos(sweep.demos_root, sweep.train_tasks, max(r.n for r in runs), sweep.n_val)
    for run in runs:
        run_one(sweep, run, extra, progress=not args.no_progress, threads=threads)
    written = assemble(sweep)
    tables_md = sweep.out / "tables" / "tables.md"
    if tables_md.is_file():
        print(tables_md.read_text())
    print(f"[sweep] wrote {len(written)} files under {sweep.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
